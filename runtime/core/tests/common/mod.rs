//! Shared fixtures of the runtime tests: the paper's baseline task built by hand (model and the
//! 14-node BT of SPEC §3.1), and helpers that compile the examples once the front end can.

#![allow(dead_code)]

use policyc_ir::bt::{Bt, BtGoal, BtNode, NodeId, NodeKind};
use policyc_ir::model::{
    AtomPattern, ConditionDef, ConditionId, EntityDef, EntityId, Goal, GoalKind, GroundAction, GroundAtom,
    Model, ParamDef, PatternArg, SkillDef, SkillId, Task, TypeDef, TypeId,
};
use policyc_syntax::Span;

pub const LOCATION: TypeId = TypeId(0);
pub const OBJECT: TypeId = TypeId(1);
pub const ROBOT_AT: ConditionId = ConditionId(0);
pub const IN_HAND: ConditionId = ConditionId(1);
pub const OBJECT_AT: ConditionId = ConditionId(2);
pub const BATTERY_OK: ConditionId = ConditionId(3);
pub const MOVE_TO: SkillId = SkillId(0);
pub const PICK: SkillId = SkillId(1);
pub const PLACE: SkillId = SkillId(2);
pub const RECHARGE: SkillId = SkillId(3);
pub const CUBE: EntityId = EntityId(0);
pub const DELIVERY: EntityId = EntityId(1);

fn param(name: &str, ty: TypeId) -> ParamDef {
    ParamDef { name: name.to_string(), ty, span: Span::default() }
}

fn pattern(condition: ConditionId, args: &[PatternArg]) -> AtomPattern {
    AtomPattern { condition, args: args.to_vec(), span: Span::default() }
}

fn skill(
    name: &str,
    params: Vec<ParamDef>,
    pre: Vec<AtomPattern>,
    post: Vec<AtomPattern>,
    del: Vec<AtomPattern>,
) -> SkillDef {
    SkillDef {
        name: name.to_string(),
        params,
        pre,
        post,
        del,
        cost: 1.0,
        decorators: Default::default(),
        span: Span::default(),
        decl_span: Span::default(),
    }
}

pub fn atom(condition: ConditionId, args: &[EntityId]) -> GroundAtom {
    GroundAtom { condition, args: args.to_vec() }
}

pub fn action(skill: SkillId, args: &[EntityId]) -> GroundAction {
    GroundAction { skill, args: args.to_vec() }
}

/// The stdlib's baseline domain (abridged as in SPEC §1) with `cube` and `delivery`, and the
/// task `Fetch { goal ObjectAt(cube, delivery) }`.
pub fn baseline_model() -> Model {
    use PatternArg::{Param, Wildcard};
    let condition = |name: &str, params: Vec<ParamDef>, exclusive: bool| ConditionDef {
        name: name.to_string(),
        params,
        exclusive,
        span: Span::default(),
    };
    Model {
        types: vec![
            TypeDef { name: "Location".into(), supertype: None, span: Span::default() },
            TypeDef { name: "Object".into(), supertype: Some(LOCATION), span: Span::default() },
        ],
        entities: vec![
            EntityDef { name: "cube".into(), ty: OBJECT, span: Span::default() },
            EntityDef { name: "delivery".into(), ty: LOCATION, span: Span::default() },
        ],
        conditions: vec![
            condition("RobotAt", vec![param("target", LOCATION)], true),
            condition("InHand", vec![param("o", OBJECT)], false),
            condition("ObjectAt", vec![param("o", OBJECT), param("at", LOCATION)], false),
            condition("BatteryOk", vec![], false),
        ],
        skills: vec![
            skill(
                "MoveTo",
                vec![param("target", LOCATION)],
                vec![],
                vec![pattern(ROBOT_AT, &[Param(0)])],
                vec![],
            ),
            skill(
                "Pick",
                vec![param("o", OBJECT)],
                vec![pattern(ROBOT_AT, &[Param(0)])],
                vec![pattern(IN_HAND, &[Param(0)])],
                vec![pattern(OBJECT_AT, &[Param(0), Wildcard])],
            ),
            skill(
                "Place",
                vec![param("o", OBJECT), param("at", LOCATION)],
                vec![pattern(IN_HAND, &[Param(0)]), pattern(ROBOT_AT, &[Param(1)])],
                vec![pattern(OBJECT_AT, &[Param(0), Param(1)])],
                vec![pattern(IN_HAND, &[Param(0)])],
            ),
            skill(
                "Recharge",
                vec![],
                vec![],
                vec![pattern(BATTERY_OK, &[])],
                vec![pattern(ROBOT_AT, &[Wildcard])],
            ),
        ],
        tasks: vec![Task {
            name: "Fetch".into(),
            goals: vec![Goal {
                kind: GoalKind::Achieve,
                atom: atom(OBJECT_AT, &[CUBE, DELIVERY]),
                span: Span::default(),
                atom_span: Span::default(),
            }],
            span: Span::default(),
        }],
    }
}

