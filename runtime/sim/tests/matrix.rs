//! The scenario matrix: every example × every target × every named scenario, run once through
//! [`policyc_sim::run_episode`] (the entry point of `policyc run` and `policyc batch`) and
//! shared by the tests below, which check their slice of it:
//! - the reactive targets (bt, fsm, hfsm) reach the goal under each of the paper's
//!   disturbances wherever the policy has the skills the disturbance calls for, and the
//!   disturbance did happen; the skipped combinations are listed and asserted;
//! - the sequential FSM fails under each disturbance that hits it;
//! - after `cube-moved-after-done` the tree-like targets fetch the cube again;
//! - at most one skill runs at any time, in the runtime's events and in the simulated robot.
//!
//! `tests/examples.rs` holds the single-example stories (fetch under each disturbance,
//! determinism, the emergency stop, the five-cube search); this file is the exhaustive sweep.
//! Episodes run on two worker threads (the CI machine has two cores) and the whole sweep is
//! computed once per test binary.

use policyc_ir::bt::{Bt, NodeKind};
use policyc_ir::fsm::Fsm;
use policyc_ir::hfsm::Hfsm;
use policyc_ir::lower::{lower_fsm, lower_hfsm, lower_seq_fsm};
use policyc_ir::model::Model;
use policyc_runtime::{Outcome, Policy, RunConfig, RunSummary, TraceEvent, TraceSink};
use policyc_sim::geometry::Pose2;
use policyc_sim::{run_episode_observed, Lab, RunStats, Scenario, SimWorld, NAMED_SCENARIOS};
use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};
use std::time::Instant;

/// The paper's disturbances the reactive targets must recover from.
const DISTURBED: [&str; 4] = ["battery-drain", "nav-blocked", "grasp-failure", "cube-dropped"];
const REACTIVE: [&str; 3] = ["bt", "fsm", "hfsm"];
const TARGETS: [&str; 4] = ["bt", "fsm", "seq-fsm", "hfsm"];
/// Worker threads of the sweep: the CI machine's cores.
const WORKERS: usize = 2;

/// The skills a policy needs for a scenario to be a fair test of it: the battery drop only
/// tests a policy that can recharge; a blocked path one that moves; a slipping grasp or a
/// dropped cube one that picks (and places).
fn skills_needed(scenario: &str) -> &'static [&'static str] {
    match scenario {
        "battery-drain" => &["Recharge"],
        "nav-blocked" => &["MoveTo"],
        "grasp-failure" => &["Pick"],
        "cube-dropped" => &["Pick", "Place"],
        _ => &[],
    }
}

/// One compiled task of an example file, lowered to every target once.
struct Example {
    /// `fetch.pol:Fetch`.
    name: String,
    file: String,
    model: Model,
    bt: Bt,
    fsm: Fsm,
    seq_fsm: Fsm,
    hfsm: Hfsm,
    /// Skill names of the BT's action nodes.
    skills: BTreeSet<String>,
}

impl Example {
    fn policy(&self, target: &str) -> Policy<'_> {
        match target {
            "bt" => Policy::Bt(&self.bt),
            "fsm" => Policy::Fsm(&self.fsm),
            "seq-fsm" => Policy::Fsm(&self.seq_fsm),
            "hfsm" => Policy::Hfsm(&self.hfsm),
            other => panic!("unknown target {other}"),
        }
    }

    fn has_skills_for(&self, scenario: &str) -> bool {
        skills_needed(scenario).iter().all(|skill| self.skills.contains(*skill))
    }
}

/// Every task of `examples/*.pol` except the chattering one (refused without a flag).
fn load_examples() -> Vec<Example> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|entry| entry.ok().map(|entry| entry.path()))
        .filter(|path| path.extension().is_some_and(|ext| ext == "pol"))
        .collect();
    paths.sort();
    let mut examples = Vec::new();
    for path in paths {
        let file = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        if file == "chattering.pol" {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        let analysis =
            policyc_sema::analyze(&file, &text, &policyc_sema::Stdlib, policyc_sema::Options::default());
        assert!(!analysis.has_errors(), "{file}: {:?}", analysis.diagnostics);
        for (task, bt) in analysis.model.tasks.iter().zip(&analysis.bts) {
            let bt = bt.clone().unwrap_or_else(|| panic!("{file}: task {} has no BT", task.name));
            let model = analysis.model.clone();
            let skills = bt
                .nodes
                .iter()
                .filter_map(|node| match &node.kind {
                    NodeKind::Action(action) => Some(model.skill(action.skill).name.to_string()),
                    _ => None,
                })
                .collect();
            examples.push(Example {
                name: format!("{file}:{}", task.name),
                file: file.clone(),
                fsm: lower_fsm(&bt, &model),
                seq_fsm: lower_seq_fsm(&bt, &model),
                hfsm: lower_hfsm(&bt, &model),
                skills,
                model,
                bt,
            });
        }
    }
    assert!(examples.len() >= 8, "the examples are there: {}", examples.len());
    examples
}

