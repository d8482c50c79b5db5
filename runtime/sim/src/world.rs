//! The simulated world: rapier physics for the cubes and fixed bodies, a kinematic robot
//! (omnidirectional base, arm with gripper, wrist camera), the battery, the scenario's
//! disturbances, and the binding of the policy's entities to objects by name.
//!
//! Time advances in ticks of [`TICK`] seconds; a tick is [`SUBSTEPS`] physics steps. The
//! robot is kinematic: its base follows planned paths and its arm interpolates between
//! configurations, so neither is part of the contact solver. Cubes are dynamic bodies that
//! sleep while they rest; while every cube sleeps the physics step is skipped (nothing can
//! move), which is what makes runs fast. A held cube is kinematic and rides in the gripper.

use crate::geometry::{Footprint, Point, Pose2};
use crate::lab::Lab;
use crate::nav::{NavProfile, TemporaryObstacle, MOVE_PROFILE};
use crate::record::{EventKind, LiveStatus, Recorder, RunStats};
use crate::scenario::{BatteryWhen, Disturbance, MoveWhen, Scenario, ScenarioError};
use crate::skills;
use crate::spec::{FileError, Role};
use policyc_ir::model::{EntityId, Model};
use policyc_runtime::rng::SplitMix64;
use policyc_runtime::skill::{ConditionFn, Implemented, Signature, Skill, World};
use rapier3d::prelude::*;
use std::fmt;
use std::sync::Arc;

/// Seconds of simulated time per tick of the policy.
pub const TICK: f64 = 0.1;
/// Mixed into the episode seed before it seeds the disturbance generator.
const SEED_SALT: u64 = 0x5DEE_CE66_D1CE_4E5B;
/// Physics steps per tick.
pub const SUBSTEPS: usize = 6;

/// RobotAt holds within this distance (m) and heading error (rad) of the target pose.
pub const POSITION_TOLERANCE: f64 = 0.08;
pub const YAW_TOLERANCE: f64 = 0.15;
/// The base controller stops this close to the goal.
const ARRIVE_POSITION: f64 = 0.02;
const ARRIVE_YAW: f64 = 0.03;

/// The arm's shoulder in the base frame (x forward, z up) and its reach from there.
pub const SHOULDER: [f64; 3] = [0.25, 0.0, 0.5];
pub const REACH: f64 = 0.9;
/// The arm moves its gripper at this speed; every motion takes at least `ARM_MIN_SECONDS`.
const ARM_SPEED: f64 = 0.4;
const ARM_MIN_SECONDS: f64 = 0.8;

/// The wrist camera: field of view and range for marker detection.
pub const CAMERA_HFOV_DEG: f64 = 70.0;
pub const CAMERA_VFOV_DEG: f64 = 55.0;
pub const CAMERA_PITCH_DEG: f64 = -35.0;
pub const CAMERA_RANGE: f64 = 3.5;

/// A cube rests when it moves slower than this (m/s, rad/s).
const REST_LINEAR: f32 = 0.05;
const REST_ANGULAR: f32 = 0.5;

/// The named configurations of the arm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ArmConfig {
    /// Compact, for driving (`ArmTucked`).
    Tucked,
    /// Holding the gripper out in front, as after a grasp.
    Carry,
    /// The wrist camera looking ahead and down at a table (Search).
    Look,
    /// The gripper at a point of the base frame (reaching for a grasp or a place).
    Reach([f64; 3]),
}

impl ArmConfig {
    fn gripper(self) -> [f64; 3] {
        match self {
            ArmConfig::Tucked => [0.48, 0.0, 0.7],
            ArmConfig::Carry => [0.6, 0.0, 0.9],
            ArmConfig::Look => [0.4, 0.0, 1.25],
            ArmConfig::Reach(p) => p,
        }
    }
}

#[derive(Clone, Debug)]
struct Arm {
    from: [f64; 3],
    target: ArmConfig,
    elapsed: f64,
    duration: f64,
}

impl Arm {
    fn gripper(&self) -> [f64; 3] {
        let t = if self.duration > 0.0 { (self.elapsed / self.duration).min(1.0) } else { 1.0 };
        let to = self.target.gripper();
        [0, 1, 2].map(|i| self.from[i] + (to[i] - self.from[i]) * t)
    }

    fn settled(&self) -> bool {
        self.elapsed >= self.duration
    }
}

/// What the base is doing.
#[derive(Clone, Debug)]
enum Base {
    Idle,
    Driving(Drive),
    Arrived,
    Failed(String),
}

#[derive(Clone, Debug)]
struct Drive {
    waypoints: Vec<Point>,
    next: usize,
    goal: Pose2,
    profile: NavProfile,
    /// Temporary obstacles' version the path was checked against.
    checked_version: u64,
    /// A straight final approach (docking): no replanning, it ends at the goal.
    straight: bool,
}

/// Progress of a navigation, as skills see it.
#[derive(Clone, Debug, PartialEq)]
pub enum NavStatus {
    Moving,
    Arrived,
    Failed(String),
}

#[derive(Debug)]
struct Robot {
    pose: Pose2,
    arm: Arm,
    base: Base,
    held: Option<usize>,
    battery: f64,
    docked: bool,
    charging: bool,
    shut_down: bool,
    /// Distance driven since the current grasp, and whether this carry drops the cube.
    carried: f64,
    drop_after: Option<f64>,
    /// The level fell below `battery.low`; only a full recharge clears it (the battery
    /// management's "needs charge" flag, so a robot at 20.1 % does not stop charging).
    needs_charge: bool,
    /// TuckArm started a motion it has not yet seen finish: `ArmTucked` waits for it, so the
    /// condition turns true in the same tick the skill succeeds.
    tuck_unacknowledged: bool,
    /// The configuration the arm rests in between manipulations: Tucked, or Carry after a
    /// grasp. Place and Search move the arm and bring it back here.
    arm_home: ArmConfig,
}

#[derive(Debug)]
struct CubeBody {
    body: RigidBodyHandle,
    collider: ColliderHandle,
    size: f64,
    found: bool,
    /// The surface it has been resting on, and since when.
    resting_since: Option<(usize, f64)>,
}

#[derive(Debug)]
struct ObstacleBody {
    footprint: Footprint,
    collider: ColliderHandle,
    until: f64,
}

/// A scheduled obstacle of a `block-target` disturbance.
#[derive(Debug)]
struct PendingObstacle {
    at: f64,
    footprint: Footprint,
    duration: f64,
}

#[derive(Debug)]
struct ActiveDisturbance {
    disturbance: Disturbance,
    fired: bool,
}

/// What a policy entity names in the world.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObjectRef {
    Surface(usize),
    Cube(usize),
}

/// Policy entities that name nothing in the world.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BindError {
    pub world: String,
    pub unknown: Vec<String>,
    pub offered: Vec<String>,
}

impl fmt::Display for BindError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let quoted: Vec<String> = self.unknown.iter().map(|n| format!("`{n}`")).collect();
        write!(
            f,
            "the world `{}` has no object named {}; it offers: {}",
            self.world,
            quoted.join(", "),
            self.offered.join(", ")
        )
    }
}

