//! Parser unit tests: every construct of SPEC §1, spans, and the syntax diagnostics.

use policyc_syntax::ast::{Clause, ClauseKind, GoalKind, Item, Term};
use policyc_syntax::{parser::parse, Code, Diagnostic, FileId, Span};

fn parse_ok(text: &str) -> Vec<Item> {
    let (file, diagnostics) = parse(FileId(0), text);
    assert!(diagnostics.is_empty(), "unexpected diagnostics for {text:?}: {diagnostics:#?}");
    file.items
}

fn only_item(text: &str) -> Item {
    let mut items = parse_ok(text);
    assert_eq!(items.len(), 1, "{items:#?}");
    items.remove(0)
}

fn slice(text: &str, span: Span) -> &str {
    &text[span.range()]
}

fn messages(diagnostics: &[Diagnostic]) -> Vec<String> {
    diagnostics.iter().map(|d| format!("{}: {}", d.code, d.message)).collect()
}

#[test]
fn use_declaration() {
    let text = "use moma";
    let Item::Use(decl) = only_item(text) else { panic!("not a use") };
    assert_eq!(decl.module.name, "moma");
    assert_eq!(slice(text, decl.span), "use moma");
    assert_eq!(slice(text, decl.module.span), "moma");
}

#[test]
fn type_declarations_with_and_without_supertype() {
    let text = "type Location\ntype Object: Location";
    let items = parse_ok(text);
    let Item::Type(location) = &items[0] else { panic!() };
    assert_eq!(location.name.name, "Location");
    assert!(location.supertype.is_none());
    let Item::Type(object) = &items[1] else { panic!() };
    assert_eq!(object.name.name, "Object");
    assert_eq!(object.supertype.as_ref().map(|s| s.name.as_str()), Some("Location"));
    assert_eq!(slice(text, object.span), "type Object: Location");
}

#[test]
fn entity_lists_keep_declaration_order() {
    let text = "entity cube: Object\nentity a, b, c: Location";
    let items = parse_ok(text);
    let Item::Entity(single) = &items[0] else { panic!() };
    assert_eq!(single.names.len(), 1);
    assert_eq!(single.ty.name, "Object");
    let Item::Entity(many) = &items[1] else { panic!() };
    let names: Vec<&str> = many.names.iter().map(|n| n.name.as_str()).collect();
    assert_eq!(names, ["a", "b", "c"]);
    assert_eq!(slice(text, many.span), "entity a, b, c: Location");
}

#[test]
fn conditions_with_params_and_exclusive() {
    let text = "condition BatteryOk\ncondition RobotAt(target: Location) exclusive\ncondition ObjectAt(o: Object, at: Location)";
    let items = parse_ok(text);
    let Item::Condition(battery) = &items[0] else { panic!() };
    assert!(battery.params.is_empty() && battery.exclusive.is_none());
    let Item::Condition(robot_at) = &items[1] else { panic!() };
    assert_eq!(robot_at.params.len(), 1);
    assert_eq!(robot_at.params[0].name.name, "target");
    assert_eq!(robot_at.params[0].ty.name, "Location");
    assert_eq!(robot_at.exclusive.map(|s| slice(text, s)), Some("exclusive"));
    assert_eq!(slice(text, robot_at.span), "condition RobotAt(target: Location) exclusive");
    let Item::Condition(object_at) = &items[2] else { panic!() };
    let params: Vec<(&str, &str)> =
        object_at.params.iter().map(|p| (p.name.name.as_str(), p.ty.name.as_str())).collect();
    assert_eq!(params, [("o", "Object"), ("at", "Location")]);
}