/// What the one-skill-at-a-time check saw during a run.
#[derive(Default)]
struct SkillSlot {
    /// The ground action running according to the runtime's events (`MoveTo(cube)`).
    running: Option<String>,
    starts: u64,
    /// Starts and running-ness at the previous end of tick, and the robot's pose then.
    last_tick: Option<(u64, bool, Pose2)>,
    violations: Vec<String>,
}

impl SkillSlot {
    fn violation(&mut self, text: String) {
        // A handful is enough to see what went wrong.
        if self.violations.len() < 5 {
            self.violations.push(text);
        }
    }

    fn on_event(&mut self, event: &TraceEvent<'_>) {
        match event {
            TraceEvent::SkillStart { tick, action, .. } => {
                if let Some(running) = self.running.clone() {
                    self.violation(format!("tick {tick}: {action} started while {running} runs"));
                }
                self.running = Some(action.to_string());
                self.starts += 1;
            }
            TraceEvent::SkillSuccess { tick, action, .. }
            | TraceEvent::SkillFailure { tick, action, .. }
            | TraceEvent::SkillCancel { tick, action, .. } => {
                if self.running.as_deref() != Some(action.as_ref()) {
                    let running = self.running.clone();
                    self.violation(format!("tick {tick}: {action} ended while {running:?} ran"));
                }
                self.running = None;
            }
            _ => {}
        }
    }

    /// After a tick: the simulated robot agrees with the runtime about the running skill, and
    /// its base did not move over a tick in which no skill ran at all (a cancelled MoveTo
    /// really stopped).
    fn on_tick(&mut self, world: &SimWorld, tick: u64) {
        let world_skill = world.live_status().active_skill;
        let runtime_skill = self.running.as_deref().map(|action| action.split('(').next().unwrap_or(action));
        if world_skill != runtime_skill {
            self.violation(format!(
                "tick {tick}: the robot runs {world_skill:?} but the runtime runs {:?}",
                self.running
            ));
        }
        let pose = world.robot_pose();
        if let Some((starts, was_running, last_pose)) = self.last_tick {
            let idle_through = !was_running && starts == self.starts && self.running.is_none();
            let moved = (pose.x - last_pose.x).hypot(pose.y - last_pose.y) > 1e-9
                || (pose.yaw - last_pose.yaw).abs() > 1e-9;
            if idle_through && moved {
                self.violation(format!("tick {tick}: the base moved while no skill ran"));
            }
        }
        self.last_tick = Some((self.starts, self.running.is_some(), pose));
    }
}

/// Forwards the runtime's events to a [`SkillSlot`] shared with the per-tick observer.
struct SlotSink<'a>(&'a RefCell<SkillSlot>);

impl TraceSink for SlotSink<'_> {
    fn record(&mut self, event: &TraceEvent<'_>) {
        self.0.borrow_mut().on_event(event);
    }
}

/// One episode of the sweep.
struct Case {
    summary: RunSummary,
    stats: RunStats,
    /// Texts of the world's disturbance events ("a person puts `cube1` on `fetch_table2`").
    disturbances: Vec<String>,
    violations: Vec<String>,
    wall_seconds: f64,
}

type Key = (String, &'static str, &'static str);

struct Sweep {
    examples: Vec<Example>,
    cases: BTreeMap<Key, Case>,
    wall_seconds: f64,
}

impl Sweep {
    fn case(&self, example: &Example, target: &'static str, scenario: &'static str) -> &Case {
        let key = (example.name.clone(), target, scenario);
        self.cases.get(&key).unwrap_or_else(|| panic!("no case {key:?}"))
    }

