//! Name resolution and type checking, through `analyze` (and `resolve` on hand-edited trees):
//! the model that is built, module loading, the symbol index, and that errors do not cascade.
//! The per-code diagnostics are covered by the UI suite (tests/suite/front/*.pol).

use std::cell::RefCell;

use policyc_ir::model::{EntityId, GoalKind, PatternArg, TypeId};
use policyc_sema::{analyze, resolve, Analysis, ModuleLoader, Options, Stdlib, Symbol, MOMA_NAME};
use policyc_syntax::{ast, Code, Diagnostic, SourceMap};

fn check(text: &str) -> Analysis {
    analyze("test.pol", text, &Stdlib, Options::default())
}

/// Parse and resolve only (no planning), for tests about the model the resolver builds.
struct FrontEnd {
    sources: SourceMap,
    resolved: resolve::Resolved,
}

fn front_end(text: &str) -> FrontEnd {
    let mut sources = SourceMap::new();
    let file = sources.add("test.pol", text);
    let (tree, parse_errors) = policyc_syntax::parser::parse(file, text);
    assert!(parse_errors.is_empty(), "{parse_errors:?}");
    let mut asts = vec![(file, tree)];
    let resolved = resolve::resolve(&mut sources, &mut asts, &Stdlib);
    FrontEnd { sources, resolved }
}

impl FrontEnd {
    fn rendered(&self) -> Vec<String> {
        self.resolved
            .diagnostics
            .iter()
            .map(|d| format!("{}: {} ({:?})", d.code, d.message, self.sources.slice(d.primary.span)))
            .collect()
    }
}

fn codes(analysis: &Analysis) -> Vec<Code> {
    analysis.diagnostics.iter().map(|d| d.code).collect()
}

/// `line:col code: message` of every diagnostic, for readable assertion failures.
fn rendered(analysis: &Analysis) -> Vec<String> {
    analysis
        .diagnostics
        .iter()
        .map(|d| {
            let file = analysis.sources.get(d.primary.span.file);
            let (line, column) = file.line_col_human(d.primary.span.start as usize);
            format!("{}:{line}:{column} {}: {}", file.name, d.code, d.message)
        })
        .collect()
}

/// A loader of in-memory modules that records every name it was asked for.
struct Modules {
    modules: Vec<(&'static str, &'static str)>,
    asked: RefCell<Vec<String>>,
}

impl Modules {
    fn new(modules: Vec<(&'static str, &'static str)>) -> Modules {
        Modules { modules, asked: RefCell::new(Vec::new()) }
    }
}

impl ModuleLoader for Modules {
    fn maybe_load(&self, name: &str) -> Option<(String, String)> {
        self.asked.borrow_mut().push(name.to_string());
        if name == "moma" {
            return Stdlib.maybe_load(name);
        }
        self.modules
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(n, text)| (format!("<test>/{n}.pol"), text.to_string()))
    }
}

const FETCH: &str = "use moma\nentity cube: Object\nentity delivery: Location\ntask Fetch { goal ObjectAt(cube, delivery) }\n";

