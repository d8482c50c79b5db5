//! Fuzzing the whole front end (STYLE §11): arbitrary text, soups of the language's tokens and
//! mutated examples go through parse → resolve → plan without a panic, and every diagnostic's
//! spans lie inside the file they name.

use policyc_sema::{analyze, Analysis, Options, Stdlib};
use proptest::prelude::*;

const TOKENS: &[&str] = &[
    "use",
    "moma",
    "type",
    "entity",
    "condition",
    "exclusive",
    "skill",
    "pre",
    "post",
    "del",
    "cost",
    "task",
    "goal",
    "always",
    "for",
    "Object",
    "Location",
    "cube",
    "delivery",
    "RobotAt",
    "InHand",
    "ObjectAt",
    "MoveTo",
    "Docked",
    "BatteryOk",
    "o",
    "at",
    "_",
    "1",
    "2.5",
    "(",
    ")",
    "{",
    "}",
    ",",
    ":",
    "//x\n",
    "/*",
    "*/",
    "\n",
    "é",
];

fn soup() -> impl Strategy<Value = String> {
    prop::collection::vec(prop::sample::select(TOKENS), 0..80).prop_map(|tokens| tokens.join(" "))
}

fn spans_inside_their_files(analysis: &Analysis) -> bool {
    analysis.diagnostics.iter().all(|d| {
        std::iter::once(&d.primary).chain(&d.labels).all(|label| {
            let len = analysis.sources.get(label.span.file).text.len() as u32;
            label.span.start <= label.span.end && label.span.end <= len
        })
    })
}

fn examples() -> Vec<String> {
    let folder = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut texts: Vec<String> = std::fs::read_dir(folder)
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .filter(|e| e.path().extension().is_some_and(|x| x == "pol"))
                .filter_map(|e| std::fs::read_to_string(e.path()).ok())
                .collect()
        })
        .unwrap_or_default();
    texts.sort();
    texts
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn arbitrary_text_never_panics(text in any::<String>()) {
        let analysis = analyze("fuzz.pol", &text, &Stdlib, Options::default());
        prop_assert!(spans_inside_their_files(&analysis));
    }

    #[test]
    fn token_soups_never_panic(text in soup(), allow in any::<bool>()) {
        let analysis = analyze("soup.pol", &text, &Stdlib, Options { allow_chattering: allow });
        prop_assert!(spans_inside_their_files(&analysis));
    }

    #[test]
    fn mutated_examples_never_panic(which in 0usize..16, at in any::<prop::sample::Index>(), cut in 0usize..12, insert in soup()) {
        let texts = examples();
        prop_assume!(!texts.is_empty());
        let text = &texts[which % texts.len()];
        let mut start = at.index(text.len() + 1);
        while !text.is_char_boundary(start) { start -= 1; }
        let mut end = (start + cut).min(text.len());
        while !text.is_char_boundary(end) { end -= 1; }
        let mutated = format!("{}{}{}", &text[..start], insert, &text[end..]);
        let analysis = analyze("mutated.pol", &mutated, &Stdlib, Options::default());
        prop_assert!(spans_inside_their_files(&analysis));
    }
}

#[test]
fn every_example_is_clean_or_only_chatters() {
    for text in examples() {
        let analysis = analyze("example.pol", &text, &Stdlib, Options::default());
        let errors: Vec<_> = analysis.diagnostics.iter().filter(|d| d.is_error()).map(|d| d.code).collect();
        assert!(
            errors.iter().all(|c| c.as_str() == "chattering-order"),
            "an example has unexpected errors: {errors:?}"
        );
    }
}
