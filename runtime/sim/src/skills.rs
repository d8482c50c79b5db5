//! The robot's skills against the physics world, one [`Skill`] implementation each, the
//! same whatever target (BT, FSM, HFSM) runs them.
//!
//! A skill is a small state machine: `start` issues commands to the world (plan a path,
//! move the arm), `poll` watches the world's state after each tick and reports Running,
//! Success or Failure (with a reason), `cancel` stops the base and the arm where they are.
//! The effects follow the declared ones of `stdlib/moma.pol`: Pick leaves the arm holding
//! the cube out in front (`del ArmTucked`); Place and Search put the arm back as it was.

use crate::geometry::Pose2;
use crate::nav::{NavProfile, MOVE_PROFILE, SAFE_MOVE_PROFILE};
use crate::record::EventKind;
use crate::spec::Role;
use crate::world::{ArmConfig, NavStatus, ObjectRef, SignatureSpec, SimWorld, LOCATION, OBJECT};
use policyc_ir::model::EntityId;
use policyc_runtime::skill::{Skill, Status, World};

/// The signature of every skill [`maybe_skill`] implements. `Search` has two arities: the
/// stdlib's `Search(o)` (look for one cube's marker) and the paper's parameterless `Search`
/// (look until the marker of every cube the policy names has been seen).
pub(crate) const SKILLS: &[SignatureSpec] = &[
    ("MoveTo", &[("target", LOCATION)]),
    ("SafeMoveTo", &[("target", LOCATION)]),
    ("Pick", &[("o", OBJECT)]),
    ("Place", &[("o", OBJECT), ("at", LOCATION)]),
    ("TuckArm", &[]),
    ("Search", &[("o", OBJECT)]),
    ("Search", &[]),
    ("Recharge", &[]),
    ("Dock", &[]),
    ("ShutDown", &[]),
];

/// A fresh instance of the skill called `name` (one object serves every arity of the name).
pub(crate) fn maybe_skill(name: &str) -> Option<Box<dyn Skill<SimWorld>>> {
    Some(match name {
        "MoveTo" => Box::new(MoveTo::new("MoveTo", MOVE_PROFILE)),
        "SafeMoveTo" => Box::new(MoveTo::new("SafeMoveTo", SAFE_MOVE_PROFILE)),
        "Pick" => Box::new(Pick::default()),
        "Place" => Box::new(Place::default()),
        "TuckArm" => Box::new(TuckArm::default()),
        "Search" => Box::new(Search::default()),
        "Recharge" => Box::new(Recharge::default()),
        "Dock" => Box::new(Dock::default()),
        "ShutDown" => Box::new(ShutDown::default()),
        _ => return None,
    })
}

/// Bookkeeping every skill shares: the label for the plot, the outcome's reason.
#[derive(Debug, Default)]
struct Run {
    label: &'static str,
    reason: Option<String>,
}

impl Run {
    fn started(&mut self, world: &mut SimWorld, args: &[EntityId]) {
        self.reason = None;
        let names: Vec<String> = args
            .iter()
            .map(|&e| {
                world.object_of(e).map_or_else(|_| "?".to_string(), |o| world.object_name(o).to_string())
            })
            .collect();
        let text = if names.is_empty() {
            self.label.to_string()
        } else {
            format!("{}({})", self.label, names.join(", "))
        };
        world.set_active_skill(Some(self.label));
        world.record(EventKind::SkillStarted, text);
    }

    fn succeed(&mut self, world: &mut SimWorld) -> Status {
        world.set_active_skill(None);
        world.record(EventKind::SkillSucceeded, format!("{} succeeded", self.label));
        Status::Success
    }

    fn fail(&mut self, world: &mut SimWorld, reason: impl Into<String>) -> Status {
        let reason = reason.into();
        world.set_active_skill(None);
        world.record(EventKind::SkillFailed, format!("{} failed: {reason}", self.label));
        self.reason = Some(reason);
        Status::Failure
    }

    fn cancelled(&mut self, world: &mut SimWorld) {
        world.set_active_skill(None);
        world.record(EventKind::SkillCancelled, format!("{} cancelled", self.label));
    }
}

/// A failure decided in `start`, reported by the first `poll`.
fn early(reason: Result<(), String>) -> Option<String> {
    reason.err()
}

