//! Rendering of diagnostics for the terminal: `human` (ariadne), `short` (one line each) and
//! `json` (one array). The only place that knows about ariadne.

use ariadne::{Config, IndexType, Label, Report, ReportKind};
use policyc_syntax::{Diagnostic, Severity, SourceMap};
use serde::Serialize;
use std::io::Write;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MessageFormat {
    /// Source snippets with labels (ariadne).
    Human,
    /// `file:line:col: error[code]: message`, one per line.
    Short,
    /// One JSON array of diagnostics.
    Json,
}

/// Whether to colour human output: never when NO_COLOR is set or stderr is not a terminal.
pub fn use_color() -> bool {
    use std::io::IsTerminal;
    std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty()) && std::io::stderr().is_terminal()
}

/// Write `diagnostics` in `format`. Human and short go to the writer given (stderr);
/// JSON is one array, so callers print it once for all files of a command.
pub fn write_diagnostics(
    out: &mut dyn Write,
    sources: &SourceMap,
    diagnostics: &[Diagnostic],
    format: MessageFormat,
    color: bool,
) -> std::io::Result<()> {
    match format {
        MessageFormat::Human => {
            for diagnostic in diagnostics {
                write_human(out, sources, diagnostic, color)?;
            }
            Ok(())
        }
        MessageFormat::Short => {
            for diagnostic in diagnostics {
                writeln!(out, "{}", short_line(sources, diagnostic))?;
            }
            Ok(())
        }
        MessageFormat::Json => {
            let records = json_records(sources, diagnostics);
            let text = serde_json::to_string_pretty(&records).map_err(std::io::Error::other)?;
            writeln!(out, "{text}")
        }
    }
}

/// `examples/fetch.pol:3:14: error[unknown-type]: no type named `Objct``
pub fn short_line(sources: &SourceMap, diagnostic: &Diagnostic) -> String {
    let span = diagnostic.primary.span;
    let file = sources.get(span.file);
    let (line, col) = file.line_col_human(span.start as usize);
    format!(
        "{}:{line}:{col}: {}[{}]: {}",
        file.name,
        diagnostic.severity.as_str(),
        diagnostic.code,
        diagnostic.message
    )
}

fn write_human(
    out: &mut dyn Write,
    sources: &SourceMap,
    diagnostic: &Diagnostic,
    color: bool,
) -> std::io::Result<()> {
    let kind = match diagnostic.severity {
        Severity::Error => ReportKind::Error,
        Severity::Warning => ReportKind::Warning,
    };
    let name_of = |span: policyc_syntax::Span| sources.get(span.file).name.clone();
    let clamp = |span: policyc_syntax::Span| {
        // ariadne wants a range inside the text; an empty span at EOF is widened to nothing past it.
        let len = sources.get(span.file).text.len();
        let start = (span.start as usize).min(len);
        let end = (span.end as usize).clamp(start, len);
        start..end
    };
    let primary = diagnostic.primary.span;
    let config = Config::default().with_index_type(IndexType::Byte).with_color(color);
    let mut report = Report::build(kind, (name_of(primary), clamp(primary)))
        .with_config(config)
        .with_code(diagnostic.code)
        .with_message(&diagnostic.message);
    let primary_message =
        if diagnostic.primary.message.is_empty() { "here" } else { diagnostic.primary.message.as_str() };
    report = report.with_label(Label::new((name_of(primary), clamp(primary))).with_message(primary_message));
    for label in &diagnostic.labels {
        report = report
            .with_label(Label::new((name_of(label.span), clamp(label.span))).with_message(&label.message));
    }
    for note in &diagnostic.notes {
        report = report.with_note(note);
    }
    if let Some(help) = &diagnostic.help {
        report = report.with_help(help);
    }
    let cache = ariadne::sources(sources.iter().map(|(_, f)| (f.name.clone(), f.text.clone())));
    report.finish().write(cache, out)
}

#[derive(Serialize)]
struct JsonLabel {
    file: String,
    line: usize,
    column: usize,
    end_line: usize,
    end_column: usize,
    message: String,
}

#[derive(Serialize)]
struct JsonEdit {
    file: String,
    start: u32,
    end: u32,
    replacement: String,
}

#[derive(Serialize)]
struct JsonFix {
    message: String,
    edits: Vec<JsonEdit>,
}

/// One diagnostic as `--message-format json` prints it.
#[derive(Serialize)]
pub struct JsonDiagnostic {
    code: &'static str,
    severity: &'static str,
    message: String,
    file: String,
    line: usize,
    column: usize,
    end_line: usize,
    end_column: usize,
    labels: Vec<JsonLabel>,
    notes: Vec<String>,
    help: Option<String>,
    fix: Option<JsonFix>,
}

fn position(sources: &SourceMap, span: policyc_syntax::Span) -> (String, usize, usize, usize, usize) {
    let file = sources.get(span.file);
    let (line, column) = file.line_col_human(span.start as usize);
    let (end_line, end_column) = file.line_col_human(span.end as usize);
    (file.name.clone(), line, column, end_line, end_column)
}

pub fn json_records(sources: &SourceMap, diagnostics: &[Diagnostic]) -> Vec<JsonDiagnostic> {
    diagnostics.iter().map(|d| json_record(sources, d)).collect()
}

fn json_record(sources: &SourceMap, diagnostic: &Diagnostic) -> JsonDiagnostic {
    let (file, line, column, end_line, end_column) = position(sources, diagnostic.primary.span);
    JsonDiagnostic {
        code: diagnostic.code.as_str(),
        severity: diagnostic.severity.as_str(),
        message: diagnostic.message.clone(),
        file,
        line,
        column,
        end_line,
        end_column,
        labels: diagnostic
            .labels
            .iter()
            .map(|label| {
                let (file, line, column, end_line, end_column) = position(sources, label.span);
                JsonLabel { file, line, column, end_line, end_column, message: label.message.clone() }
            })
            .collect(),
        notes: diagnostic.notes.clone(),
        help: diagnostic.help.clone(),
        fix: diagnostic.fix.as_ref().map(|fix| JsonFix {
            message: fix.message.clone(),
            edits: fix
                .edits
                .iter()
                .map(|edit| JsonEdit {
                    file: sources.get(edit.span.file).name.clone(),
                    start: edit.span.start,
                    end: edit.span.end,
                    replacement: edit.replacement.clone(),
                })
                .collect(),
        }),
    }
}