#[test]
fn skill_with_every_clause() {
    let text = "skill Place(o: Object, at: Location) {\n    pre  InHand(o), RobotAt(at)\n    post ObjectAt(o, at)\n    del  InHand(o), ObjectAt(o, _)\n    cost 2.5\n}";
    let Item::Skill(skill) = only_item(text) else { panic!() };
    assert_eq!(skill.name.name, "Place");
    assert_eq!(skill.params.len(), 2);
    assert_eq!(skill.clauses.len(), 4);
    let Clause::Atoms { kind: ClauseKind::Pre, atoms, span } = &skill.clauses[0] else { panic!() };
    assert_eq!(slice(text, *span), "pre  InHand(o), RobotAt(at)");
    let names: Vec<&str> = atoms.iter().map(|a| a.name.name.as_str()).collect();
    assert_eq!(names, ["InHand", "RobotAt"]);
    assert_eq!(slice(text, atoms[1].span), "RobotAt(at)");
    let Clause::Atoms { kind: ClauseKind::Post, atoms, .. } = &skill.clauses[1] else { panic!() };
    assert_eq!(atoms[0].args.len(), 2);
    let Clause::Atoms { kind: ClauseKind::Del, atoms, .. } = &skill.clauses[2] else { panic!() };
    assert!(matches!(&atoms[1].args[1], Term::Wildcard(span) if slice(text, *span) == "_"));
    assert!(matches!(&atoms[1].args[0], Term::Name(ident) if ident.name == "o"));
    let Clause::Cost { value, text: written, span } = &skill.clauses[3] else { panic!() };
    assert_eq!(*value, 2.5);
    assert_eq!(written, "2.5");
    assert_eq!(slice(text, *span), "cost 2.5");
    assert_eq!(slice(text, skill.span), text);
}

#[test]
fn skill_without_params_and_empty_skill() {
    let items = parse_ok("skill Recharge { post BatteryOk  del RobotAt(_) }\nskill Idle {}");
    let Item::Skill(recharge) = &items[0] else { panic!() };
    assert!(recharge.params.is_empty());
    assert_eq!(recharge.clauses.len(), 2);
    let Item::Skill(idle) = &items[1] else { panic!() };
    assert!(idle.clauses.is_empty());
}

#[test]
fn clauses_may_repeat_and_come_in_any_order() {
    let Item::Skill(skill) = only_item("skill S { post A  pre B  post C  cost 1 }") else { panic!() };
    let kinds: Vec<Option<ClauseKind>> = skill
        .clauses
        .iter()
        .map(|c| match c {
            Clause::Atoms { kind, .. } => Some(*kind),
            Clause::Cost { .. } | Clause::Decorator { .. } => None,
        })
        .collect();
    assert_eq!(kinds, [Some(ClauseKind::Post), Some(ClauseKind::Pre), Some(ClauseKind::Post), None]);
}

#[test]
fn task_with_every_goal_form() {
    let text = "task Fetch {\n    always BatteryOk\n    goal ObjectAt(cube, delivery)\n    goal ObjectAt(o, delivery) for o: Object\n}";
    let Item::Task(task) = only_item(text) else { panic!() };
    assert_eq!(task.name.name, "Fetch");
    assert_eq!(task.goals.len(), 3);
    assert_eq!(task.goals[0].kind, GoalKind::Always);
    assert_eq!(task.goals[0].atom.name.name, "BatteryOk");
    assert_eq!(task.goals[1].kind, GoalKind::Achieve);
    assert!(task.goals[1].for_clause.is_none());
    let for_clause = task.goals[2].for_clause.as_ref().expect("for clause");
    assert_eq!((for_clause.var.name.as_str(), for_clause.ty.name.as_str()), ("o", "Object"));
    assert_eq!(slice(text, for_clause.span), "for o: Object");
    assert_eq!(slice(text, task.goals[2].span), "goal ObjectAt(o, delivery) for o: Object");
    let Item::Task(empty) = only_item("task Nothing {}") else { panic!() };
    assert!(empty.goals.is_empty());
}

#[test]
fn the_spec_example_parses() {
    let text = include_str!("../../../stdlib/moma.pol");
    let items = parse_ok(text);
    let skills = items.iter().filter(|i| matches!(i, Item::Skill(_))).count();
    let conditions = items.iter().filter(|i| matches!(i, Item::Condition(_))).count();
    assert_eq!((skills, conditions), (8, 8));
}

#[test]
fn names_may_be_unicode_or_start_with_underscore() {
    let text = "entity größe, _x, café, π2: Ding";
    let Item::Entity(entity) = only_item(text) else { panic!() };
    let names: Vec<&str> = entity.names.iter().map(|n| n.name.as_str()).collect();
    assert_eq!(names, ["größe", "_x", "café", "π2"]);
    assert_eq!(slice(text, entity.names[0].span), "größe");
}

