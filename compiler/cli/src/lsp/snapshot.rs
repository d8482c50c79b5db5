//! One analysed version of a document: policyc-ide's [`FileAnalysis`] of its text plus what
//! the protocol needs to talk about it (a line index for UTF-16 positions, the diagnostics
//! already converted to LSP types, and where spans in other files — the stdlib — open).

use super::position::LineIndex;
use super::stdlib::{file_uri, StdlibDocument};
use lsp_types::{
    DiagnosticRelatedInformation, DiagnosticSeverity, DiagnosticTag, Location, NumberOrString, Position,
    Range, Uri,
};
use policyc_ide::{EditorDiagnostic, FileAnalysis};
use policyc_syntax::{FileId, Severity, Span};

/// An analysed document version. Immutable: requests read it while newer versions are analysed.
#[derive(Debug)]
pub struct Snapshot {
    pub uri: Uri,
    pub version: i32,
    pub analysis: FileAnalysis,
    pub lines: LineIndex,
    /// The analysis' diagnostics for this document, ready to publish (in the analysis' order,
    /// so a quick fix finds its diagnostic by index).
    pub diagnostics: Vec<lsp_types::Diagnostic>,
    pub stdlib: Option<StdlibDocument>,
}

impl Snapshot {
    /// Run the same front end and checks as `policyc check` on `text`. A `read_only` document
    /// (the stdlib copy opened in the editor) is analysed for hover and navigation, but its own
    /// warnings (declarations no task of the stdlib uses) are not published.
    pub fn analyze(
        uri: Uri,
        version: i32,
        text: &str,
        stdlib: Option<StdlibDocument>,
        read_only: bool,
    ) -> Snapshot {
        let analysis = FileAnalysis::analyze(uri.as_str(), text);
        let lines = LineIndex::new(text);
        let mut snapshot = Snapshot { uri, version, analysis, lines, diagnostics: Vec::new(), stdlib };
        if !read_only {
            snapshot.diagnostics = policyc_ide::editor_diagnostics(&snapshot.analysis)
                .iter()
                .map(|d| snapshot.lsp_diagnostic(d))
                .collect();
        }
        snapshot
    }

    pub fn text(&self) -> &str {
        self.analysis.text()
    }

    pub fn file(&self) -> FileId {
        self.analysis.file()
    }

    /// Byte offset of a client position, clamped into the document.
    pub fn offset(&self, position: Position) -> usize {
        self.lines.offset(self.text(), position)
    }

    /// The range of a span of this document (`None` for a span in another file).
    pub fn maybe_range(&self, span: Span) -> Option<Range> {
        (span.file == self.file())
            .then(|| self.lines.range(self.text(), span.range().start, span.range().end))
    }

    /// The range of a span policyc-ide guarantees to be in this document; an empty range at
    /// the start if it is not (which would be a bug there, not a reason to fail a request).
    pub fn range(&self, span: Span) -> Range {
        self.maybe_range(span).unwrap_or_default()
    }

    /// Where a span is, in this document, the stdlib copy, or another file named by path.
    pub fn maybe_location(&self, span: Span) -> Option<Location> {
        if let Some(range) = self.maybe_range(span) {
            return Some(Location::new(self.uri.clone(), range));
        }
        let (_, source) = self.analysis.sources().iter().find(|(id, _)| *id == span.file)?;
        let uri = if source.name == policyc_sema::MOMA_NAME {
            self.stdlib.as_ref()?.uri.clone()
        } else {
            let path = std::path::Path::new(&source.name);
            if !path.is_absolute() {
                return None;
            }
            file_uri(path)?
        };
        let lines = LineIndex::new(&source.text);
        Some(Location::new(uri, lines.range(&source.text, span.range().start, span.range().end)))
    }