impl std::error::Error for BindError {}

/// The physics world the policy runs against. Implements [`World`].
pub struct SimWorld {
    lab: Arc<Lab>,
    physics: PhysicsWorld,
    cubes: Vec<CubeBody>,
    robot: Robot,
    obstacles: Vec<ObstacleBody>,
    pending_obstacles: Vec<PendingObstacle>,
    obstacle_version: u64,
    disturbances: Vec<ActiveDisturbance>,
    rng: SplitMix64,
    emergency_until: Option<f64>,
    bindings: Vec<Option<ObjectRef>>,
    time: f64,
    ticks: u64,
    /// Some body moved outside a physics step, so scene queries must refresh first.
    queries_stale: bool,
    /// Per surface: Search has looked at it since the last time a cube moved off a table
    /// (a drop, a person), so a later Search goes to the others first.
    inspected: Vec<bool>,
    active_skill: Option<&'static str>,
    move_starts: u32,
    grasp_attempts: u32,
    carries: u32,
    recorder: Recorder,
    stats: RunStats,
    scenario_name: String,
}

impl fmt::Debug for SimWorld {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SimWorld")
            .field("world", &self.lab.spec.name)
            .field("scenario", &self.scenario_name)
            .field("time", &self.time)
            .field("robot", &self.robot.pose)
            .finish_non_exhaustive()
    }
}

fn v3(x: f64, y: f64, z: f64) -> Vector {
    Vector::new(x as f32, y as f32, z as f32)
}

fn yaw_pose(x: f64, y: f64, z: f64, yaw: f64) -> Pose {
    Pose::from_parts(v3(x, y, z), Rotation::from_rotation_z(yaw as f32))
}

impl SimWorld {
    /// A fresh episode in `lab` under `scenario`; `seed` drives seeded disturbances.
    /// Names in the scenario (cubes, tables) are checked against the world here.
    pub fn new(lab: Arc<Lab>, scenario: &Scenario, seed: u64) -> Result<SimWorld, ScenarioError> {
        for entry in &scenario.disturbances {
            let fail =
                |message: String| FileError { origin: scenario.origin.clone(), line: entry.line, message };
            let offered = || lab.spec.object_names().join(", ");
            if let Disturbance::MoveCube { cube, to, when } = &entry.disturbance {
                if lab.spec.maybe_cube(cube).is_none() {
                    return Err(fail(format!(
                        "the world `{}` has no cube `{cube}`; it offers: {}",
                        lab.spec.name,
                        offered()
                    )));
                }
                if to != "any" && lab.spec.maybe_surface(to).is_none() {
                    return Err(fail(format!(
                        "the world `{}` has no table or station `{to}`; it offers: {}",
                        lab.spec.name,
                        offered()
                    )));
                }
                if let MoveWhen::AfterRestingAt { surface, .. } = when {
                    if lab.spec.maybe_surface(surface).is_none() {
                        return Err(fail(format!(
                            "the world `{}` has no table or station `{surface}`; it offers: {}",
                            lab.spec.name,
                            offered()
                        )));
                    }
                }
            }
        }

        let spec = &lab.spec;
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = (TICK / SUBSTEPS as f64) as f32;
        let (w, d) = (spec.room_size.x, spec.room_size.y);
        physics.colliders.insert(
            ColliderBuilder::cuboid((w / 2.0 + 1.0) as f32, (d / 2.0 + 1.0) as f32, 0.05)
                .translation(v3(0.0, 0.0, -0.05))
                .friction(0.8),
        );
        let fixed_box = |f: &Footprint, height: f64| {
            ColliderBuilder::cuboid(f.half.x as f32, f.half.y as f32, (height / 2.0) as f32)
                .position(yaw_pose(f.center.x, f.center.y, height / 2.0, f.yaw))
                .friction(0.8)
        };
        for wall in spec.room_walls() {
            physics.colliders.insert(fixed_box(&wall, spec.wall_height));
        }
        for wall in &spec.walls {
            physics.colliders.insert(fixed_box(&wall.footprint, wall.height));
        }
        for surface in &spec.surfaces {
            physics.colliders.insert(fixed_box(&surface.footprint, surface.height));
        }
        let mut cubes = Vec::new();
        for cube in &spec.cubes {
            let top = spec
                .surfaces
                .iter()
                .find(|s| s.footprint.contains(cube.position, cube.size / 2.0))
                .map_or(0.0, |s| s.height);
            // Placed exactly at rest on the surface, so they start asleep and cost nothing.
            let body = physics.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(yaw_pose(cube.position.x, cube.position.y, top + cube.size / 2.0, cube.yaw))
                    .sleeping(true),
            );
            let half = (cube.size / 2.0) as f32;
            let collider = physics.colliders.insert_with_parent(
                ColliderBuilder::cuboid(half, half, half).density(800.0).friction(0.8).restitution(0.0),
                body,
                &mut physics.bodies,
            );
            cubes.push(CubeBody { body, collider, size: cube.size, found: false, resting_since: None });
        }