#[test]
fn comments_are_skipped_by_the_parser() {
    let items = parse_ok("// a\ntype /* inline */ A // trailing\n/* multi\nline */ type B");
    assert_eq!(items.len(), 2);
}

#[test]
fn spans_carry_the_file_id() {
    let (file, _) = parse(FileId(7), "type A");
    assert_eq!(file.items[0].span(), Span::new(FileId(7), 0, 6));
}

#[test]
fn missing_colon_is_reported_with_expected_and_found() {
    let (file, diagnostics) = parse(FileId(0), "condition At(o Object)");
    assert_eq!(messages(&diagnostics), ["syntax-error: expected `:`, found `Object`"]);
    assert_eq!(diagnostics[0].primary.span, Span::new(FileId(0), 15, 21));
    assert!(diagnostics[0].help.as_deref().is_some_and(|h| h.contains("condition Name(p: Type")));
    assert!(matches!(file.items.as_slice(), [Item::Error(_)]));
}

#[test]
fn empty_parentheses_get_a_help_line() {
    let (_, diagnostics) = parse(FileId(0), "condition Docked()");
    assert_eq!(messages(&diagnostics), ["syntax-error: expected a name, found `)`"]);
    assert_eq!(
        diagnostics[0].help.as_deref(),
        Some("leave out the parentheses when there is nothing to put in them")
    );
}

#[test]
fn keyword_used_as_name_gets_a_help_line() {
    let (_, diagnostics) = parse(FileId(0), "entity goal: Object");
    assert_eq!(messages(&diagnostics), ["syntax-error: expected a name, found `goal`"]);
    assert_eq!(diagnostics[0].help.as_deref(), Some("`goal` is a keyword and cannot be used as a name"));
}

#[test]
fn stray_token_at_top_level() {
    let (file, diagnostics) = parse(FileId(0), "type A\n)\ntype B");
    assert_eq!(
        messages(&diagnostics),
        // `type A` could still go on with `: Supertype`.
        ["syntax-error: expected `:` or an item (`use`, `type`, `entity`, `condition`, `skill` or `task`), found `)`"]
    );
    assert_eq!(file.items.len(), 3);
    assert!(matches!(file.items[1], Item::Error(span) if span == Span::new(FileId(0), 7, 8)));
}

#[test]
fn three_errors_in_three_items_are_all_reported_and_valid_items_kept() {
    let text = "type Location\n\
                condition At(o Location)\n\
                entity cube: Location\n\
                skill Go(to: Location { post At(to) }\n\
                condition Ok\n\
                task T { goal At(cube) for }\n\
                skill Wait { post Ok }\n";
    let (file, diagnostics) = parse(FileId(0), text);
    assert_eq!(diagnostics.len(), 3, "{:#?}", messages(&diagnostics));
    assert!(diagnostics.iter().all(|d| d.code == Code::SyntaxError));
    let lines: Vec<usize> =
        diagnostics.iter().map(|d| text[..d.primary.span.start as usize].matches('\n').count() + 1).collect();
    assert_eq!(lines, [2, 4, 6]);
    assert_eq!(diagnostics[0].message, "expected `:`, found `Location`");
    assert_eq!(diagnostics[1].message, "expected `,` or `)`, found `{`");
    let valid: Vec<&str> = file
        .items
        .iter()
        .filter_map(|item| match item {
            Item::Type(d) => Some(d.name.name.as_str()),
            Item::Entity(d) => Some(d.names[0].name.as_str()),
            Item::Condition(d) => Some(d.name.name.as_str()),
            Item::Skill(d) => Some(d.name.name.as_str()),
            Item::Task(d) => Some(d.name.name.as_str()),
            _ => None,
        })
        .collect();
    // The task keeps its name though its only goal is broken.
    assert_eq!(valid, ["Location", "cube", "Ok", "T", "Wait"]);
}

#[test]
fn a_broken_clause_keeps_the_other_clauses() {
    let (file, diagnostics) = parse(
        FileId(0),
        "skill S(o: Object) {\n    pre At(o\n    post Held(o)\n    del  Free(o,)\n    cost 2\n}",
    );
    assert_eq!(
        messages(&diagnostics),
        [
            "syntax-error: expected `,` or `)`, found `post`",
            "syntax-error: expected a name or `_`, found `)`"
        ]
    );
    let Item::Skill(skill) = &file.items[0] else { panic!("{:#?}", file.items) };
    assert_eq!(skill.clauses.len(), 2);
    assert!(matches!(&skill.clauses[0], Clause::Atoms { kind: ClauseKind::Post, .. }));
    assert!(matches!(&skill.clauses[1], Clause::Cost { value, .. } if *value == 2.0));
}

