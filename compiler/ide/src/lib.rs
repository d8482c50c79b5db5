//! The editor's questions about one analysed `.pol` file, answered as plain data: hover,
//! completion, go to definition, references, the outline, semantic tokens, quick fixes,
//! formatting and the diagnostics as an editor shows them.
//!
//! Every query takes a [`FileAnalysis`] (the compiler's [`Analysis`] of one file) and, where a
//! cursor matters, a **byte** offset into its text, and returns Rust values whose places are
//! byte [`Span`]s. Nothing here knows the Language Server Protocol, JSON or UTF-16: the
//! language server in `compiler/cli/src/lsp` converts positions at its edge and maps these
//! values to lsp-types (rust-analyzer's `ide` crate and Typst's `typst-ide` are the model).
//! Like the other compiler crates this one does no I/O.

mod completion;
mod describe;
mod diagnostics;
mod fixes;
mod hover;
mod navigation;
mod outline;
mod semantic_tokens;

pub use completion::{completions, Completion, CompletionKind};
pub use diagnostics::{editor_diagnostic, editor_diagnostics, EditorDiagnostic, Related};
pub use fixes::{fixes, formatting, Fix, TextEdit};
pub use hover::{hover, Hover};
pub use navigation::{definition, references};
pub use outline::{outline, OutlineItem, OutlineKind};
pub use semantic_tokens::{semantic_tokens, SemanticToken, TokenKind, TokenModifiers};

use policyc_sema::{Analysis, Options, Symbol};
use policyc_syntax::{ast, FileId, Span};

/// One analysed file: what every query reads. Immutable, so an editor can answer requests from
/// one version while a newer one is analysed.
#[derive(Debug)]
pub struct FileAnalysis {
    analysis: Analysis,
}

impl FileAnalysis {
    /// Run the same front end and checks as `policyc check` on `text` (named `name` in
    /// diagnostics), with the embedded stdlib for `use moma`.
    pub fn analyze(name: &str, text: &str) -> FileAnalysis {
        FileAnalysis::new(policyc_sema::analyze(name, text, &policyc_sema::Stdlib, Options::default()))
    }

    /// Queries over an analysis made elsewhere (other options or module loader).
    pub fn new(analysis: Analysis) -> FileAnalysis {
        FileAnalysis { analysis }
    }

    pub fn analysis(&self) -> &Analysis {
        &self.analysis
    }

    pub fn model(&self) -> &policyc_ir::model::Model {
        &self.analysis.model
    }

    /// Every file of the analysis: the analysed one and the modules it uses.
    pub fn sources(&self) -> &policyc_syntax::SourceMap {
        &self.analysis.sources
    }

    /// The text of the analysed file.
    pub fn text(&self) -> &str {
        &self.analysis.sources.get(self.analysis.file).text
    }

    /// The analysed file's id: spans with another id are in a used module (the stdlib).
    pub fn file(&self) -> FileId {
        self.analysis.file
    }

    /// The analysed file's syntax tree (the checked file is always first).
    pub fn ast(&self) -> Option<&ast::File> {
        self.analysis.asts.iter().find(|(file, _)| *file == self.analysis.file).map(|(_, ast)| ast)
    }

    /// The innermost symbol (definition or reference) at byte `offset` of the analysed file,
    /// and the span of its name there. A cursor just after a name still finds it.
    pub fn maybe_symbol_at(&self, offset: usize) -> Option<(Symbol, Span)> {
        let symbols = &self.analysis.symbols;
        let offset = self.clamp(offset) as u32;
        symbols
            .definitions
            .iter()
            .chain(symbols.references.iter())
            .filter(|(_, span)| span.file == self.analysis.file && span.start <= offset && offset <= span.end)
            .min_by_key(|(_, span)| (span.len(), span.start))
            .copied()
    }

    /// Where `symbol` is defined (the first definition, if a duplicate was reported); in any
    /// file of the analysis.
    pub fn maybe_definition(&self, symbol: Symbol) -> Option<Span> {
        self.analysis.symbols.definitions.iter().find(|(s, _)| *s == symbol).map(|(_, span)| *span)
    }

    /// An offset from an editor, clamped into the text (a stale cursor past the end is at the end).
    fn clamp(&self, offset: usize) -> usize {
        offset.min(self.text().len())
    }
}

#[cfg(test)]
pub(crate) mod test_support {
    use super::FileAnalysis;

    /// The analysis of `source` with its one `|` removed, and the byte offset of the `|`.
    pub fn analyze_at(source: &str) -> (FileAnalysis, usize) {
        let offset = source.find('|').unwrap_or(source.len());
        let text = source.replacen('|', "", 1);
        (FileAnalysis::analyze("test.pol", &text), offset)
    }

    /// Byte span `start..start + needle.len()` of the `n`th `needle` in `text`.
    pub fn nth(text: &str, needle: &str, n: usize) -> std::ops::Range<usize> {
        let start =
            text.match_indices(needle).nth(n).map_or_else(|| panic!("no {n}th `{needle}`"), |(i, _)| i);
        start..start + needle.len()
    }
}
