//! Cancels that take time (`Skill::poll_cancel`): a skill that needs 5 ticks to stop keeps the
//! engine's one skill slot, every target waits for it, and the trace shows `cancel_requested`
//! then, 5 ticks later, `cancelled`, with no skill started in between.
//!
//! The oracle is the world's, not the engine's: the [`Braking`] world keeps its own record of
//! which skills physically move (from their start until they finish, or until their stop has
//! taken its ticks) and logs every start while another one still moves. The mutation check
//! runs the same cases with skills that tell the engine they stopped at once while they go on
//! moving — what an engine that did not wait would do — and requires the oracle to catch it.

mod common;

use common::Compiled;
use policyc_ir::model::{EntityId, GroundAction, Model, SkillId};
use policyc_runtime::skill::{CancelStatus, ConditionFn, Skill, Status, World};
use policyc_runtime::{
    run, Implemented, MemoryTrace, Outcome, RunConfig, RunSummary, Scenario, SymbolicWorld, TraceEvent,
};

/// Ticks every skill of the [`Braking`] world needs to stop after a cancel.
const STOP_TICKS: u64 = 5;

/// A skill that physically moves.
struct Motor {
    label: String,
    /// After a cancel: the world tick at which it has stopped.
    stops_at: Option<u64>,
}

/// The symbolic world with skills that take [`STOP_TICKS`] to stop (the base braking).
struct Braking {
    inner: SymbolicWorld,
    model: Model,
    stop_ticks: u64,
    /// Skills report `Cancelled` at once while they keep moving (the mutation).
    lying: bool,
    /// The first call of this ground action never finishes on its own (a hung navigation).
    hang_first: Option<String>,
    /// What moves now, by the world's own account.
    motion: Vec<Motor>,
    /// `(tick, still moving, started)`: a start while another skill still moved.
    overlaps: Vec<(u64, String, String)>,
    /// Calls started so far, per ground action.
    calls: std::collections::BTreeMap<String, u32>,
}

impl Braking {
    fn new(model: &Model, scenario: &Scenario) -> Braking {
        Braking {
            inner: SymbolicWorld::new(model, scenario, 0),
            model: model.clone(),
            stop_ticks: STOP_TICKS,
            lying: false,
            hang_first: None,
            motion: Vec::new(),
            overlaps: Vec::new(),
            calls: Default::default(),
        }
    }

    fn tick(&self) -> u64 {
        self.inner.time() as u64
    }

    fn is_moving(&self, label: &str) -> bool {
        self.motion.iter().any(|motor| motor.label == label)
    }

    fn stop(&mut self, label: &str) {
        self.motion.retain(|motor| motor.label != label);
    }
}

struct BrakingSkill {
    inner: Box<dyn Skill<SymbolicWorld>>,
    skill: SkillId,
    label: String,
    hanging: bool,
}

impl Skill<Braking> for BrakingSkill {
    fn start(&mut self, world: &mut Braking, args: &[EntityId]) {
        self.label = world.model.action_name(&GroundAction { skill: self.skill, args: args.to_vec() });
        for motor in &world.motion {
            world.overlaps.push((world.inner.time() as u64, motor.label.clone(), self.label.clone()));
        }
        world.motion.push(Motor { label: self.label.clone(), stops_at: None });
        let calls = world.calls.entry(self.label.clone()).or_insert(0);
        *calls += 1;
        self.hanging = *calls == 1 && world.hang_first.as_deref() == Some(&self.label);
        self.inner.start(&mut world.inner, args);
    }

    fn poll(&mut self, world: &mut Braking) -> Status {
        if self.hanging {
            return Status::Running;
        }
        let status = self.inner.poll(&mut world.inner);
        if status != Status::Running {
            world.stop(&self.label);
        }
        status
    }

    fn cancel(&mut self, world: &mut Braking) {
        self.inner.cancel(&mut world.inner);
        let stops_at = world.tick() + world.stop_ticks;
        if world.stop_ticks == 0 {
            world.stop(&self.label);
        }
        for motor in world.motion.iter_mut().filter(|motor| motor.label == self.label) {
            motor.stops_at = Some(stops_at);
        }
    }

    fn poll_cancel(&mut self, world: &mut Braking) -> CancelStatus {
        if world.lying || !world.is_moving(&self.label) {
            CancelStatus::Cancelled
        } else {
            CancelStatus::Cancelling
        }
    }

    fn failure_reason(&self) -> Option<&str> {
        self.inner.failure_reason()
    }
}

