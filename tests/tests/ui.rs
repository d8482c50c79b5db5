//! The UI suite (STYLE.md §10): every `tests/suite/**/*.pol` file is analysed and its
//! diagnostics are compared with the expectations written inside it, as comment lines:
//!
//! ```text
//! // error[unknown-type]: 4:14
//! // warning[unused-declaration]: 3:8 substring of the message
//! ```
//!
//! (1-based line and character column of the primary span's start, then an optional piece of
//! text that must occur in the message, the primary label or the help line, so suggestions
//! like "did you mean `Object`?" can be tested too). A file without expectations must produce no diagnostic at all. Directives:
//! `// options: allow-chattering` sets [`Options`]; `// select-task` or `// select-task: NAME`
//! also runs [`policyc_sema::select_task`] and includes its diagnostic; `// bind: lab` also
//! binds the (first) task's BT to the simulated lab as `policyc run` does and includes the
//! binding diagnostics (skills and conditions the lab does not implement as declared).
//! Expectations are comments, so they never disturb what is checked.

use std::path::{Path, PathBuf};

use policyc_sema::{analyze, select_task, Analysis, Options, Stdlib};
use policyc_syntax::{Code, Diagnostic, Severity};

/// One expected diagnostic, as written in a suite file.
#[derive(Clone, Debug, PartialEq)]
struct Expectation {
    severity: Severity,
    code: Code,
    line: usize,
    column: usize,
    /// Must occur in the message when given.
    fragment: Option<String>,
    /// Line of the comment itself, for failure messages.
    written_on: usize,
}

impl Expectation {
    fn render(&self, file: &str) -> String {
        let fragment = self.fragment.as_deref().map(|f| format!(" …{f}…")).unwrap_or_default();
        format!(
            "{file}:{}:{}: {}[{}]{fragment}   (expected on line {})",
            self.line,
            self.column,
            self.severity.as_str(),
            self.code,
            self.written_on
        )
    }
}

/// Everything a suite file asks for.
#[derive(Debug, Default, PartialEq)]
struct SuiteFile {
    expectations: Vec<Expectation>,
    options: OptionsRequested,
    /// `Some(None)`: `// select-task`; `Some(Some(name))`: `// select-task: name`.
    select_task: Option<Option<String>>,
    /// `// bind: lab`.
    bind_lab: bool,
}

#[derive(Debug, Default, PartialEq)]
struct OptionsRequested {
    allow_chattering: bool,
}

/// A diagnostic as the suite compares it: position of the primary span in its file.
#[derive(Clone, Debug)]
struct Actual {
    severity: Severity,
    code: Code,
    file: String,
    line: usize,
    column: usize,
    message: String,
    /// The primary label's message and the help line, also searched for a fragment.
    details: String,
    in_checked_file: bool,
}

impl Actual {
    fn render(&self) -> String {
        format!(
            "{}:{}:{}: {}[{}]: {}",
            self.file,
            self.line,
            self.column,
            self.severity.as_str(),
            self.code,
            self.message
        )
    }

    fn matches(&self, expected: &Expectation) -> bool {
        self.in_checked_file
            && self.severity == expected.severity
            && self.code == expected.code
            && self.line == expected.line
            && self.column == expected.column
            && expected
                .fragment
                .as_deref()
                .is_none_or(|f| self.message.contains(f) || self.details.contains(f))
    }
}

/// Read the expectations and directives of a suite file; an error names a malformed line.
fn parse_suite_file(text: &str) -> Result<SuiteFile, String> {
    let mut suite = SuiteFile::default();
    for (index, line) in text.lines().enumerate() {
        let line_number = index + 1;
        let Some(comment) = line.trim_start().strip_prefix("//") else { continue };
        let comment = comment.trim();
        let severity = if comment.starts_with("error[") {
            Some(Severity::Error)
        } else if comment.starts_with("warning[") {
            Some(Severity::Warning)
        } else {
            None
        };
        if let Some(severity) = severity {
            let expectation = parse_expectation(severity, comment, line_number)
                .map_err(|problem| format!("line {line_number}: {problem}: `{comment}`"))?;
            suite.expectations.push(expectation);
        } else if let Some(options) = comment.strip_prefix("options:") {
            for option in options.split([',', ' ']).filter(|o| !o.is_empty()) {
                match option {
                    "allow-chattering" => suite.options.allow_chattering = true,
                    other => return Err(format!("line {line_number}: unknown option `{other}`")),
                }
            }
        } else if let Some(world) = comment.strip_prefix("bind:") {
            if world.trim() != "lab" {
                return Err(format!("line {line_number}: write `// bind: lab`"));
            }
            suite.bind_lab = true;
        } else if let Some(rest) = comment.strip_prefix("select-task") {
            let name =
                rest.trim().strip_prefix(':').map(|name| name.trim().to_string()).filter(|n| !n.is_empty());
            if name.is_none() && !rest.trim().is_empty() && rest.trim() != ":" {
                return Err(format!("line {line_number}: write `// select-task` or `// select-task: NAME`"));
            }
            suite.select_task = Some(name);
        }
    }
    Ok(suite)
}