        let robot = Robot {
            pose: spec.robot_start,
            arm: Arm {
                from: ArmConfig::Tucked.gripper(),
                target: ArmConfig::Tucked,
                elapsed: 0.0,
                duration: 0.0,
            },
            base: Base::Idle,
            held: None,
            battery: spec.battery.initial,
            docked: false,
            charging: false,
            shut_down: false,
            carried: 0.0,
            drop_after: None,
            needs_charge: spec.battery.initial < spec.battery.low,
            tuck_unacknowledged: false,
            arm_home: ArmConfig::Tucked,
        };
        let stats =
            RunStats { battery_final: robot.battery, battery_min: robot.battery, ..RunStats::default() };
        let mut world = SimWorld {
            lab: Arc::clone(&lab),
            physics,
            cubes,
            robot,
            obstacles: Vec::new(),
            pending_obstacles: Vec::new(),
            obstacle_version: 0,
            disturbances: scenario
                .disturbances
                .iter()
                .map(|e| ActiveDisturbance { disturbance: e.disturbance.clone(), fired: false })
                .collect(),
            // Salted so the simulator's draws differ from a symbolic world's with the same seed.
            rng: SplitMix64::new(seed ^ SEED_SALT),
            emergency_until: None,
            bindings: Vec::new(),
            time: 0.0,
            ticks: 0,
            queries_stale: true,
            inspected: vec![false; lab.spec.surfaces.len()],
            active_skill: None,
            move_starts: 0,
            grasp_attempts: 0,
            carries: 0,
            recorder: Recorder::default(),
            stats,
            scenario_name: scenario.name.clone(),
        };
        let pose = world.robot.pose;
        world.recorder.sample(0.0, &pose, None);
        Ok(world)
    }

    /// The default lab in the nominal scenario (tests, examples).
    pub fn default_lab() -> Result<SimWorld, FileError> {
        SimWorld::new(Lab::default_lab()?, &Scenario::nominal(), 0)
    }

    // ----- binding ---------------------------------------------------------------------

    /// Bind the model's entities to world objects by name (entity id = index).
    pub fn bind(&mut self, model: &Model) -> Result<(), BindError> {
        let names: Vec<&str> = model.entities.iter().map(|e| e.name.as_str()).collect();
        self.bind_names(&names).map(|_| ())
    }

    /// Bind entity ids `0..names.len()` to the objects with those names; returns the ids.
    /// Every unknown name is listed in the error, with the names the world offers.
    pub fn bind_names(&mut self, names: &[&str]) -> Result<Vec<EntityId>, BindError> {
        let mut unknown = Vec::new();
        let mut bindings = Vec::with_capacity(names.len());
        for name in names {
            let object = self.maybe_object(name);
            if object.is_none() {
                unknown.push(name.to_string());
            }
            bindings.push(object);
        }
        if !unknown.is_empty() {
            return Err(BindError {
                world: self.lab.spec.name.clone(),
                unknown,
                offered: self.lab.spec.object_names(),
            });
        }
        self.bindings = bindings;
        Ok((0..names.len()).map(|i| EntityId(i as u32)).collect())
    }

    /// The object called `name` (a table, a station, a cube or a cube's alias).
    pub fn maybe_object(&self, name: &str) -> Option<ObjectRef> {
        let spec = &self.lab.spec;
        spec.maybe_surface(name)
            .map(ObjectRef::Surface)
            .or_else(|| spec.maybe_cube(name).map(ObjectRef::Cube))
    }

    pub(crate) fn object_of(&self, entity: EntityId) -> Result<ObjectRef, String> {
        self.bindings
            .get(entity.index())
            .copied()
            .flatten()
            .ok_or_else(|| format!("entity #{} is not bound to a world object", entity.index()))
    }

    /// The argument `i` of a skill or condition, bound.
    pub(crate) fn arg(&self, args: &[EntityId], i: usize) -> Result<ObjectRef, String> {
        let entity = args.get(i).ok_or_else(|| format!("missing argument {}", i + 1))?;
        self.object_of(*entity)
    }

    pub fn object_name(&self, object: ObjectRef) -> &str {
        match object {
            ObjectRef::Surface(s) => &self.lab.spec.surfaces[s].name,
            ObjectRef::Cube(c) => &self.lab.spec.cubes[c].name,
        }
    }

    // ----- state queries ---------------------------------------------------------------

    pub fn lab(&self) -> &Arc<Lab> {
        &self.lab
    }

    pub fn robot_pose(&self) -> Pose2 {
        self.robot.pose
    }

    pub fn battery(&self) -> f64 {
        self.robot.battery
    }

    pub fn held_cube(&self) -> Option<usize> {
        self.robot.held
    }

    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Centre of cube `c` in the world.
    pub fn cube_position(&self, c: usize) -> [f64; 3] {
        let t = self.physics.bodies[self.cubes[c].body].translation();
        [t.x as f64, t.y as f64, t.z as f64]
    }

    fn cube_point(&self, c: usize) -> Point {
        let [x, y, _] = self.cube_position(c);
        Point::new(x, y)
    }

    /// Is the cube lying still (and not in the gripper)?
    pub fn cube_resting(&self, c: usize) -> bool {
        if self.robot.held == Some(c) {
            return false;
        }
        let body = &self.physics.bodies[self.cubes[c].body];
        body.is_sleeping() || (body.linvel().length() < REST_LINEAR && body.angvel().length() < REST_ANGULAR)
    }

    /// The surface the cube lies on (its centre over the top, its bottom at the top's height).
    pub fn surface_under_cube(&self, c: usize) -> Option<usize> {
        let [x, y, z] = self.cube_position(c);
        let half = self.cubes[c].size / 2.0;
        self.lab
            .spec
            .surfaces
            .iter()
            .position(|s| s.footprint.contains(Point::new(x, y), 0.0) && (z - half - s.height).abs() <= half)
    }

    fn cube_on_floor(&self, c: usize) -> bool {
        self.cube_position(c)[2] <= self.cubes[c].size * 1.5
    }

    /// Where the robot stands to work at `object` now; `Err` when it has no such pose.
    pub fn target_pose(&self, object: ObjectRef) -> Result<Pose2, String> {
        match object {
            ObjectRef::Surface(s) => Ok(self.lab.approach_pose(s)),
            ObjectRef::Cube(c) => {
                if self.robot.held == Some(c) {
                    return Err(format!("`{}` is in the gripper", self.lab.spec.cubes[c].name));
                }
                match self.surface_under_cube(c) {
                    Some(s) => Ok(self.lab.pose_facing_on_surface(s, self.cube_point(c))),
                    None if self.cube_on_floor(c) => Ok(self.lab.pose_facing_on_floor(self.cube_point(c))),
                    None => Err(format!(
                        "`{}` is not lying anywhere the robot can reach",
                        self.lab.spec.cubes[c].name
                    )),
                }
            }
        }
    }

    /// `RobotAt(x)`: the base stands still within tolerance of the pose it works at `x` from
    /// (driving past does not count, and a navigation that has arrived counts once its skill
    /// has seen it, so the condition turns true in the tick the skill succeeds). Docked at the
    /// inspection table counts as being at it.
    pub fn robot_at(&self, object: ObjectRef) -> bool {
        if matches!(self.robot.base, Base::Driving(_) | Base::Arrived) {
            return false;
        }
        if let ObjectRef::Surface(s) = object {
            if self.docked()
                && self.lab.spec.surfaces[s].role == Role::Dock
                && self.robot.pose.is_near(&self.lab.dock_pose(s), POSITION_TOLERANCE, YAW_TOLERANCE)
            {
                return true;
            }
        }
        self.target_pose(object).is_ok_and(|t| self.robot.pose.is_near(&t, POSITION_TOLERANCE, YAW_TOLERANCE))
    }

    pub fn in_hand(&self, object: ObjectRef) -> bool {
        matches!(object, ObjectRef::Cube(c) if self.robot.held == Some(c))
    }

    /// `ObjectAt(o, at)`: cube `o` lies still on surface `at`.
    pub fn object_at(&self, cube: ObjectRef, at: ObjectRef) -> bool {
        match (cube, at) {
            (ObjectRef::Cube(c), ObjectRef::Surface(s)) => {
                self.cube_resting(c) && self.surface_under_cube(c) == Some(s)
            }
            _ => false,
        }
    }

    /// `BatteryOk`: the level is at least `battery.low`, and it has been fully recharged
    /// since it last fell below.
    pub fn battery_ok(&self) -> bool {
        !self.robot.needs_charge && self.robot.battery >= self.lab.spec.battery.low
    }

    pub fn found(&self, object: ObjectRef) -> bool {
        matches!(object, ObjectRef::Cube(c) if self.cubes[c].found)
    }

    pub fn docked(&self) -> bool {
        self.robot.docked
    }

    /// `ArmTucked`: the arm's resting configuration is the tucked one (TuckArm has finished
    /// and no grasp has brought it out since). A Place or a Search from a tucked arm moves it
    /// and brings it back, so they do not falsify it — Place may require a tucked arm.
    pub fn arm_tucked(&self) -> bool {
        self.robot.arm_home == ArmConfig::Tucked && !self.robot.tuck_unacknowledged
    }

    pub(crate) fn arm_home(&self) -> ArmConfig {
        self.robot.arm_home
    }

    pub(crate) fn set_arm_home(&mut self, home: ArmConfig) {
        self.robot.arm_home = home;
    }

    pub(crate) fn set_tuck_unacknowledged(&mut self, pending: bool) {
        self.robot.tuck_unacknowledged = pending;
    }

    pub fn emergency_active(&self) -> bool {
        self.emergency_until.is_some()
    }

    /// `Safe`: no emergency stop is pressed, or the robot has shut down for it.
    pub fn safe(&self) -> bool {
        !self.emergency_active() || self.robot.shut_down
    }

    /// Can the robot move this tick (battery left, not shut down for an emergency)?
    fn powered(&self) -> bool {
        self.robot.battery > 0.0 && !(self.robot.shut_down && self.emergency_active())
    }

    pub(crate) fn battery_empty(&self) -> bool {
        self.robot.battery <= 0.0
    }

    /// The gripper's position in the world.
    pub fn gripper_position(&self) -> [f64; 3] {
        let [x, y, z] = self.robot.arm.gripper();
        let p = self.robot.pose.to_world(Point::new(x, y));
        [p.x, p.y, z]
    }

    fn shoulder_world(&self) -> [f64; 3] {
        let p = self.robot.pose.to_world(Point::new(SHOULDER[0], SHOULDER[1]));
        [p.x, p.y, SHOULDER[2]]
    }

    /// Can the arm reach the world point `p` from where the base stands?
    pub fn within_reach(&self, p: [f64; 3]) -> bool {
        let s = self.shoulder_world();
        let local = self.robot.pose.to_local(Point::new(p[0], p[1]));
        let d = ((p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2) + (p[2] - s[2]).powi(2)).sqrt();
        let in_front =
            local.x > SHOULDER[0] - 0.05 && local.y.abs() <= (local.x - SHOULDER[0] + 0.05) * 1.8 + 0.1;
        d <= REACH && in_front && p[2] >= 0.0 && p[2] <= 1.4
    }

    /// A world point in the base frame, for an arm target.
    fn to_base_frame(&self, p: [f64; 3]) -> [f64; 3] {
        let l = self.robot.pose.to_local(Point::new(p[0], p[1]));
        [l.x, l.y, p[2]]
    }

    pub(crate) fn arm_config(&self) -> ArmConfig {
        self.robot.arm.target
    }

    pub(crate) fn arm_settled(&self) -> bool {
        self.robot.arm.settled()
    }

    /// A snapshot for a progress line.
    pub fn live_status(&self) -> LiveStatus {
        let p = self.robot.pose;
        LiveStatus {
            sim_time: self.time,
            battery: self.robot.battery,
            active_skill: self.active_skill,
            pose: [p.x, p.y, p.yaw],
            holding: self.robot.held.map(|c| self.lab.spec.cubes[c].name.clone()),
        }
    }

    /// Summary numbers so far.
    pub fn stats(&self) -> RunStats {
        RunStats {
            sim_time: self.time,
            ticks: self.ticks,
            battery_final: self.robot.battery,
            ..self.stats.clone()
        }
    }

    pub fn recorder(&self) -> &Recorder {
        &self.recorder
    }

    /// A hash of the whole dynamic state (robot, battery, cubes, bit for bit): two runs with
    /// the same seed have the same digest after every tick.
    pub fn state_digest(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut mix = |bits: u64| {
            for byte in bits.to_le_bytes() {
                h ^= byte as u64;
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        };
        let p = self.robot.pose;
        for v in [p.x, p.y, p.yaw, self.robot.battery, self.time] {
            mix(v.to_bits());
        }
        for c in &self.cubes {
            let body = &self.physics.bodies[c.body];
            let t = body.translation();
            let r = body.rotation();
            for v in [t.x, t.y, t.z, r.x, r.y, r.z, r.w] {
                mix(v.to_bits() as u64);
            }
            mix(c.found as u64);
        }
        mix(self.robot.held.map_or(u64::MAX, |c| c as u64));
        h
    }

    // ----- commands used by the skills -------------------------------------------------

    pub(crate) fn set_active_skill(&mut self, skill: Option<&'static str>) {
        self.active_skill = skill;
        let pose = self.robot.pose;
        self.recorder.sample(self.time, &pose, skill);
    }

    pub(crate) fn record(&mut self, kind: EventKind, text: String) {
        let pose = self.robot.pose;
        self.recorder.event(self.time, &pose, kind, text);
    }

    /// Count a MoveTo / SafeMoveTo start (a `block-target` disturbance may pick it).
    pub(crate) fn note_move_start(&mut self, goal: Pose2) {
        self.move_starts += 1;
        let n = self.move_starts;
        let time = self.time;
        let mut scheduled = Vec::new();
        for d in &mut self.disturbances {
            if let Disturbance::BlockTarget { nth_move, delay, duration, size } = d.disturbance {
                if !d.fired && nth_move == n {
                    d.fired = true;
                    scheduled.push(PendingObstacle {
                        at: time + delay,
                        footprint: Footprint::new(goal.position(), Point::new(size, size), 0.0),
                        duration,
                    });
                }
            }
        }
        self.pending_obstacles.extend(scheduled);
    }

    /// Plan a path to `goal` and start driving; undocks and stops charging.
    pub(crate) fn begin_navigation(&mut self, goal: Pose2, profile: NavProfile) -> Result<(), String> {
        self.robot.docked = false;
        self.robot.charging = false;
        if self.battery_empty() {
            self.robot.base = Base::Failed("battery empty".to_string());
            return Err("battery empty".to_string());
        }
        let obstacles = self.temporary_obstacles();
        match self.lab.grid.plan(self.robot.pose.position(), goal, &profile, &obstacles) {
            Ok(waypoints) => {
                self.robot.base = Base::Driving(Drive {
                    waypoints,
                    next: 1,
                    goal,
                    profile,
                    checked_version: self.obstacle_version,
                    straight: false,
                });
                Ok(())
            }
            Err(reason) => {
                self.robot.base = Base::Failed(reason.clone());
                Err(reason)
            }
        }
    }

    /// Drive straight to `goal` at `speed` without planning (the last centimetres of docking).
    pub(crate) fn begin_straight(&mut self, goal: Pose2, speed: f64) {
        let profile = NavProfile { speed, ..MOVE_PROFILE };
        self.robot.base = Base::Driving(Drive {
            waypoints: vec![self.robot.pose.position(), goal.position()],
            next: 1,
            goal,
            profile,
            checked_version: self.obstacle_version,
            straight: true,
        });
    }

    pub(crate) fn navigation(&self) -> NavStatus {
        match &self.robot.base {
            Base::Idle | Base::Driving(_) => NavStatus::Moving,
            Base::Arrived => NavStatus::Arrived,
            Base::Failed(reason) => NavStatus::Failed(reason.clone()),
        }
    }

    pub(crate) fn stop_base(&mut self) {
        self.robot.base = Base::Idle;
        self.robot.charging = false;
    }

    pub(crate) fn set_docked(&mut self) {
        self.robot.docked = true;
    }

    pub(crate) fn begin_charging(&mut self) {
        self.robot.charging = true;
    }

    pub(crate) fn stop_charging(&mut self) {
        self.robot.charging = false;
    }

    pub(crate) fn note_recharged(&mut self) {
        self.robot.needs_charge = false;
        self.stats.recharges += 1;
        self.record(EventKind::Note, "battery recharged".to_string());
    }

    pub(crate) fn shut_down(&mut self) {
        self.robot.base = Base::Idle;
        self.robot.charging = false;
        if self.emergency_active() {
            self.robot.shut_down = true;
        }
    }

    /// Move the arm to `config`; the gripper interpolates at the arm's speed.
    pub(crate) fn begin_arm(&mut self, config: ArmConfig) {
        let from = self.robot.arm.gripper();
        let to = config.gripper();
        let distance =
            ((to[0] - from[0]).powi(2) + (to[1] - from[1]).powi(2) + (to[2] - from[2]).powi(2)).sqrt();
        let duration = if config == self.robot.arm.target && self.robot.arm.settled() {
            0.0
        } else {
            (distance / ARM_SPEED).max(ARM_MIN_SECONDS)
        };
        self.robot.arm = Arm { from, target: config, elapsed: 0.0, duration };
    }

    /// Stop the arm where it is.
    pub(crate) fn freeze_arm(&mut self) {
        if self.robot.arm.settled() {
            return;
        }
        let here = self.robot.arm.gripper();
        self.robot.arm = Arm { from: here, target: ArmConfig::Reach(here), elapsed: 0.0, duration: 0.0 };
    }

    /// Begin reaching for a world point, in the base frame.
    pub(crate) fn begin_reach(&mut self, p: [f64; 3]) {
        let local = self.to_base_frame(p);
        self.begin_arm(ArmConfig::Reach(local));
    }

    /// Close the gripper on cube `c`: fails when a scenario makes this grasp slip or the
    /// cube is no longer under the gripper.
    pub(crate) fn grasp(&mut self, c: usize) -> Result<(), String> {
        self.grasp_attempts += 1;
        let gripper = self.gripper_position();
        let cube = self.cube_position(c);
        let miss = ((gripper[0] - cube[0]).powi(2)
            + (gripper[1] - cube[1]).powi(2)
            + (gripper[2] - cube[2]).powi(2))
        .sqrt();
        if miss > 0.05 {
            self.stats.grasp_failures += 1;
            return Err("grasp missed: the cube moved".to_string());
        }
        let n = self.grasp_attempts;
        let mut slip = false;
        for i in 0..self.disturbances.len() {
            if let Disturbance::GraspSlip { nth, probability } = self.disturbances[i].disturbance {
                let hit = match (nth, probability) {
                    (Some(k), _) => k == n && !self.disturbances[i].fired,
                    (None, Some(p)) => self.rng.next_f64() < p,
                    (None, None) => false,
                };
                if hit {
                    self.disturbances[i].fired = true;
                    slip = true;
                }
            }
        }
        if slip {
            self.stats.grasp_failures += 1;
            self.stats.disturbances += 1;
            self.record(
                EventKind::Disturbance,
                format!("grasp of `{}` slipped", self.lab.spec.cubes[c].name),
            );
            return Err("grasp slipped".to_string());
        }
        self.attach(c);
        self.stats.grasps += 1;
        Ok(())
    }

    fn attach(&mut self, c: usize) {
        self.robot.held = Some(c);
        self.robot.carried = 0.0;
        self.carries += 1;
        let carry_number = self.carries;
        self.robot.drop_after = None;
        for i in 0..self.disturbances.len() {
            if let Disturbance::DropCube { after_carrying, nth, probability } =
                self.disturbances[i].disturbance
            {
                let hit = match (nth, probability) {
                    (Some(k), _) => k == carry_number && !self.disturbances[i].fired,
                    (None, Some(p)) => self.rng.next_f64() < p,
                    (None, None) => false,
                };
                if hit {
                    self.disturbances[i].fired = true;
                    self.robot.drop_after = Some(after_carrying);
                }
            }
        }
        let body = &mut self.physics.bodies[self.cubes[c].body];
        body.set_body_type(RigidBodyType::KinematicPositionBased, true);
        self.cubes[c].resting_since = None;
        self.update_held_cube();
    }

    /// Open the gripper: the held cube becomes dynamic where it is and falls or settles.
    pub(crate) fn release(&mut self) -> Option<usize> {
        let c = self.robot.held.take()?;
        self.robot.drop_after = None;
        let body = &mut self.physics.bodies[self.cubes[c].body];
        body.set_body_type(RigidBodyType::Dynamic, true);
        body.set_linvel(Vector::ZERO, true);
        body.set_angvel(Vector::ZERO, true);
        body.wake_up(true);
        Some(c)
    }

    /// A point on `surface`'s top, within reach, away from the edges and from other cubes,
    /// for placing cube `c`.
    pub(crate) fn maybe_place_point(&self, c: usize, surface: usize) -> Option<[f64; 3]> {
        let s = &self.lab.spec.surfaces[surface];
        let size = self.cubes[c].size;
        let inset = (size * 1.5).max(0.06);
        let (hx, hy) = (s.footprint.half.x - inset, s.footprint.half.y - inset);
        if hx < 0.0 || hy < 0.0 {
            return None;
        }
        let shoulder = self.shoulder_world();
        let spacing = (size * 2.0).max(0.08);
        let (nx, ny) = ((hx / spacing).floor() as i64, (hy / spacing).floor() as i64);
        let mut best: Option<(f64, [f64; 3])> = None;
        for i in -nx..=nx {
            for j in -ny..=ny {
                let p = s.footprint.to_world(Point::new(i as f64 * spacing, j as f64 * spacing));
                // Released half a millimetre above the top: the cube is at rest on it at once.
                let z = s.height + size / 2.0 + 0.0005;
                let point = [p.x, p.y, z];
                let crowded = (0..self.cubes.len()).any(|o| {
                    o != c
                        && (self.cube_point(o) - p).norm() < spacing * 0.9
                        && self.cube_position(o)[2] > s.height
                });
                if crowded || !self.within_reach(point) {
                    continue;
                }
                let d = (p.x - shoulder[0]).powi(2) + (p.y - shoulder[1]).powi(2);
                if best.is_none_or(|(bd, _)| d < bd - 1e-12) {
                    best = Some((d, point));
                }
            }
        }
        best.map(|(_, p)| p)
    }

    /// Look with the wrist camera: every cube whose marker is in the field of view and not
    /// hidden behind something (a ray from the camera hits that cube first) is found.
    /// Returns the cubes found by this look.
    pub(crate) fn was_inspected(&self, surface: usize) -> bool {
        self.inspected[surface]
    }

    pub(crate) fn note_inspected(&mut self, surface: usize) {
        self.inspected[surface] = true;
    }

    pub(crate) fn look_for_markers(&mut self) -> Vec<usize> {
        if self.queries_stale {
            self.physics.detect_collisions(&(), &());
            self.queries_stale = false;
        }
        let cam = self.gripper_position();
        let heading = self.robot.pose.yaw;
        let mut seen = Vec::new();
        for c in 0..self.cubes.len() {
            if self.cubes[c].found || self.robot.held == Some(c) {
                continue;
            }
            let p = self.cube_position(c);
            let v = [p[0] - cam[0], p[1] - cam[1], p[2] - cam[2]];
            let range = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let flat = (v[0] * v[0] + v[1] * v[1]).sqrt();
            if !(1e-6..=CAMERA_RANGE).contains(&range) {
                continue;
            }
            let bearing = crate::geometry::wrap_angle(v[1].atan2(v[0]) - heading);
            let elevation = v[2].atan2(flat);
            if bearing.abs() > (CAMERA_HFOV_DEG / 2.0).to_radians()
                || (elevation - CAMERA_PITCH_DEG.to_radians()).abs() > (CAMERA_VFOV_DEG / 2.0).to_radians()
            {
                continue;
            }
            let dir = v3(v[0] / range, v[1] / range, v[2] / range);
            let ray = Ray::new(v3(cam[0], cam[1], cam[2]), dir);
            let mut filter = QueryFilter::default();
            if let Some(h) = self.robot.held {
                filter = filter.exclude_rigid_body(self.cubes[h].body);
            }
            let hit = self.physics.cast_ray(&ray, (range + self.cubes[c].size) as f32, true, filter);
            if hit.is_some_and(|(collider, _)| collider == self.cubes[c].collider) {
                self.cubes[c].found = true;
                seen.push(c);
            }
        }
        for &c in &seen {
            let text = format!("marker of `{}` found", self.lab.spec.cubes[c].name);
            self.record(EventKind::Note, text);
        }
        seen
    }

    pub(crate) fn temporary_obstacles(&self) -> Vec<TemporaryObstacle> {
        self.obstacles.iter().map(|o| TemporaryObstacle { footprint: o.footprint }).collect()
    }

    pub(crate) fn cube_name(&self, c: usize) -> &str {
        &self.lab.spec.cubes[c].name
    }

    // ----- time ------------------------------------------------------------------------

    fn step_world(&mut self) {
        self.time = (self.ticks + 1) as f64 * TICK;
        self.ticks += 1;
        self.apply_timed_disturbances();

        if self.emergency_until.is_none() {
            self.robot.shut_down = false;
        }
        let powered = self.powered();
        let mut driven = 0.0;
        if powered {
            driven = self.drive_base();
            let arm = &mut self.robot.arm;
            if !arm.settled() {
                arm.elapsed = (arm.elapsed + TICK).min(arm.duration);
                self.robot.battery -= self.lab.spec.battery.arm_per_second * TICK;
            }
        }
        let battery = self.lab.spec.battery;
        self.robot.battery -= battery.idle_per_second * TICK + battery.drive_per_metre * driven;
        if self.robot.charging && powered {
            self.robot.battery += battery.recharge_per_second * TICK;
        }
        self.robot.battery = self.robot.battery.clamp(0.0, 1.0);
        if self.battery_empty() {
            if let Base::Driving(_) = self.robot.base {
                self.robot.base = Base::Failed("battery empty".to_string());
            }
        }
        if self.robot.battery < battery.low {
            self.robot.needs_charge = true;
        }
        self.stats.battery_min = self.stats.battery_min.min(self.robot.battery);
        self.stats.distance_driven += driven;

        if self.robot.held.is_some() {
            self.robot.carried += driven;
            self.apply_carry_disturbances();
            self.update_held_cube();
        }

        // Physics only while some cube is awake: a sleeping scene cannot change.
        let awake = self
            .cubes
            .iter()
            .enumerate()
            .any(|(i, c)| self.robot.held != Some(i) && !self.physics.bodies[c.body].is_sleeping());
        if awake {
            for _ in 0..SUBSTEPS {
                self.physics.step();
            }
            self.stats.physics_steps += SUBSTEPS as u64;
            self.queries_stale = false;
        }
        self.track_resting();
        self.apply_resting_disturbances();

        let pose = self.robot.pose;
        self.recorder.sample(self.time, &pose, self.active_skill);
    }

    /// Move the base along its path for one tick; returns the distance driven.
    fn drive_base(&mut self) -> f64 {
        let version = self.obstacle_version;
        let obstacles = self.temporary_obstacles();
        let Base::Driving(drive) = &mut self.robot.base else { return 0.0 };

        // A new obstacle: check the rest of the path, replan around it, or give up.
        if drive.checked_version != version && !drive.straight {
            let required = crate::nav::ROBOT_RADIUS + drive.profile.clearance * 0.5;
            let mut from = self.robot.pose.position();
            let mut clear = true;
            for &w in &drive.waypoints[drive.next.min(drive.waypoints.len())..] {
                if !self.lab.grid.segment_clear(from, w, required, &obstacles) {
                    clear = false;
                    break;
                }
                from = w;
            }
            drive.checked_version = version;
            if !clear {
                match self.lab.grid.plan(self.robot.pose.position(), drive.goal, &drive.profile, &obstacles) {
                    Ok(waypoints) => {
                        drive.waypoints = waypoints;
                        drive.next = 1;
                    }
                    Err(reason) => {
                        self.robot.base = Base::Failed(reason);
                        return 0.0;
                    }
                }
            }
        }

        let mut budget = drive.profile.speed * TICK;
        let mut position = self.robot.pose.position();
        let start = position;
        // Bounded by the number of waypoints.
        while budget > 1e-12 && drive.next < drive.waypoints.len() {
            let target = drive.waypoints[drive.next];
            let to_go = (target - position).norm();
            if to_go <= budget {
                position = target;
                budget -= to_go;
                drive.next += 1;
            } else {
                position += (target - position) * (budget / to_go);
                budget = 0.0;
            }
        }
        // Omnidirectional: the base turns towards the goal heading while it drives.
        let yaw_error = crate::geometry::wrap_angle(drive.goal.yaw - self.robot.pose.yaw);
        let max_turn = drive.profile.yaw_rate * TICK;
        let yaw = self.robot.pose.yaw + yaw_error.clamp(-max_turn, max_turn);
        let goal = drive.goal;
        self.robot.pose = Pose2::new(position.x, position.y, yaw);
        if drive.next >= drive.waypoints.len() && self.robot.pose.is_near(&goal, ARRIVE_POSITION, ARRIVE_YAW)
        {
            self.robot.pose = Pose2::new(goal.x, goal.y, goal.yaw);
            self.robot.base = Base::Arrived;
        }
        (position - start).norm()
    }

    /// The held cube rides in the gripper (teleported: it is kinematic and nothing touches it).
    fn update_held_cube(&mut self) {
        let Some(c) = self.robot.held else { return };
        // The fingers close around the cube's middle: its centre is the gripper point.
        let g = self.gripper_position();
        let yaw = self.robot.pose.yaw;
        let body = &mut self.physics.bodies[self.cubes[c].body];
        body.set_position(yaw_pose(g[0], g[1], g[2], yaw), false);
        self.queries_stale = true;
    }

    fn track_resting(&mut self) {
        for c in 0..self.cubes.len() {
            let now = if self.cube_resting(c) { self.surface_under_cube(c) } else { None };
            match (now, self.cubes[c].resting_since) {
                (Some(s), Some((prev, _))) if s == prev => {}
                (Some(s), _) => self.cubes[c].resting_since = Some((s, self.time)),
                (None, _) => self.cubes[c].resting_since = None,
            }
        }
    }

    fn apply_timed_disturbances(&mut self) {
        let time = self.time;
        // Obstacles: appear when due, leave when their time is up.
        let due: Vec<PendingObstacle> = {
            let (due, later): (Vec<_>, Vec<_>) =
                std::mem::take(&mut self.pending_obstacles).into_iter().partition(|p| p.at <= time + 1e-9);
            self.pending_obstacles = later;
            due
        };
        for p in due {
            let f = p.footprint;
            let collider = self.physics.colliders.insert(
                ColliderBuilder::cuboid(f.half.x as f32, f.half.y as f32, 0.85)
                    .position(yaw_pose(f.center.x, f.center.y, 0.85, f.yaw)),
            );
            self.obstacles.push(ObstacleBody { footprint: f, collider, until: time + p.duration });
            self.obstacle_version += 1;
            self.queries_stale = true;
            self.stats.disturbances += 1;
            self.record(
                EventKind::Disturbance,
                format!("an obstacle blocks ({:.2}, {:.2})", f.center.x, f.center.y),
            );
        }
        let (gone, stay): (Vec<_>, Vec<_>) =
            std::mem::take(&mut self.obstacles).into_iter().partition(|o| o.until <= time + 1e-9);
        self.obstacles = stay;
        for o in gone {
            self.physics.remove_collider(o.collider);
            self.obstacle_version += 1;
            self.queries_stale = true;
            self.record(EventKind::Note, "the obstacle is gone".to_string());
        }
        if let Some(until) = self.emergency_until {
            if time >= until - 1e-9 {
                self.emergency_until = None;
                self.record(EventKind::Note, "emergency stop released".to_string());
            }
        }

        for i in 0..self.disturbances.len() {
            if self.disturbances[i].fired {
                continue;
            }
            match self.disturbances[i].disturbance.clone() {
                Disturbance::BatteryLevel { level, when: BatteryWhen::At(t) } if time >= t - 1e-9 => {
                    self.disturbances[i].fired = true;
                    self.set_battery(level);
                }
                Disturbance::Emergency { at, duration } if time >= at - 1e-9 => {
                    self.disturbances[i].fired = true;
                    self.emergency_until = Some(at + duration);
                    self.stats.disturbances += 1;
                    self.record(EventKind::Disturbance, "emergency stop pressed".to_string());
                }
                Disturbance::MoveCube { cube, to, when: MoveWhen::At(t) } if time >= t - 1e-9 => {
                    // Not while the robot holds the cube: the person tries again next tick.
                    self.disturbances[i].fired = self.move_cube_by_person(&cube, &to);
                }
                _ => {}
            }
        }
    }

    fn set_battery(&mut self, level: f64) {
        self.robot.battery = level;
        if level < self.lab.spec.battery.low {
            self.robot.needs_charge = true;
        }
        self.stats.disturbances += 1;
        self.record(EventKind::Disturbance, format!("battery drops to {:.0} %", level * 100.0));
    }

    fn apply_carry_disturbances(&mut self) {
        let carried = self.robot.carried;
        for i in 0..self.disturbances.len() {
            if let Disturbance::BatteryLevel { level, when: BatteryWhen::AfterCarrying(d) } =
                self.disturbances[i].disturbance
            {
                if !self.disturbances[i].fired && carried >= d {
                    self.disturbances[i].fired = true;
                    self.set_battery(level);
                }
            }
        }
        if self.robot.drop_after.is_some_and(|d| carried >= d) {
            if let Some(c) = self.release() {
                self.stats.drops += 1;
                self.inspected.iter_mut().for_each(|i| *i = false);
                self.stats.disturbances += 1;
                let text = format!("`{}` slipped from the gripper", self.lab.spec.cubes[c].name);
                self.record(EventKind::Disturbance, text);
            }
        }
    }

    fn apply_resting_disturbances(&mut self) {
        for i in 0..self.disturbances.len() {
            if self.disturbances[i].fired {
                continue;
            }
            if let Disturbance::MoveCube { cube, to, when: MoveWhen::AfterRestingAt { surface, seconds } } =
                self.disturbances[i].disturbance.clone()
            {
                let (Some(c), Some(s)) =
                    (self.lab.spec.maybe_cube(&cube), self.lab.spec.maybe_surface(&surface))
                else {
                    continue;
                };
                if matches!(self.cubes[c].resting_since, Some((on, since)) if on == s && self.time - since >= seconds - 1e-9)
                    && self.move_cube_by_person(&cube, &to)
                {
                    self.disturbances[i].fired = true;
                }
            }
        }
    }

    /// A person puts `cube` on the surface `to` (`any`: a seeded-random fetch table other than
    /// the one it is on). Not while the robot holds it. Returns whether it happened.
    fn move_cube_by_person(&mut self, cube: &str, to: &str) -> bool {
        let Some(c) = self.lab.spec.maybe_cube(cube) else { return false };
        if self.robot.held == Some(c) {
            return false;
        }
        let target = if to == "any" {
            let current = self.surface_under_cube(c);
            let tables: Vec<usize> =
                self.lab.surfaces_with(Role::Fetch).filter(|&s| Some(s) != current).collect();
            if tables.is_empty() {
                return false;
            }
            tables[self.rng.below(tables.len())]
        } else {
            match self.lab.spec.maybe_surface(to) {
                Some(s) => s,
                None => return false,
            }
        };
        let s = &self.lab.spec.surfaces[target];
        let size = self.cubes[c].size;
        // The middle of the top, or the first free spot along the long axis.
        let along = if s.footprint.half.x >= s.footprint.half.y {
            Point::new(1.0, 0.0)
        } else {
            Point::new(0.0, 1.0)
        };
        let reach = s.footprint.half.x.max(s.footprint.half.y) - size;
        let mut spot = s.footprint.center;
        for k in 0..20 {
            let offset = (k as f64 * 0.1).min(reach.max(0.0)) * if k % 2 == 0 { 1.0 } else { -1.0 };
            let p = s.footprint.to_world(along * offset);
            let free = (0..self.cubes.len()).all(|o| o == c || (self.cube_point(o) - p).norm() > size * 2.0);
            if free {
                spot = p;
                break;
            }
        }
        let z = s.height + size / 2.0 + 0.002;
        let body = &mut self.physics.bodies[self.cubes[c].body];
        body.set_position(yaw_pose(spot.x, spot.y, z, 0.0), true);
        body.set_linvel(Vector::ZERO, true);
        body.set_angvel(Vector::ZERO, true);
        body.wake_up(true);
        self.cubes[c].resting_since = None;
        self.queries_stale = true;
        self.inspected.iter_mut().for_each(|i| *i = false);
        self.stats.disturbances += 1;
        let text = format!("a person puts `{}` on `{}`", self.lab.spec.cubes[c].name, s.name);
        self.record(EventKind::Disturbance, text);
        true
    }

    /// The skills this world implements, with their parameters' kinds (see [`OBJECT`] and
    /// [`LOCATION`]); declared next to the implementations in `skills.rs`.
    pub const SKILLS: &'static [SignatureSpec] = skills::SKILLS;
    /// The conditions this world implements, with their parameters' kinds. `Found` has two
    /// arities: `Found(o)` (that cube's marker has been seen) and the paper's parameterless
    /// `Found` (every cube the policy names has been seen).
    pub const CONDITIONS: &'static [SignatureSpec] = &[
        ("RobotAt", &[("target", LOCATION)]),
        ("InHand", &[("o", OBJECT)]),
        ("ObjectAt", &[("o", OBJECT), ("at", LOCATION)]),
        ("BatteryOk", &[]),
        ("Found", &[("o", OBJECT)]),
        ("Found", &[]),
        ("Docked", &[]),
        ("ArmTucked", &[]),
        ("Safe", &[]),
    ];

    /// Every cube some policy entity is bound to, in the lab's order, once each.
    pub(crate) fn bound_cubes(&self) -> Vec<usize> {
        let mut cubes: Vec<usize> = self
            .bindings
            .iter()
            .filter_map(|b| match b {
                Some(ObjectRef::Cube(c)) => Some(*c),
                _ => None,
            })
            .collect();
        cubes.sort_unstable();
        cubes.dedup();
        cubes
    }

    /// The paper's parameterless `Found`: the marker of every cube the policy names has been seen.
    pub fn all_found(&self) -> bool {
        self.bindings.iter().all(|b| match b {
            Some(ObjectRef::Cube(c)) => self.cubes[*c].found,
            _ => true,
        })
    }
}