    fn example(&self, file: &str) -> &Example {
        self.examples.iter().find(|e| e.file == file).unwrap_or_else(|| panic!("no example {file}"))
    }
}

fn run_case(lab: &std::sync::Arc<Lab>, example: &Example, target: &str, scenario_name: &str) -> Case {
    // The fixed set-up: the assertions below name the exact episode of each scenario.
    let scenario =
        Scenario::named(scenario_name).unwrap_or_else(|| panic!("scenario {scenario_name}")).fixed();
    let config = RunConfig { max_ticks: policyc_sim::ticks_for(1800.0), ..RunConfig::default() };
    let slot = RefCell::new(SkillSlot::default());
    let mut sink = SlotSink(&slot);
    let episode = run_episode_observed(
        &example.policy(target),
        &example.model,
        lab.clone(),
        &scenario,
        0,
        &config,
        &mut sink,
        &mut |world, tick| slot.borrow_mut().on_tick(world, tick),
    )
    .unwrap_or_else(|e| panic!("{} {target} {scenario_name}: {e}", example.name));
    let mut slot = slot.into_inner();
    if let Some(running) = &slot.running {
        slot.violations.push(format!("{running} still runs after the run ended"));
    }
    Case {
        disturbances: episode
            .world
            .recorder()
            .events
            .iter()
            .filter(|e| e.kind == policyc_sim::EventKind::Disturbance)
            .map(|e| e.text.clone())
            .collect(),
        summary: episode.summary,
        stats: episode.stats,
        violations: slot.violations,
        wall_seconds: episode.wall_seconds,
    }
}

/// Every example × target × named scenario, once per test binary, on [`WORKERS`] threads.
fn sweep() -> &'static Sweep {
    static SWEEP: OnceLock<Sweep> = OnceLock::new();
    SWEEP.get_or_init(|| {
        let started = Instant::now();
        let lab = Lab::default_lab().expect("the embedded lab loads");
        let examples = load_examples();
        let mut jobs: Vec<(usize, &'static str, &'static str)> = Vec::new();
        for index in 0..examples.len() {
            for target in TARGETS {
                for scenario in NAMED_SCENARIOS {
                    jobs.push((index, target, scenario));
                }
            }
        }
        let next = AtomicUsize::new(0);
        let cases = Mutex::new(BTreeMap::new());
        std::thread::scope(|scope| {
            for _ in 0..WORKERS {
                // Each worker takes the next job until none is left.
                scope.spawn(|| {
                    while let Some(&(index, target, scenario)) =
                        jobs.get(next.fetch_add(1, Ordering::Relaxed))
                    {
                        let example = &examples[index];
                        let case = run_case(&lab, example, target, scenario);
                        let key = (example.name.clone(), target, scenario);
                        cases.lock().unwrap_or_else(|poison| poison.into_inner()).insert(key, case);
                    }
                });
            }
        });
        let cases = cases.into_inner().unwrap_or_else(|poison| poison.into_inner());
        assert_eq!(cases.len(), jobs.len(), "every episode ran");
        Sweep { examples, cases, wall_seconds: started.elapsed().as_secs_f64() }
    })
}

fn describe(case: &Case) -> String {
    let s = &case.summary;
    format!("{:?} ({}) after {:.1} s; skills {:?}", s.outcome, s.reason, s.time, s.skills)
}

/// The combinations the matrix leaves out because the policy lacks a skill the disturbance
/// calls for. Written out, so a change to the examples or the rule shows here.
const SKIPPED: [(&str, &str); 5] = [
    ("fetch.pol", "battery-drain"),
    ("five_cubes.pol", "battery-drain"),
    ("five_cubes_per_object.pol", "battery-drain"),
    ("safe_move.pol", "battery-drain"),
    ("tuck_arm.pol", "battery-drain"),
];