/// `error[code]: L:C optional message fragment`
fn parse_expectation(severity: Severity, comment: &str, written_on: usize) -> Result<Expectation, String> {
    let open = comment.find('[').ok_or("missing `[`")?;
    let close = comment.find("]:").ok_or("missing `]:`")?;
    let code_name = comment.get(open + 1..close).ok_or("malformed code")?;
    let code = Code::maybe_from_str(code_name).ok_or_else(|| format!("unknown code `{code_name}`"))?;
    let rest = comment[close + 2..].trim_start();
    let (position, fragment) = match rest.split_once(char::is_whitespace) {
        Some((position, fragment)) => (position, Some(fragment.trim().to_string()).filter(|f| !f.is_empty())),
        None => (rest, None),
    };
    let (line, column) = position.split_once(':').ok_or("position must be LINE:COLUMN")?;
    let line = line.parse().map_err(|_| "line is not a number")?;
    let column = column.parse().map_err(|_| "column is not a number")?;
    Ok(Expectation { severity, code, line, column, fragment, written_on })
}

/// The diagnostics of binding the first task's BT to the simulated lab (`// bind: lab`).
fn lab_binding_diagnostics(analysis: &Analysis) -> Result<Vec<Diagnostic>, String> {
    let Some(Some(bt)) = analysis.bts.first() else { return Ok(Vec::new()) };
    let lab = policyc_sim::Lab::default_lab().map_err(|e| e.to_string())?;
    let mut world =
        policyc_sim::SimWorld::new(lab, &policyc_sim::Scenario::nominal(), 0).map_err(|e| e.to_string())?;
    world.bind(&analysis.model).map_err(|e| e.to_string())?;
    let policy = policyc_runtime::Policy::Bt(bt);
    Ok(match policyc_runtime::Session::new(&policy, &analysis.model, &world, &Default::default()) {
        Ok(_) => Vec::new(),
        Err(error) => error.diagnostics(),
    })
}

fn actual_diagnostics(analysis: &Analysis, extra: Option<Diagnostic>) -> Vec<Actual> {
    actual_diagnostics_with(analysis, extra.into_iter().collect())
}

fn actual_diagnostics_with(analysis: &Analysis, extra: Vec<Diagnostic>) -> Vec<Actual> {
    analysis
        .diagnostics
        .iter()
        .chain(&extra)
        .map(|diagnostic| {
            let span = diagnostic.primary.span;
            let source = analysis.sources.get(span.file);
            let (line, column) = source.line_col_human(span.start as usize);
            Actual {
                severity: diagnostic.severity,
                code: diagnostic.code,
                file: source.name.clone(),
                line,
                column,
                message: diagnostic.message.clone(),
                details: format!(
                    "{}\n{}",
                    diagnostic.primary.message,
                    diagnostic.help.as_deref().unwrap_or_default()
                ),
                in_checked_file: span.file == analysis.file,
            }
        })
        .collect()
}

/// Pair expectations with diagnostics; returns the expectations nobody met and the
/// diagnostics nobody expected. Expectations with a message fragment choose first, so a
/// plain `L:C` expectation cannot take the diagnostic a more specific one needs.
fn compare(expectations: &[Expectation], actual: &[Actual]) -> (Vec<Expectation>, Vec<Actual>) {
    let mut taken = vec![false; actual.len()];
    let mut missing = Vec::new();
    let specific_first = expectations
        .iter()
        .filter(|e| e.fragment.is_some())
        .chain(expectations.iter().filter(|e| e.fragment.is_none()));
    for expected in specific_first {
        match (0..actual.len()).find(|&i| !taken[i] && actual[i].matches(expected)) {
            Some(i) => taken[i] = true,
            None => missing.push(expected.clone()),
        }
    }
    let unexpected = actual.iter().zip(&taken).filter(|(_, &t)| !t).map(|(a, _)| a.clone()).collect();
    (missing, unexpected)
}

/// Run one suite file; `Err` carries a readable account of every difference.
fn check_suite_file(path: &Path, display: &str) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{display}: cannot read: {e}"))?;
    let suite = parse_suite_file(&text).map_err(|problem| format!("{display}: {problem}"))?;
    let options = Options { allow_chattering: suite.options.allow_chattering };
    let analysis = analyze(display, &text, &Stdlib, options);
    let selected = suite.select_task.as_ref().and_then(|name| select_task(&analysis, name.as_deref()).err());
    let mut extra: Vec<Diagnostic> = selected.into_iter().collect();
    if suite.bind_lab && !analysis.has_errors() {
        extra.extend(
            lab_binding_diagnostics(&analysis)
                .map_err(|e| format!("{display}: cannot bind to the lab: {e}"))?,
        );
    }
    let actual = actual_diagnostics_with(&analysis, extra);
    let (missing, unexpected) = compare(&suite.expectations, &actual);
    if missing.is_empty() && unexpected.is_empty() {
        return Ok(());
    }
    let mut report = format!("{display}: diagnostics differ from the expectations\n");
    for expected in &missing {
        report.push_str(&format!("  missing:    {}\n", expected.render(display)));
    }
    for actual in &unexpected {
        report.push_str(&format!("  unexpected: {}\n", actual.render()));
    }
    Err(report)
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map(Path::to_path_buf).unwrap_or_default()
}

