//! Your own robot (README "Your own robot"): a warehouse robot that policyc's runtime drives
//! through the public API only — `policyc_sema::analyze` compiles `warehouse.pol`,
//! `policyc_ir::Compiled::lower` gives any target, and `policyc_runtime::run` runs it against
//! [`Warehouse`], a world this crate defines with its own skills and conditions. No
//! `use moma`, no physics engine.
//!
//! The robot drives along one aisle (a position in metres from the charger), lifts totes with
//! its forks, and its base brakes when a drive is cancelled: [`Drive`] and [`Charge`] need
//! several ticks to stop, which the runtime waits for before it starts anything else. One tick
//! is [`TICK`] seconds of the robot's time: run it with `RunConfig::rate` at `1 / TICK` (10 Hz)
//! and the robot's clock keeps pace with the wall clock.
//!
//! The regions between `ANCHOR` comments are included verbatim in the README; a test checks
//! that the README's copies are these.

use policyc_ir::bt::Bt;
use policyc_ir::model::Model;
use policyc_ir::Target;
use policyc_runtime::{
    BindingError, CancelStatus, ConditionFn, Entities, EntitiesError, EntityId, Implemented, Policy,
    RunConfig, RunSummary, Signature, Skill, Status, TraceSink, World,
};

/// The policy: this robot's own domain and task.
pub const POLICY: &str = include_str!("../warehouse.pol");

/// Seconds of the robot's time per tick: its controller runs at 10 Hz.
pub const TICK: f64 = 0.1;
/// Top speed of the base, m/s.
pub const MAX_SPEED: f64 = 1.0;
/// Speed change per tick, m/s: braking from top speed takes 5 ticks.
pub const SPEED_STEP: f64 = 0.2;
/// How close counts as "at" a place, m.
pub const TOLERANCE: f64 = 0.05;
/// Where the charger is on the aisle, m.
pub const CHARGER_X: f64 = 0.0;
/// Below this battery level the robot needs charging (`Charged` turns false)…
pub const LOW_BATTERY: f64 = 0.2;
/// …until it has charged to this level (the battery monitor's hysteresis).
pub const FULL_BATTERY: f64 = 0.95;
/// Battery used per metre driven.
pub const DRAIN_PER_METRE: f64 = 0.01;
/// Battery gained per tick on the charger.
pub const CHARGE_PER_TICK: f64 = 0.05;
/// Ticks the forks take to lift a tote, and a misaligned one to show it.
pub const LIFT_TICKS: u32 = 10;
/// Ticks the forks take to set a tote down.
pub const LOWER_TICKS: u32 = 8;

// ANCHOR: compile
/// A policy that compiled: its model and the BT of its first task, from which any target is
/// lowered.
pub struct Program {
    model: Model,
    bt: Bt,
}

impl Program {
    /// The typed model: the entity ids, ground actions and atoms of a run refer to it.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The task, ready to be lowered to any target (`compiled().lower(Target::Fsm)`).
    pub fn compiled(&self) -> policyc_ir::Compiled<'_> {
        policyc_ir::Compiled::new(&self.model, &self.bt)
    }
}

/// Compile a policy's text, or its error diagnostics as `file:line:column: error[code]:
/// message` lines.
pub fn compile(name: &str, text: &str) -> Result<Program, String> {
    // `Stdlib` answers `use moma`; this policy uses no module.
    let analysis = policyc_sema::analyze(name, text, &policyc_sema::Stdlib, Default::default());
    if analysis.has_errors() {
        let errors: Vec<String> = analysis
            .diagnostics
            .iter()
            .filter(|d| d.is_error())
            .map(|d| {
                let file = analysis.sources.get(d.primary.span.file);
                let (line, column) = file.line_col_human(d.primary.span.start as usize);
                format!("{name}:{line}:{column}: error[{}]: {}", d.code, d.message)
            })
            .collect();
        return Err(errors.join("\n"));
    }
    let Some(bt) = analysis.bts.into_iter().next().flatten() else {
        return Err(format!("{name}: the policy has no task"));
    };
    Ok(Program { model: analysis.model, bt })
}
// ANCHOR_END: compile