impl World for Braking {
    fn description(&self) -> String {
        "the braking world".to_string()
    }
    fn implemented(&self) -> Implemented {
        self.inner.implemented()
    }
    fn maybe_skill(&self, name: &str) -> Option<Box<dyn Skill<Self>>> {
        let skill = SkillId(self.model.skills.iter().position(|s| s.name == name)? as u32);
        let inner = self.inner.maybe_skill(name)?;
        Some(Box::new(BrakingSkill { inner, skill, label: String::new(), hanging: false }))
    }
    fn maybe_condition(&self, name: &str) -> Option<ConditionFn<Self>> {
        let inner = self.inner.maybe_condition(name)?;
        Some(Box::new(move |world: &Braking, args: &[EntityId]| inner(&world.inner, args)))
    }
    fn advance(&mut self) {
        self.inner.advance();
        let now = self.tick();
        self.motion.retain(|motor| motor.stops_at.is_none_or(|at| at > now));
    }
    fn time(&self) -> f64 {
        self.inner.time()
    }
    fn disturbances_pending(&self) -> bool {
        self.inner.disturbances_pending()
    }
}

struct BrakingRun {
    summary: RunSummary,
    trace: MemoryTrace,
    world: Braking,
}

fn run_braking(
    case: &Compiled,
    target: &str,
    scenario: &str,
    config: &RunConfig,
    set_up: impl FnOnce(&mut Braking),
) -> BrakingRun {
    let scenario = Scenario::parse(scenario, &case.model).expect("scenario");
    let mut world = Braking::new(&case.model, &scenario);
    set_up(&mut world);
    let mut trace = MemoryTrace::default();
    let summary = run(&case.policy(target), &case.model, &mut world, config, &mut trace).expect("binds");
    BrakingRun { summary, trace, world }
}

/// The slow cancels of a trace as `(requested, cancelled, action)`, after checking the trace's
/// side of the invariant: every cancel is a `cancel_requested` followed `STOP_TICKS` later by
/// its `cancelled`, and no skill starts or is cancelled in between.
fn slow_cancels(trace: &MemoryTrace) -> Result<Vec<(u64, u64, String)>, String> {
    let mut found = Vec::new();
    let mut open: Option<(u64, String)> = None;
    for event in &trace.events {
        match event {
            TraceEvent::CancelRequested { tick, action, .. } => {
                if let Some((at, other)) = &open {
                    return Err(format!(
                        "{action} cancelled at {tick} while {other} (cancelled at {at}) stops"
                    ));
                }
                open = Some((*tick, action.to_string()));
            }
            TraceEvent::Cancelled { tick, action, requested, .. } => {
                let Some((at, which)) = open.take() else {
                    return Err(format!("{action} cancelled at {tick} without a request"));
                };
                if which != *action || at != *requested || *tick != at + STOP_TICKS {
                    return Err(format!(
                        "{which} requested at {at}, but {action} cancelled at {tick} (requested {requested})"
                    ));
                }
                found.push((at, *tick, which));
            }
            TraceEvent::SkillStart { tick, action, .. } => {
                if let Some((at, which)) = &open {
                    return Err(format!(
                        "{action} started at {tick} while {which} (cancelled at {at}) stops"
                    ));
                }
            }
            TraceEvent::SkillCancel { tick, action, .. } => {
                return Err(format!("{action} stopped at once at {tick}: every skill here takes time"));
            }
            _ => {}
        }
    }
    match open {
        Some((at, which)) => Err(format!("{which} was still stopping at the end (requested at {at})")),
        None => Ok(found),
    }
}

/// The world's side: no skill ever started while another still moved.
fn one_at_a_time(world: &Braking) -> Result<(), String> {
    match world.overlaps.first() {
        None => Ok(()),
        Some((tick, moving, started)) => {
            Err(format!("tick {tick}: {started} started while {moving} still moved"))
        }
    }
}

fn compile(name: &str, text: &str) -> Compiled {
    let analysis = policyc_sema::analyze(name, text, &policyc_sema::Stdlib, Default::default());
    assert!(!analysis.has_errors(), "{name}: {:#?}", analysis.diagnostics);
    let bt = analysis.bts[0].clone().expect("a BT");
    Compiled::new(name, analysis.model, bt)
}

