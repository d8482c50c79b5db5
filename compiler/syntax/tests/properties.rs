//! Property tests of the front end: no input makes the lexer, parser or formatter panic;
//! broken input always gets a diagnostic; generated valid files parse to what was generated;
//! the formatter keeps meaning and comments and is idempotent.

use proptest::prelude::*;
use proptest::sample::select;

use policyc_syntax::lexer::lex;
use policyc_syntax::{format::format_source, parser::parse, FileId};

#[path = "common/mod.rs"]
mod common;
use common::{shape, AtomShape, ClauseShape, GoalShape, Shape};

// ---- generated valid files -------------------------------------------------------------

fn name() -> impl Strategy<Value = String> {
    select(vec!["a", "B", "cube", "Obj_1", "_x", "größe", "café", "π", "x9", "RobotAt", "delivery"])
        .prop_map(str::to_owned)
}

fn params() -> impl Strategy<Value = Vec<(String, String)>> {
    prop::collection::vec((name(), name()), 0..3)
}

fn atom() -> impl Strategy<Value = AtomShape> {
    (name(), prop::collection::vec(prop::option::weighted(0.8, name()), 0..3))
        .prop_map(|(n, a)| AtomShape(n, a))
}

fn clause() -> impl Strategy<Value = ClauseShape> {
    prop_oneof![
        (select(vec!["pre", "post", "del"]), prop::collection::vec(atom(), 1..4))
            .prop_map(|(k, atoms)| ClauseShape::Atoms(k, atoms)),
        select(vec!["1", "2", "0.5", "10.25"]).prop_map(|c| ClauseShape::Cost(c.to_owned())),
        (select(vec!["retry", "backoff", "timeout"]), select(vec!["2", "0", "500ms", "1.5s", "2h", "-1"]))
            .prop_map(|(k, v)| ClauseShape::Decorator(k, v.to_owned())),
    ]
}

fn goal() -> impl Strategy<Value = GoalShape> {
    (select(vec!["goal", "always"]), atom(), prop::option::of((name(), name())))
        .prop_map(|(k, atom, for_clause)| GoalShape(k, atom, for_clause))
}

fn item() -> impl Strategy<Value = Shape> {
    prop_oneof![
        name().prop_map(Shape::Use),
        (name(), prop::option::of(name())).prop_map(|(n, s)| Shape::Type(n, s)),
        (prop::collection::vec(name(), 1..4), name()).prop_map(|(ns, t)| Shape::Entity(ns, t)),
        (name(), params(), any::<bool>()).prop_map(|(n, p, e)| Shape::Condition(n, p, e)),
        (name(), params(), prop::collection::vec(clause(), 0..5)).prop_map(|(n, p, c)| Shape::Skill(n, p, c)),
        (name(), prop::collection::vec(goal(), 0..4)).prop_map(|(n, g)| Shape::Task(n, g)),
    ]
}

fn push_list<T>(tokens: &mut Vec<String>, elements: &[T], mut push: impl FnMut(&mut Vec<String>, &T)) {
    for (index, element) in elements.iter().enumerate() {
        if index > 0 {
            tokens.push(",".into());
        }
        push(tokens, element);
    }
}

fn push_params(tokens: &mut Vec<String>, params: &[(String, String)]) {
    if params.is_empty() {
        return;
    }
    tokens.push("(".into());
    push_list(tokens, params, |t, (n, ty)| t.extend([n.clone(), ":".into(), ty.clone()]));
    tokens.push(")".into());
}

fn push_atom(tokens: &mut Vec<String>, atom: &AtomShape) {
    tokens.push(atom.0.clone());
    if !atom.1.is_empty() {
        tokens.push("(".into());
        push_list(tokens, &atom.1, |t, arg| t.push(arg.clone().unwrap_or_else(|| "_".into())));
        tokens.push(")".into());
    }
}

/// The tokens of a file, to be joined by generated whitespace and comments.
fn tokens_of(items: &[Shape]) -> Vec<String> {
    let mut tokens = Vec::new();
    for item in items {
        match item {
            Shape::Use(n) => tokens.extend(["use".into(), n.clone()]),
            Shape::Type(n, s) => {
                tokens.extend(["type".into(), n.clone()]);
                if let Some(s) = s {
                    tokens.extend([":".into(), s.clone()]);
                }
            }
            Shape::Entity(ns, ty) => {
                tokens.push("entity".into());
                push_list(&mut tokens, ns, |t, n| t.push(n.clone()));
                tokens.extend([":".into(), ty.clone()]);
            }
            Shape::Condition(n, p, exclusive) => {
                tokens.extend(["condition".into(), n.clone()]);
                push_params(&mut tokens, p);
                if *exclusive {
                    tokens.push("exclusive".into());
                }
            }
            Shape::Skill(n, p, clauses) => {
                tokens.extend(["skill".into(), n.clone()]);
                push_params(&mut tokens, p);
                tokens.push("{".into());
                for clause in clauses {
                    match clause {
                        ClauseShape::Atoms(kind, atoms) => {
                            tokens.push((*kind).into());
                            push_list(&mut tokens, atoms, push_atom);
                        }
                        ClauseShape::Cost(c) => tokens.extend(["cost".into(), c.clone()]),
                        ClauseShape::Decorator(kind, value) => {
                            tokens.push((*kind).into());
                            match value.strip_prefix('-') {
                                Some(rest) => tokens.extend(["-".into(), rest.to_owned()]),
                                None => tokens.push(value.clone()),
                            }
                        }
                    }
                }
                tokens.push("}".into());
            }
            Shape::Task(n, goals) => {
                tokens.extend(["task".into(), n.clone(), "{".into()]);
                for GoalShape(kind, atom, for_clause) in goals {
                    tokens.push((*kind).into());
                    push_atom(&mut tokens, atom);
                    if let Some((v, ty)) = for_clause {
                        tokens.extend(["for".into(), v.clone(), ":".into(), ty.clone()]);
                    }
                }
                tokens.push("}".into());
            }
            Shape::Error => {}
        }
    }
    tokens
}

