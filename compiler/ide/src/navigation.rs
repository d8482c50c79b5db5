//! Go to definition and find references, straight from the resolver's
//! [`SymbolIndex`](policyc_sema::SymbolIndex): no name is looked up here.

use crate::FileAnalysis;
use policyc_syntax::Span;

/// Where the name at byte `offset` is declared: a span of the analysed file or of a used
/// module (a stdlib name is declared in the stdlib's text).
pub fn definition(analysis: &FileAnalysis, offset: usize) -> Option<Span> {
    let (symbol, _) = analysis.maybe_symbol_at(offset)?;
    analysis.maybe_definition(symbol)
}

/// Every use of the name at byte `offset` (in the analysed file and the modules it uses), plus
/// its declaration when `include_declaration`; sorted by file and position, without repeats.
/// `None` when the cursor is on no name.
pub fn references(analysis: &FileAnalysis, offset: usize, include_declaration: bool) -> Option<Vec<Span>> {
    let (symbol, _) = analysis.maybe_symbol_at(offset)?;
    let symbols = &analysis.analysis().symbols;
    let mut spans: Vec<Span> =
        symbols.references.iter().filter(|(s, _)| *s == symbol).map(|(_, span)| *span).collect();
    if include_declaration {
        spans.extend(symbols.definitions.iter().filter(|(s, _)| *s == symbol).map(|(_, span)| *span));
    }
    spans.sort();
    spans.dedup();
    Some(spans)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::nth;
    use crate::FileAnalysis;

    const FETCH: &str = "// Müll ☕ — non-ASCII before every name\nuse moma\n\nentity kübel: Object\n\
                         /* 🤖 */ entity box: Object\nentity dépôt: Location\n\n\
                         task Fetch {\n    goal ObjectAt(kübel, dépôt)\n    goal ObjectAt(box, dépôt)\n}\n";

    #[test]
    fn definition_is_the_declared_name_in_bytes() {
        let analysis = FileAnalysis::analyze("fetch.pol", FETCH);
        let use_of_kubel = nth(FETCH, "kübel", 1);
        // Anywhere on the name, including just after it.
        for offset in [use_of_kubel.start, use_of_kubel.start + 1, use_of_kubel.end] {
            let span = definition(&analysis, offset);
            assert_eq!(span.map(|s| (s.file, s.range())), Some((analysis.file(), nth(FETCH, "kübel", 0))));
        }
        assert_eq!(definition(&analysis, FETCH.find("Müll").unwrap_or(0)), None, "a comment");
    }

    #[test]
    fn a_stdlib_name_is_defined_in_the_stdlib_text() {
        let analysis = FileAnalysis::analyze("fetch.pol", FETCH);
        let Some(span) = definition(&analysis, nth(FETCH, "Object", 0).start) else {
            panic!("Object is defined in the stdlib");
        };
        assert_ne!(span.file, analysis.file());
        assert_eq!(analysis.sources().get(span.file).name, policyc_sema::MOMA_NAME);
        assert_eq!(analysis.sources().slice(span), "Object");
    }

    #[test]
    fn references_are_sorted_byte_spans_with_the_declaration_on_request() {
        let analysis = FileAnalysis::analyze("fetch.pol", FETCH);
        let offset = nth(FETCH, "dépôt", 2).start + 2; // inside the two-byte `é`
        let ranges = |include| {
            references(&analysis, offset, include)
                .unwrap_or_default()
                .into_iter()
                .map(|s| s.range())
                .collect::<Vec<_>>()
        };
        assert_eq!(ranges(false), vec![nth(FETCH, "dépôt", 1), nth(FETCH, "dépôt", 2)]);
        assert_eq!(
            ranges(true),
            vec![nth(FETCH, "dépôt", 0), nth(FETCH, "dépôt", 1), nth(FETCH, "dépôt", 2)]
        );
        assert_eq!(references(&analysis, 0, true), None);
    }
}