/// Builds a BT in pre-order from a nested description.
pub enum Shape {
    Seq(Vec<Shape>),
    Fb(Vec<Shape>),
    Cond(GroundAtom),
    Act(GroundAction),
}

fn push(nodes: &mut Vec<BtNode>, shape: &Shape, parent: Option<NodeId>) -> NodeId {
    let id = NodeId(nodes.len() as u32);
    let (kind, children) = match shape {
        Shape::Seq(children) => (NodeKind::Sequence, Some(children)),
        Shape::Fb(children) => (NodeKind::Fallback, Some(children)),
        Shape::Cond(atom) => (NodeKind::Condition(atom.clone()), None),
        Shape::Act(action) => (NodeKind::Action(action.clone()), None),
    };
    nodes.push(BtNode { kind, children: Vec::new(), parent, span: Span::default() });
    for child in children.into_iter().flatten() {
        let child_id = push(nodes, child, Some(id));
        nodes[id.index()].children.push(child_id);
    }
    id
}

pub fn bt_from(task: &str, shape: &Shape, goals: Vec<(GoalKind, GroundAtom)>) -> Bt {
    let mut nodes = Vec::new();
    push(&mut nodes, shape, None);
    // With several goals the root is a Sequence of their subtrees, in order.
    let several = goals.len() > 1;
    let goals = goals
        .into_iter()
        .enumerate()
        .map(|(i, (kind, atom))| {
            let subtree = if several { nodes[0].children[i] } else { Bt::ROOT };
            BtGoal { kind, atom, subtree, span: Span::default() }
        })
        .collect();
    Bt { task: task.to_string(), nodes, goals }
}

/// `expand(ObjectAt(cube, delivery))` of SPEC §3.1: 14 nodes.
pub fn baseline_shape() -> Shape {
    use Shape::*;
    Fb(vec![
        Cond(atom(OBJECT_AT, &[CUBE, DELIVERY])),
        Seq(vec![
            Fb(vec![
                Cond(atom(IN_HAND, &[CUBE])),
                Seq(vec![
                    Fb(vec![Cond(atom(ROBOT_AT, &[CUBE])), Act(action(MOVE_TO, &[CUBE]))]),
                    Act(action(PICK, &[CUBE])),
                ]),
            ]),
            Fb(vec![Cond(atom(ROBOT_AT, &[DELIVERY])), Act(action(MOVE_TO, &[DELIVERY]))]),
            Act(action(PLACE, &[CUBE, DELIVERY])),
        ]),
    ])
}

pub fn baseline_bt() -> Bt {
    bt_from("Fetch", &baseline_shape(), vec![(GoalKind::Achieve, atom(OBJECT_AT, &[CUBE, DELIVERY]))])
}

/// The baseline with `always BatteryOk` first: Sequence(Fallback(BatteryOk, Recharge), baseline).
pub fn recharge_model_and_bt() -> (Model, Bt) {
    use Shape::*;
    let mut model = baseline_model();
    model.tasks[0].goals.insert(
        0,
        Goal {
            kind: GoalKind::Always,
            atom: atom(BATTERY_OK, &[]),
            span: Span::default(),
            atom_span: Span::default(),
        },
    );
    let shape =
        Seq(vec![Fb(vec![Cond(atom(BATTERY_OK, &[])), Act(action(RECHARGE, &[]))]), baseline_shape()]);
    let bt = bt_from(
        "Fetch",
        &shape,
        vec![
            (GoalKind::Always, atom(BATTERY_OK, &[])),
            (GoalKind::Achieve, atom(OBJECT_AT, &[CUBE, DELIVERY])),
        ],
    );
    (model, bt)
}

