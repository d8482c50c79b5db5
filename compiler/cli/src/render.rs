//! Rendering of diagnostics for the terminal: `human` (ariadne), `short` (one line each) and
//! `json` (one array). The only place that knows about ariadne.
//!
//! Human output stays small and linear at any input size: at most [`MAX_HUMAN_DIAGNOSTICS`]
//! reports, each rendered from an excerpt of the lines it points at (long lines cut to a
//! window around the span) with long texts capped, so one report never costs the file's size.

use ariadne::{Config, IndexType, Label, Report, ReportKind};
use policyc_syntax::{Diagnostic, FileId, Severity, SourceMap};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::Write;

/// Most diagnostics one human-format listing shows; the rest are counted in one line (the
/// short and JSON formats list all). A screenful of reports is what a reader can use, and
/// ariadne's cost grows with each.
pub const MAX_HUMAN_DIAGNOSTICS: usize = 50;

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
            for diagnostic in diagnostics.iter().take(MAX_HUMAN_DIAGNOSTICS) {
                write_human(out, sources, diagnostic, color)?;
            }
            let more = diagnostics.len().saturating_sub(MAX_HUMAN_DIAGNOSTICS);
            if more > 0 {
                writeln!(out, "{ELLIPSIS} and {more} more (use `--message-format short` to see all)")?;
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
    let clamp = |span: policyc_syntax::Span| {
        // ariadne wants a range inside the text; an empty span at EOF is widened to nothing past it.
        let len = sources.get(span.file).text.len();
        let start = (span.start as usize).min(len);
        let end = (span.end as usize).clamp(start, len);
        (span.file, start, end)
    };
    let primary = clamp(diagnostic.primary.span);
    let shown_labels = &diagnostic.labels[..diagnostic.labels.len().min(MAX_LABELS)];
    let mut spans = vec![primary];
    spans.extend(shown_labels.iter().map(|label| clamp(label.span)));
    let excerpts = Excerpts::new(sources, &spans, primary);
    let name_of = |file: FileId| sources.get(file).name.clone();
    let at = |(file, start, end): (FileId, usize, usize)| (name_of(file), excerpts.map(file, start, end));

    let config = Config::default().with_index_type(IndexType::Byte).with_color(color);
    let mut report = Report::build(kind, at(primary))
        .with_config(config)
        .with_code(diagnostic.code)
        .with_message(cap_text(&diagnostic.message));
    let primary_message =
        if diagnostic.primary.message.is_empty() { "here" } else { diagnostic.primary.message.as_str() };
    report = report.with_label(Label::new(at(primary)).with_message(cap_text(primary_message)));
    for label in shown_labels {
        report = report.with_label(Label::new(at(clamp(label.span))).with_message(cap_text(&label.message)));
    }
    if let Some(note) = excerpts.cut_note(sources, primary) {
        report = report.with_note(note);
    }
    for note in &diagnostic.notes {
        report = report.with_note(cap_text(note));
    }
    let hidden_labels = diagnostic.labels.len() - shown_labels.len();
    if hidden_labels > 0 {
        report = report
            .with_note(format!("… and {hidden_labels} more labels (use `--message-format json` to see all)"));
    }
    if let Some(help) = &diagnostic.help {
        report = report.with_help(cap_text(help));
    }
    let cache =
        ariadne::sources(excerpts.files.into_iter().map(|(file, excerpt)| (name_of(file), excerpt.text)));
    report.finish().write(cache, out)
}

/// Longest message, label, note or help shown in human format, in characters; a longer one
/// (a 5 MB identifier inside a message) is cut in the middle.
const MAX_TEXT: usize = 1_000;
/// Most secondary labels shown under one diagnostic.
const MAX_LABELS: usize = 32;
/// A snippet line longer than this (in characters) is cut to a window around the span.
const LONG_LINE: usize = 160;
/// Characters of a cut line shown in all, and before the span's start.
const WINDOW: usize = 120;
const WINDOW_BEFORE: usize = 40;
const ELLIPSIS: &str = "…";

/// `text`, or its start and end around `…` when it is longer than [`MAX_TEXT`].
fn cap_text(text: &str) -> String {
    let chars = text.chars().count();
    if chars <= MAX_TEXT {
        return text.to_string();
    }
    let head: String = text.chars().take(MAX_TEXT - 100).collect();
    let tail: String = text.chars().skip(chars - 60).collect();
    format!("{head}{ELLIPSIS}{tail} ({chars} characters)")
}

/// The texts ariadne renders for one diagnostic: per file, only the lines the labels touch,
/// with long lines cut to a window around the span, so a report costs what it shows, not the
/// size of the file. Untouched lines stay as empty lines, so line numbers (and ariadne's
/// line-number margin) are those of the file.
struct Excerpts {
    files: BTreeMap<FileId, Excerpt>,
}

#[derive(Default)]
struct Excerpt {
    text: String,
    /// Per shown line of the file (zero-based), how its bytes map into `text`.
    lines: BTreeMap<usize, ShownLine>,
}

struct ShownLine {
    /// The line's byte range in the file (without its newline).
    start: usize,
    end: usize,
    /// Where it starts in the excerpt.
    excerpt_start: usize,
    /// The window shown of a cut line: file bytes `window.0..window.1`, after `prefix` bytes of `…`.
    window: Option<(usize, usize, usize)>,
    chars: usize,
}