#[test]
fn fetch_builds_the_stdlib_model() {
    let analysis = check(FETCH);
    assert!(analysis.diagnostics.is_empty(), "{:?}", rendered(&analysis));
    let model = &analysis.model;
    let type_names: Vec<&str> = model.types.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(type_names, ["Location", "Object"]);
    assert_eq!(model.types[1].supertype, Some(TypeId(0)));
    let skill_names: Vec<&str> = model.skills.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(skill_names, ["MoveTo", "Pick", "Place", "TuckArm", "Recharge", "Dock", "Search", "ShutDown"]);
    let condition_names: Vec<&str> = model.conditions.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        condition_names,
        ["RobotAt", "InHand", "ObjectAt", "ArmTucked", "BatteryOk", "Docked", "Found", "Safe"]
    );
    assert!(model.conditions[0].exclusive, "RobotAt is exclusive");
    assert!(!model.conditions[1].exclusive);

    let place = &model.skills[2];
    let pre: Vec<&str> = place.pre.iter().map(|p| model.condition(p.condition).name.as_str()).collect();
    assert_eq!(pre, ["InHand", "RobotAt"], "pre-conditions in the author's order");
    assert_eq!(place.pre[1].args, [PatternArg::Param(1)]);
    assert_eq!(place.cost, 1.0, "default cost");
    let pick = &model.skills[1];
    assert_eq!(pick.del[0].args, [PatternArg::Param(0), PatternArg::Wildcard]);
    assert_eq!(analysis.sources.get(place.span.file).name, MOMA_NAME);

    assert_eq!(model.tasks.len(), 1);
    let goal = &model.tasks[0].goals[0];
    assert_eq!(goal.kind, GoalKind::Achieve);
    assert_eq!(model.atom_name(&goal.atom), "ObjectAt(cube, delivery)");
    assert_eq!(analysis.sources.slice(goal.atom_span), "ObjectAt(cube, delivery)");
}

#[test]
fn clauses_concatenate_and_cost_is_kept() {
    let checked = front_end(
        "type T\nentity a: T\ncondition P(x: T)\ncondition Q\ncondition R\n\
         skill S(x: T) { pre P(x) post R pre Q post P(x) del Q cost 2.5 }\ntask Go { goal R goal P(a) }\n",
    );
    assert!(checked.resolved.diagnostics.is_empty(), "{:?}", checked.rendered());
    let model = &checked.resolved.model;
    let skill = &model.skills[0];
    let names = |atoms: &[policyc_ir::model::AtomPattern]| -> Vec<String> {
        atoms.iter().map(|a| model.condition(a.condition).name.clone()).collect()
    };
    assert_eq!(names(&skill.pre), ["P", "Q"]);
    assert_eq!(names(&skill.post), ["R", "P"]);
    assert_eq!(names(&skill.del), ["Q"]);
    assert_eq!(skill.cost, 2.5);
}

#[test]
fn for_goals_expand_over_subtypes_in_declaration_order() {
    let checked = front_end(
        "use moma\ntype Crate: Object\nentity a: Object\nentity b: Crate\nentity here: Location\nentity d: Object\n\
         task Tidy {\n  always BatteryOk\n  goal ObjectAt(o, here) for o: Object\n  goal InHand(c) for c: Crate\n}\n",
    );
    // Entities a `for` goal ranges over count as used: no warning either.
    assert!(checked.resolved.diagnostics.is_empty(), "{:?}", checked.rendered());
    let model = &checked.resolved.model;
    let goals: Vec<String> = model.tasks[0].goals.iter().map(|g| model.atom_name(&g.atom)).collect();
    assert_eq!(
        goals,
        ["BatteryOk", "ObjectAt(a, here)", "ObjectAt(b, here)", "ObjectAt(d, here)", "InHand(b)"]
    );
    assert_eq!(model.tasks[0].goals[0].kind, GoalKind::Always);
    // Every instance of a `for` goal points back at the one goal line it came from.
    assert_eq!(model.tasks[0].goals[1].span, model.tasks[0].goals[3].span);
}

#[test]
fn used_modules_declare_first_and_load_once() {
    let loader = Modules::new(vec![
        ("lab", "use moma\nuse tools\nentity station: Location\n"),
        ("tools", "use lab\ntype Tool: Object\nentity hammer: Tool\n"),
    ]);
    let text = "entity cube: Object\nuse lab\nuse moma\nuse lab\ntask T { goal InHand(cube) }\ntask U { goal InHand(hammer) goal RobotAt(station) }\n";
    let analysis = analyze("test.pol", text, &loader, Options::default());
    assert!(analysis.diagnostics.is_empty(), "{:?}", rendered(&analysis));
    let mut asked = loader.asked.borrow().clone();
    asked.sort();
    assert_eq!(asked, ["lab", "moma", "tools"], "each module is looked up once, cycles included");
    assert_eq!(analysis.asts.len(), 4, "the file and three modules");
    assert_eq!(analysis.asts[0].0, analysis.file, "the checked file's tree comes first");
    let entities: Vec<&str> = analysis.model.entities.iter().map(|e| e.name.as_str()).collect();
    // moma (declares none), then tools (used by lab), then lab, then the file.
    assert_eq!(entities, ["hammer", "station", "cube"]);
    let types: Vec<&str> = analysis.model.types.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(types, ["Location", "Object", "Tool"]);
}