/// Where a place is on the aisle (the world's own data for each of the policy's entities).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spot {
    /// Metres from the charger.
    pub x: f64,
    /// A tote on the forks (it moves with the base).
    pub carried: bool,
}

/// The robot's base: where it is, how fast it goes, and how fast it is told to go.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Base {
    /// Metres from the charger.
    pub x: f64,
    /// m/s along the aisle (negative: toward the charger).
    pub speed: f64,
    /// The speed a skill asks for; `advance` moves `speed` toward it by [`SPEED_STEP`].
    pub command: f64,
    /// Standing still with no drive under way. A drive that has just stopped at its goal parks
    /// the base when its skill sees the arrival, so `At` turns true in the tick `Drive`
    /// succeeds (as the lab's `RobotAt` does).
    pub parked: bool,
}

/// How a run is set up: the warehouse map, the robot's start, and what goes wrong.
#[derive(Clone, Debug)]
pub struct Setup {
    /// Each place and tote of the policy, by name, with its position.
    pub map: Vec<(String, f64)>,
    /// Where the base starts, m.
    pub start_x: f64,
    /// The battery level at the start, 0 to 1.
    pub battery: f64,
    /// The first this many lifts find the tote misaligned and fail.
    pub misaligned_lifts: u32,
}

impl Default for Setup {
    /// tote7 on its shelf 12 m down the aisle, packing at 4 m, the robot at 2 m, charged.
    fn default() -> Self {
        Setup {
            map: vec![("tote7".to_string(), 12.0), ("packing".to_string(), 4.0)],
            start_x: 2.0,
            battery: 0.9,
            misaligned_lifts: 0,
        }
    }
}

/// The warehouse robot, as the runtime sees it: its state, and a table of the policy's
/// entities with the world's [`Spot`] for each.
pub struct Warehouse {
    /// The policy's entities, with where each is ([`Spot`]).
    pub entities: Entities<Spot>,
    /// The robot's base.
    pub base: Base,
    /// The battery level, 0 to 1.
    pub battery: f64,
    /// The battery monitor says "charge me" (below [`LOW_BATTERY`] until [`FULL_BATTERY`]).
    pub needs_charge: bool,
    /// The tote on the forks.
    pub holding: Option<EntityId>,
    /// Lifts still to fail (from [`Setup::misaligned_lifts`]).
    pub misaligned_lifts: u32,
    /// Ticks so far: the robot's clock is `tick × TICK`.
    pub tick: u64,
}

impl Warehouse {
    /// The warehouse for `model`'s entities, placed as `setup` says; every entity the map lacks
    /// is refused at once (before any tick).
    pub fn new(model: &Model, setup: &Setup) -> Result<Warehouse, EntitiesError> {
        let entities = Entities::bind(model, |entity| {
            let spot = setup.map.iter().find(|(name, _)| *name == entity.name);
            let x = spot.map(|&(_, x)| x).ok_or_else(|| {
                format!("the warehouse map has no {} `{}`", entity.ty.to_lowercase(), entity.name)
            })?;
            Ok(Spot { x, carried: false })
        })?;
        Ok(Warehouse {
            entities,
            base: Base { x: setup.start_x, parked: true, ..Base::default() },
            battery: setup.battery,
            needs_charge: setup.battery < LOW_BATTERY,
            holding: None,
            misaligned_lifts: setup.misaligned_lifts,
            tick: 0,
        })
    }

    /// `At(p)`: the base is parked within [`TOLERANCE`] of `p` (a tote on the forks is not a
    /// place to be at).
    pub fn at(&self, place: EntityId) -> bool {
        self.entities.get(place).is_some_and(|entity| {
            !entity.data.carried && self.base.parked && (self.base.x - entity.data.x).abs() < TOLERANCE
        })
    }