#[test]
fn the_skipped_combinations_are_exactly_the_policies_without_the_needed_skill() {
    let sweep = sweep();
    let mut skipped = Vec::new();
    for example in &sweep.examples {
        for scenario in std::iter::once("nominal").chain(DISTURBED) {
            if !example.has_skills_for(scenario) {
                skipped.push((example.file.as_str(), scenario));
            }
        }
    }
    assert_eq!(skipped, SKIPPED);
    // A policy without Recharge cannot answer the drop: it finishes exactly when the 15 % left
    // last to the end of its task (the one-cube fetches), and otherwise runs the battery flat
    // and never reaches its goal (the five cubes: Dock fails with "battery empty").
    for (file, scenario) in SKIPPED {
        let example = sweep.example(file);
        for target in TARGETS {
            let case = sweep.case(example, target, scenario);
            let what = format!("{file} {target} {scenario}");
            assert!(case.stats.battery_min < 0.2, "{what}: the battery did drop");
            assert_eq!(case.stats.recharges, 0, "{what}: nothing recharges");
            let flat = case.stats.battery_min <= 0.0;
            assert_eq!(case.summary.is_success(), !flat, "{what}: {}", describe(case));
            assert_eq!(flat, file.starts_with("five_cubes"), "{what}: {}", describe(case));
        }
    }
}

#[test]
fn every_example_reaches_its_goal_on_the_reactive_targets_under_every_disturbance_it_can_handle() {
    let sweep = sweep();
    let mut checked = 0;
    for example in &sweep.examples {
        for scenario in std::iter::once("nominal").chain(DISTURBED) {
            if !example.has_skills_for(scenario) {
                continue;
            }
            for target in REACTIVE {
                let case = sweep.case(example, target, scenario);
                let what = format!("{} {target} {scenario}", example.name);
                assert!(case.summary.is_success(), "{what}: {}", describe(case));
                // The disturbance happened and was answered, so success is recovery, not luck.
                let stats = &case.stats;
                match scenario {
                    "nominal" => {
                        assert_eq!(stats.disturbances, 0, "{what}");
                        assert_eq!(case.summary.skill_failures, 0, "{what}: {}", describe(case));
                    }
                    "battery-drain" => {
                        assert!(stats.battery_min < 0.2, "{what}: the battery dropped");
                        assert!(stats.recharges >= 1, "{what}: recharged: {}", describe(case));
                    }
                    "nav-blocked" => {
                        assert_eq!(stats.disturbances, 1, "{what}: {:?}", case.disturbances);
                        let move_failures: u64 = case
                            .summary
                            .skills
                            .iter()
                            .filter(|(action, _)| action.starts_with("MoveTo("))
                            .map(|(_, counts)| counts.failures)
                            .sum();
                        // The obstacle stands on the target for a while: the policy retries.
                        assert!(move_failures >= 1, "{what}: the first MoveTo failed: {}", describe(case));
                        assert!(case.summary.recoveries >= 1, "{what}: {}", describe(case));
                    }
                    "grasp-failure" => {
                        assert_eq!(stats.grasp_failures, 1, "{what}: {}", describe(case));
                        assert!(case.summary.recoveries >= 1, "{what}: {}", describe(case));
                    }
                    "cube-dropped" => {
                        assert_eq!(stats.drops, 1, "{what}: {:?}", case.disturbances);
                        assert!(stats.grasps >= 2, "{what}: picked again: {}", describe(case));
                        // The tree-like targets see `InHand` drop and turn back at once (no
                        // skill fails); the FSM carries on to Place, which fails on an empty
                        // gripper, and its SELECTOR sends it back for the cube.
                        let failures = if target == "fsm" { 1 } else { 0 };
                        assert_eq!(case.summary.skill_failures, failures, "{what}: {}", describe(case));
                    }
                    other => panic!("no check for {other}"),
                }
                checked += 1;
            }
        }
    }
    let examples = sweep.examples.len();
    assert_eq!(checked, (examples * 5 - SKIPPED.len()) * REACTIVE.len());
    eprintln!("matrix: {checked} episodes checked; the sweep took {:.1} s", sweep.wall_seconds);
}

