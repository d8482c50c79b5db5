//! What every executor shares: the skills and conditions of one policy bound to a world's
//! implementations, the single running-skill slot, and the bookkeeping of a run (counts,
//! preemptions, recoveries, the chattering detector).
//!
//! Executors only say "tick this ground action on behalf of node N"; the engine starts, polls
//! and cancels the one [`Skill`] object bound to that ground action. Because there is one slot,
//! a running skill is always cancelled before another one starts, whatever the target: at most
//! one skill runs at any instant by construction.
//!
//! A cancel is a request ([`Skill::cancel`], then [`Skill::poll_cancel`]): a skill that does not
//! stop within the tick keeps the slot, *cancelling*, and the engine polls its cancel at the
//! start of every tick until it has stopped. Meanwhile the executors tick as usual, but an
//! action they choose waits — [`Engine::tick_action`] reports it Running without starting it —
//! and starts on the first tick its executor still chooses it once the slot is free.

use std::borrow::Cow;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;

use policyc_ir::model::{
    format_duration_ms, ConditionId, Decorators, EntityId, GroundAction, GroundAtom, Model, ParamDef,
    SkillId, TypeId,
};
use policyc_syntax::{Code, Diagnostic, Span};

use crate::chatter::{Chatter, ChatterDetector, ChatterLimit};
use crate::realtime::TickRate;
use crate::skill::{CancelStatus, ConditionFn, ParamSignature, Signature, Skill, Status, World};
use crate::trace::{merge_failures, FailureCount, Outcome, RunSummary, SkillCounts, TraceEvent, TraceSink};

/// Slack when comparing world times (sums of fixed steps): a 1 s backoff at a 0.05 s step ends
/// after exactly 20 ticks, not 21.
const TIME_EPSILON: f64 = 1e-9;

/// What the trace and the summary say when a skill fails without giving a reason.
const NO_FAILURE_REASON: &str = "the skill reported failure";

/// Whether a mismatch concerns a skill or a condition of the policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Declared {
    Skill,
    Condition,
}

impl Declared {
    fn noun(self) -> &'static str {
        match self {
            Declared::Skill => "skill",
            Declared::Condition => "condition",
        }
    }
}

/// One way a policy's skill or condition does not match what the world implements.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Mismatch {
    /// The world implements no skill (condition) of this name.
    Unimplemented {
        what: Declared,
        /// The policy's declaration, e.g. `Teleport(o: Object, at: Location)`.
        declared: Signature,
        /// The span of the declaration's name.
        span: Span,
        /// What the world implements of the same sort (skills or conditions), sorted.
        offered: Vec<Signature>,
    },
    /// The world implements the name, but with other numbers of parameters.
    Arity { what: Declared, declared: Signature, span: Span, offered: Vec<Signature> },
    /// Same name and arity, but parameters whose declared type fits no kind the world takes.
    ParamKind {
        what: Declared,
        declared: Signature,
        span: Span,
        offered: Signature,
        /// Index and span of each parameter that does not fit.
        params: Vec<(usize, Span)>,
    },
    /// An entity the policy passes to a parameter is not of the parameter's kind in the world
    /// (a table given to the lab's `Pick(o: Object)`, which takes a cube).
    EntityKind {
        what: Declared,
        /// `Pick(o: Object)` as the world implements it.
        offered: Signature,
        param: usize,
        entity: String,
        /// The span of the entity's declaration.
        span: Span,
        /// What the entity is in the world instead.
        reason: String,
    },
}

/// Why a policy cannot be bound to a world: every mismatch, found before the first tick.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BindingError {
    /// How messages name the world ("the lab").
    pub world: String,
    /// In a stable order: skills, then conditions (model order), then entities.
    pub mismatches: Vec<Mismatch>,
}

/// The name this type had before binding checked signatures (it listed missing names only).
pub type MissingImplementations = BindingError;

fn quoted_list(signatures: &[Signature]) -> String {
    signatures.iter().map(|s| format!("`{s}`")).collect::<Vec<_>>().join(", ")
}

/// `(o: Object)`, or `(o: Object) or ()` when the world has several arities.
fn params_alternatives(signatures: &[Signature]) -> String {
    signatures.iter().map(Signature::params_text).collect::<Vec<_>>().join(" or ")
}

impl Mismatch {
    /// The message of the mismatch's diagnostic (also its line in [`BindingError`]'s text).
    fn message(&self, world: &str) -> String {
        match self {
            Mismatch::Unimplemented { what, declared, .. } => {
                format!("{world} has no implementation of {} `{}`", what.noun(), declared.name)
            }
            Mismatch::Arity { declared, offered, .. } => format!(
                "{world}'s `{}` takes {}; this policy declares `{}`",
                declared.name,
                params_alternatives(offered),
                declared.with_empty_parens()
            ),
            Mismatch::ParamKind { declared, offered, .. } => format!(
                "{world}'s `{}` takes {}; this policy declares `{}`",
                declared.name,
                offered.params_text(),
                declared.with_empty_parens()
            ),
            Mismatch::EntityKind { offered, param, entity, reason, .. } => {
                let p = &offered.params[*param];
                format!(
                    "`{entity}` cannot be the `{}: {}` of {world}'s `{}`: {reason}",
                    p.name, p.kind, offered.name
                )
            }
        }
    }

    fn code(&self) -> Code {
        match self {
            Mismatch::Unimplemented { what: Declared::Skill, .. } => Code::UnimplementedSkill,
            Mismatch::Unimplemented { what: Declared::Condition, .. } => Code::UnimplementedCondition,
            Mismatch::Arity { .. } => Code::ImplementationArityMismatch,
            Mismatch::ParamKind { .. } | Mismatch::EntityKind { .. } => Code::ImplementationKindMismatch,
        }
    }