// ----- MoveTo / SafeMoveTo -------------------------------------------------------------

/// Drive to where the robot works at the target (a table's or station's working side; for
/// a cube, the side of the table it lies on, facing it), around obstacles.
///
/// It always ends: a goal that something occupies, or a path that an obstacle or a person
/// blocks (the robot boxed in by an obstacle that appeared beside it), is waited for with
/// bounded patience ([`GOAL_PATIENCE`], re-trying every [`RETRY_SECONDS`], as Nav2's wait
/// recovery does) before it fails with "path blocked: the goal stayed occupied for 10 s" or
/// "path blocked: no free path for 10 s"; a path that only fixed bodies block fails at once;
/// a drive that makes no progress for [`STALL_SECONDS`] (the body is stuck, the path leads
/// nowhere) fails with "stalled".
#[derive(Debug)]
pub struct MoveTo {
    run: Run,
    profile: NavProfile,
    failed: Option<String>,
    /// A target cube still falling (just dropped): wait until this time for it to land
    /// before planning, rather than fail because it lies nowhere yet.
    landing: Option<(ObjectRef, f64)>,
    /// The target, for re-planning after a wait.
    target: Option<ObjectRef>,
    /// Waiting for an occupied goal to clear: give up at the first time, try again at the second.
    waiting: Option<(f64, f64)>,
    /// The last pose that counted as progress, and when.
    progress: (Pose2, f64),
}

/// Seconds a MoveTo waits for a falling target cube to land (a drop takes well under one).
const LANDING_WAIT: f64 = 3.0;
/// Seconds a MoveTo waits for an occupied goal to clear before it fails.
pub const GOAL_PATIENCE: f64 = 10.0;
/// While waiting, the goal is checked again this often.
pub const RETRY_SECONDS: f64 = 0.5;
/// A powered drive that moves less than [`PROGRESS_DISTANCE`] (and turns less than
/// [`PROGRESS_YAW`]) for this long has stalled.
pub const STALL_SECONDS: f64 = 5.0;
pub const PROGRESS_DISTANCE: f64 = 0.05;
pub const PROGRESS_YAW: f64 = 0.1;

/// The planner's reason when no path leads to the goal (`nav::NavGrid::plan`).
const NO_PATH: &str = "path blocked";

/// The planner's reason for a goal something stands on (`nav::NavGrid::plan`).
fn goal_occupied(reason: &str) -> bool {
    reason.contains("goal is occupied")
}

impl MoveTo {
    fn new(label: &'static str, profile: NavProfile) -> Self {
        MoveTo {
            run: Run { label, reason: None },
            profile,
            failed: None,
            landing: None,
            target: None,
            waiting: None,
            progress: (Pose2::new(0.0, 0.0, 0.0), 0.0),
        }
    }

    /// Plan and start driving; `first` counts the start for `block-target` disturbances.
    fn begin(&self, world: &mut SimWorld, target: ObjectRef, first: bool) -> Result<(), String> {
        let goal = world.target_pose(target)?;
        if first {
            world.note_move_start(goal);
        }
        world.begin_navigation(goal, self.profile)
    }

    /// An occupied goal, or a path an obstacle or a person blocks: wait for it (until the
    /// patience runs out); anything else fails.
    fn blocked(&mut self, world: &mut SimWorld, reason: String) -> Status {
        world.stop_base();
        let now = world_time(world);
        let wait = if goal_occupied(&reason) {
            Some(("the goal is occupied", "the goal stayed occupied"))
        } else if reason == NO_PATH && world.has_passing_bodies() {
            Some(("something blocks the way", "no free path"))
        } else {
            None
        };
        if let Some((why, gave_up)) = wait {
            let give_up = match self.waiting {
                Some((give_up, _)) => give_up,
                None => {
                    world.record(
                        EventKind::Note,
                        format!("{}: {why}; waiting up to {GOAL_PATIENCE} s", self.run.label),
                    );
                    now + GOAL_PATIENCE
                }
            };
            if now < give_up - 1e-9 {
                self.waiting = Some((give_up, now + RETRY_SECONDS));
                return Status::Running;
            }
            self.waiting = None;
            return self.run.fail(world, format!("path blocked: {gave_up} for {GOAL_PATIENCE} s"));
        }
        self.waiting = None;
        self.run.fail(world, reason)
    }
}