#[test]
fn a_module_that_uses_itself_terminates() {
    let loader = Modules::new(vec![("loop", "use loop\nuse loop\ntype Thing\n")]);
    let text = "use loop\nentity x: Thing\ncondition P(t: Thing)\nskill Q(t: Thing) { post P(t) }\ntask T { goal P(x) }\n";
    let analysis = analyze("test.pol", text, &loader, Options::default());
    assert!(!analysis.has_errors(), "{:?}", rendered(&analysis));
    assert_eq!(loader.asked.borrow().len(), 1);
}

#[test]
fn unknown_module_is_reported_at_each_use_with_the_stdlib_name() {
    let analysis = check("use vision\nuse vision\n");
    let unknown: Vec<&Diagnostic> =
        analysis.diagnostics.iter().filter(|d| d.code == Code::UnknownModule).collect();
    assert_eq!(unknown.len(), 2);
    assert_eq!(unknown[0].message, "no module named `vision`");
    assert_eq!(unknown[0].help.as_deref(), Some("the standard library module is `moma`"));
    assert_eq!(analysis.sources.slice(unknown[1].primary.span), "vision");
}

#[test]
fn redefining_a_stdlib_name_points_into_the_stdlib() {
    let analysis = check("use moma\nskill Pick(o: Object) { post InHand(o) }\n");
    assert_eq!(codes(&analysis), [Code::DuplicateDefinition], "{:?}", rendered(&analysis));
    let diagnostic = &analysis.diagnostics[0];
    assert_eq!(diagnostic.primary.span.file, analysis.file);
    assert_eq!(analysis.sources.slice(diagnostic.primary.span), "Pick");
    let first = &diagnostic.labels[0];
    assert_eq!(first.message, "first defined here");
    assert_eq!(analysis.sources.get(first.span.file).name, MOMA_NAME);
    assert_eq!(analysis.sources.slice(first.span), "Pick");
    assert!(diagnostic.message.contains("by module `moma`"), "{}", diagnostic.message);
}

#[test]
fn one_mistake_gives_one_diagnostic() {
    // The entity's type is misspelled; its five uses must not be reported again.
    let analysis = check(
        "use moma\nentity cube: Objet\nentity here: Location\n\
         task T { goal InHand(cube) goal ObjectAt(cube, here) goal RobotAt(cube) goal Found(cube) always ObjectAt(cube, cube) }\n",
    );
    assert_eq!(codes(&analysis), [Code::UnknownType], "{:?}", rendered(&analysis));
    assert_eq!(analysis.diagnostics[0].help.as_deref(), Some("did you mean `Object`?"));
    assert!(analysis.model.maybe_entity("cube").is_none(), "a half-typed entity stays out of the model");
    assert_eq!(analysis.model.tasks[0].goals.len(), 0, "goals naming it are left out");
}

#[test]
fn a_condition_with_an_unknown_parameter_type_still_has_an_arity() {
    let analysis = check(
        "type T\nentity a: T\ncondition P(x: Nope, y: T)\ncondition Q\nskill S { post Q }\n\
         task Go { goal P(a) goal P(a, a) goal Q }\n",
    );
    assert_eq!(codes(&analysis), [Code::UnknownType, Code::WrongArity], "{:?}", rendered(&analysis));
    assert!(analysis.model.maybe_condition("P").is_none());
    let goals: Vec<String> =
        analysis.model.tasks[0].goals.iter().map(|g| analysis.model.atom_name(&g.atom)).collect();
    assert_eq!(goals, ["Q"]);
}