    /// The mismatch as a diagnostic at the policy's declaration, with the world's signature.
    fn diagnostic(&self, world: &str) -> Diagnostic {
        let code = self.code();
        let message = self.message(world);
        match self {
            Mismatch::Unimplemented { what, declared, span, offered } => {
                let noun = what.noun();
                let diagnostic = Diagnostic::new(code, message, *span)
                    .with_primary_message(format!("{noun} declared here"));
                let diagnostic = if offered.is_empty() {
                    diagnostic.with_note(format!("{world} implements no {noun}s"))
                } else {
                    diagnostic.with_note(format!("{world} implements the {noun}s {}", quoted_list(offered)))
                };
                diagnostic.with_help(format!(
                    "use one of the {noun}s {world} implements, or run on a world that implements `{}`",
                    declared.name
                ))
            }
            Mismatch::Arity { what, declared, span, offered } => {
                let mut diagnostic = Diagnostic::new(code, message, *span).with_primary_message(format!(
                    "{} parameter{} here",
                    declared.params.len(),
                    if declared.params.len() == 1 { "" } else { "s" }
                ));
                let forms: Vec<String> = offered.iter().map(|s| format!("`{} {s}`", what.noun())).collect();
                diagnostic = diagnostic
                    .with_help(format!("declare it as {world} implements it: {}", forms.join(" or ")));
                diagnostic
            }
            Mismatch::ParamKind { declared, span, offered, params, .. } => {
                let mut diagnostic =
                    Diagnostic::new(code, message, *span).with_primary_message("declared here");
                let mut fixes = Vec::new();
                for &(index, param_span) in params {
                    let (ours, theirs) = (&declared.params[index], &offered.params[index]);
                    diagnostic = diagnostic.with_label(
                        param_span,
                        format!("`{}` is not `{}` or a subtype of it", ours.kind, theirs.kind),
                    );
                    fixes.push(format!("`{}: {}`", ours.name, theirs.kind));
                }
                diagnostic
                    .with_note(
                        "a parameter fits the world's kind when its type, or one of its supertypes, has the kind's name",
                    )
                    .with_help(format!("declare {} (or a subtype of that kind)", fixes.join(", ")))
            }
            Mismatch::EntityKind { offered, param, span, .. } => {
                let p = &offered.params[*param];
                Diagnostic::new(code, message, *span).with_primary_message("declared here").with_help(
                    format!(
                        "pass `{}` an entity that names a{} `{}` of {world}",
                        offered.name,
                        if p.kind.starts_with(['A', 'E', 'I', 'O', 'U']) { "n" } else { "" },
                        p.kind
                    ),
                )
            }
        }
    }
}

impl Signature {
    /// `Search()` rather than `Search`, so "declares `Search()`" reads as a call with no arguments.
    fn with_empty_parens(&self) -> String {
        format!("{}{}", self.name, self.params_text())
    }
}

impl BindingError {
    /// One diagnostic per mismatch, in the error's order, for the CLI and the language server.
    pub fn diagnostics(&self) -> Vec<Diagnostic> {
        self.mismatches.iter().map(|mismatch| mismatch.diagnostic(&self.world)).collect()
    }
}

impl fmt::Display for BindingError {
    /// Every mismatch's message, joined with "; " (one line, for logs and tests).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let messages: Vec<String> = self.mismatches.iter().map(|m| m.message(&self.world)).collect();
        f.write_str(&messages.join("; "))
    }
}

impl std::error::Error for BindingError {}

/// The policy's declaration as a signature: parameter kinds are its type names.
fn declared_signature(model: &Model, name: &str, params: &[ParamDef]) -> Signature {
    Signature {
        name: name.to_string(),
        params: params
            .iter()
            .map(|p| ParamSignature { name: p.name.clone(), kind: model.ty(p.ty).name.clone() })
            .collect(),
    }
}

/// Does a parameter of type `ty` fit the world's `kind`: is `ty`, or one of its supertypes,
/// named `kind`? Bounded by the number of types, so a (reported) cycle cannot hang it.
fn type_fits(model: &Model, ty: TypeId, kind: &str) -> bool {
    let mut current = Some(ty);
    for _ in 0..=model.types.len() {
        match current {
            Some(t) if model.ty(t).name == kind => return true,
            Some(t) => current = model.ty(t).supertype,
            None => return false,
        }
    }
    false
}

/// Match one declaration against the world's signatures of that sort: the signature it binds
/// to, or the mismatch.
fn match_signature(
    model: &Model,
    what: Declared,
    name: &str,
    params: &[ParamDef],
    span: Span,
    offered: &[Signature],
) -> Result<Signature, Box<Mismatch>> {
    let declared = declared_signature(model, name, params);
    let same_name: Vec<Signature> = offered.iter().filter(|s| s.name == name).cloned().collect();
    if same_name.is_empty() {
        let mut offered = offered.to_vec();
        offered.sort();
        offered.dedup();
        return Err(Box::new(Mismatch::Unimplemented { what, declared, span, offered }));
    }
    let Some(found) = same_name.iter().find(|s| s.params.len() == params.len()) else {
        return Err(Box::new(Mismatch::Arity { what, declared, span, offered: same_name }));
    };
    let bad: Vec<(usize, Span)> = params
        .iter()
        .zip(&found.params)
        .enumerate()
        .filter(|(_, (param, theirs))| !type_fits(model, param.ty, &theirs.kind))
        .map(|(index, (param, _))| (index, param.span))
        .collect();
    if bad.is_empty() {
        Ok(found.clone())
    } else {
        Err(Box::new(Mismatch::ParamKind { what, declared, span, offered: found.clone(), params: bad }))
    }
}