impl Skill<SimWorld> for MoveTo {
    fn start(&mut self, world: &mut SimWorld, args: &[EntityId]) {
        self.run.started(world, args);
        self.landing = None;
        self.waiting = None;
        self.target = None;
        self.progress = (world.robot_pose(), world.time());
        self.failed = early((|| {
            let target = world.arg(args, 0)?;
            self.target = Some(target);
            if let ObjectRef::Cube(c) = target {
                if world.held_cube() != Some(c)
                    && !world.cube_resting(c)
                    && world.target_pose(target).is_err()
                {
                    self.landing = Some((target, world.time() + LANDING_WAIT));
                    return Ok(());
                }
            }
            self.begin(world, target, true)
        })());
    }

    fn poll(&mut self, world: &mut SimWorld) -> Status {
        if let Some(reason) = self.failed.take() {
            // Planning failed at the start: an occupied goal is waited for, the rest fails.
            return self.blocked(world, reason);
        }
        let now = world.time();
        if let Some((target, deadline)) = self.landing {
            let landed = world.target_pose(target).is_ok();
            if !landed && now < deadline {
                return Status::Running;
            }
            self.landing = None;
            self.progress = (world.robot_pose(), now);
            if let Err(reason) = self.begin(world, target, true) {
                return self.blocked(world, reason);
            }
        }
        if let Some((_, retry_at)) = self.waiting {
            if now < retry_at - 1e-9 {
                return Status::Running;
            }
            let Some(target) = self.target else { return self.run.fail(world, "no target") };
            self.progress = (world.robot_pose(), now);
            if let Err(reason) = self.begin(world, target, false) {
                return self.blocked(world, reason);
            }
            self.waiting = None;
            world.record(EventKind::Note, format!("{}: the way is free again", self.run.label));
        }
        match world.navigation() {
            NavStatus::Moving => {
                let pose = world.robot_pose();
                let (mark, since) = self.progress;
                let moved = (pose.position() - mark.position()).norm() >= PROGRESS_DISTANCE
                    || crate::geometry::wrap_angle(pose.yaw - mark.yaw).abs() >= PROGRESS_YAW;
                if moved || !world.base_powered() {
                    // Progress, or a robot that may not move (shut down): the clock restarts.
                    self.progress = (pose, now);
                } else if now - since >= STALL_SECONDS - 1e-9 {
                    world.stop_base();
                    let contact = if world.base_in_contact() { " (the base is in contact)" } else { "" };
                    return self
                        .run
                        .fail(world, format!("stalled: no progress for {STALL_SECONDS} s{contact}"));
                }
                Status::Running
            }
            NavStatus::Arrived => {
                world.stop_base();
                self.run.succeed(world)
            }
            NavStatus::Failed(reason) => self.blocked(world, reason),
        }
    }

    fn cancel(&mut self, world: &mut SimWorld) {
        self.landing = None;
        self.waiting = None;
        world.stop_base();
        self.run.cancelled(world);
    }

    fn failure_reason(&self) -> Option<&str> {
        self.run.reason.as_deref()
    }
}

// ----- Pick ----------------------------------------------------------------------------

#[derive(Debug, Default, PartialEq)]
enum PickPhase {
    #[default]
    Reaching,
    AlreadyHeld,
    /// The grasp slipped: the cube slides out of the fingers until this time, then Pick fails.
    Slipping {
        until: f64,
        reason: String,
    },
    Failed(String),
}

/// Reach for a cube within the arm's reach and grasp it (the cube is attached to the
/// gripper); the arm then lifts it out in front.
#[derive(Debug)]
pub struct Pick {
    run: Run,
    cube: usize,
    phase: PickPhase,
}

impl Default for Pick {
    fn default() -> Self {
        Pick { run: Run { label: "Pick", reason: None }, cube: 0, phase: PickPhase::Reaching }
    }
}

