//! The analysis' diagnostics as an editor shows them: each one placed in the analysed file and
//! written as one message. A problem located in another file (the stdlib) is shown at the `use`
//! line that loads it, with its real place as related information, since the user's document
//! is the only one the editor shows problems for.

use crate::FileAnalysis;
use policyc_sema::Symbol;
use policyc_syntax::{ast, Code, Diagnostic, FileId, Severity, Span};

/// One diagnostic, ready for an editor.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EditorDiagnostic {
    /// Where to show it: always a span of the analysed file.
    pub span: Span,
    pub severity: Severity,
    pub code: Code,
    /// The message with the primary label's text, the notes and the help on lines of their own.
    pub message: String,
    /// Other places that explain it, in any file of the analysis.
    pub related: Vec<Related>,
    /// The diagnostic is about code that does nothing (an unused declaration), which editors
    /// fade out.
    pub unnecessary: bool,
}

/// A place that explains a diagnostic.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Related {
    pub span: Span,
    pub message: String,
}

/// Every diagnostic of the analysis, in its order (by file and position).
pub fn editor_diagnostics(analysis: &FileAnalysis) -> Vec<EditorDiagnostic> {
    analysis.analysis().diagnostics.iter().map(|d| editor_diagnostic(analysis, d)).collect()
}

/// One compiler diagnostic (of this analysis' files) as an editor shows it.
pub fn editor_diagnostic(analysis: &FileAnalysis, diagnostic: &Diagnostic) -> EditorDiagnostic {
    let primary = diagnostic.primary.span;
    let mut related = Vec::new();
    let mut message = diagnostic.message.clone();
    let span = if primary.file == analysis.file() {
        primary
    } else {
        let file_name = &analysis.sources().get(primary.file).name;
        message = format!("in {file_name}: {message}");
        let text = if diagnostic.primary.message.is_empty() {
            diagnostic.message.clone()
        } else {
            diagnostic.primary.message.clone()
        };
        related.push(Related { span: primary, message: text });
        use_site(analysis, primary.file)
    };
    if !diagnostic.primary.message.is_empty() && diagnostic.primary.message != diagnostic.message {
        message.push_str(&format!("\n{}", diagnostic.primary.message));
    }
    for note in &diagnostic.notes {
        message.push_str(&format!("\nnote: {note}"));
    }
    if let Some(help) = &diagnostic.help {
        message.push_str(&format!("\nhelp: {help}"));
    }
    for label in &diagnostic.labels {
        related.push(Related { span: label.span, message: label.message.clone() });
    }
    EditorDiagnostic {
        span,
        severity: diagnostic.severity,
        code: diagnostic.code,
        message,
        related,
        unnecessary: diagnostic.code == Code::UnusedDeclaration,
    }
}

/// The `use` line that brought `file` in, as a span of the analysed file (its start, if no
/// `use` is found).
fn use_site(analysis: &FileAnalysis, file: FileId) -> Span {
    let by_symbol = analysis
        .analysis()
        .symbols
        .references
        .iter()
        .find(|(symbol, span)| *symbol == Symbol::Module(file) && span.file == analysis.file());
    let span = by_symbol.map(|(_, span)| *span).or_else(|| {
        analysis.ast()?.items.iter().find_map(|item| match item {
            ast::Item::Use(decl) => Some(decl.span),
            _ => None,
        })
    });
    span.filter(|span| span.file == analysis.file()).unwrap_or(Span::new(analysis.file(), 0, 0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagnostics_keep_byte_spans_and_flatten_help_and_labels() {
        let text = "// ☕\nuse moma\nentity kübel: Objct\n";
        let analysis = FileAnalysis::analyze("test.pol", text);
        let diagnostics = editor_diagnostics(&analysis);
        assert_eq!(diagnostics.len(), 1, "{diagnostics:?}");
        let unknown = &diagnostics[0];
        assert_eq!(unknown.code, Code::UnknownType);
        assert_eq!(unknown.severity, Severity::Error);
        // `Objct` starts after `entity kübel: ` (15 bytes) on the third line.
        let start = text.find("Objct").unwrap_or(0);
        assert_eq!(start, "// ☕\nuse moma\n".len() + 15);
        assert_eq!(unknown.span, Span::new(analysis.file(), start, start + 5));
        assert!(unknown.message.contains("help: did you mean `Object`?"), "{}", unknown.message);
        assert!(!unknown.unnecessary);

        let file = analysis.file();
        let duplicate =
            Diagnostic::new(Code::DuplicateDefinition, "`A` is defined twice", Span::new(file, 5, 6))
                .with_primary_message("second definition")
                .with_label(Span::new(file, 0, 4), "first definition")
                .with_note("names are global")
                .with_help("rename one of them");
        let shown = editor_diagnostic(&analysis, &duplicate);
        assert_eq!(shown.span, Span::new(file, 5, 6));
        assert_eq!(
            shown.message,
            "`A` is defined twice\nsecond definition\nnote: names are global\nhelp: rename one of them"
        );
        assert_eq!(
            shown.related,
            vec![Related { span: Span::new(file, 0, 4), message: "first definition".into() }]
        );
    }

    #[test]
    fn a_problem_in_the_stdlib_is_shown_at_the_use_line() {
        let text = "// the domain ☕\nuse moma\n";
        let analysis = FileAnalysis::analyze("test.pol", text);
        let Some(moma) = analysis.sources().maybe_find(policyc_sema::MOMA_NAME) else {
            panic!("`use moma` loads the stdlib");
        };
        let inside =
            Diagnostic::new(Code::UnusedDeclaration, "condition `Safe` is never used", Span::new(moma, 0, 4));
        let shown = editor_diagnostic(&analysis, &inside);
        let moma_name = text.find("moma").unwrap_or(0);
        assert_eq!(shown.span, Span::new(analysis.file(), moma_name, moma_name + 4));
        assert_eq!(shown.message, "in <stdlib>/moma.pol: condition `Safe` is never used");
        assert_eq!(
            shown.related,
            vec![Related { span: Span::new(moma, 0, 4), message: "condition `Safe` is never used".into() }]
        );
        assert!(shown.unnecessary);
    }
}
