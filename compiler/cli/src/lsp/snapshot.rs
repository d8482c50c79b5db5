//! One analysed version of a document: the compiler's [`Analysis`] of its text plus what the
//! editor needs to talk about it (a line index for UTF-16 positions, the diagnostics already
//! converted to LSP types, and where spans in other files — the stdlib — open).

use super::position::LineIndex;
use super::stdlib::{file_uri, StdlibDocument};
use lsp_types::{
    DiagnosticRelatedInformation, DiagnosticSeverity, DiagnosticTag, Location, NumberOrString, Position,
    Range, Uri,
};
use policyc_sema::{Analysis, Options, Symbol};
use policyc_syntax::{ast, Code, Diagnostic, FileId, Severity, Span};

/// An analysed document version. Immutable: requests read it while newer versions are analysed.
#[derive(Debug)]
pub struct Snapshot {
    pub uri: Uri,
    pub version: i32,
    pub analysis: Analysis,
    pub lines: LineIndex,
    /// The analysis' diagnostics for this document, ready to publish.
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
        let analysis = policyc_sema::analyze(uri.as_str(), text, &policyc_sema::Stdlib, Options::default());
        let lines = LineIndex::new(text);
        let mut snapshot = Snapshot { uri, version, analysis, lines, diagnostics: Vec::new(), stdlib };
        if !read_only {
            snapshot.diagnostics =
                snapshot.analysis.diagnostics.iter().map(|d| snapshot.lsp_diagnostic(d)).collect();
        }
        snapshot
    }

    pub fn text(&self) -> &str {
        &self.analysis.sources.get(self.analysis.file).text
    }

    pub fn file(&self) -> FileId {
        self.analysis.file
    }

    /// The user's syntax tree (the checked file is always first).
    pub fn ast(&self) -> Option<&ast::File> {
        self.analysis.asts.iter().find(|(file, _)| *file == self.analysis.file).map(|(_, ast)| ast)
    }

    /// Byte offset of a client position, clamped into the document.
    pub fn offset(&self, position: Position) -> usize {
        self.lines.offset(self.text(), position)
    }

    /// The range of a span of this document (`None` for a span in another file).
    pub fn maybe_range(&self, span: Span) -> Option<Range> {
        (span.file == self.analysis.file)
            .then(|| self.lines.range(self.text(), span.range().start, span.range().end))
    }

    /// Where a span is, in this document, the stdlib copy, or another file named by path.
    pub fn maybe_location(&self, span: Span) -> Option<Location> {
        if let Some(range) = self.maybe_range(span) {
            return Some(Location::new(self.uri.clone(), range));
        }
        let (_, source) = self.analysis.sources.iter().find(|(id, _)| *id == span.file)?;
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

    /// The `use` line that brought `file` in, as a range of this document: where problems
    /// inside the stdlib are shown, since the stdlib is not the user's document.
    fn use_site(&self, file: FileId) -> Range {
        let by_symbol = self
            .analysis
            .symbols
            .references
            .iter()
            .find(|(symbol, span)| *symbol == Symbol::Module(file) && span.file == self.analysis.file);
        let span = by_symbol.map(|(_, span)| *span).or_else(|| {
            self.ast()?.items.iter().find_map(|item| match item {
                ast::Item::Use(decl) => Some(decl.span),
                _ => None,
            })
        });
        match span.and_then(|span| self.maybe_range(span)) {
            Some(range) => range,
            None => Range::new(Position::new(0, 0), Position::new(0, 0)),
        }
    }

    /// One compiler diagnostic as an LSP diagnostic. A diagnostic located in another file
    /// (the stdlib) is shown at the `use` line that loads it, with the real place as related
    /// information.
    fn lsp_diagnostic(&self, diagnostic: &Diagnostic) -> lsp_types::Diagnostic {
        let primary = diagnostic.primary.span;
        let mut related = Vec::new();
        let mut message = diagnostic.message.clone();
        let range = match self.maybe_range(primary) {
            Some(range) => range,
            None => {
                let file_name = self.analysis.sources.get(primary.file).name.clone();
                message = format!("in {file_name}: {message}");
                if let Some(location) = self.maybe_location(primary) {
                    let text = if diagnostic.primary.message.is_empty() {
                        diagnostic.message.clone()
                    } else {
                        diagnostic.primary.message.clone()
                    };
                    related.push(DiagnosticRelatedInformation { location, message: text });
                }
                self.use_site(primary.file)
            }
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
            if let Some(location) = self.maybe_location(label.span) {
                related.push(DiagnosticRelatedInformation { location, message: label.message.clone() });
            }
        }
        let tags = (diagnostic.code == Code::UnusedDeclaration).then(|| vec![DiagnosticTag::UNNECESSARY]);
        lsp_types::Diagnostic {
            range,
            severity: Some(match diagnostic.severity {
                Severity::Error => DiagnosticSeverity::ERROR,
                Severity::Warning => DiagnosticSeverity::WARNING,
            }),
            code: Some(NumberOrString::String(diagnostic.code.as_str().to_string())),
            code_description: None,
            source: Some("policyc".to_string()),
            message,
            related_information: (!related.is_empty()).then_some(related),
            tags,
            data: None,
        }
    }

    /// The innermost symbol (definition or reference) under byte `offset` of this document.
    pub fn maybe_symbol_at(&self, offset: usize) -> Option<(Symbol, Span)> {
        let symbols = &self.analysis.symbols;
        let offset = offset as u32;
        symbols
            .definitions
            .iter()
            .chain(symbols.references.iter())
            .filter(|(_, span)| span.file == self.analysis.file && span.start <= offset && offset <= span.end)
            .min_by_key(|(_, span)| (span.len(), span.start))
            .copied()
    }

    /// Where `symbol` is defined (first definition, if a duplicate was reported).
    pub fn maybe_definition(&self, symbol: Symbol) -> Option<Span> {
        self.analysis.symbols.definitions.iter().find(|(s, _)| *s == symbol).map(|(_, span)| *span)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
        let converted = snapshot.lsp_diagnostic(&diagnostic);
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
        let Some(moma) = snapshot.analysis.sources.maybe_find(policyc_sema::MOMA_NAME) else {
            panic!("`use moma` loads the stdlib");
        };
        let inside =
            Diagnostic::new(Code::UnusedDeclaration, "condition `Safe` is never used", Span::new(moma, 0, 4));
        let converted = snapshot.lsp_diagnostic(&inside);
        assert_eq!(converted.range.start.line, 1, "on the `use moma` line");
        assert_eq!(converted.range.end.line, 1);
        assert_eq!(converted.message, "in <stdlib>/moma.pol: condition `Safe` is never used");
        let related = converted.related_information.unwrap_or_default();
        assert_eq!(related.first().map(|r| r.location.uri.as_str().to_string()), stdlib_uri);
    }
}