/// `n` cubes delivered in order: a 1 + 14n node BT (the 1k-goal benchmark task).
pub fn many_goals(n: usize) -> (Model, Bt) {
    use Shape::*;
    let mut model = baseline_model();
    model.entities.clear();
    model.entities.push(EntityDef { name: "delivery".into(), ty: LOCATION, span: Span::default() });
    let delivery = EntityId(0);
    let mut goals = Vec::new();
    let mut subtrees = Vec::new();
    for i in 0..n {
        let cube = EntityId(model.entities.len() as u32);
        model.entities.push(EntityDef { name: format!("cube{i}"), ty: OBJECT, span: Span::default() });
        let goal = atom(OBJECT_AT, &[cube, delivery]);
        goals.push((GoalKind::Achieve, goal.clone()));
        subtrees.push(Fb(vec![
            Cond(goal),
            Seq(vec![
                Fb(vec![
                    Cond(atom(IN_HAND, &[cube])),
                    Seq(vec![
                        Fb(vec![Cond(atom(ROBOT_AT, &[cube])), Act(action(MOVE_TO, &[cube]))]),
                        Act(action(PICK, &[cube])),
                    ]),
                ]),
                Fb(vec![Cond(atom(ROBOT_AT, &[delivery])), Act(action(MOVE_TO, &[delivery]))]),
                Act(action(PLACE, &[cube, delivery])),
            ]),
        ]));
    }
    model.tasks[0].goals = goals
        .iter()
        .map(|(kind, atom)| Goal {
            kind: *kind,
            atom: atom.clone(),
            span: Span::default(),
            atom_span: Span::default(),
        })
        .collect();
    let bt = bt_from("Fetch", &Seq(subtrees), goals);
    (model, bt)
}

// ---------------------------------------------------------------------------------------------
// Every target of one task, and runs of them on a monitored symbolic world.

use policyc_ir::fsm::{Fsm, StateKind};
use policyc_ir::hfsm::Hfsm;
use policyc_ir::lower::{lower_fsm, lower_hfsm, lower_seq_fsm};
use policyc_runtime::skill::{ConditionFn, Skill, Status, World};
use policyc_runtime::{run, MemoryTrace, Policy, RunConfig, RunSummary, Scenario, SymbolicWorld};

pub const TARGETS: [&str; 4] = ["bt", "fsm", "seq-fsm", "hfsm"];

/// One task compiled to every target.
pub struct Compiled {
    pub name: String,
    pub model: Model,
    pub bt: Bt,
    pub fsm: Fsm,
    pub seq_fsm: Fsm,
    pub hfsm: Hfsm,
}

impl Compiled {
    pub fn new(name: &str, model: Model, bt: Bt) -> Compiled {
        let fsm = lower_fsm(&bt, &model);
        let seq_fsm = lower_seq_fsm(&bt, &model);
        let hfsm = lower_hfsm(&bt, &model);
        Compiled { name: name.to_string(), model, bt, fsm, seq_fsm, hfsm }
    }

    pub fn policy(&self, target: &str) -> Policy<'_> {
        match target {
            "bt" => Policy::Bt(&self.bt),
            "fsm" => Policy::Fsm(&self.fsm),
            "seq-fsm" => Policy::Fsm(&self.seq_fsm),
            "hfsm" => Policy::Hfsm(&self.hfsm),
            other => panic!("unknown target {other}"),
        }
    }

    /// Whether the task has an `always BatteryOk` goal (the recharge experiments).
    pub fn has_battery_goal(&self) -> bool {
        self.model.tasks.iter().any(|task| {
            task.goals.iter().any(|goal| {
                goal.kind == GoalKind::Always && self.model.condition(goal.atom.condition).name == "BatteryOk"
            })
        })
    }

    /// The alternative achiever the FSM runs when `primary` (a ground action label) fails.
    pub fn alternative_of(&self, primary: &str) -> Option<String> {
        self.fsm.states.iter().find_map(|state| match &state.kind {
            StateKind::Alternative { action, primary: p } => {
                let primary_action = self.fsm.state(*p).kind.action()?;
                (self.model.action_name(primary_action) == primary).then(|| self.model.action_name(action))
            }
            _ => None,
        })
    }

    /// Run `target` on a monitored symbolic world.
    pub fn run(&self, target: &str, scenario: &str, seed: u64, config: &RunConfig) -> Outcome3 {
        let scenario =
            Scenario::parse(scenario, &self.model).unwrap_or_else(|e| panic!("{}: scenario: {e}", self.name));
        let mut world = Monitor::new(SymbolicWorld::new(&self.model, &scenario, seed));
        let mut trace = MemoryTrace::default();
        let summary = run(&self.policy(target), &self.model, &mut world, config, &mut trace)
            .unwrap_or_else(|e| panic!("{}: {target}: {e}", self.name));
        Outcome3 { summary, trace, world }
    }
}

/// What one monitored run leaves behind.
pub struct Outcome3 {
    pub summary: RunSummary,
    pub trace: MemoryTrace,
    pub world: Monitor,
}