impl Skill<SimWorld> for Pick {
    fn start(&mut self, world: &mut SimWorld, args: &[EntityId]) {
        self.run.started(world, args);
        self.phase = match world.arg(args, 0) {
            Err(reason) => PickPhase::Failed(reason),
            Ok(ObjectRef::Surface(s)) => {
                PickPhase::Failed(format!("`{}` is not a cube", world.object_name(ObjectRef::Surface(s))))
            }
            Ok(ObjectRef::Cube(c)) => {
                self.cube = c;
                if world.held_cube() == Some(c) {
                    PickPhase::AlreadyHeld
                } else if let Some(other) = world.held_cube() {
                    PickPhase::Failed(format!("the gripper already holds `{}`", world.cube_name(other)))
                } else if world.battery_empty() {
                    PickPhase::Failed("battery empty".to_string())
                } else {
                    let p = world.cube_position(c);
                    if world.within_reach(p) {
                        world.begin_reach(p);
                        PickPhase::Reaching
                    } else {
                        PickPhase::Failed("out of reach".to_string())
                    }
                }
            }
        };
    }

    fn poll(&mut self, world: &mut SimWorld) -> Status {
        match std::mem::take(&mut self.phase) {
            PickPhase::Failed(reason) => self.run.fail(world, reason),
            PickPhase::AlreadyHeld => self.run.succeed(world),
            PickPhase::Slipping { until, reason } => {
                if world_time(world) < until - 1e-9 {
                    self.phase = PickPhase::Slipping { until, reason };
                    return Status::Running;
                }
                world.begin_arm(world.arm_home());
                self.run.fail(world, reason)
            }
            PickPhase::Reaching if !world.arm_settled() => {
                self.phase = PickPhase::Reaching;
                if world.battery_empty() {
                    return self.run.fail(world, "battery empty");
                }
                Status::Running
            }
            // `InHand` turns true at the grasp, so Pick succeeds right then; the arm lifts
            // the cube out in front while the next skill runs.
            PickPhase::Reaching => match world.grasp(self.cube) {
                Ok(()) => {
                    world.set_arm_home(ArmConfig::Carry);
                    world.begin_arm(ArmConfig::Carry);
                    self.run.succeed(world)
                }
                Err(reason) => {
                    // A slip takes a moment to show (seeded; none in the fixed set-up).
                    let delay = world.slip_seconds();
                    if delay > 0.0 && reason == "grasp slipped" {
                        self.phase = PickPhase::Slipping { until: world_time(world) + delay, reason };
                        return Status::Running;
                    }
                    world.begin_arm(world.arm_home());
                    self.run.fail(world, reason)
                }
            },
        }
    }

    fn cancel(&mut self, world: &mut SimWorld) {
        // Halted before the grasp: the arm comes back from the reach.
        world.begin_arm(world.arm_home());
        self.run.cancelled(world);
    }

    fn failure_reason(&self) -> Option<&str> {
        self.run.reason.as_deref()
    }
}

// ----- Place ---------------------------------------------------------------------------

#[derive(Debug, Default, PartialEq)]
enum PlacePhase {
    #[default]
    Lowering,
    Settling {
        since: f64,
    },
    Failed(String),
}

/// Longest wait for a released cube to come to rest.
const SETTLE_TIMEOUT: f64 = 5.0;

/// Lower the held cube onto a free spot of the surface within reach and release it (physics
/// settles it); succeeds when the cube lies on the surface. The arm goes back as it was.
#[derive(Debug)]
pub struct Place {
    run: Run,
    cube: usize,
    surface: usize,
    restore: Option<ArmConfig>,
    phase: PlacePhase,
}

impl Default for Place {
    fn default() -> Self {
        Place {
            run: Run { label: "Place", reason: None },
            cube: 0,
            surface: 0,
            restore: None,
            phase: PlacePhase::Lowering,
        }
    }
}

impl Skill<SimWorld> for Place {
    fn start(&mut self, world: &mut SimWorld, args: &[EntityId]) {
        self.run.started(world, args);
        self.phase = (|| {
            let ObjectRef::Cube(c) = world.arg(args, 0)? else {
                return Err("the first argument of Place is not a cube".to_string());
            };
            let at = world.arg(args, 1)?;
            let ObjectRef::Surface(s) = at else {
                return Err(format!("cannot place on `{}`: not a table or station", world.object_name(at)));
            };
            if world.held_cube() != Some(c) {
                return Err(format!("not holding `{}`", world.cube_name(c)));
            }
            if world.battery_empty() {
                return Err("battery empty".to_string());
            }
            let point = world.maybe_place_point(c, s).ok_or("out of reach")?;
            self.cube = c;
            self.surface = s;
            self.restore = Some(world.arm_home());
            world.begin_reach(point);
            Ok(PlacePhase::Lowering)
        })()
        .unwrap_or_else(PlacePhase::Failed);
    }