    /// Set the battery level, and the monitor's "charge me" flag with its hysteresis.
    fn set_battery(&mut self, level: f64) {
        self.battery = level.clamp(0.0, 1.0);
        if self.battery < LOW_BATTERY {
            self.needs_charge = true;
        } else if self.battery >= FULL_BATTERY {
            self.needs_charge = false;
        }
    }

    /// Command the base toward `x` (slowing down in time to stop there); whether it has
    /// arrived (then it is parked).
    fn drive_toward(&mut self, x: f64) -> bool {
        let distance = x - self.base.x;
        if distance.abs() < TOLERANCE && self.base.speed == 0.0 {
            self.base.command = 0.0;
            self.base.parked = true;
            return true;
        }
        self.base.parked = false;
        let stopping = (2.0 * SPEED_STEP / TICK * distance.abs()).sqrt();
        let speed = MAX_SPEED.min(stopping).min(distance.abs() / TICK);
        self.base.command = speed.copysign(distance);
        false
    }
}

/// One step of at most [`SPEED_STEP`] from `speed` toward `command` (landing on it exactly).
fn approach(speed: f64, command: f64) -> f64 {
    let change = command - speed;
    if change.abs() <= SPEED_STEP + 1e-9 {
        command
    } else {
        speed + SPEED_STEP.copysign(change)
    }
}

// ANCHOR: drive
/// `Drive(to: Place)`: drive the base to a place. The arguments are entity ids; the place's
/// position is the world's own data for that entity, looked up in its `Entities` table.
#[derive(Default)]
pub struct Drive {
    target: Option<f64>,
    failure: Option<String>,
}

impl Skill<Warehouse> for Drive {
    fn start(&mut self, world: &mut Warehouse, args: &[EntityId]) {
        let place = args.first().and_then(|&id| world.entities.get(id));
        self.target = place.map(|entity| entity.data.x);
        self.failure = match place {
            None => Some("no place to drive to".to_string()),
            Some(entity) if entity.data.carried => Some(format!("{} is on the forks", entity.name)),
            Some(_) => None,
        };
    }

    fn poll(&mut self, world: &mut Warehouse) -> Status {
        match (self.target, &self.failure) {
            (Some(x), None) if world.drive_toward(x) => Status::Success,
            (Some(_), None) => Status::Running,
            _ => Status::Failure,
        }
    }

    /// A request: the base starts braking, and stops over the next ticks.
    fn cancel(&mut self, world: &mut Warehouse) {
        world.base.command = 0.0;
    }

    /// Still rolling: the runtime asks again next tick and starts nothing meanwhile.
    fn poll_cancel(&mut self, world: &mut Warehouse) -> CancelStatus {
        if world.base.speed == 0.0 {
            world.base.parked = true;
            CancelStatus::Cancelled
        } else {
            CancelStatus::Cancelling
        }
    }

    fn failure_reason(&self) -> Option<&str> {
        self.failure.as_deref()
    }
}
// ANCHOR_END: drive

/// `Lift(t: Tote)`: raise the forks under a tote the base stands at.
#[derive(Default)]
pub struct Lift {
    tote: Option<EntityId>,
    remaining: u32,
    failure: Option<String>,
    reason: Option<String>,
}

impl Skill<Warehouse> for Lift {
    fn start(&mut self, world: &mut Warehouse, args: &[EntityId]) {
        self.tote = args.first().copied().filter(|&tote| world.at(tote));
        let name = args.first().and_then(|&id| world.entities.get(id)).map_or("?", |e| e.name.as_str());
        self.failure = if self.tote.is_none() {
            Some(format!("{name} is not in front of the forks"))
        } else if world.misaligned_lifts > 0 {
            world.misaligned_lifts -= 1;
            Some(format!("{name} is misaligned on the forks"))
        } else {
            None
        };
        self.remaining = if self.tote.is_none() { 1 } else { LIFT_TICKS };
    }