    /// An editor diagnostic as an LSP diagnostic; related places that cannot be opened (a
    /// module named by a relative path) are left out.
    fn lsp_diagnostic(&self, diagnostic: &EditorDiagnostic) -> lsp_types::Diagnostic {
        let related: Vec<DiagnosticRelatedInformation> = diagnostic
            .related
            .iter()
            .filter_map(|related| {
                let location = self.maybe_location(related.span)?;
                Some(DiagnosticRelatedInformation { location, message: related.message.clone() })
            })
            .collect();
        lsp_types::Diagnostic {
            range: self.range(diagnostic.span),
            severity: Some(match diagnostic.severity {
                Severity::Error => DiagnosticSeverity::ERROR,
                Severity::Warning => DiagnosticSeverity::WARNING,
            }),
            code: Some(NumberOrString::String(diagnostic.code.as_str().to_string())),
            code_description: None,
            source: Some("policyc".to_string()),
            message: diagnostic.message.clone(),
            related_information: (!related.is_empty()).then_some(related),
            tags: diagnostic.unnecessary.then(|| vec![DiagnosticTag::UNNECESSARY]),
            data: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use policyc_syntax::{Code, Diagnostic};
    use std::str::FromStr;

    fn uri() -> Uri {
        match Uri::from_str("file:///tmp/test.pol") {
            Ok(uri) => uri,
            Err(err) => panic!("test URI: {err}"),
        }
    }

    #[test]
    fn a_snapshot_keeps_the_analysed_text_and_version() {
        let snapshot = Snapshot::analyze(uri(), 7, "use moma\n", None, false);
        assert_eq!(snapshot.text(), "use moma\n");
        assert_eq!(snapshot.version, 7);
        assert_eq!(snapshot.lines.line_count(), 2);
    }

    #[test]
    fn read_only_documents_publish_nothing() {
        let snapshot = Snapshot::analyze(uri(), 1, "condition Unused €\n", None, true);
        assert!(snapshot.diagnostics.is_empty());
    }

    #[test]
    fn diagnostics_carry_code_severity_help_and_labels() {
        let snapshot = Snapshot::analyze(uri(), 1, "type A\n", None, false);
        let file = snapshot.file();
        let diagnostic =
            Diagnostic::new(Code::DuplicateDefinition, "`A` is defined twice", Span::new(file, 5, 6))
                .with_primary_message("second definition")
                .with_label(Span::new(file, 0, 4), "first definition")
                .with_help("rename one of them");
        let converted =
            snapshot.lsp_diagnostic(&policyc_ide::editor_diagnostic(&snapshot.analysis, &diagnostic));
        assert_eq!(converted.range, Range::new(Position::new(0, 5), Position::new(0, 6)));
        assert_eq!(converted.code, Some(NumberOrString::String("duplicate-definition".into())));
        assert_eq!(converted.severity, Some(DiagnosticSeverity::ERROR));
        assert_eq!(converted.message, "`A` is defined twice\nsecond definition\nhelp: rename one of them");
        let related = converted.related_information.unwrap_or_default();
        assert_eq!(related.len(), 1);
        assert_eq!(related[0].message, "first definition");
        assert_eq!(related[0].location.range, Range::new(Position::new(0, 0), Position::new(0, 4)));
    }

    #[test]
    fn a_problem_inside_the_stdlib_is_shown_at_the_use_line() {
        let stdlib = StdlibDocument::materialize();
        let stdlib_uri = stdlib.as_ref().map(|s| s.uri.as_str().to_string());
        let snapshot = Snapshot::analyze(uri(), 1, "// the domain\nuse moma\n", stdlib, false);
        let Some(moma) = snapshot.analysis.sources().maybe_find(policyc_sema::MOMA_NAME) else {
            panic!("`use moma` loads the stdlib");
        };
        let inside =
            Diagnostic::new(Code::UnusedDeclaration, "condition `Safe` is never used", Span::new(moma, 0, 4));
        let converted = snapshot.lsp_diagnostic(&policyc_ide::editor_diagnostic(&snapshot.analysis, &inside));
        assert_eq!(converted.range.start.line, 1, "on the `use moma` line");
        assert_eq!(converted.range.end.line, 1);
        assert_eq!(converted.message, "in <stdlib>/moma.pol: condition `Safe` is never used");
        let related = converted.related_information.unwrap_or_default();
        assert_eq!(related.first().map(|r| r.location.uri.as_str().to_string()), stdlib_uri);
    }
}