    fn poll(&mut self, world: &mut SimWorld) -> Status {
        match std::mem::take(&mut self.phase) {
            PlacePhase::Failed(reason) => self.run.fail(world, reason),
            PlacePhase::Lowering if !world.arm_settled() => {
                self.phase = PlacePhase::Lowering;
                if world.battery_empty() {
                    return self.run.fail(world, "battery empty");
                }
                Status::Running
            }
            PlacePhase::Lowering => {
                if world.held_cube() != Some(self.cube) {
                    return self.run.fail(world, "grasp slipped");
                }
                world.release();
                world.begin_arm(self.restore.unwrap_or(ArmConfig::Carry));
                // Set down on the top, the cube rests there at once (`ObjectAt` turns true in
                // this tick); physics settles it from here on.
                if world.object_at(ObjectRef::Cube(self.cube), ObjectRef::Surface(self.surface)) {
                    return self.run.succeed(world);
                }
                self.phase = PlacePhase::Settling { since: world_time(world) };
                Status::Running
            }
            PlacePhase::Settling { since } => {
                let waited = world_time(world) - since;
                let resting = world.cube_resting(self.cube);
                if (world.arm_settled() && resting) || waited >= SETTLE_TIMEOUT {
                    if world.object_at(ObjectRef::Cube(self.cube), ObjectRef::Surface(self.surface)) {
                        self.run.succeed(world)
                    } else {
                        self.run.fail(world, "the cube did not come to rest on the surface")
                    }
                } else {
                    self.phase = PlacePhase::Settling { since };
                    Status::Running
                }
            }
        }
    }

    fn cancel(&mut self, world: &mut SimWorld) {
        world.begin_arm(self.restore.unwrap_or(ArmConfig::Carry));
        self.run.cancelled(world);
    }

    fn failure_reason(&self) -> Option<&str> {
        self.run.reason.as_deref()
    }
}

fn world_time(world: &SimWorld) -> f64 {
    policyc_runtime::skill::World::time(world)
}

// ----- TuckArm -------------------------------------------------------------------------

/// Fold the arm into its compact configuration (a held cube stays in the gripper).
#[derive(Debug)]
pub struct TuckArm {
    run: Run,
    failed: Option<String>,
}

impl Default for TuckArm {
    fn default() -> Self {
        TuckArm { run: Run { label: "TuckArm", reason: None }, failed: None }
    }
}

impl Skill<SimWorld> for TuckArm {
    fn start(&mut self, world: &mut SimWorld, args: &[EntityId]) {
        self.run.started(world, args);
        self.failed = world.battery_empty().then(|| "battery empty".to_string());
        if self.failed.is_none() {
            world.begin_arm(ArmConfig::Tucked);
            world.set_tuck_unacknowledged(true);
        }
    }

    fn poll(&mut self, world: &mut SimWorld) -> Status {
        if let Some(reason) = self.failed.take() {
            return self.run.fail(world, reason);
        }
        if world.arm_settled() && world.arm_config() == ArmConfig::Tucked {
            world.set_tuck_unacknowledged(false);
            world.set_arm_home(ArmConfig::Tucked);
            self.run.succeed(world)
        } else if world.battery_empty() {
            self.run.fail(world, "battery empty")
        } else {
            Status::Running
        }
    }

    fn cancel(&mut self, world: &mut SimWorld) {
        // The arm goes on folding: a half-tucked arm is no use to anyone.
        world.set_tuck_unacknowledged(false);
        self.run.cancelled(world);
    }

    fn failure_reason(&self) -> Option<&str> {
        self.run.reason.as_deref()
    }
}

// ----- Search --------------------------------------------------------------------------

#[derive(Debug, Default, PartialEq)]
enum SearchPhase {
    #[default]
    Driving,
    Looking {
        since: f64,
    },
    Failed(String),
    Done,
}

/// Seconds the camera looks at a table before the markers are read.
const INSPECT_SECONDS: f64 = 0.5;

