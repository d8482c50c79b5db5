//! `verify` on the code that runs: for every valuation of the BT's conditions (and of which
//! skills with `retry` gave up), a world where exactly those conditions hold and every skill
//! stays Running, one tick of each target's real executor from its start, and the action it
//! starts compared with the BT executor's (issue 17). `policyc_ir::analysis::verify` holds the
//! check's data and its enumeration of valuations; the decisions are the executors' own, so
//! the compiler has no second copy of the tick semantics to keep in step.

use std::collections::BTreeMap;

use policyc_ir::analysis::verify::{
    check_valuations, Checked, Decision, Leaves, VerifyOptions, VerifyReport,
};
use policyc_ir::bt::{Bt, NodeId};
use policyc_ir::fsm::Fsm;
use policyc_ir::hfsm::Hfsm;
use policyc_ir::model::{ConditionId, EntityId, GroundAtom, Model};
use policyc_ir::Compiled;

use crate::engine::{Catalog, Engine, RunConfig};
use crate::exec::bt::{BtExecutor, FlatBt};
use crate::exec::fsm::{FsmExecutor, FsmTick};
use crate::exec::hfsm::HfsmExecutor;
use crate::skill::{ConditionFn, Implemented, ParamSignature, Signature, Skill, Status, World};
use crate::trace::{NoTrace, Outcome};
use crate::BindingError;

/// A world that is one valuation: the conditions hold as `values` says, and every skill, once
/// started, reports Running (so a tick shows what each executor chooses).
struct ValuationWorld {
    /// Ground condition → its index in `values`.
    index: BTreeMap<(ConditionId, Vec<EntityId>), usize>,
    values: Vec<bool>,
    implemented: Implemented,
    conditions: Vec<(String, ConditionId)>,
}

struct Hold;

impl Skill<ValuationWorld> for Hold {
    fn start(&mut self, _: &mut ValuationWorld, _: &[EntityId]) {}
    fn poll(&mut self, _: &mut ValuationWorld) -> Status {
        Status::Running
    }
    fn cancel(&mut self, _: &mut ValuationWorld) {}
}

impl ValuationWorld {
    fn new(model: &Model, atoms: &[GroundAtom]) -> ValuationWorld {
        let signature = |name: &str, params: &[policyc_ir::model::ParamDef]| Signature {
            name: name.to_string(),
            params: params
                .iter()
                .map(|p| ParamSignature { name: p.name.clone(), kind: model.ty(p.ty).name.clone() })
                .collect(),
        };
        ValuationWorld {
            index: atoms.iter().enumerate().map(|(i, a)| ((a.condition, a.args.clone()), i)).collect(),
            values: vec![false; atoms.len()],
            implemented: Implemented {
                skills: model.skills.iter().map(|s| signature(&s.name, &s.params)).collect(),
                conditions: model.conditions.iter().map(|c| signature(&c.name, &c.params)).collect(),
            },
            conditions: model
                .conditions
                .iter()
                .enumerate()
                .map(|(i, c)| (c.name.clone(), ConditionId(i as u32)))
                .collect(),
        }
    }
}

impl World for ValuationWorld {
    fn description(&self) -> String {
        "the valuation world of `verify`".to_string()
    }
    fn implemented(&self) -> Implemented {
        self.implemented.clone()
    }
    fn maybe_skill(&self, _: &str) -> Option<Box<dyn Skill<Self>>> {
        Some(Box::new(Hold))
    }
    fn maybe_condition(&self, name: &str) -> Option<ConditionFn<Self>> {
        let id = self.conditions.iter().find(|(n, _)| n == name)?.1;
        Some(Box::new(move |world: &ValuationWorld, args: &[EntityId]| {
            world.index.get(&(id, args.to_vec())).is_some_and(|&i| world.values[i])
        }))
    }
    fn advance(&mut self) {}
    fn time(&self) -> f64 {
        0.0
    }
}

/// One executor with its engine, and how the leaves' give-ups map to its actions.
struct Bound<E> {
    engine: Engine<ValuationWorld>,
    executor: E,
    give_up_actions: Vec<Option<u32>>,
}

fn bind<E>(
    model: &Model,
    world: &ValuationWorld,
    leaves: &Leaves,
    build: impl FnOnce(&mut Catalog) -> E,
) -> Result<Bound<E>, BindingError> {
    let mut catalog = Catalog::default();
    let executor = build(&mut catalog);
    let give_up_actions = leaves.give_ups.iter().map(|action| catalog.maybe_action_index(action)).collect();
    let config = RunConfig { max_ticks: u64::MAX, chatter: None, ..RunConfig::default() };
    let engine = Engine::bind(model, catalog, &[], world, &config)?;
    Ok(Bound { engine, executor, give_up_actions })
}