impl ShownLine {
    /// The excerpt offset of file offset `offset` on this line; offsets cut away map onto the `…`.
    fn map(&self, offset: usize) -> usize {
        let Some((window_start, window_end, prefix)) = self.window else {
            return self.excerpt_start + (offset - self.start);
        };
        if offset < window_start {
            self.excerpt_start
        } else if offset <= window_end {
            self.excerpt_start + prefix + (offset - window_start)
        } else {
            self.excerpt_start + prefix + (window_end - window_start) + ELLIPSIS.len()
        }
    }
}

impl Excerpts {
    fn new(
        sources: &SourceMap,
        spans: &[(FileId, usize, usize)],
        primary: (FileId, usize, usize),
    ) -> Excerpts {
        let mut points: BTreeMap<FileId, BTreeMap<usize, Vec<usize>>> = BTreeMap::new();
        for &(file, start, end) in spans {
            let source = sources.get(file);
            let lines = points.entry(file).or_default();
            let (start_line, _) = source.line_col(start);
            let (end_line, _) = source.line_col(end);
            lines.entry(start_line).or_default().push(start);
            lines.entry(end_line).or_default().push(end);
            // ariadne draws a span's end at its last byte and shows the first line inside a
            // multi-line span: both must keep their text.
            let (last_line, _) = source.line_col(end.saturating_sub(1).max(start));
            lines.entry(last_line).or_default();
            if end_line > start_line {
                lines.entry(start_line + 1).or_default();
            }
        }
        let files = points
            .into_iter()
            .map(|(file, lines)| {
                let focus = (primary.0 == file).then_some(primary.1);
                (file, Excerpt::new(&sources.get(file).text, sources.get(file), &lines, focus))
            })
            .collect();
        Excerpts { files }
    }

    /// `start..end` of `file` as a range of its excerpt.
    fn map(&self, file: FileId, start: usize, end: usize) -> std::ops::Range<usize> {
        let Some(excerpt) = self.files.get(&file) else { return start..end };
        // Shown lines are few; the last one starting at or before the offset holds it.
        let find = |offset: usize| excerpt.lines.values().rev().find(|line| line.start <= offset);
        let mapped = |offset: usize| find(offset).map_or(0, |line| line.map(offset.min(line.end)));
        let (start, end) = (mapped(start), mapped(end));
        start..end.max(start)
    }

    /// A note saying where a cut primary line really is: ariadne's header counts columns in
    /// the excerpt, and offers no way to print another position.
    fn cut_note(&self, sources: &SourceMap, (file, start, _): (FileId, usize, usize)) -> Option<String> {
        let source = sources.get(file);
        let (line, _) = source.line_col(start);
        let shown = self.files.get(&file)?.lines.get(&line)?;
        let (window_start, window_end, _) = shown.window?;
        let (line_number, column) = source.line_col_human(start);
        let (_, first) = source.line_col_human(window_start);
        let (_, after) = source.line_col_human(window_end);
        Some(format!(
            "line {line_number} has {} characters: the snippet shows columns {first}–{}, and the span starts at column {column}",
            shown.chars,
            after - 1
        ))
    }
}

impl Excerpt {
    fn new(
        text: &str,
        source: &policyc_syntax::SourceFile,
        lines: &BTreeMap<usize, Vec<usize>>,
        focus: Option<usize>,
    ) -> Excerpt {
        let mut excerpt = Excerpt::default();
        let mut next_line = 0;
        for (&line, line_points) in lines {
            if line >= source.line_count() {
                continue;
            }
            let start = source.line_start(line);
            // Lines nothing points at are empty: they keep the numbering, not the text.
            excerpt.text.extend(std::iter::repeat_n('\n', line - next_line));
            next_line = line + 1;
            let end = text[start..].find('\n').map_or(text.len(), |newline| start + newline);
            let content = &text[start..end];
            let excerpt_start = excerpt.text.len();
            let chars = content.chars().count();
            let mut window = None;
            if chars > LONG_LINE {
                let anchor = focus
                    .filter(|f| (start..=end).contains(f))
                    .or_else(|| line_points.iter().copied().min())
                    .unwrap_or(start);
                let (window_start, window_end) = window_around(content, anchor - start);
                let prefix = if window_start > 0 { ELLIPSIS } else { "" };
                excerpt.text.push_str(prefix);
                excerpt.text.push_str(&content[window_start..window_end]);
                if window_end < content.len() {
                    excerpt.text.push_str(ELLIPSIS);
                }
                window = Some((start + window_start, start + window_end, prefix.len()));
            } else {
                excerpt.text.push_str(content);
            }
            if end < text.len() {
                excerpt.text.push('\n');
            }
            excerpt.lines.insert(line, ShownLine { start, end, excerpt_start, window, chars });
        }
        excerpt
    }
}

/// Byte range of `content` to show around byte `anchor`: [`WINDOW`] characters, starting
/// [`WINDOW_BEFORE`] characters before it when the line allows.
fn window_around(content: &str, anchor: usize) -> (usize, usize) {
    let anchor = (0..=anchor.min(content.len())).rev().find(|&i| content.is_char_boundary(i)).unwrap_or(0);
    let before: Vec<usize> =
        content[..anchor].char_indices().rev().take(WINDOW_BEFORE).map(|(i, _)| i).collect();
    let mut window_start = before.last().copied().unwrap_or(anchor);
    let mut taken = before.len();
    let mut window_end = anchor;
    for (i, c) in content[anchor..].char_indices() {
        if taken == WINDOW {
            break;
        }
        window_end = anchor + i + c.len_utf8();
        taken += 1;
    }
    // Near the end of the line, show more of what comes before instead.
    for (i, _) in content[..window_start].char_indices().rev() {
        if taken == WINDOW {
            break;
        }
        window_start = i;
        taken += 1;
    }
    (window_start, window_end)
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
