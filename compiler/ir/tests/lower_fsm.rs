//! The fault-tolerant FSM, sequential FSM and HFSM of the baseline in full, on the 14-node BT
//! built by hand; the nominal plan; the incremental ticker against the definition of a tick,
//! the runtime's BT executor.

mod common;

use common::{fetch_case, five_cubes_case, Step};
use policyc_ir::analysis::verify::Decision;
use policyc_ir::bt::{Bt, BtGoal, BtNode, NodeId, NodeKind};
use policyc_ir::emit::fsm::fsm_text;
use policyc_ir::fsm::{GuardRole, GuardSyntax, Outcome, PlanEnd, StateKind, Trigger};
use policyc_ir::lower::simulate::{AtomTable, IncrementalTicker};
use policyc_ir::lower::{lower_fsm, lower_hfsm, lower_seq_fsm, nominal_plan, TickResult};
use policyc_ir::model::GoalKind;
use policyc_syntax::Span;

/// The `policyc` binary's allocator, so the timing probes measure what users run.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// The baseline BT of SPEC §3.1, node by node in pre-order:
/// Fallback(Cond ObjectAt(cube,delivery), Sequence(Fallback(Cond InHand(cube),
/// Sequence(Fallback(Cond RobotAt(cube), Action MoveTo(cube)), Action Pick(cube))),
/// Fallback(Cond RobotAt(delivery), Action MoveTo(delivery)), Action Place(cube,delivery))).
fn hand_built_baseline() -> (Bt, policyc_ir::model::Model) {
    let d = common::moma(common::MomaOptions::default());
    let mut d = d;
    d.entity("cube", "Object");
    d.entity("delivery", "Location");
    let c = |kind: NodeKind, parent: Option<u32>, children: &[u32]| BtNode {
        kind,
        children: children.iter().map(|&i| NodeId(i)).collect(),
        parent: parent.map(NodeId),
        span: Span::default(),
    };
    let cond = |name: &str, args: &[&str]| NodeKind::Condition(d.atom(name, args));
    let act = |name: &str, args: &[&str]| NodeKind::Action(d.action(name, args));
    let nodes = vec![
        c(NodeKind::Fallback, None, &[1, 2]),                     // 0
        c(cond("ObjectAt", &["cube", "delivery"]), Some(0), &[]), // 1
        c(NodeKind::Sequence, Some(0), &[3, 10, 13]),             // 2
        c(NodeKind::Fallback, Some(2), &[4, 5]),                  // 3
        c(cond("InHand", &["cube"]), Some(3), &[]),               // 4
        c(NodeKind::Sequence, Some(3), &[6, 9]),                  // 5
        c(NodeKind::Fallback, Some(5), &[7, 8]),                  // 6
        c(cond("RobotAt", &["cube"]), Some(6), &[]),              // 7
        c(act("MoveTo", &["cube"]), Some(6), &[]),                // 8
        c(act("Pick", &["cube"]), Some(5), &[]),                  // 9
        c(NodeKind::Fallback, Some(2), &[11, 12]),                // 10
        c(cond("RobotAt", &["delivery"]), Some(10), &[]),         // 11
        c(act("MoveTo", &["delivery"]), Some(10), &[]),           // 12
        c(act("Place", &["cube", "delivery"]), Some(2), &[]),     // 13
    ];
    let goal = BtGoal {
        kind: GoalKind::Achieve,
        atom: d.atom("ObjectAt", &["cube", "delivery"]),
        subtree: NodeId(0),
        span: Span::default(),
    };
    (Bt { task: "Fetch".into(), nodes, goals: vec![goal] }, d.model)
}

#[test]
fn test_backchainer_builds_the_hand_built_baseline() {
    let (hand, _) = hand_built_baseline();
    let case = fetch_case(Step::Baseline);
    assert_eq!(case.bt, hand);
    assert_eq!((hand.len(), hand.edge_count()), (14, 13));
}

#[test]
fn nominal_plan_of_the_baseline() {
    let (bt, model) = hand_built_baseline();
    let plan = nominal_plan(&bt, &model);
    assert_eq!(plan.steps, vec![NodeId(8), NodeId(9), NodeId(12), NodeId(13)]);
    assert_eq!(plan.end, PlanEnd::Success);
}

const BASELINE_TABLE: &str = "\
fsm Fetch: 6 states, 18 transitions, initial SELECTOR