/// A skill or condition signature of the lab: its name and its parameters' (name, kind).
pub type SignatureSpec = (&'static str, &'static [(&'static str, &'static str)]);

/// The lab's kind of a cube: `Pick`'s object, `Found`'s marker. A policy parameter fits it
/// when its type, or a supertype, is named `Object`; an entity passed to it must name a cube.
pub const OBJECT: &str = "Object";
/// The lab's kind of a place the base can go to: a table, a station, or a cube (the table it
/// lies on). A policy parameter fits it when its type, or a supertype, is named `Location`.
pub const LOCATION: &str = "Location";

fn signatures(specs: &[SignatureSpec]) -> Vec<Signature> {
    specs.iter().map(|(name, params)| Signature::new(name, params)).collect()
}

fn role_noun(role: Role) -> &'static str {
    match role {
        Role::Fetch => "fetch table",
        Role::Delivery => "delivery station",
        Role::Recharge => "recharge station",
        Role::Dock => "inspection table",
    }
}

/// A condition over bound arguments: unbound or ill-typed arguments make it false.
fn unary(check: fn(&SimWorld, ObjectRef) -> bool) -> ConditionFn<SimWorld> {
    Box::new(move |w: &SimWorld, args: &[EntityId]| w.arg(args, 0).is_ok_and(|o| check(w, o)))
}