/// Check every skill and condition the catalog uses against what `world` implements, and every
/// entity passed to them against the kinds the world takes. All mismatches at once.
fn check_signatures<W: World + ?Sized>(
    model: &Model,
    catalog: &Catalog,
    world: &W,
) -> Result<(), BindingError> {
    let implemented = world.implemented();
    let mut mismatches = Vec::new();
    let mut entity_mismatches = Vec::new();
    // (entity, kind) pairs already checked, so an entity used by many actions is reported once.
    let mut checked: BTreeSet<(EntityId, String)> = BTreeSet::new();
    let mut check_args =
        |signature: &Signature, what: Declared, args: &[EntityId], out: &mut Vec<Mismatch>| {
            for (param, &entity) in args.iter().enumerate() {
                let Some(kind) = signature.params.get(param).map(|p| &p.kind) else { continue };
                if !checked.insert((entity, kind.clone())) {
                    continue;
                }
                if let Err(reason) = world.check_argument(kind, entity) {
                    let def = model.entity(entity);
                    out.push(Mismatch::EntityKind {
                        what,
                        offered: signature.clone(),
                        param,
                        entity: def.name.clone(),
                        span: def.span,
                        reason,
                    });
                }
            }
        };

    let skills: BTreeSet<SkillId> = catalog.action_order.iter().map(|a| a.skill).collect();
    let mut skill_signatures = BTreeMap::new();
    for skill in skills {
        let def = model.skill(skill);
        match match_signature(model, Declared::Skill, &def.name, &def.params, def.span, &implemented.skills) {
            Ok(signature) => {
                skill_signatures.insert(skill, signature);
            }
            Err(mismatch) => mismatches.push(*mismatch),
        }
    }
    let conditions: BTreeSet<ConditionId> = catalog.atom_order.iter().map(|a| a.condition).collect();
    let mut condition_signatures = BTreeMap::new();
    for condition in conditions {
        let def = model.condition(condition);
        match match_signature(
            model,
            Declared::Condition,
            &def.name,
            &def.params,
            def.span,
            &implemented.conditions,
        ) {
            Ok(signature) => {
                condition_signatures.insert(condition, signature);
            }
            Err(mismatch) => mismatches.push(*mismatch),
        }
    }
    for action in &catalog.action_order {
        if let Some(signature) = skill_signatures.get(&action.skill) {
            check_args(signature, Declared::Skill, &action.args, &mut entity_mismatches);
        }
    }
    for atom in &catalog.atom_order {
        if let Some(signature) = condition_signatures.get(&atom.condition) {
            check_args(signature, Declared::Condition, &atom.args, &mut entity_mismatches);
        }
    }
    mismatches.extend(entity_mismatches);
    if mismatches.is_empty() {
        Ok(())
    } else {
        Err(BindingError { world: world.description(), mismatches })
    }
}

/// The ground actions and atoms a policy uses, each given a dense index once.
#[derive(Debug, Default)]
pub(crate) struct Catalog {
    actions: BTreeMap<GroundAction, u32>,
    action_order: Vec<GroundAction>,
    atoms: BTreeMap<GroundAtom, u32>,
    atom_order: Vec<GroundAtom>,
}

impl Catalog {
    /// The index of a ground action already registered.
    pub(crate) fn maybe_action_index(&self, action: &GroundAction) -> Option<u32> {
        self.actions.get(action).copied()
    }

    pub(crate) fn action(&mut self, action: &GroundAction) -> u32 {
        if let Some(&index) = self.actions.get(action) {
            return index;
        }
        let index = self.action_order.len() as u32;
        self.actions.insert(action.clone(), index);
        self.action_order.push(action.clone());
        index
    }

    pub(crate) fn atom(&mut self, atom: &GroundAtom) -> u32 {
        if let Some(&index) = self.atoms.get(atom) {
            return index;
        }
        let index = self.atom_order.len() as u32;
        self.atoms.insert(atom.clone(), index);
        self.atom_order.push(atom.clone());
        index
    }
}

/// One ground action of the policy bound to one skill object of the world. Every node or state
/// that runs this ground action shares it ("same skills, different container").
struct BoundAction<W: ?Sized> {
    skill: Box<dyn Skill<W>>,
    args: Vec<EntityId>,
    label: String,
}

/// One ground atom of the policy: which condition implementation, with which arguments.
struct BoundAtom {
    function: u32,
    args_start: u32,
    args_end: u32,
}

/// Where one activation of a skill with `retry`/`timeout` stands (README "Retry, backoff,
/// timeout"). An activation begins when an executor first ticks the ground action and ends when
/// it succeeds, when it is halted or preempted, or when an executor stops reaching it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// No attempt yet (or the last activation ended).
    Idle,
    /// An attempt runs since this world time.
    Attempt { since: f64 },
    /// A failed attempt with retries left: the next starts at this world time.
    Backoff { until: f64 },
    /// The last attempt failed: every tick reports Failure until the activation ends.
    Exhausted,
}

/// The decorator state of one ground action (only for skills with `retry` or `timeout`).
#[derive(Clone, Copy, Debug)]
struct Activation {
    decorators: Decorators,
    /// Failed attempts in this activation.
    failures: u32,
    phase: Phase,
    /// Ticked by an executor during the current tick.
    ticked: bool,
    /// The node or state that ticked it last (for trace events).
    node: u32,
}