state MoveTo(cube) (step 1)
  running -> MoveTo(cube)
  success -> Pick(cube)
  failure -> SELECTOR

state Pick(cube) (step 2)
  running -> Pick(cube)
  success -> MoveTo(delivery)
  failure -> SELECTOR

state MoveTo(delivery) (step 3)
  running -> MoveTo(delivery)
  success -> Place(cube, delivery)
  failure -> SELECTOR

state Place(cube, delivery) (step 4)
  running -> Place(cube, delivery)
  success -> SUCCESS
  failure -> SELECTOR

state SELECTOR (selector)
  running -> SELECTOR
  when ObjectAt(cube, delivery) -> SUCCESS
  when not ObjectAt(cube, delivery) and not InHand(cube) and not RobotAt(cube) -> MoveTo(cube)
  when not ObjectAt(cube, delivery) and not InHand(cube) and RobotAt(cube) -> Pick(cube)
  when not ObjectAt(cube, delivery) and InHand(cube) and not RobotAt(delivery) -> MoveTo(delivery)
  when not ObjectAt(cube, delivery) and InHand(cube) and RobotAt(delivery) -> Place(cube, delivery)

state SUCCESS (final)
";

#[test]
fn full_fault_tolerant_fsm_of_the_baseline() {
    let (bt, model) = hand_built_baseline();
    let fsm = lower_fsm(&bt, &model);
    assert_eq!(fsm_text(&fsm, &model), BASELINE_TABLE);

    // Every transition with its trigger, structurally (guards shown in code syntax).
    let described: Vec<(String, String, String)> = fsm
        .transitions
        .iter()
        .map(|t| {
            let trigger = match t.trigger {
                Trigger::Outcome(o) => o.name().to_string(),
                Trigger::Guard { guard, role } => {
                    format!("{role:?}: {}", fsm.guards.display(guard, &model, GuardSyntax::Code))
                }
            };
            (fsm.state(t.source).name.clone(), trigger, fsm.state(t.target).name.clone())
        })
        .collect();
    let s = |a: &str, b: &str, c: &str| (a.to_string(), b.to_string(), c.to_string());
    assert_eq!(
        described,
        vec![
            s("MoveTo(cube)", "running", "MoveTo(cube)"),
            s("MoveTo(cube)", "success", "Pick(cube)"),
            s("MoveTo(cube)", "failure", "SELECTOR"),
            s("Pick(cube)", "running", "Pick(cube)"),
            s("Pick(cube)", "success", "MoveTo(delivery)"),
            s("Pick(cube)", "failure", "SELECTOR"),
            s("MoveTo(delivery)", "running", "MoveTo(delivery)"),
            s("MoveTo(delivery)", "success", "Place(cube, delivery)"),
            s("MoveTo(delivery)", "failure", "SELECTOR"),
            s("Place(cube, delivery)", "running", "Place(cube, delivery)"),
            s("Place(cube, delivery)", "success", "SUCCESS"),
            s("Place(cube, delivery)", "failure", "SELECTOR"),
            s("SELECTOR", "running", "SELECTOR"),
            s("SELECTOR", "Done: ObjectAt(cube, delivery)", "SUCCESS"),
            s(
                "SELECTOR",
                "Select: !ObjectAt(cube, delivery) && !InHand(cube) && !RobotAt(cube)",
                "MoveTo(cube)"
            ),
            s(
                "SELECTOR",
                "Select: !ObjectAt(cube, delivery) && !InHand(cube) && RobotAt(cube)",
                "Pick(cube)"
            ),
            s(
                "SELECTOR",
                "Select: !ObjectAt(cube, delivery) && InHand(cube) && !RobotAt(delivery)",
                "MoveTo(delivery)"
            ),
            s(
                "SELECTOR",
                "Select: !ObjectAt(cube, delivery) && InHand(cube) && RobotAt(delivery)",
                "Place(cube, delivery)"
            ),
        ]
    );

    // The metrics graph: 6 nodes, 18 edges (one per distinct pair), each with one label here.
    let graph = fsm.graph();
    assert_eq!((graph.node_count(), graph.edge_count()), (6, 18));
    let mut labels: Vec<String> = graph.edge_indices().map(|e| graph[e].joined()).collect();
    labels.sort();
    let mut expected: Vec<String> =
        [["running"; 5].as_slice(), &["success"; 4], &["failure"; 4], &["done"], &["select"; 4]]
            .concat()
            .into_iter()
            .map(String::from)
            .collect();
    expected.sort();
    assert_eq!(labels, expected);

    // Every state and transition points back at the BT node it came from.
    for state in &fsm.states {
        match (&state.kind, &bt.node(state.bt_node).kind) {
            (StateKind::Step { action, .. }, NodeKind::Action(node_action)) => {
                assert_eq!(action, node_action)
            }
            (StateKind::Selector | StateKind::Success, _) => assert_eq!(state.bt_node, Bt::ROOT),
            other => panic!("unexpected state/node pair {other:?}"),
        }
    }
    for t in &fsm.transitions {
        let expected_node = match t.trigger {
            Trigger::Outcome(_) => fsm.state(t.source).bt_node,
            Trigger::Guard { role: GuardRole::Done, .. } => Bt::ROOT,
            Trigger::Guard { .. } => fsm.state(t.target).bt_node,
        };
        assert_eq!(t.bt_node, expected_node);
    }
}