/// Visit the fetch tables' viewpoints (nearest first), look at each with the wrist camera,
/// and stop when the targets' markers are seen (markers of other cubes seen on the way are
/// found too). `Search(o)` targets one cube; the paper's parameterless `Search` every cube the
/// policy names. Fails with "marker not found" ("markers not found") after the last viewpoint.
#[derive(Debug)]
pub struct Search {
    run: Run,
    /// The cubes whose markers this call looks for.
    targets: Vec<usize>,
    /// The tour: a surface and the pose to look at it from.
    viewpoints: Vec<(usize, Pose2)>,
    next: usize,
    restore: ArmConfig,
    phase: SearchPhase,
}

impl Default for Search {
    fn default() -> Self {
        Search {
            run: Run { label: "Search", reason: None },
            targets: Vec::new(),
            viewpoints: Vec::new(),
            next: 0,
            restore: ArmConfig::Tucked,
            phase: SearchPhase::Driving,
        }
    }
}

impl Search {
    /// Drive to the next viewpoint, skipping those the base cannot reach now.
    fn drive_to_next(&mut self, world: &mut SimWorld) -> SearchPhase {
        while self.next < self.viewpoints.len() {
            let (_, goal) = self.viewpoints[self.next];
            self.next += 1;
            if world.begin_navigation(goal, MOVE_PROFILE).is_ok() {
                return SearchPhase::Driving;
            }
        }
        SearchPhase::Failed(self.not_found(world))
    }

    fn all_found(&self, world: &SimWorld) -> bool {
        self.targets.iter().all(|&c| world.found(ObjectRef::Cube(c)))
    }

    /// "marker not found" (one target) or "markers not found" (several): a fixed reason, so
    /// summaries and batch records count Search failures as one kind. The cubes still unseen
    /// are named in the world's event log (`--plot`), not in the reason.
    fn not_found(&self, world: &mut SimWorld) -> String {
        if self.targets.len() <= 1 {
            return "marker not found".to_string();
        }
        let missing: Vec<String> = self
            .targets
            .iter()
            .filter(|&&c| !world.found(ObjectRef::Cube(c)))
            .map(|&c| format!("`{}`", world.object_name(ObjectRef::Cube(c))))
            .collect();
        world.record(EventKind::Note, format!("Search: not seen: {}", missing.join(", ")));
        "markers not found".to_string()
    }
}

impl Skill<SimWorld> for Search {
    fn start(&mut self, world: &mut SimWorld, args: &[EntityId]) {
        self.run.started(world, args);
        self.next = 0;
        self.restore = world.arm_home();
        let targets = if args.is_empty() {
            Ok(world.bound_cubes())
        } else {
            match world.arg(args, 0) {
                Err(reason) => Err(reason),
                Ok(ObjectRef::Surface(_)) => Err("Search looks for a cube's marker".to_string()),
                Ok(ObjectRef::Cube(c)) => Ok(vec![c]),
            }
        };
        self.phase = match targets {
            Err(reason) => SearchPhase::Failed(reason),
            Ok(targets) => {
                self.targets = targets;
                if self.all_found(world) {
                    SearchPhase::Done
                } else {
                    // Greedy nearest-first tour from where the robot stands: tables not yet
                    // looked at first, then the others again.
                    let lab = std::sync::Arc::clone(world.lab());
                    let mut from = world.robot_pose().position();
                    self.viewpoints.clear();
                    for inspected in [false, true] {
                        let mut left: Vec<(usize, Pose2)> = lab
                            .surfaces_with(Role::Fetch)
                            .filter(|&s| world.was_inspected(s) == inspected)
                            .map(|s| (s, lab.viewpoint(s)))
                            .collect();
                        while !left.is_empty() {
                            let (i, _) =
                                left.iter().enumerate().fold((0, f64::INFINITY), |(bi, bd), (i, (_, v))| {
                                    let d = (v.position() - from).norm();
                                    if d < bd - 1e-12 {
                                        (i, d)
                                    } else {
                                        (bi, bd)
                                    }
                                });
                            let v = left.remove(i);
                            from = v.1.position();
                            self.viewpoints.push(v);
                        }
                    }
                    self.drive_to_next(world)
                }
            }
        };
    }

