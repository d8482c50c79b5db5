//! What a run leaves behind for people: the robot's path coloured by the active skill and
//! the events along it (for the SVG plot), summary numbers, and a live status line.

use crate::geometry::Pose2;
use serde::Serialize;

/// Samples kept at most; a run longer than this keeps its first part (the plot says so).
pub const MAX_PATH_SAMPLES: usize = 200_000;
/// Events kept at most.
pub const MAX_EVENTS: usize = 20_000;

/// Where the robot was and which skill was driving it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PathSample {
    pub time: f64,
    pub x: f64,
    pub y: f64,
    /// The skill running at that moment, if any.
    pub skill: Option<&'static str>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EventKind {
    SkillStarted,
    SkillSucceeded,
    SkillFailed,
    SkillCancelled,
    /// A scenario disturbance fired.
    Disturbance,
    /// Something else worth marking (a marker found, a recharge completed).
    Note,
}

/// Something that happened at a place and time.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Event {
    pub time: f64,
    pub x: f64,
    pub y: f64,
    pub kind: EventKind,
    pub text: String,
}

/// The path and the events of one run.
#[derive(Clone, Debug, Default)]
pub struct Recorder {
    pub path: Vec<PathSample>,
    pub events: Vec<Event>,
    /// Samples or events were dropped because a limit was reached.
    pub truncated: bool,
}

/// A new sample is kept when the robot moved this far or the skill changed.
const SAMPLE_DISTANCE: f64 = 0.02;

impl Recorder {
    pub fn sample(&mut self, time: f64, pose: &Pose2, skill: Option<&'static str>) {
        if let Some(last) = self.path.last() {
            let moved = ((last.x - pose.x).powi(2) + (last.y - pose.y).powi(2)).sqrt();
            if moved < SAMPLE_DISTANCE && last.skill == skill {
                return;
            }
        }
        if self.path.len() >= MAX_PATH_SAMPLES {
            self.truncated = true;
            return;
        }
        self.path.push(PathSample { time, x: pose.x, y: pose.y, skill });
    }

    pub fn event(&mut self, time: f64, pose: &Pose2, kind: EventKind, text: String) {
        if self.events.len() >= MAX_EVENTS {
            self.truncated = true;
            return;
        }
        self.events.push(Event { time, x: pose.x, y: pose.y, kind, text });
    }
}

/// Numbers for the run summary.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RunStats {
    pub sim_time: f64,
    pub ticks: u64,
    /// Metres the base drove.
    pub distance_driven: f64,
    /// Completed recharges.
    pub recharges: u32,
    pub battery_final: f64,
    pub battery_min: f64,
    pub grasps: u32,
    pub grasp_failures: u32,
    pub drops: u32,
    pub disturbances: u32,
    /// Physics steps taken (the world skips them while every cube sleeps).
    pub physics_steps: u64,
}

/// A snapshot for a live progress line.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LiveStatus {
    pub sim_time: f64,
    pub battery: f64,
    pub active_skill: Option<&'static str>,
    pub pose: [f64; 3],
    /// Name of the cube in the gripper.
    pub holding: Option<String>,
}