    fn poll(&mut self, world: &mut Warehouse) -> Status {
        self.remaining = self.remaining.saturating_sub(1);
        if self.remaining > 0 {
            return Status::Running;
        }
        if let Some(reason) = self.failure.take() {
            self.reason = Some(reason);
            return Status::Failure;
        }
        let Some(tote) = self.tote else { return Status::Failure };
        if let Some(entity) = world.entities.get_mut(tote) {
            entity.data.carried = true;
        }
        world.holding = Some(tote);
        Status::Success
    }

    /// The forks stop where they are: a cancel that takes no time (the default `poll_cancel`).
    fn cancel(&mut self, _world: &mut Warehouse) {
        self.tote = None;
    }

    fn failure_reason(&self) -> Option<&str> {
        self.reason.as_deref()
    }
}

/// `Lower(t: Tote, at: Place)`: set the tote on the forks down where the base stands.
#[derive(Default)]
pub struct Lower {
    tote: Option<EntityId>,
    remaining: u32,
}

impl Skill<Warehouse> for Lower {
    fn start(&mut self, world: &mut Warehouse, args: &[EntityId]) {
        let ready = match args {
            [tote, at] => world.holding == Some(*tote) && world.at(*at),
            _ => false,
        };
        self.tote = args.first().copied().filter(|_| ready);
        self.remaining = LOWER_TICKS;
    }

    fn poll(&mut self, world: &mut Warehouse) -> Status {
        let Some(tote) = self.tote else { return Status::Failure };
        self.remaining = self.remaining.saturating_sub(1);
        if self.remaining > 0 {
            return Status::Running;
        }
        let x = world.base.x;
        if let Some(entity) = world.entities.get_mut(tote) {
            entity.data = Spot { x, carried: false };
        }
        world.holding = None;
        Status::Success
    }

    fn cancel(&mut self, _world: &mut Warehouse) {
        self.tote = None;
    }

    fn failure_reason(&self) -> Option<&str> {
        self.tote.is_none().then_some("no tote on the forks, or not at the place")
    }
}

/// `Charge`: drive to the charger and charge until the battery monitor is satisfied.
/// Cancelled, it brakes as [`Drive`] does.
#[derive(Default)]
pub struct Charge;

impl Skill<Warehouse> for Charge {
    fn start(&mut self, _world: &mut Warehouse, _args: &[EntityId]) {}

    fn poll(&mut self, world: &mut Warehouse) -> Status {
        if !world.drive_toward(CHARGER_X) {
            return Status::Running;
        }
        world.set_battery(world.battery + CHARGE_PER_TICK);
        if !world.needs_charge {
            Status::Success
        } else {
            Status::Running
        }
    }

    fn cancel(&mut self, world: &mut Warehouse) {
        world.base.command = 0.0;
    }

    fn poll_cancel(&mut self, world: &mut Warehouse) -> CancelStatus {
        Drive::default().poll_cancel(world)
    }
}

// ANCHOR: world
impl World for Warehouse {
    fn description(&self) -> String {
        "the warehouse robot".to_string()
    }

    /// What the robot implements, with parameter kinds: the policy's declarations are checked
    /// against these before the first tick.
    fn implemented(&self) -> Implemented {
        Implemented {
            skills: vec![
                Signature::new("Drive", &[("to", "Place")]),
                Signature::new("Lift", &[("t", "Tote")]),
                Signature::new("Lower", &[("t", "Tote"), ("at", "Place")]),
                Signature::new("Charge", &[]),
            ],
            conditions: vec![
                Signature::new("At", &[("p", "Place")]),
                Signature::new("Holding", &[("t", "Tote")]),
                Signature::new("ToteAt", &[("t", "Tote"), ("p", "Place")]),
                Signature::new("Charged", &[]),
            ],
        }
    }

    /// One fresh skill object per ground action of the policy.
    fn maybe_skill(&self, name: &str) -> Option<Box<dyn Skill<Self>>> {
        match name {
            "Drive" => Some(Box::new(Drive::default())),
            "Lift" => Some(Box::new(Lift::default())),
            "Lower" => Some(Box::new(Lower::default())),
            "Charge" => Some(Box::new(Charge)),
            _ => None,
        }
    }