#[test]
fn supertype_cycles_are_cut_and_reported_once() {
    let analysis = check("type A: B\ntype B: C\ntype C: A\nentity x: A\ncondition P(y: C)\ncondition Q(y: B)\ntask T { goal P(x) goal Q(x) }\n");
    assert_eq!(codes(&analysis), [Code::TypeCycle], "{:?}", rendered(&analysis));
    let diagnostic = &analysis.diagnostics[0];
    assert!(diagnostic.message.ends_with("A: B: C: A"), "{}", diagnostic.message);
    assert_eq!(diagnostic.labels.len(), 2);
}

#[test]
fn subtypes_are_accepted_and_supertypes_are_not() {
    let analysis = check(
        "type Place\ntype Shelf: Place\ntype Top: Shelf\nentity t: Top\nentity p: Place\n\
         condition At(x: Shelf)\ntask T { goal At(t) goal At(p) }\n",
    );
    assert_eq!(codes(&analysis), [Code::TypeMismatch], "{:?}", rendered(&analysis));
    assert_eq!(analysis.sources.slice(analysis.diagnostics[0].primary.span), "p");
    assert!(
        analysis.diagnostics[0].message.contains("`p` has type `Place`"),
        "{}",
        analysis.diagnostics[0].message
    );
}

#[test]
fn symbol_index_knows_definitions_and_references() {
    let text = "use moma\nentity cube: Object\nentity delivery: Location\nskill Grab(o: Object) { pre RobotAt(o) post InHand(o) }\n\
                task Fetch { goal ObjectAt(cube, delivery) goal Found(x) for x: Object }\n";
    let analysis = check(text);
    let symbols = &analysis.symbols;
    let offset =
        |needle: &str, nth: usize| text.match_indices(needle).nth(nth).map(|(i, _)| i).unwrap_or(usize::MAX);

    let cube = symbols.maybe_symbol_at(analysis.file, offset("cube", 0));
    assert_eq!(cube, Some(Symbol::Entity(EntityId(0))));
    let cube_refs: Vec<&str> =
        symbols.references_to(Symbol::Entity(EntityId(0))).map(|s| analysis.sources.slice(s)).collect();
    assert_eq!(cube_refs, ["cube"]);
    let definition = symbols.maybe_definition(Symbol::Entity(EntityId(0))).map(|s| s.start as usize);
    assert_eq!(definition, Some(offset("cube", 0)));

    // The cursor on `Object` in the entity declaration is the stdlib's type.
    let object = symbols.maybe_symbol_at(analysis.file, offset("Object", 0));
    assert_eq!(object, Some(Symbol::Type(TypeId(1))));
    let object_definition = symbols.maybe_definition(Symbol::Type(TypeId(1)));
    assert_eq!(object_definition.map(|s| analysis.sources.get(s.file).name.as_str()), Some(MOMA_NAME));

    // Skill parameters: one definition, two references.
    let grab = analysis.model.maybe_skill("Grab");
    let grab = grab.unwrap_or(policyc_ir::model::SkillId(u32::MAX));
    assert_eq!(symbols.references_to(Symbol::SkillParam(grab, 0)).count(), 2);
    assert_eq!(symbols.maybe_symbol_at(analysis.file, offset("Grab", 0)), Some(Symbol::Skill(grab)));

    // The `for` variable is defined by its clause and referenced in the atom.
    let for_var = Symbol::ForVar { task: 0, goal: 1 };
    assert_eq!(symbols.maybe_symbol_at(analysis.file, offset("x", 0)), Some(for_var));
    assert_eq!(symbols.references_to(for_var).count(), 1);
    assert_eq!(symbols.maybe_symbol_at(analysis.file, offset("Fetch", 0)), Some(Symbol::Task(0)));
    assert!(matches!(symbols.maybe_symbol_at(analysis.file, offset("moma", 0)), Some(Symbol::Module(_))));
}

