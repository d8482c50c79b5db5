//! The simulated mobile manipulator (rapier3d + nalgebra): the paper's lab as the default
//! world, implementing the runtime's skill and condition interfaces.
//!
//! # Using it
//!
//! ```
//! use policyc_sim::{Lab, Scenario, SimWorld};
//! use policyc_runtime::skill::{Skill, Status, World};
//!
//! // The lab is built once (grid, planned fields) and shared by every episode.
//! let lab = Lab::default_lab().expect("the embedded lab loads");
//! let scenario = Scenario::named("nominal").expect("a built-in scenario");
//! let mut world = SimWorld::new(lab, &scenario, 42).expect("the scenario fits the lab");
//!
//! // Entities of a policy are bound by name (`world.bind(&model)` for a compiled model).
//! let ids = world.bind_names(&["cube", "delivery"]).expect("both exist in the lab");
//!
//! // Skills are driven the way every executor drives them: start, then poll once per tick.
//! let mut move_to = world.maybe_skill("MoveTo").expect("implemented");
//! move_to.start(&mut world, &ids[..1]);
//! let mut status = Status::Running;
//! while status == Status::Running && world.time() < 60.0 {
//!     status = move_to.poll(&mut world);
//!     world.advance();
//! }
//! assert_eq!(status, Status::Success);
//! let robot_at = world.maybe_condition("RobotAt").expect("implemented");
//! assert!(robot_at(&world, &ids[..1]));
//! ```
//!
//! # The pieces
//!
//! - [`WorldSpec`] (`spec.rs`): the TOML world schema and its checks. The default lab is
//!   [`DEFAULT_WORLD_TOML`] (`worlds/lab.toml`, embedded). Errors ([`FileError`]) carry the
//!   file and line: unknown keys, overlapping bodies, a cube on no surface, duplicate names.
//! - [`Lab`] (`lab.rs`): a validated world plus the navigation grid shared by episodes;
//!   checks that the robot can reach every table and station from its start.
//! - [`Scenario`] (`scenario.rs`): disturbances by name ([`NAMED_SCENARIOS`]) or from a TOML
//!   file, scripted (a time, the n-th MoveTo / grasp / carry) or seeded-random.
//! - [`SimWorld`] (`world.rs`): one episode — physics, robot, battery, disturbances,
//!   bindings; implements [`policyc_runtime::skill::World`]. A tick is [`TICK`] seconds
//!   (six 1/60 s physics steps, skipped while every cube sleeps).
//! - Skills (`skills.rs`): MoveTo, SafeMoveTo, Pick, Place, TuckArm, Search, Recharge, Dock,
//!   ShutDown ([`SimWorld::SKILLS`]); conditions RobotAt, InHand, ObjectAt, BatteryOk, Found,
//!   Docked, ArmTucked, Safe ([`SimWorld::CONDITIONS`]). Failures give a reason through
//!   `Skill::failure_reason`: "path blocked", "out of reach", "grasp slipped", ...
//! - [`Recorder`], [`RunStats`], [`LiveStatus`] (`record.rs`): the path coloured by skill
//!   and the events for [`plot::render_svg`], summary numbers, a progress-line snapshot.
//! - [`run_episode`] (`episode.rs`): one whole episode of a compiled policy in a fresh world
//!   (build, bind, run, collect); what `policyc run`, `policyc batch` and the benchmarks call.
//!
//! # Semantics worth knowing
//!
//! - `RobotAt(x)` compares the base pose with the pose the robot works at `x` from
//!   (tolerance [`POSITION_TOLERANCE`] m and [`YAW_TOLERANCE`] rad): a table's or station's
//!   working side; for a cube, the side of the table it lies on, slid to face it, or a free
//!   spot next to it on the floor. A cube in the gripper has no such pose.
//! - `ObjectAt(o, at)`: the cube lies still with its centre over `at`'s top.
//! - `BatteryOk`: level ≥ the world's `battery.low` (20 % in the lab); the battery drains
//!   with time, driving and arm motion, and refills at the recharge station.
//! - `Safe`: no emergency stop is pressed, or the robot has shut down for it; while it stays
//!   pressed a shut-down robot does not move (running skills wait).
//! - Determinism: rapier's enhanced determinism, integer-cost planning, a seeded SplitMix64;
//!   [`SimWorld::state_digest`] hashes the dynamic state bit for bit.