impl Activation {
    fn reset(&mut self) {
        self.failures = 0;
        self.phase = Phase::Idle;
    }
}

/// The skill currently running and the node or state that started it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct RunningSkill {
    pub action: u32,
    pub node: u32,
}

/// A skill whose cancel was requested and that has not stopped yet: it holds the slot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Cancelling {
    pub action: u32,
    pub node: u32,
    /// The tick of the request.
    pub requested: u64,
}

/// Options common to every executor. Build it with `..RunConfig::default()` so new options keep
/// their defaults.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// The run ends with [`Outcome::TickLimit`] after this many ticks.
    pub max_ticks: u64,
    /// `None` turns the runtime chattering detector off.
    pub chatter: Option<ChatterLimit>,
    /// Pace the ticks on the wall clock at this rate ([`crate::realtime`]); `None` (the
    /// default) runs as fast as possible, as simulations do.
    pub rate: Option<TickRate>,
    /// When the run ends while a cancelled skill is still stopping, tick the world (without
    /// the policy) up to this many more ticks for it to stop; if it has not, the summary says so
    /// ([`crate::RunSummary::still_cancelling`]).
    pub max_stop_ticks: u64,
}

/// [`RunConfig::max_stop_ticks`] by default.
pub const DEFAULT_MAX_STOP_TICKS: u64 = 1_000;

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            max_ticks: 10_000,
            chatter: Some(ChatterLimit::default()),
            rate: None,
            max_stop_ticks: DEFAULT_MAX_STOP_TICKS,
        }
    }
}

pub(crate) struct Engine<W: ?Sized> {
    actions: Vec<BoundAction<W>>,
    condition_functions: Vec<ConditionFn<W>>,
    atoms: Vec<BoundAtom>,
    atom_args: Vec<EntityId>,
    atom_labels: Vec<String>,
    /// Values at the last scan, to report changes in the trace.
    atom_values: Vec<Option<bool>>,
    goal_atoms: Vec<u32>,
    running: Option<RunningSkill>,
    /// A cancelled skill still stopping: while it is `Some`, `running` is `None` and no skill
    /// starts.
    cancelling: Option<Cancelling>,
    /// Whether the running skill was polled during the current tick (BT halting).
    running_polled: bool,
    pub(crate) tick: u64,
    counts: Vec<SkillCounts>,
    preemptions: u64,
    recoveries: u64,
    /// A skill failed and no skill has started since: the next start is a recovery.
    failure_unanswered: bool,
    /// How often each (action, reason its skill gave) failed, for the summary's `failures`.
    failure_reasons: BTreeMap<(u32, String), u64>,
    detector: ChatterDetector,
    /// Set when the engine itself decides the run must end (chattering).
    stop: Option<(Outcome, String)>,
    /// Per action: its decorator state, `None` for a plain skill (no `retry`, no `timeout`).
    activations: Vec<Option<Activation>>,
    /// Actions with an activation, to visit at the end of a tick.
    decorated: Vec<u32>,
    /// Actions whose last attempt ended by their `timeout` (cleared when they start again).
    timeouts: BTreeMap<u32, String>,
    /// The last final failure (an exhausted `retry`): the action and the summary's reason.
    last_give_up: Option<(u32, String)>,
}

impl<W: World + ?Sized> Engine<W> {
    /// Bind every action and condition of `catalog` to `world`, or list every mismatch between
    /// the policy's declarations and what the world implements (see [`check_signatures`]).
    pub(crate) fn bind(
        model: &Model,
        catalog: Catalog,
        goals: &[GroundAtom],
        world: &W,
        config: &RunConfig,
    ) -> Result<Engine<W>, BindingError> {
        let mut catalog = catalog;
        let goal_atoms: Vec<u32> = goals.iter().map(|goal| catalog.atom(goal)).collect();
        check_signatures(model, &catalog, world)?;

        // A world that lists a signature but then has no implementation is inconsistent;
        // report it the same way rather than panic later.
        let mut unimplemented: BTreeMap<(Declared, String), Mismatch> = BTreeMap::new();
        let mut actions = Vec::with_capacity(catalog.action_order.len());
        for action in &catalog.action_order {
            let def = model.skill(action.skill);
            match world.maybe_skill(&def.name) {
                Some(skill) => actions.push(BoundAction {
                    skill,
                    args: action.args.clone(),
                    label: model.action_name(action),
                }),
                None => {
                    unimplemented.entry((Declared::Skill, def.name.clone())).or_insert_with(|| {
                        Mismatch::Unimplemented {
                            what: Declared::Skill,
                            declared: declared_signature(model, &def.name, &def.params),
                            span: def.span,
                            offered: Vec::new(),
                        }
                    });
                }
            }
        }

        let mut function_of_condition = BTreeMap::new();
        let mut condition_functions = Vec::new();
        let mut atoms = Vec::with_capacity(catalog.atom_order.len());
        let mut atom_args = Vec::new();
        let mut atom_labels = Vec::with_capacity(catalog.atom_order.len());
        for atom in &catalog.atom_order {
            let def = model.condition(atom.condition);
            let function = match function_of_condition.get(&atom.condition) {
                Some(&function) => Some(function),
                None => match world.maybe_condition(&def.name) {
                    Some(implementation) => {
                        let function = condition_functions.len() as u32;
                        condition_functions.push(implementation);
                        function_of_condition.insert(atom.condition, function);
                        Some(function)
                    }
                    None => {
                        unimplemented.entry((Declared::Condition, def.name.clone())).or_insert_with(|| {
                            Mismatch::Unimplemented {
                                what: Declared::Condition,
                                declared: declared_signature(model, &def.name, &def.params),
                                span: def.span,
                                offered: Vec::new(),
                            }
                        });
                        None
                    }
                },
            };
            let args_start = atom_args.len() as u32;
            atom_args.extend_from_slice(&atom.args);
            let args_end = atom_args.len() as u32;
            atoms.push(BoundAtom { function: function.unwrap_or(0), args_start, args_end });
            atom_labels.push(model.atom_name(atom));
        }

        if !unimplemented.is_empty() {
            return Err(BindingError {
                world: world.description(),
                mismatches: unimplemented.into_values().collect(),
            });
        }
        let action_count = actions.len();
        let atom_count = atoms.len();
        let activations: Vec<Option<Activation>> = catalog
            .action_order
            .iter()
            .map(|action| {
                let decorators = model.skill(action.skill).decorators;
                (!decorators.is_plain()).then_some(Activation {
                    decorators,
                    failures: 0,
                    phase: Phase::Idle,
                    ticked: false,
                    node: 0,
                })
            })
            .collect();
        let decorated = (0..action_count as u32).filter(|&a| activations[a as usize].is_some()).collect();
        Ok(Engine {
            actions,
            condition_functions,
            atoms,
            atom_args,
            atom_labels,
            atom_values: vec![None; atom_count],
            goal_atoms,
            running: None,
            cancelling: None,
            running_polled: false,
            tick: 0,
            counts: vec![SkillCounts::default(); action_count],
            preemptions: 0,
            recoveries: 0,
            failure_unanswered: false,
            failure_reasons: BTreeMap::new(),
            detector: ChatterDetector::new(config.chatter, model, &catalog.action_order, &catalog.atom_order),
            stop: None,
            activations,
            decorated,
            timeouts: BTreeMap::new(),
            last_give_up: None,
        })
    }

