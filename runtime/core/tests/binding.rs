//! Binding a policy to a world checks every skill and condition it uses against the world's
//! signatures ([`World::implemented`]) before the first tick: the reproducer of issue #11 (the
//! paper's `skill Search { post Found }` in a world that only has `Search(o)`), and each kind
//! of mismatch as a diagnostic at the policy's declaration.

use policyc_ir::model::EntityId;
use policyc_runtime::skill::{ConditionFn, Implemented, Signature, Skill, Status, World};
use policyc_runtime::{run, Mismatch, NoTrace, Policy, RunConfig, Scenario, SymbolicWorld};
use policyc_syntax::Code;
use std::cell::Cell;

/// A world that implements only the stdlib's per-object `Search(o: Object)` and `Found(o:
/// Object)`, and counts the skill objects it hands out (none may be made for a refused policy).
#[derive(Default)]
struct PerObjectWorld {
    made: Cell<u32>,
    ticks: u64,
}

struct Never;

impl Skill<PerObjectWorld> for Never {
    fn start(&mut self, _: &mut PerObjectWorld, _: &[EntityId]) {}
    fn poll(&mut self, _: &mut PerObjectWorld) -> Status {
        Status::Failure
    }
    fn cancel(&mut self, _: &mut PerObjectWorld) {}
}

impl World for PerObjectWorld {
    fn description(&self) -> String {
        "the per-object world".to_string()
    }
    fn implemented(&self) -> Implemented {
        Implemented {
            skills: vec![Signature::new("Search", &[("o", "Object")])],
            conditions: vec![Signature::new("Found", &[("o", "Object")])],
        }
    }
    fn maybe_skill(&self, name: &str) -> Option<Box<dyn Skill<Self>>> {
        self.made.set(self.made.get() + 1);
        (name == "Search").then(|| Box::new(Never) as Box<dyn Skill<Self>>)
    }
    fn maybe_condition(&self, name: &str) -> Option<ConditionFn<Self>> {
        (name == "Found").then(|| Box::new(|_: &PerObjectWorld, _: &[EntityId]| false) as ConditionFn<Self>)
    }
    fn advance(&mut self) {
        self.ticks += 1;
    }
    fn time(&self) -> f64 {
        self.ticks as f64
    }
}

fn analyze(source: &str) -> policyc_sema::Analysis {
    let analysis = policyc_sema::analyze("test.pol", source, &policyc_sema::Stdlib, Default::default());
    assert!(!analysis.has_errors(), "{:?}", analysis.diagnostics);
    analysis
}

const PAPER_SEARCH: &str = "type Object\ncondition Found\nskill Search { post Found }\n\
                            entity cube1, cube2: Object\ntask Look { goal Found }\n";

#[test]
fn the_papers_search_is_refused_by_a_world_with_only_search_of_o() {
    let analysis = analyze(PAPER_SEARCH);
    let bt = analysis.bts[0].as_ref().expect("a BT");
    let mut world = PerObjectWorld::default();
    let error = run(&Policy::Bt(bt), &analysis.model, &mut world, &RunConfig::default(), &mut NoTrace)
        .expect_err("Search and Found have the wrong arity");
    assert_eq!(world.ticks, 0, "refused before tick 0");
    assert_eq!(world.made.get(), 0, "no skill object was made");
    assert_eq!(
        error.to_string(),
        "the per-object world's `Search` takes (o: Object); this policy declares `Search()`; \
         the per-object world's `Found` takes (o: Object); this policy declares `Found()`"
    );
    let diagnostics = error.diagnostics();
    assert_eq!(diagnostics.len(), 2, "both mismatches are listed");
    assert!(diagnostics.iter().all(|d| d.code == Code::ImplementationArityMismatch));
    // At the declarations: `Search` in `skill Search`, `Found` in `condition Found`.
    let text = PAPER_SEARCH;
    let at = |d: &policyc_syntax::Diagnostic| &text[d.primary.span.range()];
    assert_eq!(at(&diagnostics[0]), "Search");
    assert_eq!(at(&diagnostics[1]), "Found");
    assert_eq!(
        diagnostics[0].help.as_deref(),
        Some("declare it as the per-object world implements it: `skill Search(o: Object)`")
    );
}

#[test]
fn a_parameter_type_is_checked_through_its_supertypes() {
    // `Cube: Object`, so `Search(c: Cube)` fits the world's `Search(o: Object)`.
    let source = "type Object\ntype Cube: Object\ncondition Found(o: Object)\n\
                  skill Search(c: Cube) { post Found(c) }\n\
                  entity cube1: Cube\ntask Look { goal Found(cube1) }\n";
    let analysis = analyze(source);
    let bt = analysis.bts[0].as_ref().expect("a BT");
    let config = RunConfig { max_ticks: 3, ..RunConfig::default() };
    let summary =
        run(&Policy::Bt(bt), &analysis.model, &mut PerObjectWorld::default(), &config, &mut NoTrace)
            .expect("binds: Cube is an Object");
    assert_eq!(summary.ticks, 3);

    // A type that is not an Object does not fit, and the label is on the parameter.
    let source = source
        .replace("type Cube: Object", "type Cube")
        .replace("condition Found(o: Object)", "condition Found(o: Cube)");
    let analysis = analyze(&source);
    let bt = analysis.bts[0].as_ref().expect("a BT");
    let error = run(&Policy::Bt(bt), &analysis.model, &mut PerObjectWorld::default(), &config, &mut NoTrace)
        .expect_err("Cube is not an Object");
    let kinds: Vec<Code> = error.diagnostics().iter().map(|d| d.code).collect();
    assert_eq!(kinds, [Code::ImplementationKindMismatch, Code::ImplementationKindMismatch]);
    let labels = &error.diagnostics()[0].labels;
    assert_eq!(&source[labels[0].span.range()], "c", "at the parameter");
    assert!(matches!(&error.mismatches[0], Mismatch::ParamKind { params, .. } if params.len() == 1));
}

#[test]
fn the_symbolic_world_implements_exactly_what_the_model_declares() {
    let analysis = analyze(PAPER_SEARCH);
    let bt = analysis.bts[0].as_ref().expect("a BT");
    let mut world = SymbolicWorld::new(&analysis.model, &Scenario::default(), 0);
    assert_eq!(
        world.implemented(),
        Implemented {
            skills: vec![Signature::new("Search", &[])],
            conditions: vec![Signature::new("Found", &[])]
        }
    );
    let summary = run(&Policy::Bt(bt), &analysis.model, &mut world, &RunConfig::default(), &mut NoTrace)
        .expect("binds");
    assert!(summary.is_success());
}