    fn poll(&mut self, world: &mut SimWorld) -> Status {
        match std::mem::take(&mut self.phase) {
            SearchPhase::Failed(reason) => {
                world.stop_base();
                self.run.fail(world, reason)
            }
            SearchPhase::Done => self.run.succeed(world),
            SearchPhase::Driving => match world.navigation() {
                NavStatus::Moving => {
                    self.phase = SearchPhase::Driving;
                    Status::Running
                }
                NavStatus::Arrived => {
                    world.stop_base();
                    world.begin_arm(ArmConfig::Look);
                    self.phase = SearchPhase::Looking { since: f64::INFINITY };
                    Status::Running
                }
                NavStatus::Failed(_) if world.battery_empty() => self.run.fail(world, "battery empty"),
                NavStatus::Failed(_) => match self.drive_to_next(world) {
                    SearchPhase::Failed(reason) => self.run.fail(world, reason),
                    phase => {
                        self.phase = phase;
                        Status::Running
                    }
                },
            },
            SearchPhase::Looking { since } => {
                let now = world_time(world);
                if !world.arm_settled() {
                    self.phase = SearchPhase::Looking { since };
                    return Status::Running;
                }
                if since == f64::INFINITY {
                    self.phase = SearchPhase::Looking { since: now };
                    return Status::Running;
                }
                if now - since + 1e-9 < INSPECT_SECONDS {
                    self.phase = SearchPhase::Looking { since };
                    return Status::Running;
                }
                world.look_for_markers();
                if let Some(&(surface, _)) = self.next.checked_sub(1).and_then(|i| self.viewpoints.get(i)) {
                    world.note_inspected(surface);
                }
                if self.all_found(world) {
                    // `Found` is true from this tick: succeed now, the arm folds back meanwhile.
                    world.begin_arm(self.restore);
                    return self.run.succeed(world);
                }
                self.phase = self.drive_to_next(world);
                if let SearchPhase::Failed(reason) = std::mem::take(&mut self.phase) {
                    world.begin_arm(self.restore);
                    return self.run.fail(world, reason);
                }
                Status::Running
            }
        }
    }

    fn cancel(&mut self, world: &mut SimWorld) {
        world.stop_base();
        world.begin_arm(self.restore);
        self.run.cancelled(world);
    }

    fn failure_reason(&self) -> Option<&str> {
        self.run.reason.as_deref()
    }
}

// ----- Recharge ------------------------------------------------------------------------

#[derive(Debug, Default, PartialEq)]
enum RechargePhase {
    #[default]
    Driving,
    Charging,
    Failed(String),
}

/// Drive to the recharge station (the nearest, if several) and refill the battery there
/// over time; succeeds when it is full.
#[derive(Debug)]
pub struct Recharge {
    run: Run,
    phase: RechargePhase,
}

impl Default for Recharge {
    fn default() -> Self {
        Recharge { run: Run { label: "Recharge", reason: None }, phase: RechargePhase::Driving }
    }
}

/// The surface with `role` nearest to the robot's current position.
fn nearest_with(world: &SimWorld, role: Role) -> Option<usize> {
    let lab = world.lab();
    let here = world.robot_pose().position();
    lab.surfaces_with(role)
        .fold(None, |best: Option<(usize, f64)>, s| {
            let d = (lab.approach_pose(s).position() - here).norm();
            match best {
                Some((_, bd)) if bd <= d => best,
                _ => Some((s, d)),
            }
        })
        .map(|(s, _)| s)
}

impl Skill<SimWorld> for Recharge {
    fn start(&mut self, world: &mut SimWorld, args: &[EntityId]) {
        self.run.started(world, args);
        self.phase = match nearest_with(world, Role::Recharge) {
            None => RechargePhase::Failed("no recharge station in this world".to_string()),
            Some(s) => {
                let goal = world.lab().approach_pose(s);
                match world.begin_navigation(goal, MOVE_PROFILE) {
                    Ok(()) => RechargePhase::Driving,
                    Err(reason) => RechargePhase::Failed(reason),
                }
            }
        };
    }

    fn poll(&mut self, world: &mut SimWorld) -> Status {
        match std::mem::take(&mut self.phase) {
            RechargePhase::Failed(reason) => self.run.fail(world, reason),
            RechargePhase::Driving => match world.navigation() {
                NavStatus::Moving => {
                    self.phase = RechargePhase::Driving;
                    Status::Running
                }
                NavStatus::Arrived => {
                    world.stop_base();
                    world.begin_charging();
                    self.phase = RechargePhase::Charging;
                    Status::Running
                }
                NavStatus::Failed(reason) => {
                    world.stop_base();
                    self.run.fail(world, reason)
                }
            },
            RechargePhase::Charging => {
                if world.battery() >= 1.0 - 1e-9 {
                    world.stop_charging();
                    world.note_recharged();
                    self.run.succeed(world)
                } else {
                    self.phase = RechargePhase::Charging;
                    Status::Running
                }
            }
        }
    }