/// Fetch whose `MoveTo` gives up an attempt after 10 s (10 ticks of the symbolic world) and
/// tries once more: the timeout's cancel reaches every target, the sequential FSM included.
const FETCH_TIMEOUT: &str = "type Location\ntype Object: Location\n\
    condition RobotAt(target: Location) exclusive\ncondition InHand(o: Object)\n\
    condition ObjectAt(o: Object, at: Location)\nentity cube: Object\nentity delivery: Location\n\
    skill MoveTo(target: Location) {\n    post RobotAt(target)\n    retry 1\n    timeout 10s\n}\n\
    skill Pick(o: Object) {\n    pre RobotAt(o)\n    post InHand(o)\n    del ObjectAt(o, _)\n}\n\
    skill Place(o: Object, at: Location) {\n    pre InHand(o), RobotAt(at)\n    post ObjectAt(o, at)\n    del InHand(o)\n}\n\
    task Fetch {\n    goal ObjectAt(cube, delivery)\n}\n";

fn hang_first_move(world: &mut Braking) {
    world.hang_first = Some("MoveTo(cube)".to_string());
}

#[test]
fn a_timed_out_skill_that_takes_5_ticks_to_stop_holds_the_slot_on_every_target() {
    let case = compile("fetch_timeout.pol", FETCH_TIMEOUT);
    for target in common::TARGETS {
        let braking = run_braking(&case, target, "", &RunConfig::default(), hang_first_move);
        assert!(braking.summary.is_success(), "{target}: {}", braking.summary.reason);
        one_at_a_time(&braking.world).unwrap_or_else(|e| panic!("{target}: {e}"));
        let cancels = slow_cancels(&braking.trace).unwrap_or_else(|e| panic!("{target}: {e}"));
        assert_eq!(cancels, vec![(10, 15, "MoveTo(cube)".to_string())], "{target}");
        // The retry waited for the slot and started in the tick it was free, not later.
        let events = braking.trace.skill_events();
        let cancelled = events.iter().position(|e| e.1 == "cancelled").expect("cancelled");
        assert_eq!(events[cancelled + 1], (15, "start", "MoveTo(cube)".to_string()), "{target}");
        assert_eq!(
            braking.trace.skill_starts(),
            ["MoveTo(cube)", "MoveTo(cube)", "Pick(cube)", "MoveTo(delivery)", "Place(cube, delivery)"],
            "{target}"
        );
        // The timeout's failure is counted when it fires; the cancel once.
        let counts = braking.summary.skills["MoveTo(cube)"];
        assert_eq!((counts.starts, counts.failures, counts.cancels), (2, 1, 1), "{target}");
        let requested = braking.trace.events.iter().find_map(|event| match event {
            TraceEvent::CancelRequested { reason, .. } => Some(reason.to_string()),
            _ => None,
        });
        assert_eq!(requested.as_deref(), Some("timed out after 10s"), "{target}");
    }
}

#[test]
fn a_preempted_skill_that_takes_5_ticks_to_stop_delays_recharge_on_the_reactive_targets() {
    let (model, bt) = common::recharge_model_and_bt();
    let case = Compiled::new("hand-built recharge", model, bt);
    let scenario = "[[event]]\ntick = 7\ndrop_battery = true\n";
    let mut recharge_starts = Vec::new();
    for target in ["bt", "fsm", "hfsm"] {
        let braking = run_braking(&case, target, scenario, &RunConfig::default(), |_| {});
        assert!(braking.summary.is_success(), "{target}: {}", braking.summary.reason);
        one_at_a_time(&braking.world).unwrap_or_else(|e| panic!("{target}: {e}"));
        let cancels = slow_cancels(&braking.trace).unwrap_or_else(|e| panic!("{target}: {e}"));
        assert_eq!(cancels.len(), 1, "{target}: {cancels:?}");
        let (requested, cancelled, _) = &cancels[0];
        assert_eq!(*requested, 7, "{target}: the battery drop preempts at once");
        let events = braking.trace.skill_events();
        let start = events.iter().find(|e| e.1 == "start" && e.2 == "Recharge").expect("Recharge ran");
        assert_eq!(start.0, *cancelled, "{target}: Recharge waited for the stop, then started");
        recharge_starts.push(start.0);
        assert!(braking.summary.preemptions >= 1, "{target}");
    }
    assert_eq!(recharge_starts, [12, 12, 12], "the three reactive targets wait alike");

    // With immediate stops the same runs start Recharge in the tick of the drop: the wait above
    // is the stop's, not something else.
    for target in ["bt", "fsm", "hfsm"] {
        let quick = run_braking(&case, target, scenario, &RunConfig::default(), |w| w.stop_ticks = 0);
        let events = quick.trace.skill_events();
        let start = events.iter().find(|e| e.1 == "start" && e.2 == "Recharge").expect("Recharge ran");
        assert_eq!(start.0, 7, "{target}");
        assert!(events.iter().any(|e| e.1 == "cancel"), "{target}: one `skill_cancel` per immediate stop");
    }
}

