//! The simulated world: rapier physics for the cubes and fixed bodies, a kinematic robot
//! (omnidirectional base, arm with gripper, wrist camera), the battery, the scenario's
//! disturbances, and the binding of the policy's entities to objects by name.
//!
//! Time advances in ticks of [`TICK`] seconds; a tick is [`SUBSTEPS`] physics steps. The
//! robot's base is a body: a kinematic cylinder ([`BASE_RADIUS`]) that the base controller
//! drives along planned paths. It pushes the dynamic cubes it drives into (the contact solver
//! moves them), and it cannot pass through walls, tables, stations or obstacles: a motion that
//! would is cut at the contact ([`SimWorld::base_in_contact`]), and a navigation that makes no
//! progress stalls (see `skills::MoveTo`). The arm interpolates between configurations and is
//! not part of the solver (grasping is abstracted as attachment, as in the paper's set-up).
//! Cubes are dynamic bodies that sleep while they rest; while every cube sleeps and the base
//! is not near a cube on the floor the physics step is skipped (nothing can move), which is
//! what makes runs fast. A held cube is kinematic and rides in the gripper.
//!
//! Seeded variation (a scenario's `randomize`, on by default): the episode's one generator
//! (SplitMix64, seeded with the salted episode seed) first draws the set-up — each cube's pose
//! on its table (uniform over the top minus [`TABLE_MARGIN`], within the arm's reach, random
//! yaw), the robot's start (free floor from which every table and station is reachable), each
//! disturbance's timing and parameters around the scenario's values — and then, during the
//! run, perception misses ([`PERCEPTION_MISS`] per look and cube) and range noise
//! ([`RANGE_NOISE`]), the base's arrival-pose noise ([`ARRIVAL_NOISE`]) and the scenario's
//! own random draws. With `randomize = false` none of these draws happen: the fixed episode.

use crate::geometry::{Footprint, Point, Pose2};
use crate::lab::Lab;
use crate::nav::{NavProfile, TemporaryObstacle, CELL, MOVE_PROFILE, ROBOT_RADIUS};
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

/// The base's body: a cylinder of this radius (m) and height, standing on the floor. The
/// planner keeps [`ROBOT_RADIUS`] (a margin more) from everything fixed.
pub const BASE_RADIUS: f64 = 0.38;
pub const BASE_HEIGHT: f64 = 0.35;

/// Seeded variation: cubes keep this far (m) from their table's edges.
pub const TABLE_MARGIN: f64 = 0.08;
/// Seeded variation: the camera misses a marker in view with this probability per look.
pub const PERCEPTION_MISS: f64 = 0.1;
/// Seeded variation: the camera's detection range varies by up to this much (m) per look.
pub const RANGE_NOISE: f64 = 0.3;
/// Seeded variation: the base stops up to this far (m, and a fifth of it in rad) from its
/// goal pose — well inside `RobotAt`'s tolerance.
pub const ARRIVAL_NOISE: f64 = 0.015;
/// How far inside the arm's reach a seeded cube spot must be from the pose the robot picks it
/// from: more than the arrival noise can move the shoulder away (√2 × [`ARRIVAL_NOISE`], plus
/// the yaw noise's share at full reach).
const REACH_MARGIN: f64 = 0.03;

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

/// A `person` disturbance: a person-sized body walking a path through the room.
#[derive(Debug)]
struct Person {
    footprint: Footprint,
    collider: Option<ColliderHandle>,
    path: Vec<Point>,
    next: usize,
    speed: f64,
    start_at: f64,
    /// Since when it has waited for the robot to get out of its way.
    waiting_since: Option<f64>,
    gone: bool,
}