pub mod episode;
pub mod geometry;
pub mod lab;
pub mod nav;
pub mod plot;
pub mod record;
pub mod scenario;
pub mod skills;
pub mod spec;
pub mod world;

pub use episode::{run_episode, run_episode_observed, EpisodeError, EpisodeResult};
pub use lab::Lab;
pub use record::{Event, EventKind, LiveStatus, PathSample, Recorder, RunStats};
pub use scenario::{Disturbance, Scenario, ScenarioError, NAMED_SCENARIOS};
pub use spec::{FileError, WorldError, WorldSpec, DEFAULT_WORLD_NAME, DEFAULT_WORLD_TOML};
pub use world::{BindError, ObjectRef, SimWorld, POSITION_TOLERANCE, TICK, YAW_TOLERANCE};

use policyc_runtime::skill::{Status, World};
use std::sync::Arc;

/// `--world W`: `lab` (or nothing) is the embedded lab; anything else is a TOML file.
pub fn load_lab(name_or_path: &str) -> Result<Arc<Lab>, FileError> {
    if name_or_path == DEFAULT_WORLD_NAME {
        return Lab::default_lab();
    }
    let source = std::fs::read_to_string(name_or_path).map_err(|e| FileError {
        origin: name_or_path.to_string(),
        line: None,
        message: format!("cannot read the world file: {e} (the built-in world is `{DEFAULT_WORLD_NAME}`)"),
    })?;
    Lab::from_toml(&source, name_or_path)
}

/// `--scenario S`: a name of [`NAMED_SCENARIOS`], or a TOML file.
pub fn load_scenario(name_or_path: &str) -> Result<Scenario, FileError> {
    if let Some(scenario) = Scenario::named(name_or_path) {
        return Ok(scenario);
    }
    if !name_or_path.ends_with(".toml") && !std::path::Path::new(name_or_path).exists() {
        return Err(FileError {
            origin: "--scenario".to_string(),
            line: None,
            message: format!(
                "unknown scenario `{name_or_path}`; the named scenarios are {}, or give a .toml file",
                NAMED_SCENARIOS.join(", ")
            ),
        });
    }
    let source = std::fs::read_to_string(name_or_path).map_err(|e| FileError {
        origin: name_or_path.to_string(),
        line: None,
        message: format!("cannot read the scenario file: {e}"),
    })?;
    Scenario::from_toml(&source, name_or_path)
}

/// Ticks in `seconds` of simulated time (for `--max-time`).
pub fn ticks_for(seconds: f64) -> u64 {
    if seconds.is_finite() && seconds > 0.0 {
        (seconds / TICK).ceil() as u64
    } else {
        0
    }
}

/// Run one skill to its end: start it with `args`, then poll and advance until it stops
/// running or `max_seconds` of sim time pass. Returns the last status and the failure reason.
/// (For tests and tools that drive skills without an executor.)
pub fn run_skill(
    world: &mut SimWorld,
    name: &str,
    args: &[policyc_ir::model::EntityId],
    max_seconds: f64,
) -> (Status, Option<String>) {
    let Some(mut skill) = world.maybe_skill(name) else {
        return (Status::Failure, Some(format!("no skill `{name}` in this world")));
    };
    skill.start(world, args);
    let deadline = world.time() + max_seconds;
    loop {
        let status = skill.poll(world);
        if status != Status::Running {
            return (status, skill.failure_reason().map(str::to_string));
        }
        if world.time() >= deadline {
            skill.cancel(world);
            return (Status::Running, Some(format!("still running after {max_seconds} s")));
        }
        world.advance();
    }
}