#[test]
fn sequential_fsm_of_the_baseline() {
    let (bt, model) = hand_built_baseline();
    let seq = lower_seq_fsm(&bt, &model);
    let names: Vec<&str> = seq.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["MoveTo(cube)", "Pick(cube)", "MoveTo(delivery)", "Place(cube, delivery)", "SUCCESS"]);
    let edges: Vec<(&str, &str)> = seq
        .transitions
        .iter()
        .map(|t| (seq.state(t.source).name.as_str(), seq.state(t.target).name.as_str()))
        .collect();
    assert_eq!(
        edges,
        [
            ("MoveTo(cube)", "Pick(cube)"),
            ("Pick(cube)", "MoveTo(delivery)"),
            ("MoveTo(delivery)", "Place(cube, delivery)"),
            ("Place(cube, delivery)", "SUCCESS")
        ]
    );
    assert!(seq.transitions.iter().all(|t| t.trigger == Trigger::Outcome(Outcome::Success)));
    assert_eq!(seq.state(seq.initial).name, "MoveTo(cube)");
    assert_eq!(seq.maybe_next_on_outcome(seq.initial, Outcome::Failure), None);
}

#[test]
fn hfsm_of_the_baseline_wires_like_the_bt() {
    let (bt, model) = hand_built_baseline();
    let hfsm = lower_hfsm(&bt, &model);
    let flat = hfsm.flat();
    assert_eq!((flat.graph.node_count(), flat.graph.edge_count()), (17, 44));
    assert_eq!(hfsm.flat_counts(), (17, 44));
    // Sequence#2: InHand fallback's Success → next child, Failure/Running → exit.
    let sequence = hfsm.container(policyc_ir::hfsm::ContainerId(2));
    use policyc_ir::hfsm::WireTarget::{Child, Exit};
    assert_eq!(sequence.maybe_wire(0, Outcome::Success), Some(Child(1)));
    assert_eq!(sequence.maybe_wire(0, Outcome::Failure), Some(Exit(Outcome::Failure)));
    assert_eq!(sequence.maybe_wire(2, Outcome::Success), Some(Exit(Outcome::Success)));
    // Conditions have no Running wire.
    let fallback = hfsm.container(policyc_ir::hfsm::ContainerId(0));
    assert_eq!(fallback.maybe_wire(0, Outcome::Running), None);
    assert_eq!(fallback.maybe_wire(0, Outcome::Failure), Some(Child(1)));
    // Executing it: in every valuation of the 4 conditions, the runtime's HFSM executor ticking
    // this structure starts what the BT executor starts (and the FSM executor too).
    let fsm = lower_fsm(&bt, &model);
    let report =
        policyc_runtime::verify_executors(&bt, &model, &fsm, &hfsm, Default::default()).expect("binds");
    assert_eq!(report.counterexample, None);
    assert_eq!((report.valuations, report.exhaustive), (16, true));
}

#[test]
fn chattering_order_makes_the_plan_repeat() {
    // Place with `pre RobotAt(at), InHand(o)`: the paper's chattering BT.
    let mut d = common::moma(common::MomaOptions::default());
    d.model.skills.iter_mut().filter(|s| s.name == "Place").for_each(|s| s.pre.reverse());
    d.entity("cube", "Object");
    d.entity("delivery", "Location");
    let goal = d.atom("ObjectAt", &["cube", "delivery"]);
    let bt = common::backchain(&d.model, "Chatter", &[(GoalKind::Achieve, goal)]);
    let plan = nominal_plan(&bt, &d.model);
    assert_eq!(plan.end, PlanEnd::Repeats);
    let names: Vec<String> = plan
        .steps
        .iter()
        .map(|n| match &bt.node(*n).kind {
            NodeKind::Action(a) => d.model.action_name(a),
            _ => String::new(),
        })
        .collect();
    assert_eq!(names, ["MoveTo(delivery)", "MoveTo(cube)"]);
}