#[test]
fn junk_between_clauses_is_skipped() {
    let (file, diagnostics) = parse(FileId(0), "skill S { pre A  oops  post B }");
    assert_eq!(
        messages(&diagnostics),
        ["syntax-error: expected `,`, `(`, `pre`, `post`, `del`, `cost`, `retry`, `backoff` or `timeout`, found `oops`"]
    );
    let Item::Skill(skill) = &file.items[0] else { panic!() };
    assert_eq!(skill.clauses.len(), 2);
}

#[test]
fn a_broken_goal_keeps_the_other_goals() {
    let (file, diagnostics) =
        parse(FileId(0), "task T {\n    goal A(x) for x Object\n    always B\n    goal C\n}");
    assert_eq!(messages(&diagnostics), ["syntax-error: expected `:`, found `Object`"]);
    let Item::Task(task) = &file.items[0] else { panic!() };
    let names: Vec<&str> = task.goals.iter().map(|g| g.atom.name.name.as_str()).collect();
    assert_eq!(names, ["B", "C"]);
}

#[test]
fn a_missing_closing_brace_is_assumed_before_the_next_item() {
    let (file, diagnostics) = parse(FileId(0), "skill S {\n    post A\nskill T { post B }");
    assert_eq!(diagnostics.len(), 1, "{:?}", messages(&diagnostics));
    assert_eq!(diagnostics[0].help.as_deref(), Some("add `}` to close the body"));
    let names: Vec<&str> = file
        .items
        .iter()
        .filter_map(|i| if let Item::Skill(s) = i { Some(s.name.name.as_str()) } else { None })
        .collect();
    assert_eq!(names, ["S", "T"]);
    let (_, diagnostics) = parse(FileId(0), "task T { goal A");
    assert_eq!(
        messages(&diagnostics),
        ["syntax-error: expected `(`, `for`, `always`, `goal` or `}`, found the end of the file"]
    );
}

#[test]
fn a_broken_argument_list_drops_the_whole_clause() {
    // Keeping `pre A` without its broken `B(` would make later stages report wrong arities.
    let (file, diagnostics) = parse(FileId(0), "skill S { pre A, B(  post C }");
    assert_eq!(diagnostics.len(), 1);
    let Item::Skill(skill) = &file.items[0] else { panic!() };
    assert_eq!(skill.clauses.len(), 1);
    assert!(matches!(&skill.clauses[0], Clause::Atoms { kind: ClauseKind::Post, .. }));
}

#[test]
fn invalid_characters_are_reported_once_by_the_lexer() {
    let (file, diagnostics) = parse(FileId(0), "skill Pick € { post A }");
    assert_eq!(messages(&diagnostics), ["invalid-character: invalid character `€`"]);
    // The bad character is left out of the parse, so the skill itself is kept.
    assert!(matches!(&file.items[0], Item::Skill(s) if s.clauses.len() == 1));
}

#[test]
fn an_unclosed_comment_hides_the_rest_of_the_file() {
    let (file, diagnostics) = parse(FileId(0), "type A\n/* open\ntype B");
    assert_eq!(messages(&diagnostics), ["unclosed-comment: unclosed block comment"]);
    assert_eq!(diagnostics[0].primary.span, Span::new(FileId(0), 7, 9));
    assert_eq!(file.items.len(), 1);
}

#[test]
fn a_huge_cost_is_reported() {
    let text = format!("skill S {{ cost 1{} }}", "0".repeat(400));
    let (_, diagnostics) = parse(FileId(0), &text);
    assert_eq!(diagnostics.len(), 1);
    assert!(diagnostics[0].message.starts_with("the cost `100000"), "{}", diagnostics[0].message);
}

#[test]
fn empty_and_comment_only_files_have_no_items() {
    assert!(parse_ok("").is_empty());
    assert!(parse_ok("  \n\t\n").is_empty());
    assert!(parse_ok("// nothing here\n/* really */").is_empty());
}