/// A world wrapper that counts skills running at the world level (started and not yet finished
/// or cancelled), to prove that no two ever run at the same instant, whatever the executor.
pub struct Monitor {
    pub inner: SymbolicWorld,
    pub active: u32,
    pub max_active: u32,
    /// A skill was polled or cancelled while not started (an executor bug).
    pub misuse: u32,
    /// Skill objects the run asked for (one per ground action of the policy).
    pub skills_created: std::cell::Cell<u32>,
}

impl Monitor {
    pub fn new(inner: SymbolicWorld) -> Monitor {
        Monitor { inner, active: 0, max_active: 0, misuse: 0, skills_created: std::cell::Cell::new(0) }
    }
}

struct MonitoredSkill {
    inner: Box<dyn Skill<SymbolicWorld>>,
    running: bool,
}

impl Skill<Monitor> for MonitoredSkill {
    fn start(&mut self, world: &mut Monitor, args: &[EntityId]) {
        if self.running {
            world.misuse += 1;
        }
        self.running = true;
        world.active += 1;
        world.max_active = world.max_active.max(world.active);
        self.inner.start(&mut world.inner, args);
    }
    fn poll(&mut self, world: &mut Monitor) -> Status {
        if !self.running {
            world.misuse += 1;
        }
        let status = self.inner.poll(&mut world.inner);
        if status != Status::Running && self.running {
            self.running = false;
            world.active -= 1;
        }
        status
    }
    fn cancel(&mut self, world: &mut Monitor) {
        if self.running {
            self.running = false;
            world.active -= 1;
        } else {
            world.misuse += 1;
        }
        self.inner.cancel(&mut world.inner);
    }
    fn failure_reason(&self) -> Option<&str> {
        self.inner.failure_reason()
    }
}

impl World for Monitor {
    fn description(&self) -> String {
        self.inner.description()
    }
    fn implemented(&self) -> policyc_runtime::Implemented {
        self.inner.implemented()
    }
    fn maybe_skill(&self, name: &str) -> Option<Box<dyn Skill<Self>>> {
        let inner = self.inner.maybe_skill(name)?;
        self.skills_created.set(self.skills_created.get() + 1);
        Some(Box::new(MonitoredSkill { inner, running: false }))
    }
    fn maybe_condition(&self, name: &str) -> Option<ConditionFn<Self>> {
        let inner = self.inner.maybe_condition(name)?;
        Some(Box::new(move |world: &Monitor, args: &[EntityId]| inner(&world.inner, args)))
    }
    fn advance(&mut self) {
        self.inner.advance()
    }
    fn time(&self) -> f64 {
        self.inner.time()
    }
    fn disturbances_pending(&self) -> bool {
        self.inner.disturbances_pending()
    }
}

/// The baseline with `skill SafeMoveTo(target: Object) { post RobotAt(target) cost 2 }` as
/// an alternative way of reaching the cube (the paper's Experiment 2, "safer Move-To").
pub fn safe_move_model_and_bt() -> (Model, Bt) {
    use Shape::*;
    let mut model = baseline_model();
    let safe = SkillId(model.skills.len() as u32);
    let mut def = skill(
        "SafeMoveTo",
        vec![param("target", OBJECT)],
        vec![],
        vec![pattern(ROBOT_AT, &[PatternArg::Param(0)])],
        vec![],
    );
    def.cost = 2.0;
    model.skills.push(def);
    let shape = Fb(vec![
        Cond(atom(OBJECT_AT, &[CUBE, DELIVERY])),
        Seq(vec![
            Fb(vec![
                Cond(atom(IN_HAND, &[CUBE])),
                Seq(vec![
                    Fb(vec![
                        Cond(atom(ROBOT_AT, &[CUBE])),
                        Act(action(MOVE_TO, &[CUBE])),
                        Act(action(safe, &[CUBE])),
                    ]),
                    Act(action(PICK, &[CUBE])),
                ]),
            ]),
            Fb(vec![Cond(atom(ROBOT_AT, &[DELIVERY])), Act(action(MOVE_TO, &[DELIVERY]))]),
            Act(action(PLACE, &[CUBE, DELIVERY])),
        ]),
    ]);
    let bt = bt_from("Fetch", &shape, vec![(GoalKind::Achieve, atom(OBJECT_AT, &[CUBE, DELIVERY]))]);
    (model, bt)
}