/// xorshift64*, seeded.
struct Rng(u64);
impl Rng {
    fn below(&mut self, n: u64) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) % n.max(1)
    }
}

/// A random BT over the atoms of `template` (any shape: Sequences/Fallbacks of any arity).
fn random_bt(rng: &mut Rng, template: &Bt) -> Bt {
    let atoms = AtomTable::of_bt(template);
    let actions: Vec<_> = template
        .nodes
        .iter()
        .filter_map(|n| match &n.kind {
            NodeKind::Action(a) => Some(a.clone()),
            _ => None,
        })
        .collect();
    let mut nodes: Vec<BtNode> = Vec::new();
    fn build(
        rng: &mut Rng,
        nodes: &mut Vec<BtNode>,
        parent: Option<NodeId>,
        depth: u32,
        atoms: &AtomTable,
        actions: &[policyc_ir::model::GroundAction],
    ) {
        let id = NodeId(nodes.len() as u32);
        let roll = rng.below(10);
        let kind = if depth < 4 && roll < 5 {
            if roll < 2 {
                NodeKind::Sequence
            } else {
                NodeKind::Fallback
            }
        } else if roll < 8 {
            NodeKind::Condition(atoms.atoms[rng.below(atoms.len() as u64) as usize].clone())
        } else {
            NodeKind::Action(actions[rng.below(actions.len() as u64) as usize].clone())
        };
        let is_control = matches!(kind, NodeKind::Sequence | NodeKind::Fallback);
        nodes.push(BtNode { kind, children: Vec::new(), parent, span: Span::default() });
        if let Some(p) = parent {
            nodes[p.index()].children.push(id);
        }
        if is_control {
            for _ in 0..(1 + rng.below(4)) {
                build(rng, nodes, Some(id), depth + 1, atoms, actions);
            }
        }
    }
    build(rng, &mut nodes, None, 0, &atoms, &actions);
    Bt { task: "Random".into(), nodes, goals: Vec::new() }
}

/// A tick's result as the runtime's [`Decision`].
fn decision(tick: TickResult) -> Decision {
    match (tick.outcome, tick.action) {
        (Outcome::Running, Some(node)) => Decision::Action(node),
        (Outcome::Success, _) => Decision::Success,
        _ => Decision::Failure,
    }
}

#[test]
fn incremental_ticker_agrees_with_the_definition() {
    let case = five_cubes_case(2, true);
    let template = case.bt;
    let mut rng = Rng(0xC0FFEE);
    let mut checks = 0;
    for _ in 0..200 {
        let bt = random_bt(&mut rng, &template);
        let atoms = AtomTable::of_bt(&bt);
        if atoms.is_empty() {
            continue;
        }
        // The definition: one tick of the runtime's BT executor (atoms in the same order).
        let mut definition = policyc_runtime::BtDecider::new(&bt, &case.model).expect("binds");
        assert_eq!(definition.conditions(), atoms.len());
        let mut ticker = IncrementalTicker::new(&bt, &atoms);
        let mut values: Vec<bool> = (0..atoms.len()).map(|_| rng.below(2) == 1).collect();
        for _ in 0..30 {
            let tick = ticker.tick(&values);
            assert_eq!(tick.outcome == Outcome::Running, tick.action.is_some(), "{tick:?}");
            assert_eq!(decision(tick), definition.decide(&values));
            checks += 1;
            for _ in 0..rng.below(3) + 1 {
                let i = rng.below(atoms.len() as u64) as usize;
                values[i] = !values[i];
                ticker.atom_changed(i);
            }
        }
    }
    assert!(checks > 3000, "{checks}");
}