impl<E> Bound<E> {
    fn restart(&mut self, gave_up: &[bool]) {
        let given_up: Vec<u32> =
            self.give_up_actions.iter().zip(gave_up).filter(|(_, &g)| g).filter_map(|(a, _)| *a).collect();
        self.engine.restart_decision(&given_up);
    }
}

/// The tree-shaped executors' decision: the node of the skill running, or the root's status.
fn tree_decision(status: Status, running: Option<u32>, failed_finally: bool) -> Decision {
    match (status, running) {
        (Status::Running, Some(node)) => Decision::Action(NodeId(node)),
        (Status::Success, _) => Decision::Success,
        (Status::Failure, _) if failed_finally => Decision::GaveUp,
        _ => Decision::Failure,
    }
}

/// Check that the runtime's FSM and HFSM executors choose as its BT executor in every valuation
/// (exhaustive up to `options.exhaustive_bits` leaves, sampled above). Fails only when the policy
/// cannot be bound to a world that implements every declared skill and condition (never for a
/// policy that compiled).
pub fn verify_executors(
    bt: &Bt,
    model: &Model,
    fsm: &Fsm,
    hfsm: &Hfsm,
    options: VerifyOptions,
) -> Result<VerifyReport, BindingError> {
    let leaves = Leaves::of_bt(bt, model);
    let mut world = ValuationWorld::new(model, &leaves.atoms);
    let mut bt_run = bind(model, &world, &leaves, |catalog| BtExecutor::new(FlatBt::new(bt, catalog)))?;
    let mut fsm_run = bind(model, &world, &leaves, |catalog| FsmExecutor::new(fsm, model, catalog))?;
    let mut hfsm_run = bind(model, &world, &leaves, |catalog| HfsmExecutor::new(hfsm, catalog))?;
    Ok(verify_bound(&leaves, &mut world, fsm, &mut bt_run, &mut fsm_run, &mut hfsm_run, options))
}

fn verify_bound(
    leaves: &Leaves,
    world: &mut ValuationWorld,
    fsm: &Fsm,
    bt_run: &mut Bound<BtExecutor>,
    fsm_run: &mut Bound<FsmExecutor>,
    hfsm_run: &mut Bound<HfsmExecutor>,
    options: VerifyOptions,
) -> VerifyReport {
    let trace = &mut NoTrace;
    check_valuations(leaves, options, |values, gave_up| {
        world.values.copy_from_slice(values);

        bt_run.restart(gave_up);
        bt_run.engine.begin_tick(world, trace);
        let status = bt_run.executor.tick(&mut bt_run.engine, world, trace);
        let running = bt_run.engine.running().map(|r| r.node);
        let expected = tree_decision(status, running, bt_run.executor.failed_finally(status));

        hfsm_run.restart(gave_up);
        hfsm_run.engine.begin_tick(world, trace);
        let status = hfsm_run.executor.tick(&mut hfsm_run.engine, world, trace);
        let running = hfsm_run.engine.running().map(|r| r.node);
        let hfsm_decision = tree_decision(status, running, hfsm_run.executor.failed_finally(status));

        fsm_run.restart(gave_up);
        fsm_run.executor.restart(fsm.initial.0);
        fsm_run.engine.begin_tick(world, trace);
        let fsm_decision = match fsm_run.executor.tick(&mut fsm_run.engine, world, trace) {
            FsmTick::Running => match fsm_run.engine.running() {
                // The state index the skill runs for → the BT node it came from.
                Some(running) => fsm
                    .states
                    .get(running.node as usize)
                    .map_or(Decision::Failure, |state| Decision::Action(state.bt_node)),
                None => Decision::Failure,
            },
            FsmTick::Ended(Outcome::Success, _) => Decision::Success,
            FsmTick::Ended(..) => Decision::GaveUp,
        };

        [(Checked::Fsm, fsm_decision), (Checked::Hfsm, hfsm_decision)]
            .into_iter()
            .find(|(_, got)| *got != expected)
            .map(|(target, got)| (expected, got, target))
    })
}

/// `policyc verify` on a compiled task: lower its FSM and HFSM and check them against its BT on
/// the runtime's executors ([`verify_executors`]).
pub fn verify(compiled: Compiled<'_>, options: VerifyOptions) -> Result<VerifyReport, BindingError> {
    verify_executors(compiled.bt, compiled.model, &compiled.fsm(), &compiled.hfsm(), options)
}

/// The BT executor as the definition of one memoryless tick: what it starts (or the root's
/// status) after one tick from its start, in a world where the BT's ground conditions
/// ([`Leaves::of_bt`]'s `atoms`, in that order) have the given values and every skill keeps
/// running. The compiler's incremental ticker (the nominal plan's simulation) is tested
/// against this, so the runtime holds the one BT semantics.
pub struct BtDecider {
    world: ValuationWorld,
    run: Bound<BtExecutor>,
    conditions: usize,
}