fn suite_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("suite")
}

/// Every `.pol` file under `dir`, sorted, so failures always come in the same order.
fn suite_files(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(dir) = pending.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                pending.push(path);
            } else if path.extension().is_some_and(|e| e == "pol") {
                found.push(path);
            }
        }
    }
    found.sort();
    found
}

fn display_name(path: &Path) -> String {
    let root = workspace_root();
    path.strip_prefix(&root).unwrap_or(path).display().to_string()
}

#[test]
fn ui_suite_matches_expectations() {
    let files = suite_files(&suite_root());
    assert!(
        files.len() >= 20,
        "expected the suite under {}, found {} files",
        suite_root().display(),
        files.len()
    );
    let failures: Vec<String> =
        files.iter().filter_map(|path| check_suite_file(path, &display_name(path)).err()).collect();
    assert!(
        failures.is_empty(),
        "{} of {} suite files failed:\n{}",
        failures.len(),
        files.len(),
        failures.join("\n")
    );
}

#[test]
fn every_code_has_a_suite_file() {
    let mut expected_codes = std::collections::BTreeSet::new();
    let mut problems = Vec::new();
    for path in suite_files(&suite_root()) {
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        let Ok(suite) = parse_suite_file(&text) else { continue };
        let codes: std::collections::BTreeSet<Code> = suite.expectations.iter().map(|e| e.code).collect();
        // A file named after a code must expect that code.
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
        if let Some(code) = Code::maybe_from_str(stem) {
            if !codes.contains(&code) {
                problems
                    .push(format!("{} is named after `{code}` but does not expect it", display_name(&path)));
            }
        }
        expected_codes.extend(codes);
    }
    let missing: Vec<&str> =
        Code::ALL.iter().filter(|c| !expected_codes.contains(c)).map(|c| c.as_str()).collect();
    if !missing.is_empty() {
        problems.push(format!("codes no suite file expects: {}", missing.join(", ")));
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn fetch_example_is_clean() {
    let path = workspace_root().join("examples/fetch.pol");
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(text.contains("use moma"), "examples/fetch.pol should be the baseline: {text}");
    let analysis = analyze("examples/fetch.pol", &text, &Stdlib, Options::default());
    let rendered: Vec<String> = actual_diagnostics(&analysis, None).iter().map(Actual::render).collect();
    assert!(rendered.is_empty(), "examples/fetch.pol should be clean:\n{}", rendered.join("\n"));
    let model = &analysis.model;
    assert_eq!(model.tasks.len(), 1);
    assert_eq!(model.tasks[0].goals.len(), 1);
    assert_eq!(model.atom_name(&model.tasks[0].goals[0].atom), "ObjectAt(cube, delivery)");
    assert_eq!(model.skills.len(), 8, "the stdlib's eight skills");
}

#[test]
fn expectation_lines_are_read() {
    let text = "// error[unknown-type]: 4:14\n  // warning[unused-declaration]: 3:8 never used\n// options: allow-chattering\n// select-task: Fetch\n// plain comment\n";
    let suite = parse_suite_file(text).unwrap_or_default();
    assert_eq!(suite.expectations.len(), 2);
    assert_eq!(suite.expectations[0].code, Code::UnknownType);
    assert_eq!((suite.expectations[0].line, suite.expectations[0].column), (4, 14));
    assert_eq!(suite.expectations[1].severity, Severity::Warning);
    assert_eq!(suite.expectations[1].fragment.as_deref(), Some("never used"));
    assert!(suite.options.allow_chattering);
    assert_eq!(suite.select_task, Some(Some("Fetch".to_string())));
    assert!(parse_suite_file("// error[no-such-code]: 1:1").is_err());
    assert!(parse_suite_file("// error[unknown-type]: x:1").is_err());
}

#[test]
fn comparison_reports_missing_and_unexpected() {
    let expected =
        parse_suite_file("// error[unknown-type]: 2:3\n// error[unknown-name]: 5:1 named `kitchen`")
            .unwrap_or_default()
            .expectations;
    let actual = vec![
        Actual {
            severity: Severity::Error,
            code: Code::UnknownType,
            file: "a.pol".into(),
            line: 2,
            column: 3,
            message: "no type named `Objct`".into(),
            details: String::new(),
            in_checked_file: true,
        },
        Actual {
            severity: Severity::Error,
            code: Code::UnknownName,
            file: "a.pol".into(),
            line: 5,
            column: 1,
            message: "no entity named `kitchn`".into(),
            details: "did you mean `kitchen`?".into(),
            in_checked_file: true,
        },
    ];
    let (missing, unexpected) = compare(&expected, &actual);
    assert_eq!(missing.len(), 1, "the fragment `named `kitchen`` is neither in the message nor in the help");
    assert_eq!(missing[0].code, Code::UnknownName);
    assert_eq!(unexpected.len(), 1);
    assert_eq!(unexpected[0].line, 5);
}