/// A person gives up waiting for the robot after this long and leaves the room.
const PERSON_PATIENCE: f64 = 4.0;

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
    persons: Vec<Person>,
    /// Cubes lying still on the floor (index, centre): obstacles for the planner.
    floor_cubes: Vec<(usize, Point)>,
    /// Walls, tables and stations: what the base's body cannot drive into.
    fixed: Vec<Footprint>,
    base_body: RigidBodyHandle,
    base_collider: ColliderHandle,
    /// The last motion of the base was cut short by a contact.
    base_contact: bool,
    randomize: bool,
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
        // Salted so the simulator's draws differ from a symbolic world's with the same seed.
        let mut rng = SplitMix64::new(seed ^ SEED_SALT);
        let randomize = scenario.randomize;
        // The set-up draws come first, in a fixed order: cubes, robot, disturbances.
        let cube_poses: Vec<(Point, f64)> = if randomize {
            draw_cube_poses(&lab, &mut rng)
        } else {
            spec.cubes.iter().map(|c| (c.position, c.yaw)).collect()
        };
        let robot_start = if randomize {
            draw_free_pose(&lab, &cube_poses, &mut rng).unwrap_or(spec.robot_start)
        } else {
            spec.robot_start
        };
        let disturbances: Vec<Disturbance> = scenario
            .disturbances
            .iter()
            .map(|e| if randomize { vary(&e.disturbance, &mut rng) } else { e.disturbance.clone() })
            .collect();
        let mut persons = Vec::new();
        for d in &disturbances {
            if let Disturbance::Person { at, speed, size, path } = d {
                let path = person_path(&lab, path, &cube_poses, randomize, &mut rng);
                let Some(&first) = path.first() else { continue };
                persons.push(Person {
                    footprint: Footprint::new(first, Point::new(*size, *size), 0.0),
                    collider: None,
                    path,
                    next: 1,
                    speed: *speed,
                    start_at: *at,
                    waiting_since: None,
                    gone: false,
                });
            }
        }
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
        let fixed: Vec<Footprint> = spec
            .room_walls()
            .into_iter()
            .chain(spec.walls.iter().map(|w| w.footprint))
            .chain(spec.surfaces.iter().map(|s| s.footprint))
            .collect();
        let base_body = physics.bodies.insert(RigidBodyBuilder::kinematic_position_based().pose(yaw_pose(
            robot_start.x,
            robot_start.y,
            BASE_HEIGHT / 2.0 + 0.01,
            robot_start.yaw,
        )));
        // Rapier's cylinders stand along y; turned a quarter about x they stand on the floor.
        let base_collider = physics.colliders.insert_with_parent(
            ColliderBuilder::cylinder((BASE_HEIGHT / 2.0) as f32, BASE_RADIUS as f32)
                .rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
                .friction(0.6),
            base_body,
            &mut physics.bodies,
        );
        let mut cubes = Vec::new();
        for (cube, &(position, yaw)) in spec.cubes.iter().zip(&cube_poses) {
            let top = spec
                .surfaces
                .iter()
                .find(|s| s.footprint.contains(position, cube.size / 2.0))
                .map_or(0.0, |s| s.height);
            // Placed exactly at rest on the surface, so they start asleep and cost nothing.
            let body = physics.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(yaw_pose(position.x, position.y, top + cube.size / 2.0, yaw))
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
            pose: robot_start,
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
            persons,
            floor_cubes: Vec::new(),
            fixed,
            base_body,
            base_collider,
            base_contact: false,
            randomize,
            disturbances: disturbances
                .into_iter()
                .map(|disturbance| ActiveDisturbance { disturbance, fired: false })
                .collect(),
            rng,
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

    /// The default lab in the nominal scenario, fixed set-up (tests, examples).
    pub fn default_lab() -> Result<SimWorld, FileError> {
        SimWorld::new(Lab::default_lab()?, &Scenario::nominal().fixed(), 0)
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
                    // At rest neither on a top nor on the floor (it slipped onto the base's
                    // rim, or leans against a station) but within the arm's reach from where
                    // the base stands still: the robot works at it from here. (A cube still
                    // falling has no pose yet: MoveTo waits for it to land.)
                    None if !matches!(self.robot.base, Base::Driving(_))
                        && self.cube_resting(c)
                        && self.within_reach(self.cube_position(c)) =>
                    {
                        Ok(self.robot.pose)
                    }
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
        reach_from(&self.robot.pose, p)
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
            // Perception noise: both draws happen for every candidate, seen or not, so the
            // stream does not depend on the geometry's borderline cases.
            let (missed, max_range) = if self.randomize {
                let missed = self.rng.next_f64() < PERCEPTION_MISS;
                (missed, CAMERA_RANGE + uniform(&mut self.rng, -RANGE_NOISE, RANGE_NOISE))
            } else {
                (false, CAMERA_RANGE)
            };
            let p = self.cube_position(c);
            let v = [p[0] - cam[0], p[1] - cam[1], p[2] - cam[2]];
            let range = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let flat = (v[0] * v[0] + v[1] * v[1]).sqrt();
            if missed || !(1e-6..=max_range).contains(&range) {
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
            let mut filter = QueryFilter::default().exclude_collider(self.base_collider);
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

    /// What the planner must keep clear of besides the fixed bodies: obstacles, people in
    /// the room and cubes lying on the floor.
    pub(crate) fn temporary_obstacles(&self) -> Vec<TemporaryObstacle> {
        let mut out: Vec<TemporaryObstacle> = self.blocking_obstacles();
        for &(c, p) in &self.floor_cubes {
            let size = self.cubes[c].size + 0.04;
            out.push(TemporaryObstacle { footprint: Footprint::new(p, Point::new(size, size), 0.0) });
        }
        out
    }

    /// Is anything in the room that will go away (an obstacle, a person)? A path it blocks is
    /// worth waiting for; one that only fixed bodies and floor cubes block is not.
    pub(crate) fn has_passing_bodies(&self) -> bool {
        !self.obstacles.is_empty() || self.persons.iter().any(|p| p.collider.is_some())
    }

    /// Temporary things the base's body cannot push: obstacles and people.
    fn blocking_obstacles(&self) -> Vec<TemporaryObstacle> {
        self.obstacles
            .iter()
            .map(|o| TemporaryObstacle { footprint: o.footprint })
            .chain(
                self.persons
                    .iter()
                    .filter(|p| p.collider.is_some())
                    .map(|p| TemporaryObstacle { footprint: p.footprint }),
            )
            .collect()
    }

    /// Did the base's last motion end at a contact with a wall, table, station, obstacle or
    /// person (it drove as far as its body allows)?
    pub fn base_in_contact(&self) -> bool {
        self.base_contact
    }

    /// Where the people of a `person` disturbance stand now (for plots and tests).
    pub fn person_positions(&self) -> Vec<Point> {
        self.persons.iter().filter(|p| p.collider.is_some()).map(|p| p.footprint.center).collect()
    }

    /// How long a slipping grasp takes to show (seeded variation: 0.2–1.5 s; none in the
    /// fixed set-up, where Pick fails at once).
    pub(crate) fn slip_seconds(&mut self) -> f64 {
        if self.randomize {
            uniform(&mut self.rng, 0.2, 1.5)
        } else {
            0.0
        }
    }

    /// Can the base move this tick (battery left, not shut down for an emergency)?
    pub(crate) fn base_powered(&self) -> bool {
        self.powered()
    }

    /// Put cube `c` down on the floor at `(x, y)` (as a person would): for tests and tools
    /// that set up a situation. Not while the robot holds it; returns whether it happened.
    pub fn put_cube_on_floor(&mut self, c: usize, x: f64, y: f64) -> bool {
        if c >= self.cubes.len() || self.robot.held == Some(c) {
            return false;
        }
        let size = self.cubes[c].size;
        let body = &mut self.physics.bodies[self.cubes[c].body];
        body.set_position(yaw_pose(x, y, size / 2.0 + 0.001, 0.0), true);
        body.set_linvel(Vector::ZERO, true);
        body.set_angvel(Vector::ZERO, true);
        body.wake_up(true);
        self.cubes[c].resting_since = None;
        self.queries_stale = true;
        true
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
        let before = self.robot.pose;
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

        // Physics only while some cube is awake or the base drives near a cube on the floor:
        // a sleeping scene the base cannot touch cannot change.
        let after = self.robot.pose;
        let moved = before.x != after.x || before.y != after.y || before.yaw != after.yaw;
        let awake = self
            .cubes
            .iter()
            .enumerate()
            .any(|(i, c)| self.robot.held != Some(i) && !self.physics.bodies[c.body].is_sleeping());
        let near = moved && self.base_near_low_cube(before, after);
        if near {
            self.push_cubes(before, after);
        }
        let awake = awake || (near && self.cubes.iter().any(|c| !self.physics.bodies[c.body].is_sleeping()));
        if awake || near {
            for k in 1..=SUBSTEPS {
                // The kinematic base sweeps the tick's motion, so the solver pushes what it meets.
                let t = k as f64 / SUBSTEPS as f64;
                let yaw = before.yaw + crate::geometry::wrap_angle(after.yaw - before.yaw) * t;
                let pose = yaw_pose(
                    before.x + (after.x - before.x) * t,
                    before.y + (after.y - before.y) * t,
                    BASE_HEIGHT / 2.0 + 0.01,
                    yaw,
                );
                self.physics.bodies[self.base_body].set_next_kinematic_position(pose);
                self.physics.step();
            }
            self.stats.physics_steps += SUBSTEPS as u64;
            self.queries_stale = false;
        } else if moved {
            // Nothing to touch: the body jumps with the pose (scene queries refresh first).
            let pose = yaw_pose(after.x, after.y, BASE_HEIGHT / 2.0 + 0.01, after.yaw);
            self.physics.bodies[self.base_body].set_position(pose, false);
            self.queries_stale = true;
        }
        self.track_resting();
        self.apply_resting_disturbances();

        let pose = self.robot.pose;
        self.recorder.sample(self.time, &pose, self.active_skill);
    }

    /// Move the base along its path for one tick; returns the distance driven.
    fn drive_base(&mut self) -> f64 {
        self.base_contact = false;
        let version = self.obstacle_version;
        let obstacles = self.temporary_obstacles();
        let blocking = self.blocking_obstacles();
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
        // The body stops where it would touch a wall, table, station, obstacle or person.
        let (reached, contact) = body_motion(&self.fixed, &blocking, start, position);
        if contact {
            position = reached;
            self.base_contact = true;
            // Touched something temporary: check the path against it again next tick.
            drive.checked_version = drive.checked_version.wrapping_sub(1);
        }
        // Omnidirectional: the base turns towards the goal heading while it drives.
        let yaw_error = crate::geometry::wrap_angle(drive.goal.yaw - self.robot.pose.yaw);
        let max_turn = drive.profile.yaw_rate * TICK;
        let yaw = self.robot.pose.yaw + yaw_error.clamp(-max_turn, max_turn);
        let goal = drive.goal;
        self.robot.pose = Pose2::new(position.x, position.y, yaw);
        if !contact
            && drive.next >= drive.waypoints.len()
            && self.robot.pose.is_near(&goal, ARRIVE_POSITION, ARRIVE_YAW)
        {
            self.robot.base = Base::Arrived;
            self.robot.pose = if self.randomize {
                // Seeded arrival noise: the controller stops a little off the goal pose.
                let dx = uniform(&mut self.rng, -ARRIVAL_NOISE, ARRIVAL_NOISE);
                let dy = uniform(&mut self.rng, -ARRIVAL_NOISE, ARRIVAL_NOISE);
                let dyaw = uniform(&mut self.rng, -ARRIVAL_NOISE, ARRIVAL_NOISE) / 5.0;
                Pose2::new(goal.x + dx, goal.y + dy, goal.yaw + dyaw)
            } else {
                Pose2::new(goal.x, goal.y, goal.yaw)
            };
            position = self.robot.pose.position();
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
        // Cubes lying on the floor are obstacles for the planner: a change re-checks paths.
        let floor: Vec<(usize, Point)> = (0..self.cubes.len())
            .filter(|&c| {
                self.cube_resting(c) && self.cube_on_floor(c) && self.surface_under_cube(c).is_none()
            })
            .map(|c| (c, self.cube_point(c)))
            .collect();
        let changed = floor.len() != self.floor_cubes.len()
            || floor.iter().zip(&self.floor_cubes).any(|(a, b)| a.0 != b.0 || (a.1 - b.1).norm() > 0.03);
        if changed {
            self.floor_cubes = floor;
            self.obstacle_version += 1;
        }
    }

    /// The base's body shoves a low cube it overlaps out of its way: the cube is set just
    /// outside the body, away from the base's centre, moving with the base, and the solver
    /// takes it from there (friction, tumbling, settling). The kinematic cylinder alone lets a
    /// light cube slip under it at these speeds.
    fn push_cubes(&mut self, before: Pose2, after: Pose2) {
        let velocity = (after.position() - before.position()) / TICK;
        for c in 0..self.cubes.len() {
            let [x, y, z] = self.cube_position(c);
            let half = self.cubes[c].size / 2.0;
            if self.robot.held == Some(c) || z > BASE_HEIGHT + half {
                continue;
            }
            let offset = Point::new(x, y) - after.position();
            let distance = offset.norm();
            let touching = BASE_RADIUS + half * std::f64::consts::SQRT_2;
            if distance >= touching {
                continue;
            }
            let away = if distance > 1e-9 { offset / distance } else { after.heading() };
            let to = after.position() + away * (touching + 0.001);
            let body = &mut self.physics.bodies[self.cubes[c].body];
            let rotation = body.rotation();
            body.set_position(Pose::from_parts(v3(to.x, to.y, z.max(half)), *rotation), true);
            body.set_linvel(v3(velocity.x, velocity.y, 0.0), true);
            body.wake_up(true);
            self.cubes[c].resting_since = None;
            self.queries_stale = true;
        }
    }

    /// Is a cube low enough for the base's body to touch within reach of its motion?
    fn base_near_low_cube(&self, before: Pose2, after: Pose2) -> bool {
        (0..self.cubes.len()).any(|c| {
            let [x, y, z] = self.cube_position(c);
            let reach = BASE_RADIUS + self.cubes[c].size + 0.1;
            self.robot.held != Some(c)
                && z < BASE_HEIGHT + self.cubes[c].size
                && [before, after].iter().any(|p| (p.position() - Point::new(x, y)).norm() < reach)
        })
    }

    /// People walk their paths: one appears when its time comes, walks at its speed, waits
    /// while the robot's body is in its way (giving up after [`PERSON_PATIENCE`]) and leaves
    /// the room at the end of its path. Each move is a new obstacle for the planner.
    fn move_persons(&mut self) {
        let time = self.time;
        let robot = self.robot.pose.position();
        for i in 0..self.persons.len() {
            if self.persons[i].gone || time < self.persons[i].start_at - 1e-9 {
                continue;
            }
            let footprint = self.persons[i].footprint;
            let Some(collider) = self.persons[i].collider else {
                let f = footprint;
                let collider = self.physics.colliders.insert(
                    ColliderBuilder::cuboid(f.half.x as f32, f.half.y as f32, 0.85)
                        .position(yaw_pose(f.center.x, f.center.y, 0.85, f.yaw)),
                );
                self.persons[i].collider = Some(collider);
                self.obstacle_version += 1;
                self.queries_stale = true;
                self.stats.disturbances += 1;
                let text = format!("a person walks into the room at ({:.2}, {:.2})", f.center.x, f.center.y);
                self.record(EventKind::Disturbance, text);
                continue;
            };
            let person = &mut self.persons[i];
            let mut budget = person.speed * TICK;
            let mut position = footprint.center;
            let mut next = person.next;
            // Bounded by the number of path points.
            while budget > 1e-12 && next < person.path.len() {
                let target = person.path[next];
                let to_go = (target - position).norm();
                if to_go <= budget {
                    position = target;
                    budget -= to_go;
                    next += 1;
                } else {
                    position += (target - position) * (budget / to_go);
                    budget = 0.0;
                }
            }
            let keep = BASE_RADIUS + footprint.half.x.max(footprint.half.y) * std::f64::consts::SQRT_2 + 0.05;
            let closer = (position - robot).norm() < (footprint.center - robot).norm();
            let leave = if (position - robot).norm() < keep && closer {
                // The robot is in the way: wait, and give up after a while.
                let since = *person.waiting_since.get_or_insert(time);
                time - since >= PERSON_PATIENCE
            } else {
                person.waiting_since = None;
                person.next = next;
                person.footprint.center = position;
                next >= person.path.len()
            };
            let moved = person.footprint.center != footprint.center;
            if leave {
                person.gone = true;
                person.collider = None;
                self.physics.remove_collider(collider);
                self.record(EventKind::Note, "the person leaves the room".to_string());
            } else if moved {
                let c = position;
                if let Some(body) = self.physics.colliders.get_mut(collider) {
                    body.set_position(yaw_pose(c.x, c.y, 0.85, footprint.yaw));
                }
            }
            if leave || moved {
                self.obstacle_version += 1;
                self.queries_stale = true;
            }
        }
    }

    fn apply_timed_disturbances(&mut self) {
        let time = self.time;
        self.move_persons();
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
        if self.randomize {
            // Seeded variation: where on the table the person puts it.
            let others: Vec<Point> =
                (0..self.cubes.len()).filter(|&o| o != c).map(|o| self.cube_point(o)).collect();
            let lab = Arc::clone(&self.lab);
            if let Some(p) = draw_spot_on(&lab, target, size, &others, &mut self.rng) {
                spot = p;
            }
        }
        let s = &self.lab.spec.surfaces[target];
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

/// How far the base's body gets from `start` towards `end` (sampled every 2 cm): it stops
/// before the first point closer than [`BASE_RADIUS`] to a fixed body or blocking obstacle —
/// unless that motion moves it out of a contact it already is in. Returns where it ends and
/// whether a contact cut the motion.
fn body_motion(
    fixed: &[Footprint],
    blocking: &[TemporaryObstacle],
    start: Point,
    end: Point,
) -> (Point, bool) {
    let clearance = |p: Point| {
        let walls = fixed.iter().map(|f| f.distance(p)).fold(f64::INFINITY, f64::min);
        blocking.iter().map(|o| o.footprint.distance(p)).fold(walls, f64::min)
    };
    let steps = ((end - start).norm() / 0.02).ceil().max(1.0) as usize;
    let mut last = start;
    let mut last_clearance = clearance(start);
    for i in 1..=steps {
        let p = start + (end - start) * (i as f64 / steps as f64);
        let c = clearance(p);
        if c < BASE_RADIUS && c < last_clearance {
            return (last, true);
        }
        last = p;
        last_clearance = c;
    }
    (end, false)
}

/// Uniform in `[lo, hi)`.
fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.next_f64()
}

/// Can an arm on a base at `pose` reach the world point `p`? (The one reach rule: Pick,
/// Place and the seeded cube poses use it.)
fn reach_from(pose: &Pose2, p: [f64; 3]) -> bool {
    let shoulder = pose.to_world(Point::new(SHOULDER[0], SHOULDER[1]));
    let local = pose.to_local(Point::new(p[0], p[1]));
    let d = ((p[0] - shoulder.x).powi(2) + (p[1] - shoulder.y).powi(2) + (p[2] - SHOULDER[2]).powi(2)).sqrt();
    let in_front =
        local.x > SHOULDER[0] - 0.05 && local.y.abs() <= (local.x - SHOULDER[0] + 0.05) * 1.8 + 0.1;
    d <= REACH && in_front && p[2] >= 0.0 && p[2] <= 1.4
}

/// A seeded spot for a cube of `size` on `surface`'s top: uniform over the top minus
/// [`TABLE_MARGIN`], reachable from where the robot would stand to pick it, and clear of
/// `others`. Bounded tries; `None` when none fits.
fn draw_spot_on(
    lab: &Lab,
    surface: usize,
    size: f64,
    others: &[Point],
    rng: &mut SplitMix64,
) -> Option<Point> {
    let s = &lab.spec.surfaces[surface];
    let margin = TABLE_MARGIN.max(size);
    let (hx, hy) = (s.footprint.half.x - margin, s.footprint.half.y - margin);
    if hx < 0.0 || hy < 0.0 {
        return None;
    }
    for _ in 0..24 {
        let p = s.footprint.to_world(Point::new(uniform(rng, -hx, hx), uniform(rng, -hy, hy)));
        let stand = lab.pose_facing_on_surface(surface, p);
        // A little inside the reach, so arrival noise cannot put it out of reach: the same
        // check for a point further from the stand, by more than the noise can add (in any
        // direction of the floor: the stand faces the table along x or along y).
        let away = (p - stand.position()).try_normalize(1e-9).unwrap_or_else(|| Point::new(1.0, 0.0));
        let far = p + away * REACH_MARGIN;
        let inner = [far.x, far.y, s.height + size / 2.0];
        let clear = others.iter().all(|o| (*o - p).norm() > size * 3.0);
        if clear && reach_from(&stand, [p.x, p.y, s.height + size / 2.0]) && reach_from(&stand, inner) {
            return Some(p);
        }
    }
    None
}

/// Seeded cube poses: each cube that lies on a table at the start gets a spot on that table
/// ([`draw_spot_on`]) and a random yaw; one without a fitting spot keeps its written pose.
fn draw_cube_poses(lab: &Lab, rng: &mut SplitMix64) -> Vec<(Point, f64)> {
    let spec = &lab.spec;
    let mut placed: Vec<Point> = Vec::new();
    let mut poses = Vec::with_capacity(spec.cubes.len());
    for cube in &spec.cubes {
        let surface = spec.surfaces.iter().position(|s| s.footprint.contains(cube.position, cube.size / 2.0));
        let spot = surface.and_then(|s| draw_spot_on(lab, s, cube.size, &placed, rng));
        let yaw = uniform(rng, -std::f64::consts::PI, std::f64::consts::PI);
        let (position, yaw) = match spot {
            Some(p) => (p, yaw),
            None => (cube.position, cube.yaw),
        };
        placed.push(position);
        poses.push((position, yaw));
    }
    poses
}

/// A seeded pose on free floor (room to turn, away from the cubes) from which every table
/// and station can be reached. Bounded tries; `None` when none is found.
fn draw_free_pose(lab: &Lab, cubes: &[(Point, f64)], rng: &mut SplitMix64) -> Option<Pose2> {
    let room = lab.spec.room_size;
    for _ in 0..64 {
        let p =
            Point::new(uniform(rng, -room.x / 2.0, room.x / 2.0), uniform(rng, -room.y / 2.0, room.y / 2.0));
        let yaw = uniform(rng, -std::f64::consts::PI, std::f64::consts::PI);
        if lab.grid.static_clearance(p) < ROBOT_RADIUS + MOVE_PROFILE.clearance + CELL
            || cubes.iter().any(|(c, _)| (*c - p).norm() < 1.0)
        {
            continue;
        }
        let reaches_all =
            (0..lab.spec.surfaces.len()).all(|s| lab.grid.reachable(p, lab.approach_pose(s), &MOVE_PROFILE));
        if reaches_all {
            return Some(Pose2::new(p.x, p.y, yaw));
        }
    }
    None
}

/// A disturbance with its timing and parameters drawn around the written values (seeded
/// variation). Which event a scripted one waits for (`nth`) stays as written.
fn vary(d: &Disturbance, rng: &mut SplitMix64) -> Disturbance {
    use Disturbance::*;
    let mut scale = |lo: f64, hi: f64, v: f64| v * uniform(rng, lo, hi);
    match d.clone() {
        BatteryLevel { level, when } => {
            let level = scale(0.6, 1.2, level);
            let when = match when {
                BatteryWhen::At(t) => BatteryWhen::At(scale(0.5, 1.5, t)),
                BatteryWhen::AfterCarrying(m) => BatteryWhen::AfterCarrying(scale(0.5, 3.0, m)),
            };
            BatteryLevel { level, when }
        }
        BlockTarget { nth_move, delay, duration, size } => BlockTarget {
            nth_move,
            delay: scale(0.5, 1.5, delay),
            duration: scale(0.5, 1.75, duration),
            size: scale(0.8, 1.2, size),
        },
        GraspSlip { nth, probability } => GraspSlip { nth, probability },
        DropCube { after_carrying, nth, probability } => {
            DropCube { after_carrying: scale(0.5, 2.5, after_carrying), nth, probability }
        }
        MoveCube { cube, to, when } => {
            let when = match when {
                MoveWhen::At(t) => MoveWhen::At(scale(0.5, 1.5, t)),
                MoveWhen::AfterRestingAt { surface, seconds } => {
                    MoveWhen::AfterRestingAt { surface, seconds: scale(0.5, 2.0, seconds) }
                }
            };
            MoveCube { cube, to, when }
        }
        Emergency { at, duration } => {
            Emergency { at: scale(0.5, 1.5, at), duration: scale(0.5, 1.5, duration) }
        }
        Person { at, speed, size, path } => {
            Person { at: scale(0.0, 3.0, at.max(0.5)), speed: scale(0.7, 1.3, speed), size, path }
        }
    }
}

/// The path a person walks: the written points, or (none written) from one side of the room
/// to the other and back — seeded free floor points, or with `randomize = false` from the
/// first table's working pose to the delivery side's. Legs follow the planner's free space.
fn person_path(
    lab: &Lab,
    written: &[[f64; 2]],
    cubes: &[(Point, f64)],
    randomize: bool,
    rng: &mut SplitMix64,
) -> Vec<Point> {
    if !written.is_empty() {
        return written.iter().map(|p| Point::new(p[0], p[1])).collect();
    }
    let (a, b) = if randomize {
        let mut ends = None;
        for _ in 0..8 {
            if let (Some(a), Some(b)) = (draw_free_pose(lab, cubes, rng), draw_free_pose(lab, cubes, rng)) {
                if (a.position() - b.position()).norm() >= 3.0 {
                    ends = Some((a, b));
                    break;
                }
            }
        }
        match ends {
            Some(ends) => ends,
            None => return Vec::new(),
        }
    } else {
        let first = lab.surfaces_with(Role::Fetch).next().unwrap_or(0);
        let last =
            lab.surfaces_with(Role::Delivery).next().unwrap_or(lab.spec.surfaces.len().saturating_sub(1));
        (lab.approach_pose(first), lab.approach_pose(last))
    };
    let walk = NavProfile { clearance: 0.0, ..MOVE_PROFILE };
    let there =
        lab.grid.plan(a.position(), b, &walk, &[]).unwrap_or_else(|_| vec![a.position(), b.position()]);
    let mut path = there.clone();
    path.extend(there.iter().rev().skip(1));
    path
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
                Err(format!(
                    "`{}` is a {} of {}, not a cube",
                    surface.name,
                    role_noun(surface.role),
                    self.description()
                ))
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
        if !self.pending_obstacles.is_empty() || self.persons.iter().any(|p| !p.gone) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;
    use std::f64::consts::FRAC_PI_2;

    /// The lab's fixed set-up: the robot at (0, 0) facing +y, nothing in front of it.
    fn fixed_world() -> SimWorld {
        let lab = Lab::default_lab().expect("lab");
        SimWorld::new(lab, &Scenario::nominal().fixed(), 0).expect("world")
    }

    #[test]
    fn the_base_pushes_a_cube_on_the_floor_it_drives_into() {
        let mut world = fixed_world();
        assert!(world.put_cube_on_floor(0, 0.0, 0.8));
        for _ in 0..20 {
            World::advance(&mut world);
        }
        let before = world.cube_position(0);
        assert!(before[2] < 0.05 && (before[1] - 0.8).abs() < 0.01, "the cube lies on the floor: {before:?}");
        world.begin_straight(Pose2::new(0.0, 1.6, FRAC_PI_2), 0.3);
        for _ in 0..60 {
            World::advance(&mut world);
        }
        let after = world.cube_position(0);
        assert!(world.robot_pose().y > 1.55, "the base drove on: {:?}", world.robot_pose());
        assert!(after[1] - before[1] > 0.3, "the cube was pushed ahead: {before:?} -> {after:?}");
        assert!(world.stats().physics_steps > 0);
    }

    #[test]
    fn the_base_stops_at_a_wall_it_drives_into() {
        let mut world = fixed_world();
        // Straight at the partition (its near face is at y = -1.54) from (0, 0).
        world.begin_straight(Pose2::new(0.5, -1.6, FRAC_PI_2), 0.5);
        let mut touched = false;
        for _ in 0..80 {
            World::advance(&mut world);
            touched |= world.base_in_contact();
        }
        let y = world.robot_pose().y;
        assert!(touched, "the body touched the partition");
        assert!(y > -1.54 - 0.0 + BASE_RADIUS - 0.03 && y < -1.0, "it stopped at the wall: y = {y}");
        assert_eq!(world.navigation(), NavStatus::Moving, "the drive did not arrive");
    }

    #[test]
    fn a_move_to_whose_body_is_stopped_by_something_the_planner_does_not_know_stalls_with_a_reason() {
        use policyc_runtime::skill::Status;
        let mut world = fixed_world();
        let ids = world.bind_names(&["fetch_table2"]).expect("bind");
        // A pane the grid was built without (as a glass wall the map lacks) across the way.
        world.fixed.push(Footprint::new(Point::new(0.0, 1.2), Point::new(2.0, 0.05), 0.0));
        let (status, reason) = crate::run_skill(&mut world, "MoveTo", &ids, 60.0);
        assert_eq!(status, Status::Failure);
        assert_eq!(reason.as_deref(), Some("stalled: no progress for 5 s (the base is in contact)"));
        let t = world.time();
        assert!(t > 5.0 && t < 8.0, "it gave up 5 s after it stopped: {t} s");
        let y = world.robot_pose().y;
        assert!((y - (1.175 - BASE_RADIUS)).abs() < 0.03, "the body stopped at the pane: y = {y}");
        assert!(matches!(world.robot.base, Base::Idle), "the base was stopped");
    }

    #[test]
    fn without_randomize_no_draw_changes_the_set_up_and_with_it_the_seed_does() {
        let lab = Lab::default_lab().expect("lab");
        let fixed: Vec<u64> = (0..3)
            .map(|seed| {
                SimWorld::new(lab.clone(), &Scenario::nominal().fixed(), seed).expect("world").state_digest()
            })
            .collect();
        assert!(fixed.iter().all(|d| *d == fixed[0]), "{fixed:?}");
        let varied: BTreeSet<u64> = (0..8)
            .map(|seed| SimWorld::new(lab.clone(), &Scenario::nominal(), seed).expect("world").state_digest())
            .collect();
        assert_eq!(varied.len(), 8);
        // Every varied set-up keeps the cubes on their tables within reach and the robot free.
        for seed in 0..8 {
            let world = SimWorld::new(lab.clone(), &Scenario::nominal(), seed).expect("world");
            for c in 0..world.cubes.len() {
                let s = world.surface_under_cube(c).expect("on a table");
                let stand = world.lab.pose_facing_on_surface(s, world.cube_point(c));
                assert!(reach_from(&stand, world.cube_position(c)), "seed {seed}: cube {c} out of reach");
            }
            assert!(world.lab.grid.fits(world.robot_pose().position(), &[]), "seed {seed}");
        }
    }

    /// Wherever the arrival noise stops the base around the pose it picks a cube from, the
    /// cube is within reach (seed 29 of `battery-drain` drew cube1 at the far edge of its
    /// table, 0.899 m from the shoulder: 1.4 cm short of the pose, Pick failed "out of reach"
    /// on every tick until the tick limit).
    #[test]
    fn a_seeded_cube_stays_within_reach_of_every_noisy_arrival() {
        let lab = Lab::default_lab().expect("lab");
        let n = ARRIVAL_NOISE;
        for seed in 0..300 {
            let world = SimWorld::new(lab.clone(), &Scenario::nominal(), seed).expect("world");
            for c in 0..world.cubes.len() {
                let s = world.surface_under_cube(c).expect("on a table");
                let stand = world.lab.pose_facing_on_surface(s, world.cube_point(c));
                for (dx, dy, dyaw) in
                    [(-n, -n, -n), (-n, n, n), (n, -n, n), (n, n, -n), (-n, 0.0, 0.0), (0.0, -n, 0.0)]
                {
                    let arrived = Pose2::new(stand.x + dx, stand.y + dy, stand.yaw + dyaw / 5.0);
                    assert!(
                        reach_from(&arrived, world.cube_position(c)),
                        "seed {seed}: cube {c} at {:?} out of reach from {arrived:?}",
                        world.cube_position(c)
                    );
                }
            }
        }
    }
}