    /// Does the policy's ground atom `atom` hold in the world now?
    #[inline]
    pub(crate) fn holds(&self, world: &W, atom: u32) -> bool {
        let bound = &self.atoms[atom as usize];
        let args = &self.atom_args[bound.args_start as usize..bound.args_end as usize];
        (self.condition_functions[bound.function as usize])(world, args)
    }

    pub(crate) fn goal_holds(&self, world: &W) -> bool {
        self.goal_atoms.iter().all(|&atom| self.holds(world, atom))
    }

    pub(crate) fn action_label(&self, action: u32) -> &str {
        &self.actions[action as usize].label
    }

    /// Trace the end of a tick of a tree-shaped executor (BT, HFSM): its status, and while it is
    /// Running the action of the leaf that runs and the path of node ids down to it.
    pub(crate) fn trace_tree_tick(
        &self,
        world: &W,
        trace: &mut dyn TraceSink,
        status: Status,
        running_action: Option<u32>,
        path: &[u32],
    ) {
        if !trace.enabled() {
            return;
        }
        let running = status == Status::Running;
        let active = match running_action {
            Some(action) if running => self.action_label(action),
            _ => "",
        };
        trace.record(&TraceEvent::Tick {
            tick: self.tick,
            time: world.time(),
            status: Cow::Borrowed(crate::exec::bt::status_name(status)),
            active: Cow::Borrowed(active),
            path: Cow::Borrowed(if running { path } else { &[] }),
        });
    }

    pub(crate) fn running(&self) -> Option<RunningSkill> {
        self.running
    }

    /// The cancelled skill that is still stopping, if any.
    pub(crate) fn cancelling(&self) -> Option<Cancelling> {
        self.cancelling
    }

    /// Why the last call of `action` failed, as its skill says (or its timeout).
    pub(crate) fn failure_reason(&self, action: u32) -> Option<&str> {
        match self.timeouts.get(&action) {
            Some(reason) => Some(reason),
            None => self.actions[action as usize].skill.failure_reason(),
        }
    }

    /// Called at the start of every tick: reports conditions that changed (when tracing), then
    /// asks a skill that is still stopping whether it has stopped (freeing the slot if so).
    pub(crate) fn begin_tick(&mut self, world: &mut W, trace: &mut dyn TraceSink) {
        self.running_polled = false;
        self.trace_conditions(world, trace);
        self.poll_cancelling(world, trace);
    }

    /// Poll the cancel of the skill that is still stopping, if any: when it has stopped, the
    /// slot is free, the chattering detector sees it end and the trace says `cancelled`.
    pub(crate) fn poll_cancelling(&mut self, world: &mut W, trace: &mut dyn TraceSink) {
        let Some(cancelling) = self.cancelling else { return };
        let action = cancelling.action as usize;
        if self.actions[action].skill.poll_cancel(world) == CancelStatus::Cancelling {
            return;
        }
        self.cancelling = None;
        self.detector_hook(world, |detector, holds| detector.on_end(cancelling.action, false, holds));
        if trace.enabled() {
            trace.record(&TraceEvent::Cancelled {
                tick: self.tick,
                action: Cow::Borrowed(&self.actions[action].label),
                node: cancelling.node,
                requested: cancelling.requested,
            });
        }
        self.trace_conditions(world, trace);
    }

