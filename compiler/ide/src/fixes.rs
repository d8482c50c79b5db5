//! Edits an editor can offer: quick fixes (every diagnostic that carries a compiler
//! [`Fix`](policyc_syntax::Fix), above all the reordering of a `chattering-order`), and
//! whole-file formatting with the same formatter as `policyc fmt`.

use crate::FileAnalysis;
use policyc_syntax::{Code, FileId, Span};
use std::ops::Range;

/// Replace the text at `span` by `text`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TextEdit {
    pub span: Span,
    pub text: String,
}

/// One quick fix: edits of the analysed file that resolve a diagnostic.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fix {
    pub title: String,
    /// The index of the diagnostic it fixes in the analysis' diagnostics (which are in the
    /// order of [`editor_diagnostics`](crate::editor_diagnostics)).
    pub diagnostic: usize,
    /// The fix to apply when the user asks for "the" fix (the chattering reordering).
    pub preferred: bool,
    pub edits: Vec<TextEdit>,
}

/// The fixes of the diagnostics whose primary span or a label touches the byte range `range`
/// of the analysed file, in diagnostic order. A fix with an edit outside the analysed file
/// (in the stdlib, say) is left out: applying only part of it would leave a broken file.
pub fn fixes(analysis: &FileAnalysis, range: Range<usize>) -> Vec<Fix> {
    let start = analysis.clamp(range.start) as u32;
    let end = analysis.clamp(range.end) as u32;
    let file = analysis.file();
    let touches = |span: Span| span.file == file && span.start <= end && start <= span.end;
    let mut fixes = Vec::new();
    for (index, diagnostic) in analysis.analysis().diagnostics.iter().enumerate() {
        let Some(fix) = &diagnostic.fix else { continue };
        let here = touches(diagnostic.primary.span) || diagnostic.labels.iter().any(|l| touches(l.span));
        if !here || fix.edits.iter().any(|edit| edit.span.file != file) {
            continue;
        }
        fixes.push(Fix {
            title: fix.message.clone(),
            diagnostic: index,
            preferred: diagnostic.code == Code::ChatteringOrder,
            edits: fix
                .edits
                .iter()
                .map(|edit| TextEdit { span: edit.span, text: edit.replacement.clone() })
                .collect(),
        });
    }
    fixes
}

/// Formatting `text` (a whole file, analysed or not): one edit replacing all of it, no edit
/// when it is already formatted, `None` when it does not parse (the formatter leaves broken
/// files alone). The edit's span is in `FileId(0)`, the id a lone text is formatted under.
pub fn formatting(text: &str) -> Option<Vec<TextEdit>> {
    let file = FileId(0);
    let formatted = policyc_syntax::format::format_source(file, text).ok()?;
    if formatted == text {
        return Some(Vec::new());
    }
    Some(vec![TextEdit { span: Span::new(file, 0, text.len()), text: formatted }])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's chattering example, with non-ASCII names: `Plaçe` wants the robot at `at`
    /// before it picks `ö`.
    const CHATTERING: &str = "type Location\ntype Object: Location\n\n\
        condition RobotAt(target: Location) exclusive\ncondition InHand(ö: Object)\n\
        condition ObjectAt(ö: Object, at: Location)\n\n\
        skill MoveTo(target: Location) { post RobotAt(target) }\n\
        skill Pick(ö: Object) { pre RobotAt(ö) post InHand(ö) del ObjectAt(ö, _) }\n\
        skill Plaçe(ö: Object, at: Location) {\n    pre  RobotAt(at), InHand(ö)\n    post ObjectAt(ö, at)\n    del  InHand(ö)\n}\n\n\
        entity würfel: Object\nentity delivery: Location\n\ntask Fetch { goal ObjectAt(würfel, delivery) }\n";

    fn apply(text: &str, edits: &[TextEdit]) -> String {
        let mut edits = edits.to_vec();
        edits.sort_by_key(|edit| std::cmp::Reverse(edit.span.start));
        let mut text = text.to_string();
        for edit in edits {
            text.replace_range(edit.span.range(), &edit.text);
        }
        text
    }

    #[test]
    fn the_chattering_fix_reorders_the_preconditions_by_byte_spans() {
        let analysis = FileAnalysis::analyze("test.pol", CHATTERING);
        let conflict = CHATTERING.find("RobotAt(at)").unwrap_or(0);
        let fixes = fixes(&analysis, conflict..conflict);
        assert_eq!(fixes.len(), 1, "{fixes:?}");
        let fix = &fixes[0];
        assert!(fix.preferred);
        let diagnostic = &analysis.analysis().diagnostics[fix.diagnostic];
        assert_eq!(diagnostic.code, Code::ChatteringOrder);
        assert!(fix.edits.iter().all(|edit| edit.span.file == analysis.file()));
        let fixed = apply(CHATTERING, &fix.edits);
        assert!(fixed.contains("pre  InHand(ö), RobotAt(at)"), "{fixed}");
        assert!(!FileAnalysis::analyze("test.pol", &fixed).analysis().has_errors());
        // Away from the conflict (in the first line) there is nothing to fix.
        assert_eq!(super::fixes(&analysis, 0..1), Vec::new());
    }

    #[test]
    fn formatting_replaces_the_whole_text_or_nothing() {
        let text = "use moma\nentity   kübel:Object\n";
        let Some(edits) = formatting(text) else { panic!("the text parses") };
        assert_eq!(edits.len(), 1);
        assert_eq!(edits[0].span.range(), 0..text.len());
        assert_eq!(edits[0].text, "use moma\nentity kübel: Object\n");
        assert_eq!(formatting(&edits[0].text), Some(Vec::new()));
        assert_eq!(formatting("skill {{{ ("), None);
    }
}