/// What goes between two tokens: whitespace, sometimes comments.
const SEPARATORS: &[&str] = &[
    " ",
    " ",
    " ",
    "  ",
    "\n",
    "\n    ",
    "\n\n",
    "\t",
    " /* c */ ",
    " // note\n",
    "\n// own line\n",
    "\n\n\n",
];

fn join(tokens: &[String], separators: &[u8]) -> String {
    let mut text = String::new();
    for (index, token) in tokens.iter().enumerate() {
        if index > 0 {
            let choice = separators.get(index % separators.len().max(1)).copied().unwrap_or(0);
            text.push_str(SEPARATORS[choice as usize % SEPARATORS.len()]);
        }
        text.push_str(token);
    }
    text
}

fn valid_file() -> impl Strategy<Value = (Vec<Shape>, Vec<String>, String)> {
    (prop::collection::vec(item(), 0..8), prop::collection::vec(any::<u8>(), 1..64)).prop_map(
        |(items, seps)| {
            let tokens = tokens_of(&items);
            let text = join(&tokens, &seps);
            (items, tokens, text)
        },
    )
}

/// The comments of a text, line comments without trailing whitespace.
fn comment_texts(text: &str) -> Vec<String> {
    lex(FileId(0), text).comments().map(|c| text[c.span.range()].trim_end().to_owned()).collect()
}

// ---- token soups -------------------------------------------------------------------------

const SOUP: &[&str] = &[
    "use",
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
    "A",
    "b",
    "_",
    "_x",
    "1",
    "2.5",
    "(",
    ")",
    "{",
    "}",
    ",",
    ":",
    "// c\n",
    "/* c */",
    "/*",
    "€",
    "\n",
    " ",
];

fn soup() -> impl Strategy<Value = String> {
    prop::collection::vec(select(SOUP), 0..80).prop_map(|parts| parts.join(" "))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_strings_never_panic(text in any::<String>()) {
        let _ = parse(FileId(0), &text);
        let _ = format_source(FileId(0), &text);
    }

    #[test]
    fn token_soups_never_panic_and_format_safely(text in soup()) {
        let (file, diagnostics) = parse(FileId(0), &text);
        if let Ok(formatted) = format_source(FileId(0), &text) {
            // A soup that happens to be valid is formatted like any valid file.
            prop_assert!(diagnostics.is_empty());
            let (reparsed, again) = parse(FileId(0), &formatted);
            prop_assert!(again.is_empty());
            prop_assert_eq!(shape(&reparsed), shape(&file));
            prop_assert_eq!(format_source(FileId(0), &formatted).ok(), Some(formatted.clone()));
        }
    }

    #[test]
    fn generated_valid_files_parse_to_what_was_generated((items, _, text) in valid_file()) {
        let (file, diagnostics) = parse(FileId(0), &text);
        prop_assert!(diagnostics.is_empty(), "{:?}\n{}", diagnostics, text);
        prop_assert_eq!(shape(&file), items);
    }

    #[test]
    fn formatting_keeps_meaning_and_comments_and_is_idempotent((items, _, text) in valid_file()) {
        let formatted = format_source(FileId(0), &text);
        prop_assert!(formatted.is_ok(), "{}", text);
        let formatted = formatted.unwrap_or_default();
        let (file, diagnostics) = parse(FileId(0), &formatted);
        prop_assert!(diagnostics.is_empty(), "{:?}\n{}", diagnostics, formatted);
        prop_assert_eq!(shape(&file), items);
        prop_assert_eq!(comment_texts(&formatted), comment_texts(&text));
        let twice = format_source(FileId(0), &formatted).unwrap_or_default();
        prop_assert_eq!(twice, formatted);
    }

    #[test]
    fn random_edits_of_valid_files_never_panic(
        (_, _, text) in valid_file(),
        position in any::<prop::sample::Index>(),
        length in 0usize..6,
        insert in select(vec!["", "}", "(", ",", ":", "skill", "€", "/*", "_", "x", "\n"]),
    ) {
        let mut edited = text.clone();
        let mut start = position.index(edited.len() + 1);
        while !edited.is_char_boundary(start) { start -= 1; }
        let mut end = (start + length).min(edited.len());
        while !edited.is_char_boundary(end) { end += 1; }
        edited.replace_range(start..end, insert);
        let _ = parse(FileId(0), &edited);
        let _ = format_source(FileId(0), &edited);
    }

    #[test]
    fn a_stray_brace_or_bad_character_is_always_reported(
        (_, tokens, _) in valid_file(),
        seps in prop::collection::vec(any::<u8>(), 1..64),
        position in any::<prop::sample::Index>(),
        stray in select(vec!["}", "€", "{", "$"]),
    ) {
        // Inserted as a token of its own (never inside a comment), the file is certainly broken.
        let mut tokens = tokens;
        let at = position.index(tokens.len() + 1);
        tokens.insert(at, stray.to_owned());
        let text = join(&tokens, &seps);
        let (_, diagnostics) = parse(FileId(0), &text);
        prop_assert!(!diagnostics.is_empty(), "no diagnostic for {}", text);
        prop_assert!(format_source(FileId(0), &text).is_err());
    }
}