impl World for SimWorld {
    fn description(&self) -> String {
        if self.lab.spec.name == "lab" {
            "the lab".to_string()
        } else {
            format!("the world `{}`", self.lab.spec.name)
        }
    }

    fn implemented(&self) -> Implemented {
        Implemented { skills: signatures(SimWorld::SKILLS), conditions: signatures(SimWorld::CONDITIONS) }
    }

    fn check_argument(&self, kind: &str, entity: EntityId) -> Result<(), String> {
        let object = self.object_of(entity)?;
        match (kind, object) {
            (LOCATION, _) | (OBJECT, ObjectRef::Cube(_)) => Ok(()),
            (OBJECT, ObjectRef::Surface(s)) => {
                let surface = &self.lab.spec.surfaces[s];
                Err(format!("`{}` is a {} of {}, not a cube", surface.name, role_noun(surface.role), self.description()))
            }
            (other, _) => Err(format!("{} has no kind `{other}`", self.description())),
        }
    }

    fn maybe_skill(&self, name: &str) -> Option<Box<dyn Skill<Self>>> {
        skills::maybe_skill(name)
    }

    fn maybe_condition(&self, name: &str) -> Option<ConditionFn<Self>> {
        Some(match name {
            "RobotAt" => unary(SimWorld::robot_at),
            "InHand" => unary(SimWorld::in_hand),
            "ObjectAt" => {
                Box::new(|w: &SimWorld, args: &[EntityId]| match (w.arg(args, 0), w.arg(args, 1)) {
                    (Ok(o), Ok(at)) => w.object_at(o, at),
                    _ => false,
                })
            }
            "Found" => Box::new(|w: &SimWorld, args: &[EntityId]| match args {
                [] => w.all_found(),
                _ => w.arg(args, 0).is_ok_and(|o| w.found(o)),
            }),
            "BatteryOk" => Box::new(|w: &SimWorld, _: &[EntityId]| w.battery_ok()),
            "Docked" => Box::new(|w: &SimWorld, _: &[EntityId]| w.docked()),
            "ArmTucked" => Box::new(|w: &SimWorld, _: &[EntityId]| w.arm_tucked()),
            "Safe" => Box::new(|w: &SimWorld, _: &[EntityId]| w.safe()),
            _ => return None,
        })
    }