    /// Conditions read the world's state; they never change it.
    fn maybe_condition(&self, name: &str) -> Option<ConditionFn<Self>> {
        match name {
            "At" => Some(Box::new(|w: &Warehouse, args: &[EntityId]| args.first().is_some_and(|&p| w.at(p)))),
            "Holding" => Some(Box::new(|w: &Warehouse, args: &[EntityId]| {
                w.holding.is_some() && w.holding == args.first().copied()
            })),
            "ToteAt" => Some(Box::new(|w: &Warehouse, args: &[EntityId]| match args {
                [tote, place] => match (w.entities.get(*tote), w.entities.get(*place)) {
                    (Some(t), Some(p)) => !t.data.carried && (t.data.x - p.data.x).abs() < TOLERANCE,
                    _ => false,
                },
                _ => false,
            })),
            "Charged" => Some(Box::new(|w: &Warehouse, _: &[EntityId]| !w.needs_charge)),
            _ => None,
        }
    }

    /// One tick of the robot: the base speeds up or brakes toward its command, moves, and uses
    /// battery; a tote on the forks moves with it.
    fn advance(&mut self) {
        self.tick += 1;
        self.base.speed = approach(self.base.speed, self.base.command);
        self.base.x += self.base.speed * TICK;
        self.set_battery(self.battery - self.base.speed.abs() * TICK * DRAIN_PER_METRE);
        let x = self.base.x;
        if let Some(tote) = self.holding.and_then(|tote| self.entities.get_mut(tote)) {
            tote.data.x = x;
        }
    }

    /// The robot's clock, in seconds: `retry`'s backoff and `timeout` are measured on it.
    fn time(&self) -> f64 {
        self.tick as f64 * TICK
    }
}
// ANCHOR_END: world

/// Why a warehouse run could not start.
#[derive(Debug)]
pub enum SetupError {
    /// The map lacks entities the policy names.
    Map(EntitiesError),
    /// The policy uses skills or conditions the robot does not implement as declared.
    Binding(BindingError),
}

impl std::fmt::Display for SetupError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SetupError::Map(error) => write!(f, "{error}"),
            SetupError::Binding(error) => write!(f, "{error}"),
        }
    }
}

impl std::error::Error for SetupError {}

// ANCHOR: run
/// Run `program` as `target` in a warehouse set up as `setup` says, recording into `trace`.
pub fn run(
    program: &Program,
    target: Target,
    setup: &Setup,
    config: &RunConfig,
    trace: &mut dyn TraceSink,
) -> Result<(RunSummary, Warehouse), SetupError> {
    let lowered = program.compiled().lower(target);
    let policy = Policy::from(&lowered);
    let mut world = Warehouse::new(program.model(), setup).map_err(SetupError::Map)?;
    let summary = policyc_runtime::run(&policy, program.model(), &mut world, config, trace)
        .map_err(SetupError::Binding)?;
    Ok((summary, world))
}
// ANCHOR_END: run

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_base_brakes_in_five_ticks_from_top_speed() {
        let mut speed = MAX_SPEED;
        let mut ticks = 0;
        while speed != 0.0 {
            speed = approach(speed, 0.0);
            ticks += 1;
        }
        assert_eq!(ticks, 5);
    }

    #[test]
    fn driving_ends_standing_at_the_target() {
        let program = compile("warehouse.pol", POLICY).expect("compiles");
        let mut world = Warehouse::new(program.model(), &Setup::default()).expect("map");
        let packing = world.entities.by_name("packing").expect("declared").id;
        let mut drive = Drive::default();
        drive.start(&mut world, &[packing]);
        let mut ticks = 0;
        while drive.poll(&mut world) == Status::Running {
            world.advance();
            ticks += 1;
            assert!(ticks < 100, "still driving at x = {}", world.base.x);
        }
        assert!(world.at(packing), "at {} with speed {}", world.base.x, world.base.speed);
    }
}