#[test]
fn stdlib_declarations_are_never_called_unused() {
    let analysis = check("use moma\ntype Spare\ncondition Lit\nentity lamp: Location\n");
    let unused: Vec<String> = analysis
        .diagnostics
        .iter()
        .filter(|d| d.code == Code::UnusedDeclaration)
        .map(|d| analysis.sources.slice(d.primary.span).to_string())
        .collect();
    assert_eq!(unused, ["Spare", "Lit", "lamp"]);
    assert!(analysis.diagnostics.iter().all(|d| d.primary.span.file == analysis.file));
}

#[test]
fn a_suggested_name_is_not_also_unused() {
    let analysis = check(
        "use moma\nentity cube: Object\nentity kitchen: Location\ntask T { goal ObjectAt(cube, kitchn) }\n",
    );
    assert_eq!(codes(&analysis), [Code::UnknownName], "{:?}", rendered(&analysis));
    assert_eq!(analysis.diagnostics[0].help.as_deref(), Some("did you mean `kitchen`?"));
}

#[test]
fn duplicate_parameters_do_not_cascade_into_unbound_parameters() {
    let analysis = check("type T\ncondition P(x: T)\nskill S(a: T, a: T) { post P(a) }\ntask G { goal P(a) for a: T }\nentity e: T\n");
    assert_eq!(codes(&analysis), [Code::DuplicateDefinition], "{:?}", rendered(&analysis));
}

#[test]
fn analysis_is_deterministic() {
    let text = "use moma\nuse nothing\ntype A: B\ntype B: A\nentity e1, e2: Objct\ncondition C(x: Y)\n\
                skill S(p: Object) { pre Q(p) post C(p, p) cost 1 cost 2 }\ntask T { goal R(e3) goal InHand(_) }\n";
    let first = check(text);
    let second = check(text);
    assert_eq!(first.diagnostics, second.diagnostics);
    assert!(first.diagnostics.len() >= 8, "{:?}", rendered(&first));
}

#[test]
fn many_declarations_resolve() {
    let mut text = String::from("use moma\n");
    for i in 0..5000 {
        text.push_str(&format!("type T{i}: Object\nentity e{i}: T{i}\ncondition C{i}(x: T{i})\nskill S{i}(x: T{i}) {{ pre RobotAt(x) post C{i}(x) }}\n"));
    }
    text.push_str("entity delivery: Location\ntask Main { goal ObjectAt(e0, delivery) }\n");
    for i in 0..5000 {
        text.push_str(&format!("task U{i} {{ goal C{i}(e{i}) }}\n"));
    }
    let checked = front_end(&text);
    let errors = checked.rendered();
    assert!(errors.is_empty(), "{:?}", &errors[..errors.len().min(5)]);
    let model = &checked.resolved.model;
    assert_eq!(model.types.len(), 5002);
    assert_eq!(model.entities.len(), 5001);
    assert_eq!(model.skills.len(), 5008);
    assert_eq!(model.tasks.len(), 5001);
    assert_eq!(model.atom_name(&model.tasks[4321].goals[0].atom), "C4320(e4320)");
}

#[test]
fn a_cost_the_parser_would_reject_is_reported_not_used() {
    // `resolve` may be handed trees built by other tools: a negative cost must not pass.
    let text = "type T\ncondition P\nskill S { post P cost 3 }\n";
    let mut sources = SourceMap::new();
    let file = sources.add("test.pol", text);
    let (mut tree, parse_errors) = policyc_syntax::parser::parse(file, text);
    assert!(parse_errors.is_empty());
    for item in &mut tree.items {
        if let ast::Item::Skill(skill) = item {
            for clause in &mut skill.clauses {
                if let ast::Clause::Cost { value, .. } = clause {
                    *value = -3.0;
                }
            }
        }
    }
    let mut asts = vec![(file, tree)];
    let resolved = resolve::resolve(&mut sources, &mut asts, &Stdlib);
    let diagnostic_codes: Vec<Code> = resolved.diagnostics.iter().map(|d| d.code).collect();
    assert!(diagnostic_codes.contains(&Code::SyntaxError), "{:?}", resolved.diagnostics);
    assert_eq!(resolved.model.skills[0].cost, 1.0);
}