    fn advance(&mut self) {
        self.step_world();
    }

    /// Disturbances that will still happen on their own, whatever the robot does next: timed
    /// ones not yet fired, obstacles not yet appeared, and a person about to move a cube that
    /// rests where the trigger watches. Those waiting for the robot to act (a grasp, a carry,
    /// a MoveTo) or drawn at random do not keep a finished run going.
    fn disturbances_pending(&self) -> bool {
        if !self.pending_obstacles.is_empty() {
            return true;
        }
        self.disturbances.iter().any(|d| {
            !d.fired
                && match &d.disturbance {
                    Disturbance::BatteryLevel { when: BatteryWhen::At(_), .. } => true,
                    Disturbance::Emergency { .. } => true,
                    Disturbance::MoveCube { when: MoveWhen::At(_), .. } => true,
                    Disturbance::MoveCube {
                        cube, when: MoveWhen::AfterRestingAt { surface, .. }, ..
                    } => match (self.lab.spec.maybe_cube(cube), self.lab.spec.maybe_surface(surface)) {
                        (Some(c), Some(s)) => self.object_at(ObjectRef::Cube(c), ObjectRef::Surface(s)),
                        _ => false,
                    },
                    _ => false,
                }
        })
    }

    fn time(&self) -> f64 {
        self.time
    }

    /// The scenario's emergency stop is pressed and not yet released.
    fn emergency_stop_pressed(&self) -> bool {
        self.emergency_active()
    }
}