impl BtDecider {
    pub fn new(bt: &Bt, model: &Model) -> Result<BtDecider, BindingError> {
        let leaves = Leaves::of_bt(bt, model);
        let world = ValuationWorld::new(model, &leaves.atoms);
        let run = bind(model, &world, &leaves, |catalog| BtExecutor::new(FlatBt::new(bt, catalog)))?;
        Ok(BtDecider { world, run, conditions: leaves.atoms.len() })
    }

    /// The decision with `values[i]` for the i-th condition (missing values are false) and no
    /// skill given up.
    pub fn decide(&mut self, values: &[bool]) -> Decision {
        for (i, value) in self.world.values.iter_mut().enumerate() {
            *value = values.get(i).copied().unwrap_or(false);
        }
        let trace = &mut NoTrace;
        self.run.restart(&[]);
        self.run.engine.begin_tick(&mut self.world, trace);
        let status = self.run.executor.tick(&mut self.run.engine, &mut self.world, trace);
        let running = self.run.engine.running().map(|r| r.node);
        tree_decision(status, running, self.run.executor.failed_finally(status))
    }

    /// How many conditions a valuation has.
    pub fn conditions(&self) -> usize {
        self.conditions
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const FETCH: &str = "use moma\nentity cube: Object\nentity delivery: Location\n\
                         task Fetch { always BatteryOk\n goal ObjectAt(cube, delivery) }\n";

    fn compiled() -> (policyc_sema::Analysis, Fsm, Hfsm) {
        let analysis = policyc_sema::analyze("t.pol", FETCH, &policyc_sema::Stdlib, Default::default());
        assert!(!analysis.has_errors(), "{:?}", analysis.diagnostics);
        let bt = analysis.bts[0].clone().expect("a BT");
        let fsm = policyc_ir::lower::lower_fsm(&bt, &analysis.model);
        let hfsm = policyc_ir::lower::lower_hfsm(&bt, &analysis.model);
        (analysis, fsm, hfsm)
    }

    #[test]
    fn the_executors_agree_on_fetch_with_recharge() {
        let (analysis, fsm, hfsm) = compiled();
        let bt = analysis.bts[0].as_ref().unwrap();
        let report = verify_executors(bt, &analysis.model, &fsm, &hfsm, VerifyOptions::default()).unwrap();
        assert!(report.exhaustive);
        assert_eq!(report.counterexample, None);
        assert_eq!(report.valuations, 1 << report.conditions);
    }

    /// The mutation test: swap two of the runtime FSM executor's SELECTOR transitions (its own
    /// flat table, not the IR) and the check must find a valuation where it chooses wrong.
    #[test]
    fn a_corrupted_fsm_executor_is_caught() {
        let (analysis, fsm, hfsm) = compiled();
        let bt = analysis.bts[0].as_ref().unwrap();
        let model = &analysis.model;
        let leaves = Leaves::of_bt(bt, model);
        let mut world = ValuationWorld::new(model, &leaves.atoms);
        let mut bt_run = bind(model, &world, &leaves, |c| BtExecutor::new(FlatBt::new(bt, c))).unwrap();
        let mut fsm_run = bind(model, &world, &leaves, |c| FsmExecutor::new(&fsm, model, c)).unwrap();
        let mut hfsm_run = bind(model, &world, &leaves, |c| HfsmExecutor::new(&hfsm, c)).unwrap();
        let clean = verify_bound(
            &leaves,
            &mut world,
            &fsm,
            &mut bt_run,
            &mut fsm_run,
            &mut hfsm_run,
            VerifyOptions::default(),
        );
        assert_eq!(clean.counterexample, None);

        // Swap the targets of the SELECTOR's last two transitions (the guards of the last two
        // steps), so it enters the wrong step whenever one of them holds.
        let selector = fsm.maybe_selector().unwrap();
        let transitions = fsm_run.executor.transitions_of_mut(selector.0);
        let n = transitions.len();
        let target = transitions[n - 1].target;
        transitions[n - 1].target = transitions[n - 2].target;
        transitions[n - 2].target = target;

        let report = verify_bound(
            &leaves,
            &mut world,
            &fsm,
            &mut bt_run,
            &mut fsm_run,
            &mut hfsm_run,
            VerifyOptions::default(),
        );
        let counterexample = report.counterexample.expect("the corrupted executor must be caught");
        assert_eq!(counterexample.target, Checked::Fsm);
        assert_ne!(counterexample.bt, counterexample.other);
    }
}