#[test]
fn the_sequential_fsm_succeeds_nominally_and_fails_under_every_disturbance_that_hits_it() {
    let sweep = sweep();
    for example in &sweep.examples {
        let nominal = sweep.case(example, "seq-fsm", "nominal");
        assert!(nominal.summary.is_success(), "{} nominal: {}", example.name, describe(nominal));
        for scenario in DISTURBED {
            if !example.has_skills_for(scenario) {
                continue; // does not hit it: asserted in the skipped-combinations test
            }
            let case = sweep.case(example, "seq-fsm", scenario);
            let what = format!("{} seq-fsm {scenario}", example.name);
            assert!(!case.summary.is_success(), "{what}: {}", describe(case));
            assert!(!case.summary.goal_holds, "{what}: {}", describe(case));
            if scenario == "battery-drain" {
                // No connected state: it carries on with its plan, never recharging.
                assert_eq!(case.stats.recharges, 0, "{what}");
            } else {
                // The first failed skill ends it.
                assert_eq!(case.summary.outcome, Outcome::Failure, "{what}: {}", describe(case));
                assert_eq!(case.summary.skill_failures, 1, "{what}: {}", describe(case));
            }
        }
    }
}

#[test]
fn after_the_cube_is_moved_back_the_tree_like_targets_fetch_it_again_in_every_example() {
    let sweep = sweep();
    for example in &sweep.examples {
        // The scenario's person moves `cube` (the lab's alias of cube1) after it was delivered.
        let cube = ["cube", "cube1"]
            .into_iter()
            .find(|name| example.model.maybe_entity(name).is_some())
            .unwrap_or_else(|| panic!("{}: no cube1", example.name));
        let pick = format!("Pick({cube})");
        for target in ["bt", "hfsm"] {
            let case = sweep.case(example, target, "cube-moved-after-done");
            let what = format!("{} {target}", example.name);
            assert!(case.summary.is_success(), "{what}: {}", describe(case));
            assert!(
                case.disturbances.iter().any(|text| text.contains("a person puts `cube1` on `fetch_table2`")),
                "{what}: {:?}",
                case.disturbances
            );
            assert_eq!(
                case.summary.skills.get(&pick).map(|counts| counts.successes),
                Some(2),
                "{what}: fetched twice: {}",
                describe(case)
            );
        }
    }
}

#[test]
fn no_two_skills_ever_run_at_once_on_any_target_in_any_scenario() {
    let sweep = sweep();
    let mut starts = 0;
    for ((example, target, scenario), case) in &sweep.cases {
        assert!(case.violations.is_empty(), "{example} {target} {scenario}: {:?}", case.violations);
        starts += case.summary.skill_starts;
    }
    // The check saw real work: every episode of every example, target and scenario.
    assert_eq!(sweep.cases.len(), sweep.examples.len() * TARGETS.len() * NAMED_SCENARIOS.len());
    assert!(starts > 1000, "{starts} skill starts");
    let slowest = sweep.cases.values().map(|case| case.wall_seconds).fold(0.0, f64::max);
    eprintln!("{} episodes, {starts} skill starts, slowest episode {slowest:.2} s", sweep.cases.len());
}

#[test]
fn the_one_skill_check_catches_overlaps_and_a_robot_driving_on_its_own() {
    let mut slot = SkillSlot::default();
    let start = |action: &'static str| TraceEvent::SkillStart { tick: 3, action: action.into(), node: 0 };
    slot.on_event(&start("MoveTo(cube)"));
    slot.on_event(&start("Pick(cube)"));
    slot.on_event(&TraceEvent::SkillCancel {
        tick: 4,
        action: "MoveTo(cube)".into(),
        node: 0,
        reason: "".into(),
    });
    assert_eq!(
        slot.violations,
        [
            "tick 3: Pick(cube) started while MoveTo(cube) runs",
            "tick 4: MoveTo(cube) ended while Some(\"Pick(cube)\") ran"
        ]
    );

    // A skill started behind the runtime's back: the robot drives while the runtime runs nothing.
    let mut world = SimWorld::default_lab().expect("the lab");
    let ids = world.bind_names(&["delivery"]).expect("bound");
    let mut slot = SkillSlot::default();
    slot.on_tick(&world, 0);
    let mut move_to = policyc_runtime::World::maybe_skill(&world, "MoveTo").expect("implemented");
    move_to.start(&mut world, &ids);
    for tick in 1..=5 {
        let _ = move_to.poll(&mut world);
        policyc_runtime::World::advance(&mut world);
        slot.on_tick(&world, tick);
    }
    assert!(
        slot.violations.iter().any(|v| v.contains("the robot runs Some(\"MoveTo\")")),
        "{:?}",
        slot.violations
    );
    assert!(
        slot.violations.iter().any(|v| v.contains("the base moved while no skill ran")),
        "{:?}",
        slot.violations
    );
}