    /// Report the conditions whose value differs from the last one reported (when tracing), as
    /// of this tick: called when a tick begins and whenever a skill ends or is cancelled within
    /// it, so a condition a skill made true is logged in the tick the policy first sees it.
    fn trace_conditions(&mut self, world: &W, trace: &mut dyn TraceSink) {
        if !trace.enabled() {
            return;
        }
        for atom in 0..self.atoms.len() {
            let value = self.holds(world, atom as u32);
            if self.atom_values[atom] != Some(value) {
                self.atom_values[atom] = Some(value);
                trace.record(&TraceEvent::Condition {
                    tick: self.tick,
                    atom: Cow::Borrowed(&self.atom_labels[atom]),
                    value,
                });
            }
        }
    }

    /// Run ground action `action` for `node` this tick: poll it if `node` is the one running it,
    /// otherwise cancel whatever runs and start it. Returns the skill's status after this tick.
    ///
    /// A skill with `retry`/`timeout` is wrapped here, once for every target: a timed-out attempt
    /// is cancelled and counts as a failure; a failure with retries left reports Running while
    /// the backoff passes, then starts the next attempt; the last failure is final — Failure on
    /// every tick of this activation, without starting the skill again.
    pub(crate) fn tick_action(
        &mut self,
        world: &mut W,
        action: u32,
        node: u32,
        trace: &mut dyn TraceSink,
    ) -> Status {
        let Some(mut activation) = self.activations[action as usize] else {
            return self.tick_plain(world, action, node, trace);
        };
        activation.ticked = true;
        activation.node = node;
        let now = world.time();
        let wanted = RunningSkill { action, node };
        let status = match activation.phase {
            Phase::Exhausted => Status::Failure,
            Phase::Backoff { until } if now + TIME_EPSILON < until => {
                // Waiting: no skill of ours runs. Whatever else runs is not what the policy wants now.
                self.cancel_running(world, trace, CancelReason::PreemptedBy(action));
                self.running_polled = true;
                Status::Running
            }
            phase => {
                let attempt_running = matches!(phase, Phase::Attempt { .. }) && self.running == Some(wanted);
                let since = match phase {
                    Phase::Attempt { since } if attempt_running => since,
                    _ => now,
                };
                let timed_out = attempt_running
                    && activation
                        .decorators
                        .timeout_ms
                        .is_some_and(|ms| now - since + TIME_EPSILON >= ms as f64 / 1000.0);
                let status = if timed_out {
                    self.time_out(world, action, activation.decorators, trace);
                    Status::Failure
                } else {
                    activation.phase = Phase::Attempt { since };
                    // The plain path may cancel (and so reset) another activation, never this one.
                    self.activations[action as usize] = Some(activation);
                    self.tick_plain(world, action, node, trace)
                };
                match status {
                    Status::Running => Status::Running,
                    Status::Success => {
                        activation.reset();
                        Status::Success
                    }
                    Status::Failure => self.after_failure(world, action, &mut activation, trace),
                }
            }
        };
        self.activations[action as usize] = Some(activation);
        status
    }

    /// An attempt of `action` ran past its `timeout`: cancel it, and count it as a failure.
    fn time_out(&mut self, world: &mut W, action: u32, decorators: Decorators, trace: &mut dyn TraceSink) {
        let limit = format_duration_ms(decorators.timeout_ms.unwrap_or(0));
        let reason = format!("timed out after {limit}");
        if let Some(running) = self.running.take() {
            // The attempt that timed out is the one running (`tick_action` checks it).
            self.request_cancel(world, trace, running, Cow::Borrowed(&reason));
        }
        self.counts[action as usize].failures += 1;
        self.failure_unanswered = true;
        *self.failure_reasons.entry((action, reason.clone())).or_insert(0) += 1;
        self.timeouts.insert(action, reason);
        self.trace_conditions(world, trace);
    }

    /// A failed attempt of a decorated `action`: retry after the backoff, give up, or (without
    /// `retry`) report the failure as a plain skill does.
    fn after_failure(
        &mut self,
        world: &W,
        action: u32,
        activation: &mut Activation,
        trace: &mut dyn TraceSink,
    ) -> Status {
        let Some(retries) = activation.decorators.retry else {
            activation.reset();
            return Status::Failure;
        };
        activation.failures += 1;
        let attempts = retries + 1;
        if activation.failures <= retries {
            let wait = activation.decorators.backoff_ms as f64 / 1000.0;
            activation.phase = Phase::Backoff { until: world.time() + wait };
            if trace.enabled() {
                trace.record(&TraceEvent::Retry {
                    tick: self.tick,
                    action: Cow::Borrowed(&self.actions[action as usize].label),
                    node: activation.node,
                    attempt: activation.failures + 1,
                    attempts,
                    wait,
                });
            }
            // The failure is answered by the retry (for the recoveries count, as a restart is).
            return Status::Running;
        }
        activation.phase = Phase::Exhausted;
        let why = self.last_failure_reason(action).to_string();
        let label = &self.actions[action as usize].label;
        let reason = format!(
            "{label} failed {} (retry {retries}); last failure: {why}",
            if attempts == 1 { "its only attempt".to_string() } else { format!("all {attempts} attempts") }
        );
        if trace.enabled() {
            trace.record(&TraceEvent::GiveUp {
                tick: self.tick,
                action: Cow::Borrowed(label),
                node: activation.node,
                attempts,
                reason: Cow::Borrowed(&why),
            });
        }
        self.last_give_up = Some((action, reason));
        Status::Failure
    }

    /// Why the last attempt of `action` failed: its timeout, or what its skill said.
    fn last_failure_reason(&self, action: u32) -> &str {
        match self.timeouts.get(&action) {
            Some(reason) => reason,
            None => self.actions[action as usize].skill.failure_reason().unwrap_or(NO_FAILURE_REASON),
        }
    }