/// The hand-built cases, then every task of every example that compiles (none until the
/// planner lands: analysis gives no BT yet).
pub fn cases() -> Vec<Compiled> {
    let mut out = vec![Compiled::new("hand-built baseline", baseline_model(), baseline_bt())];
    let (model, bt) = recharge_model_and_bt();
    out.push(Compiled::new("hand-built recharge", model, bt));
    let (model, bt) = safe_move_model_and_bt();
    out.push(Compiled::new("hand-built safe move", model, bt));
    out.extend(examples(false));
    out
}

/// `examples/*.pol` (sorted), compiled with the default options — or, with `chattering`, only
/// the chattering examples compiled with `--allow chattering`.
pub fn examples(chattering: bool) -> Vec<Compiled> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .map(|entries| entries.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    paths.retain(|p| p.extension().is_some_and(|e| e == "pol"));
    paths.sort();
    let mut out = Vec::new();
    for path in paths {
        let file = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        if file.contains("chatter") != chattering {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(&path) else { continue };
        let options = policyc_sema::Options { allow_chattering: chattering };
        let analysis = policyc_sema::analyze(&file, &text, &policyc_sema::Stdlib, options);
        if analysis.has_errors() {
            continue;
        }
        for (task, bt) in analysis.model.tasks.iter().zip(&analysis.bts) {
            if let Some(bt) = bt {
                out.push(Compiled::new(&format!("{file}:{}", task.name), analysis.model.clone(), bt.clone()));
            }
        }
    }
    out
}

/// Every task of `examples/<file>`, compiled; panics with the diagnostics when it does not.
pub fn example(file: &str) -> Vec<Compiled> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples").join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
    let options = policyc_sema::Options { allow_chattering: file.contains("chatter") };
    let analysis = policyc_sema::analyze(file, &text, &policyc_sema::Stdlib, options);
    assert!(!analysis.has_errors(), "{file}: {:?}", analysis.diagnostics);
    let mut out = Vec::new();
    for (task, bt) in analysis.model.tasks.iter().zip(&analysis.bts) {
        let bt = bt.as_ref().unwrap_or_else(|| panic!("{file}: task {} has no BT", task.name));
        out.push(Compiled::new(&format!("{file}:{}", task.name), analysis.model.clone(), bt.clone()));
    }
    assert!(!out.is_empty(), "{file} has no task");
    out
}

/// The paper's "the robot behaves the same whatever the representation": in the nominal run
/// and with any one ground action failing once, the BT, the fault-tolerant FSM and the HFSM
/// start the same skills. The HFSM mimics the BT tick for tick. The one difference by design:
/// when a primary achiever with an alternative fails, the BT's memoryless Fallback starts the
/// alternative and, on the next tick, retries the primary first (cancelling the alternative),
/// while the FSM stays in the alternative state until it ends.
pub fn check_trace_equivalence(case: &Compiled) {
    let config = RunConfig::default();
    let nominal = case.run("bt", "", 0, &config);
    assert!(nominal.summary.is_success(), "{}: {}", case.name, nominal.summary.reason);
    let nominal_starts = nominal.trace.skill_starts();
    for target in ["fsm", "hfsm"] {
        let run = case.run(target, "", 0, &config);
        assert_eq!(run.trace.skill_starts(), nominal_starts, "{}: nominal {target}", case.name);
    }
    let mut failing_actions = nominal_starts.clone();
    failing_actions.sort();
    failing_actions.dedup();
    for failing in &failing_actions {
        let scenario = format!("[[event]]\nfail = \"{failing}\"\n");
        let bt = case.run("bt", &scenario, 0, &config);
        let fsm = case.run("fsm", &scenario, 0, &config);
        let hfsm = case.run("hfsm", &scenario, 0, &config);
        assert_eq!(
            hfsm.trace.skill_events(),
            bt.trace.skill_events(),
            "{}: hfsm, {failing} failing",
            case.name
        );
        let bt_starts = bt.trace.skill_starts();
        let fsm_starts = fsm.trace.skill_starts();
        match case.alternative_of(failing) {
            None => assert_eq!(fsm_starts, bt_starts, "{}: fsm, {failing} failing", case.name),
            Some(alternative) => {
                let failed_at = bt_starts.iter().position(|a| a == failing).expect("the primary ran");
                assert_eq!(bt_starts.get(failed_at + 1), Some(&alternative), "{}", case.name);
                assert_eq!(
                    bt_starts.get(failed_at + 2),
                    Some(failing),
                    "{}: the BT retries the primary",
                    case.name
                );
                let mut expected = bt_starts.clone();
                expected.remove(failed_at + 2);
                assert_eq!(fsm_starts, expected, "{}: the FSM stays in {alternative}", case.name);
            }
        }
    }
}