#[test]
fn a_run_that_ends_while_a_skill_stops_waits_for_it_and_says_so_when_it_does_not_stop() {
    let case = compile("fetch_timeout.pol", FETCH_TIMEOUT);
    for target in common::TARGETS {
        // The tick limit ends the run while MoveTo(cube) hangs: the run waits for its stop.
        let config = RunConfig { max_ticks: 4, ..RunConfig::default() };
        let braking = run_braking(&case, target, "", &config, hang_first_move);
        assert_eq!(braking.summary.outcome, Outcome::TickLimit, "{target}");
        assert_eq!(braking.summary.still_cancelling, None, "{target}");
        assert!(braking.world.motion.is_empty(), "{target}: the robot stands still at the end");
        let cancels = slow_cancels(&braking.trace).unwrap_or_else(|e| panic!("{target}: {e}"));
        assert_eq!(cancels, vec![(3, 8, "MoveTo(cube)".to_string())], "{target}");
        assert_eq!(braking.summary.ticks, 9, "{target}: the stop's ticks are ticks of the run");
        assert!(matches!(braking.trace.events.last(), Some(TraceEvent::End { .. })), "{target}");

        // Allowed fewer ticks than the stop needs, the run ends and says what still moves.
        let config = RunConfig { max_ticks: 4, max_stop_ticks: 2, ..RunConfig::default() };
        let braking = run_braking(&case, target, "", &config, hang_first_move);
        assert_eq!(braking.summary.still_cancelling.as_deref(), Some("MoveTo(cube)"), "{target}");
        assert!(
            braking
                .summary
                .reason
                .ends_with("MoveTo(cube) had still not stopped 3 ticks after its cancel at tick 3"),
            "{target}: {}",
            braking.summary.reason
        );
        assert_eq!(braking.summary.ticks, 6, "{target}");
        let json = serde_json::to_string(braking.trace.summary().expect("end")).expect("json");
        assert!(json.contains(r#""still_cancelling":"MoveTo(cube)""#), "{json}");
    }
}

#[test]
fn the_chattering_detector_still_stops_a_chattering_policy_whose_skills_stop_slowly() {
    let cases = common::examples(true);
    assert!(!cases.is_empty(), "examples/chattering.pol compiles with --allow chattering");
    for case in &cases {
        for target in ["bt", "hfsm"] {
            let config = RunConfig { max_ticks: 2_000, ..RunConfig::default() };
            let braking = run_braking(case, target, "", &config, |_| {});
            assert_eq!(braking.summary.outcome, Outcome::Chattering, "{}: {target}", case.name);
            one_at_a_time(&braking.world).unwrap_or_else(|e| panic!("{target}: {e}"));
            slow_cancels(&braking.trace).unwrap_or_else(|e| panic!("{target}: {e}"));
        }
    }
}

/// The mutation check: skills that report `Cancelled` at once but go on moving for 5 ticks are
/// what an engine that did not wait for the stop would run. The world's oracle must catch the
/// overlap in every case above — so the tests above fail if the engine stops waiting.
#[test]
fn the_oracle_catches_a_start_while_a_skill_still_stops() {
    let lie = |world: &mut Braking| {
        hang_first_move(world);
        world.lying = true;
    };
    let case = compile("fetch_timeout.pol", FETCH_TIMEOUT);
    for target in common::TARGETS {
        let braking = run_braking(&case, target, "", &RunConfig::default(), lie);
        let error = one_at_a_time(&braking.world).expect_err(target);
        assert!(error.contains("MoveTo(cube) started while MoveTo(cube) still moved"), "{target}: {error}");
    }
    let (model, bt) = common::recharge_model_and_bt();
    let case = Compiled::new("hand-built recharge", model, bt);
    let scenario = "[[event]]\ntick = 7\ndrop_battery = true\n";
    for target in ["bt", "fsm", "hfsm"] {
        let braking = run_braking(&case, target, scenario, &RunConfig::default(), |w| w.lying = true);
        let error = one_at_a_time(&braking.world).expect_err(target);
        assert!(error.contains("tick 7: Recharge started while"), "{target}: {error}");
    }
}