    /// Whether `action` gave up (an exhausted `retry`) and its activation goes on: a tick that
    /// reaches it gets Failure at once. Executors use it to tell a final failure from one the
    /// policy will retry.
    pub(crate) fn gave_up(&self, action: u32) -> bool {
        matches!(self.activations[action as usize], Some(Activation { phase: Phase::Exhausted, .. }))
    }

    /// The summary's reason for a run that ends on a final failure: the skill, its attempts and
    /// its last failure reason.
    pub(crate) fn give_up_reason(&self) -> Option<&str> {
        self.last_give_up.as_ref().map(|(_, reason)| reason.as_str())
    }

    /// Decorated actions that gave up, for an executor that keeps their activation going while
    /// it does not tick them (the FSM, from its SELECTOR's view of the tree).
    pub(crate) fn given_up(&self) -> impl Iterator<Item = u32> + '_ {
        self.decorated.iter().copied().filter(|&action| self.gave_up(action))
    }

    /// End of a tick: an activation that no executor ticked this tick ends (its backoff timer is
    /// dropped, a given-up skill gets all its attempts again next time) unless `keep` says the
    /// policy still reaches it.
    pub(crate) fn end_activations(&mut self, keep: &mut dyn FnMut(u32) -> bool) {
        for index in 0..self.decorated.len() {
            let action = self.decorated[index];
            let Some(mut activation) = self.activations[action as usize] else { continue };
            let waiting = matches!(activation.phase, Phase::Backoff { .. } | Phase::Exhausted);
            if !activation.ticked && waiting && !keep(action) {
                activation.reset();
            }
            activation.ticked = false;
            self.activations[action as usize] = Some(activation);
        }
    }

    fn tick_plain(&mut self, world: &mut W, action: u32, node: u32, trace: &mut dyn TraceSink) -> Status {
        let wanted = RunningSkill { action, node };
        if self.running != Some(wanted) {
            // Cancel first, so two skills never run at the same instant.
            self.cancel_running(world, trace, CancelReason::PreemptedBy(action));
            if self.cancelling.is_some() {
                // A skill is still stopping: this one waits (Running, not started) and starts on
                // a later tick that still chooses it, once the slot is free.
                return Status::Running;
            }
            self.start(world, wanted, trace);
        }
        self.running_polled = true;
        let status = self.actions[action as usize].skill.poll(world);
        match status {
            Status::Running => {}
            Status::Success => {
                self.running = None;
                self.counts[action as usize].successes += 1;
                self.detector_hook(world, |detector, holds| detector.on_end(action, true, holds));
                if trace.enabled() {
                    trace.record(&TraceEvent::SkillSuccess {
                        tick: self.tick,
                        action: Cow::Borrowed(&self.actions[action as usize].label),
                        node,
                    });
                }
            }
            Status::Failure => {
                self.running = None;
                self.counts[action as usize].failures += 1;
                self.failure_unanswered = true;
                self.detector_hook(world, |detector, holds| detector.on_end(action, false, holds));
                // Counted even without a trace: the summary says why skills failed.
                let reason =
                    self.actions[action as usize].skill.failure_reason().unwrap_or(NO_FAILURE_REASON);
                *self.failure_reasons.entry((action, reason.to_string())).or_insert(0) += 1;
                if trace.enabled() {
                    let bound = &self.actions[action as usize];
                    let reason = bound.skill.failure_reason().unwrap_or(NO_FAILURE_REASON);
                    trace.record(&TraceEvent::SkillFailure {
                        tick: self.tick,
                        action: Cow::Borrowed(&bound.label),
                        node,
                        reason: Cow::Borrowed(reason),
                    });
                }
            }
        }
        if status != Status::Running {
            self.trace_conditions(world, trace);
        }
        status
    }

    fn start(&mut self, world: &mut W, wanted: RunningSkill, trace: &mut dyn TraceSink) {
        let action = wanted.action as usize;
        if self.failure_unanswered {
            self.failure_unanswered = false;
            self.recoveries += 1;
        }
        self.counts[action].starts += 1;
        self.timeouts.remove(&wanted.action);
        let tick = self.tick;
        let fired =
            self.detector_hook(world, |detector, holds| detector.on_start(wanted.action, tick, holds));
        if let Some(chatter) = fired {
            if self.stop.is_none() {
                self.stop = Some((Outcome::Chattering, self.chatter_message(chatter)));
            }
        }
        if trace.enabled() {
            trace.record(&TraceEvent::SkillStart {
                tick: self.tick,
                action: Cow::Borrowed(&self.actions[action].label),
                node: wanted.node,
            });
        }
        let bound = &mut self.actions[action];
        bound.skill.start(world, &bound.args);
        self.running = Some(wanted);
    }

    /// Run a chattering-detector hook with a view of the policy's conditions in `world` (the
    /// detector and the condition tables are borrowed apart).
    fn detector_hook<R>(
        &mut self,
        world: &W,
        hook: impl FnOnce(&mut ChatterDetector, &dyn Fn(u32) -> bool) -> R,
    ) -> R {
        let Engine { detector, atoms, atom_args, condition_functions, .. } = self;
        let holds = |atom: u32| {
            let bound = &atoms[atom as usize];
            let args = &atom_args[bound.args_start as usize..bound.args_end as usize];
            (condition_functions[bound.function as usize])(world, args)
        };
        hook(detector, &holds)
    }

    fn chatter_message(&self, chatter: Chatter) -> String {
        let limit = self.detector.limit().unwrap_or_default();
        let (first, second) = chatter.pair;
        format!(
            "{} and {} keep preempting each other ({} times within {} ticks): {} undid {}, which {} had achieved",
            self.action_label(first),
            self.action_label(second),
            limit.max_preemptions + 1,
            limit.window_ticks,
            self.action_label(chatter.undoer),
            self.atom_labels[chatter.atom as usize],
            self.action_label(chatter.achiever),
        )
    }

    /// Stop the running skill, if any (a request: see [`Engine::request_cancel`]).
    pub(crate) fn cancel_running(
        &mut self,
        world: &mut W,
        trace: &mut dyn TraceSink,
        reason: CancelReason<'_>,
    ) {
        let Some(running) = self.running.take() else { return };
        let action = running.action as usize;
        // Halting or preempting a decorated skill ends its activation (and its timeout).
        if let Some(activation) = self.activations[action].as_mut() {
            activation.reset();
        }
        self.preemptions += 1;
        let text: Cow<'_, str> = if trace.enabled() {
            match reason {
                CancelReason::PreemptedBy(other) => {
                    Cow::Owned(format!("preempted by {}", self.action_label(other)))
                }
                CancelReason::NotReached => Cow::Borrowed("halted: not reached this tick"),
                CancelReason::Guard(guard) => Cow::Owned(format!("preempted by a connected state: {guard}")),
                CancelReason::RunEnded => Cow::Borrowed("the run ended"),
            }
        } else {
            Cow::Borrowed("")
        };
        self.request_cancel(world, trace, running, text);
    }

    /// Cancel `running` (already taken out of the slot): ask its skill to stop and whether it
    /// has. Stopped at once: the trace says `skill_cancel` (as before cancels could take time).
    /// Still stopping: the skill holds the slot as [`Cancelling`] and the trace says
    /// `cancel_requested`; [`Engine::poll_cancelling`] frees the slot when it has stopped.
    fn request_cancel(
        &mut self,
        world: &mut W,
        trace: &mut dyn TraceSink,
        running: RunningSkill,
        reason: Cow<'_, str>,
    ) {
        let action = running.action as usize;
        self.actions[action].skill.cancel(world);
        self.counts[action].cancels += 1;
        let stopped = self.actions[action].skill.poll_cancel(world) == CancelStatus::Cancelled;
        if stopped {
            self.detector_hook(world, |detector, holds| detector.on_end(running.action, false, holds));
        } else {
            self.cancelling =
                Some(Cancelling { action: running.action, node: running.node, requested: self.tick });
        }
        if trace.enabled() {
            let (tick, action_label, node) =
                (self.tick, Cow::Borrowed(self.actions[action].label.as_str()), running.node);
            trace.record(&if stopped {
                TraceEvent::SkillCancel { tick, action: action_label, node, reason }
            } else {
                TraceEvent::CancelRequested { tick, action: action_label, node, reason }
            });
        }
        self.trace_conditions(world, trace);
    }

    /// BT/HFSM halting: a skill that was running but whose node was not reached this tick.
    pub(crate) fn halt_unreached(&mut self, world: &mut W, trace: &mut dyn TraceSink) {
        if self.running.is_some() && !self.running_polled {
            self.cancel_running(world, trace, CancelReason::NotReached);
        }
    }

    /// Start a fresh decision (the executor check of `verify`): nothing runs, every activation
    /// is idle except the actions in `given_up`, which gave up; the tick count moves on so
    /// executors do not mistake the new decision for the previous tick.
    pub(crate) fn restart_decision(&mut self, given_up: &[u32]) {
        self.running = None;
        self.cancelling = None;
        self.running_polled = false;
        self.stop = None;
        self.last_give_up = None;
        self.tick += 1;
        for activation in self.activations.iter_mut().flatten() {
            activation.reset();
            activation.ticked = false;
        }
        for &action in given_up {
            if let Some(activation) = self.activations.get_mut(action as usize).and_then(Option::as_mut) {
                activation.phase = Phase::Exhausted;
            }
        }
    }

    /// Why the engine wants the run to end now (the chattering detector fired).
    pub(crate) fn stop_request(&self) -> Option<&(Outcome, String)> {
        self.stop.as_ref()
    }

    pub(crate) fn summary(&self, world: &W, target: &str, outcome: Outcome, reason: String) -> RunSummary {
        let mut skills = BTreeMap::new();
        for (bound, counts) in self.actions.iter().zip(&self.counts) {
            skills.insert(bound.label.clone(), *counts);
        }
        let failures: Vec<FailureCount> = self
            .failure_reasons
            .iter()
            .map(|((action, reason), &count)| FailureCount {
                skill: self.action_label(*action).to_string(),
                reason: reason.clone(),
                count,
            })
            .collect();
        RunSummary {
            target: target.to_string(),
            outcome,
            reason,
            ticks: self.tick,
            time: world.time(),
            goal_holds: self.goal_holds(world),
            skill_starts: self.counts.iter().map(|c| c.starts).sum(),
            skill_failures: self.counts.iter().map(|c| c.failures).sum(),
            skills,
            preemptions: self.preemptions,
            recoveries: self.recoveries,
            failures: merge_failures(&failures),
            still_cancelling: None,
            real_time: None,
        }
    }
}

/// Why the engine cancelled a running skill (written into the trace).
#[derive(Clone, Copy, Debug)]
pub(crate) enum CancelReason<'a> {
    /// Another ground action is started in its place.
    PreemptedBy(u32),
    /// BT/HFSM: its node was not reached this tick.
    NotReached,
    /// FSM: a connected state's guard fired (its text, `not BatteryOk`).
    Guard(&'a str),
    RunEnded,
}