#[test]
fn many_goals_lower_linearly_in_size() {
    let case = common::many_goals_case(200, false);
    let fsm = lower_fsm(&case.bt, &case.model);
    assert_eq!(fsm.plan.steps.len(), 800);
    assert_eq!(fsm.plan.end, PlanEnd::Success);
    let graph = fsm.graph();
    assert_eq!((graph.node_count(), graph.edge_count()), (802, 3 * 800 + 800 + 2));
    // The guard arena stays linear: a small constant per BT node.
    assert!(
        fsm.guards.len() < 20 * case.bt.len(),
        "{} formulas for {} nodes",
        fsm.guards.len(),
        case.bt.len()
    );
}

#[test]
#[ignore = "timing probe; run with --release -- --ignored --nocapture"]
fn lowering_timing_probe() {
    use policyc_ir::analysis::metrics::{task_metrics_of, CompiledTargets};
    for goals in [1_000usize, 10_000, 1_000, 10_000] {
        let case = common::many_goals_case(goals, false);
        let t = std::time::Instant::now();
        let plan = nominal_plan(&case.bt, &case.model);
        let t_plan = t.elapsed();
        let t = std::time::Instant::now();
        let _ = policyc_ir::lower::reach::ReachFormulas::of_bt(&case.bt, &case.model);
        let t_reach = t.elapsed();
        let t = std::time::Instant::now();
        let fsm = lower_fsm(&case.bt, &case.model);
        let t_fsm = t.elapsed();
        let t = std::time::Instant::now();
        let _ = lower_seq_fsm(&case.bt, &case.model);
        let _ = lower_hfsm(&case.bt, &case.model);
        let t_other = t.elapsed();
        let targets = CompiledTargets::new(&case.bt, &case.model);
        let t = std::time::Instant::now();
        let _ = task_metrics_of(&case.bt, &targets);
        let t_metrics = t.elapsed();
        eprintln!("{goals}: plan {t_plan:?} ({} steps) reach {t_reach:?} fsm {t_fsm:?} ({} guards) seq+hfsm {t_other:?} metrics {t_metrics:?}", plan.steps.len(), fsm.guards.len());
    }
}

#[test]
#[ignore = "timing probe; run with --release -- --ignored --nocapture"]
fn scaling_probe() {
    for goals in [1_000usize, 2_000, 4_000, 8_000, 16_000] {
        let case = common::many_goals_case(goals, false);
        let t = std::time::Instant::now();
        let _ = lower_hfsm(&case.bt, &case.model);
        let hfsm = t.elapsed();
        let t = std::time::Instant::now();
        let _ = policyc_ir::lower::reach::ReachFormulas::of_bt(&case.bt, &case.model);
        let reach = t.elapsed();
        let t = std::time::Instant::now();
        let _ = nominal_plan(&case.bt, &case.model);
        let plan = t.elapsed();
        eprintln!(
            "{goals}: hfsm {:?}/goal reach {:?}/goal plan {:?}/goal",
            hfsm / goals as u32,
            reach / goals as u32,
            plan / goals as u32
        );
    }
}

#[test]
#[ignore = "timing probe; run with --release -- --ignored --nocapture"]
fn metrics_scaling_probe() {
    use policyc_ir::analysis::ged::{ged, GedOptions, Graph};
    for goals in [1_000usize, 4_000, 16_000] {
        let case = common::many_goals_case(goals, false);
        let fsm = lower_fsm(&case.bt, &case.model);
        let seq = lower_seq_fsm(&case.bt, &case.model);
        let t = std::time::Instant::now();
        let g1 = Graph::of_fsm(&seq, &case.model);
        let g2 = Graph::of_fsm(&fsm, &case.model);
        let build = t.elapsed();
        let t = std::time::Instant::now();
        let r = ged(&g1, &g2, GedOptions::unlabeled());
        let solve = t.elapsed();
        eprintln!(
            "{goals}: graphs {:?}/goal ged {:?}/goal {:?}",
            build / goals as u32,
            solve / goals as u32,
            r.bounds
        );
    }
}