    fn cancel(&mut self, world: &mut SimWorld) {
        world.stop_base();
        self.run.cancelled(world);
    }

    fn failure_reason(&self) -> Option<&str> {
        self.run.reason.as_deref()
    }
}

// ----- Dock ----------------------------------------------------------------------------

#[derive(Debug, Default, PartialEq)]
enum DockPhase {
    #[default]
    Approaching,
    Docking,
    Failed(String),
}

/// The last centimetres of docking are driven slowly and straight.
const DOCK_SPEED: f64 = 0.1;

/// Drive to the inspection table and dock at it (closer than the working distance).
#[derive(Debug)]
pub struct Dock {
    run: Run,
    table: usize,
    phase: DockPhase,
}

impl Default for Dock {
    fn default() -> Self {
        Dock { run: Run { label: "Dock", reason: None }, table: 0, phase: DockPhase::Approaching }
    }
}

impl Skill<SimWorld> for Dock {
    fn start(&mut self, world: &mut SimWorld, args: &[EntityId]) {
        self.run.started(world, args);
        self.phase = match nearest_with(world, Role::Dock) {
            None => DockPhase::Failed("no inspection table (a dock) in this world".to_string()),
            Some(s) => {
                self.table = s;
                let goal = world.lab().approach_pose(s);
                match world.begin_navigation(goal, MOVE_PROFILE) {
                    Ok(()) => DockPhase::Approaching,
                    Err(reason) => DockPhase::Failed(reason),
                }
            }
        };
    }

    fn poll(&mut self, world: &mut SimWorld) -> Status {
        match std::mem::take(&mut self.phase) {
            DockPhase::Failed(reason) => self.run.fail(world, reason),
            phase @ (DockPhase::Approaching | DockPhase::Docking) => match world.navigation() {
                NavStatus::Moving => {
                    self.phase = phase;
                    Status::Running
                }
                NavStatus::Arrived if phase == DockPhase::Approaching => {
                    let dock = world.lab().dock_pose(self.table);
                    world.begin_straight(dock, DOCK_SPEED);
                    self.phase = DockPhase::Docking;
                    Status::Running
                }
                NavStatus::Arrived => {
                    world.stop_base();
                    world.set_docked();
                    self.run.succeed(world)
                }
                NavStatus::Failed(reason) => {
                    world.stop_base();
                    self.run.fail(world, reason)
                }
            },
        }
    }

    fn cancel(&mut self, world: &mut SimWorld) {
        world.stop_base();
        self.run.cancelled(world);
    }

    fn failure_reason(&self) -> Option<&str> {
        self.run.reason.as_deref()
    }
}

// ----- ShutDown ------------------------------------------------------------------------

/// Seconds to stop and power down.
const SHUTDOWN_SECONDS: f64 = 1.0;

/// Stop all motion and power down; while the emergency stop is pressed the robot stays
/// down (skills started meanwhile wait), and it powers up again when it is released.
#[derive(Debug)]
pub struct ShutDown {
    run: Run,
    since: f64,
}

impl Default for ShutDown {
    fn default() -> Self {
        ShutDown { run: Run { label: "ShutDown", reason: None }, since: 0.0 }
    }
}

impl Skill<SimWorld> for ShutDown {
    fn start(&mut self, world: &mut SimWorld, args: &[EntityId]) {
        self.run.started(world, args);
        world.stop_base();
        world.freeze_arm();
        self.since = world_time(world);
    }

    fn poll(&mut self, world: &mut SimWorld) -> Status {
        if world_time(world) - self.since + 1e-9 >= SHUTDOWN_SECONDS {
            world.shut_down();
            self.run.succeed(world)
        } else {
            Status::Running
        }
    }

    fn cancel(&mut self, world: &mut SimWorld) {
        self.run.cancelled(world);
    }

    fn failure_reason(&self) -> Option<&str> {
        self.run.reason.as_deref()
    }
}