/// The benchmark's body phase by phase, at each size of `POLICYC_PROBE_GOALS` (comma-separated,
/// default 1000), the sizes' runs interleaved, `POLICYC_PROBE_RUNS` times (default 3): for
/// comparing sizes under valgrind or `perf`, or on a busy machine (the fastest run per phase).
#[test]
#[ignore]
fn single_size_probe() {
    use policyc_ir::analysis::ged::{fsm_ged, GedOptions};
    use policyc_ir::analysis::metrics::{fsm_metrics, hfsm_metrics};
    use policyc_ir::lower::lower_fsm_with_plan;
    let var = |name: &str| std::env::var(name).ok();
    let sizes: Vec<usize> = var("POLICYC_PROBE_GOALS")
        .map(|s| s.split(',').filter_map(|g| g.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![1000]);
    let runs = var("POLICYC_PROBE_RUNS").and_then(|s| s.parse().ok()).unwrap_or(3);
    let cases: Vec<_> = sizes.iter().map(|&goals| common::many_goals_case(goals, false)).collect();
    // The fastest of the runs, per size and phase: robust against other work on the machine.
    let mut best: Vec<Vec<(&'static str, std::time::Duration)>> = vec![Vec::new(); sizes.len()];
    for _ in 0..runs {
        for ((&goals, case), best) in sizes.iter().zip(&cases).zip(&mut best) {
            let mut times = Vec::new();
            let mut t = std::time::Instant::now();
            let mut lap = |name: &'static str| {
                times.push((name, t.elapsed()));
                t = std::time::Instant::now();
            };
            let plan = nominal_plan(&case.bt, &case.model);
            lap("plan");
            let fsm = lower_fsm_with_plan(&case.bt, &case.model, plan);
            lap("fsm");
            let seq = lower_seq_fsm(&case.bt, &case.model);
            lap("seq (with plan)");
            let hfsm = lower_hfsm(&case.bt, &case.model);
            lap("hfsm");
            let counts = (fsm_metrics(&fsm), fsm_metrics(&seq), hfsm_metrics(&hfsm));
            lap("counts");
            let effort = fsm_ged(&seq, &fsm, &case.model, GedOptions::unlabeled());
            lap("effort");
            drop((fsm, seq, hfsm));
            lap("drop");
            assert_eq!((effort.bounds.ged, counts.0.edges), (12 * goals as u64 + 3, 16 * goals as u64 + 2));
            if best.is_empty() {
                *best = times;
            } else {
                for (slot, (_, time)) in best.iter_mut().zip(times) {
                    slot.1 = slot.1.min(time);
                }
            }
        }
    }
    for (&goals, best) in sizes.iter().zip(&best) {
        let total: std::time::Duration = best.iter().map(|(_, d)| *d).sum();
        let per_goal = |d: std::time::Duration| d.as_nanos() as f64 / goals as f64;
        let phases: Vec<String> =
            best.iter().map(|(name, d)| format!("{name} {:.0}", per_goal(*d))).collect();
        eprintln!(
            "{goals} goals, fastest run per phase, ns/goal: total {:.0}: {}",
            per_goal(total),
            phases.join(", ")
        );
    }
}

/// The effort's GED on FSMs directly equals the GED of their string graphs (the same bounds,
/// mapping and search, labeled and unlabeled) and the metrics count the metrics graph's edges,
/// also with transitions not grouped by source.
#[test]
fn fsm_ged_and_counts_equal_those_of_the_fsm_graphs() {
    use policyc_ir::analysis::ged::{fsm_ged, ged, GedOptions, Graph};
    let mut cases: Vec<common::Case> =
        [Step::Baseline, Step::Tuck, Step::SafeMove, Step::Dock, Step::Recharge, Step::RechargeDock]
            .into_iter()
            .map(fetch_case)
            .collect();
    cases.push(five_cubes_case(3, true));
    cases.push(five_cubes_case(5, false));
    cases.push(common::many_goals_case(40, true));
    for case in &cases {
        let fsm = lower_fsm(&case.bt, &case.model);
        let seq = lower_seq_fsm(&case.bt, &case.model);
        let mut shuffled = fsm.clone();
        shuffled.transitions.reverse();
        // One compilation shares name classes between its lowerings: the same targets.
        let targets = policyc_ir::analysis::metrics::CompiledTargets::new(&case.bt, &case.model);
        assert_eq!(format!("{:?}", targets.fsm), format!("{fsm:?}"), "{}", case.name);
        assert_eq!(format!("{:?}", targets.seq_fsm), format!("{seq:?}"), "{}", case.name);
        let hfsm = lower_hfsm(&case.bt, &case.model);
        assert_eq!(format!("{:?}", targets.hfsm), format!("{hfsm:?}"), "{}", case.name);
        let metrics = policyc_ir::analysis::metrics::task_metrics_of(&case.bt, &targets);
        let effort = ged(
            &Graph::of_fsm(&seq, &case.model),
            &Graph::of_fsm(&fsm, &case.model),
            GedOptions::unlabeled(),
        );
        assert_eq!((metrics.effort, metrics.effort_exact), (effort.bounds.ged, effort.bounds.exact));
        for machine in [&fsm, &seq, &shuffled] {
            let metrics = policyc_ir::analysis::metrics::fsm_metrics(machine);
            assert_eq!(metrics.edges, machine.graph().edge_count() as u64, "{}", case.name);
        }
        for (a, b) in [(&seq, &fsm), (&fsm, &seq), (&fsm, &fsm), (&seq, &shuffled), (&shuffled, &fsm)] {
            for options in
                [GedOptions::unlabeled(), GedOptions::labeled(), GedOptions { labeled: true, budget: 3 }]
            {
                let expected = ged(&Graph::of_fsm(a, &case.model), &Graph::of_fsm(b, &case.model), options);
                assert_eq!(fsm_ged(a, b, &case.model, options), expected, "{} {options:?}", case.name);
            }
        }
    }
}

/// Every outcome edge of the flattened HFSM goes where the parent's wiring sends that outcome:
/// the next sibling it enters, else the parent (the root's to its outcome vertex).
#[test]
fn flat_hfsm_edges_follow_the_wiring() {
    use policyc_ir::hfsm::{FlatEdgeKind, FlatVertex, Hfsm, WireTarget};
    let cases = [fetch_case(Step::RechargeDock), five_cubes_case(4, true), common::many_goals_case(30, true)];
    for case in &cases {
        let hfsm: Hfsm = lower_hfsm(&case.bt, &case.model);
        let flat = hfsm.flat();
        let graph = &flat.graph;
        assert_eq!(hfsm.flat_counts(), (graph.node_count(), graph.edge_count()), "{}", case.name);
        let mut outcome_edges = 0;
        for edge in graph.edge_indices() {
            let FlatEdgeKind::Outcome(outcome) = graph[edge].kind else { continue };
            let Some((source, target)) = graph.edge_endpoints(edge) else { continue };
            let FlatVertex::Container(id) = graph[source] else { panic!("edge from an outcome vertex") };
            let expected = match hfsm.container(id).parent {
                None => FlatVertex::RootOutcome(outcome),
                Some(parent) => {
                    let siblings = &hfsm.container(parent).children;
                    let position = siblings.iter().position(|&c| c == id).expect("a child of its parent");
                    match hfsm.container(parent).maybe_wire(position, outcome) {
                        Some(WireTarget::Child(next)) => FlatVertex::Container(siblings[next as usize]),
                        _ => FlatVertex::Container(parent),
                    }
                }
            };
            assert_eq!(graph[target], expected, "{}: {:?} {outcome:?}", case.name, id);
            outcome_edges += 1;
        }
        assert!(outcome_edges > hfsm.containers.len(), "{}", case.name);
    }
}

/// HFSM container names (built on demand) are unique: a control's is its kind and id, a leaf's
/// its atom or action, numbered with its id exactly when an earlier leaf has the same name.
#[test]
fn hfsm_container_names_are_unique_and_number_repeated_leaves() {
    use policyc_ir::hfsm::ContainerKind;
    let cases = [fetch_case(Step::RechargeDock), five_cubes_case(4, true), common::many_goals_case(30, true)];
    let mut repeated = 0;
    for case in &cases {
        let hfsm = lower_hfsm(&case.bt, &case.model);
        let names = hfsm.container_names(&case.model);
        assert_eq!(names.len(), hfsm.containers.len(), "{}", case.name);
        let mut seen_leaves = std::collections::HashSet::new();
        for (index, (container, name)) in hfsm.containers.iter().zip(&names).enumerate() {
            let base = match &container.kind {
                ContainerKind::Sequence => "Sequence".to_string(),
                ContainerKind::Fallback => "Fallback".to_string(),
                ContainerKind::Condition(atom) => case.model.atom_name(atom),
                ContainerKind::Action(action) => case.model.action_name(action),
            };
            let numbered = !container.kind.is_leaf() || !seen_leaves.insert(base.clone());
            repeated += usize::from(numbered && container.kind.is_leaf());
            let expected = if numbered { format!("{base}#{index}") } else { base };
            assert_eq!(name, &expected, "{}", case.name);
        }
        let unique: std::collections::HashSet<&String> = names.iter().collect();
        assert_eq!(unique.len(), names.len(), "{}", case.name);
    }
    assert!(repeated > 0, "some leaf name repeats");
}
