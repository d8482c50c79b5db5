//! Scenarios: disturbances the world applies to a run, scripted (at a time, or on the n-th
//! occurrence of an event) or seeded-random, by name or from a TOML file.
//!
//! The named scenarios are the paper's reactivity cases. A scenario file lists
//! `[[disturbance]]` tables, each with a `kind`; unknown kinds and keys are errors with
//! their line. Names of cubes and tables are checked against the world when the run starts
//! ([`crate::SimWorld::new`]), so the same file works in any world that has them.
//!
//! Seeded variation: unless a scenario says `randomize = false`, each episode draws from its
//! seed the cubes' poses on their tables, the robot's start, every disturbance's timing and
//! parameters around the values written here, perception misses and range noise, and small
//! arrival-pose noise (see [`crate::SimWorld::new`]). `randomize = false` is the paper's fixed
//! set-up: exactly these values, every seed. A file may start from a named scenario with
//! `extends = "battery-drain"` (its disturbances first, then the file's), so
//! `extends = "battery-drain"` + `randomize = false` is that scenario's fixed episode.

use crate::spec::FileError;
use serde::Deserialize;
use toml::Spanned;

/// Errors of scenario files.
pub type ScenarioError = FileError;

/// The scenarios `--scenario NAME` knows, in the order the documentation lists them.
pub const NAMED_SCENARIOS: &[&str] = &[
    "nominal",
    "battery-drain",
    "cube-moved-after-done",
    "nav-blocked",
    "grasp-failure",
    "cube-dropped",
    "emergency",
    "random-faults",
    "person-crossing",
];

/// One thing that goes wrong.
#[derive(Clone, Debug, PartialEq)]
pub enum Disturbance {
    /// The battery level jumps to `level` (a sudden drain), at a time or after the robot has
    /// carried a cube for some distance ("`BatteryOk` drops in transport").
    BatteryLevel { level: f64, when: BatteryWhen },
    /// An obstacle (a person, a cart) appears on the target of the `nth_move`-th MoveTo or
    /// SafeMoveTo, `delay` seconds after it starts, and leaves after `duration` seconds:
    /// that MoveTo fails with "path blocked".
    BlockTarget { nth_move: u32, delay: f64, duration: f64, size: f64 },
    /// A grasp fails ("grasp slipped"): the `nth` grasp, or each with `probability` (seeded).
    GraspSlip { nth: Option<u32>, probability: Option<f64> },
    /// The held cube slips from the gripper after being carried `after_carrying` metres:
    /// on the `nth` carry, or on each with `probability` (seeded).
    DropCube { after_carrying: f64, nth: Option<u32>, probability: Option<f64> },
    /// A person moves `cube` onto the surface `to` (or a seeded-random fetch table when
    /// `to` is `"any"`).
    MoveCube { cube: String, to: String, when: MoveWhen },
    /// The emergency stop is pressed at `at` and released `duration` seconds later:
    /// `Safe` is false in between until the robot has shut down.
    Emergency { at: f64, duration: f64 },
    /// A person-sized body (a square of side `size`) walks at `speed` through the room from
    /// `at` seconds on, along `path` (floor points; empty: a seeded path across the room),
    /// and leaves at its end. It stops while the robot is in its way; the planner treats it
    /// as an obstacle and re-plans around it.
    Person { at: f64, speed: f64, size: f64, path: Vec<[f64; 2]> },
}

#[derive(Clone, Debug, PartialEq)]
pub enum BatteryWhen {
    At(f64),
    AfterCarrying(f64),
}

#[derive(Clone, Debug, PartialEq)]
pub enum MoveWhen {
    At(f64),
    /// Once the cube has rested on `surface` for `seconds` (the task was done).
    AfterRestingAt {
        surface: String,
        seconds: f64,
    },
}

/// A disturbance and where it was written.
#[derive(Clone, Debug, PartialEq)]
pub struct DisturbanceEntry {
    pub disturbance: Disturbance,
    pub line: Option<usize>,
}

/// A named set of disturbances.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub name: String,
    /// The file it came from (or `scenario NAME`), for messages.
    pub origin: String,
    pub disturbances: Vec<DisturbanceEntry>,
    /// Draw the set-up and the disturbances' parameters from the seed (the default); `false`
    /// is the fixed episode, the same for every seed.
    pub randomize: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    description: Option<String>,
    randomize: Option<bool>,
    extends: Option<Spanned<String>>,
    #[serde(default)]
    disturbance: Vec<Spanned<RawDisturbance>>,
}

#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
enum RawDisturbance {
    BatteryLevel {
        level: f64,
        at: Option<f64>,
        after_carrying: Option<f64>,
    },
    BlockTarget {
        nth_move: Option<u32>,
        delay: Option<f64>,
        duration: Option<f64>,
        size: Option<f64>,
    },
    GraspSlip {
        nth: Option<u32>,
        probability: Option<f64>,
    },
    DropCube {
        after_carrying: Option<f64>,
        nth: Option<u32>,
        probability: Option<f64>,
    },
    MoveCube {
        cube: String,
        to: String,
        at: Option<f64>,
        after_resting_at: Option<String>,
        rest_seconds: Option<f64>,
    },
    Emergency {
        at: f64,
        duration: Option<f64>,
    },
    Person {
        at: Option<f64>,
        speed: Option<f64>,
        size: Option<f64>,
        #[serde(default)]
        path: Vec<[f64; 2]>,
    },
}

impl Scenario {
    /// No disturbances.
    pub fn nominal() -> Scenario {
        Scenario {
            name: "nominal".to_string(),
            origin: "scenario nominal".to_string(),
            disturbances: Vec::new(),
            randomize: true,
        }
    }

    /// The same scenario without seeded variation: the paper's fixed episode.
    pub fn fixed(mut self) -> Scenario {
        self.randomize = false;
        self
    }

    /// A built-in scenario (see [`NAMED_SCENARIOS`]).
    pub fn named(name: &str) -> Option<Scenario> {
        use Disturbance::*;
        let list = match name {
            "nominal" => vec![],
            "battery-drain" => vec![BatteryLevel { level: 0.15, when: BatteryWhen::AfterCarrying(0.5) }],
            "cube-moved-after-done" => vec![MoveCube {
                cube: "cube".to_string(),
                to: "fetch_table2".to_string(),
                when: MoveWhen::AfterRestingAt { surface: "delivery".to_string(), seconds: 3.0 },
            }],
            "nav-blocked" => vec![BlockTarget { nth_move: 1, delay: 1.0, duration: 14.0, size: 0.5 }],
            "grasp-failure" => vec![GraspSlip { nth: Some(1), probability: None }],
            "cube-dropped" => vec![DropCube { after_carrying: 1.0, nth: Some(1), probability: None }],
            "emergency" => vec![Emergency { at: 6.0, duration: 8.0 }],
            "random-faults" => vec![
                GraspSlip { nth: None, probability: Some(0.2) },
                DropCube { after_carrying: 1.0, nth: None, probability: Some(0.15) },
            ],
            "person-crossing" => vec![Person { at: 2.0, speed: 0.8, size: 0.5, path: Vec::new() }],
            _ => return None,
        };
        Some(Scenario {
            name: name.to_string(),
            origin: format!("scenario {name}"),
            disturbances: list
                .into_iter()
                .map(|disturbance| DisturbanceEntry { disturbance, line: None })
                .collect(),
            randomize: true,
        })
    }

    /// Parse a scenario file; `origin` names it in messages.
    pub fn from_toml(source: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        let raw: RawScenario =
            toml::from_str(source).map_err(|e| FileError::from_toml(origin, source, &e))?;
        let _ = raw.description;
        let mut disturbances = Vec::new();
        if let Some(base) = raw.extends {
            let line = crate::spec::line_of(source, base.span().start);
            let name = base.into_inner();
            let named = Scenario::named(&name).ok_or_else(|| FileError {
                origin: origin.to_string(),
                line: Some(line),
                message: format!(
                    "`extends` = \"{name}\" is not a named scenario; the named scenarios are {}",
                    NAMED_SCENARIOS.join(", ")
                ),
            })?;
            disturbances.extend(named.disturbances);
        }
        for spanned in raw.disturbance {
            let offset = spanned.span().start;
            let line = crate::spec::line_of(source, offset);
            let fail = |message: String| FileError { origin: origin.to_string(), line: Some(line), message };
            let disturbance = lower(spanned.into_inner()).map_err(fail)?;
            disturbances.push(DisturbanceEntry { disturbance, line: Some(line) });
        }
        Ok(Scenario {
            name: raw.name.unwrap_or_else(|| origin.to_string()),
            origin: origin.to_string(),
            disturbances,
            randomize: raw.randomize.unwrap_or(true),
        })
    }
}

fn check_time(value: f64, key: &str) -> Result<f64, String> {
    if value >= 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(format!("`{key}` = {value} must be a time in seconds, not negative"))
    }
}

fn check_probability(value: Option<f64>) -> Result<Option<f64>, String> {
    match value {
        Some(p) if !(0.0..=1.0).contains(&p) => Err(format!("`probability` = {p} must be between 0 and 1")),
        other => Ok(other),
    }
}

/// Exactly one of `nth` and `probability`; `nth` defaults to 1.
fn one_trigger(nth: Option<u32>, probability: Option<f64>) -> Result<(Option<u32>, Option<f64>), String> {
    match (nth, check_probability(probability)?) {
        (Some(_), Some(_)) => Err("give either `nth` or `probability`, not both".to_string()),
        (Some(0), None) => Err("`nth` counts from 1".to_string()),
        (None, None) => Ok((Some(1), None)),
        other => Ok(other),
    }
}

fn lower(raw: RawDisturbance) -> Result<Disturbance, String> {
    Ok(match raw {
        RawDisturbance::BatteryLevel { level, at, after_carrying } => {
            if !(0.0..=1.0).contains(&level) {
                return Err(format!("`level` = {level} must be between 0 and 1"));
            }
            let when = match (at, after_carrying) {
                (Some(t), None) => BatteryWhen::At(check_time(t, "at")?),
                (None, Some(d)) => BatteryWhen::AfterCarrying(check_time(d, "after_carrying")?),
                _ => return Err("battery-level needs exactly one of `at` or `after_carrying`".to_string()),
            };
            Disturbance::BatteryLevel { level, when }
        }
        RawDisturbance::BlockTarget { nth_move, delay, duration, size } => {
            let nth_move = nth_move.unwrap_or(1);
            if nth_move == 0 {
                return Err("`nth_move` counts from 1".to_string());
            }
            let size = size.unwrap_or(0.5);
            if !(size > 0.05 && size < 3.0) {
                return Err(format!("`size` = {size} must be between 0.05 and 3 m"));
            }
            Disturbance::BlockTarget {
                nth_move,
                delay: check_time(delay.unwrap_or(1.0), "delay")?,
                duration: check_time(duration.unwrap_or(8.0), "duration")?,
                size,
            }
        }
        RawDisturbance::GraspSlip { nth, probability } => {
            let (nth, probability) = one_trigger(nth, probability)?;
            Disturbance::GraspSlip { nth, probability }
        }
        RawDisturbance::DropCube { after_carrying, nth, probability } => {
            let (nth, probability) = one_trigger(nth, probability)?;
            Disturbance::DropCube {
                after_carrying: check_time(after_carrying.unwrap_or(1.0), "after_carrying")?,
                nth,
                probability,
            }
        }
        RawDisturbance::MoveCube { cube, to, at, after_resting_at, rest_seconds } => {
            let when = match (at, after_resting_at) {
                (Some(t), None) if rest_seconds.is_none() => MoveWhen::At(check_time(t, "at")?),
                (None, Some(surface)) => MoveWhen::AfterRestingAt {
                    surface,
                    seconds: check_time(rest_seconds.unwrap_or(3.0), "rest_seconds")?,
                },
                (Some(_), None) => {
                    return Err("`rest_seconds` goes with `after_resting_at`, not `at`".to_string())
                }
                _ => return Err("move-cube needs exactly one of `at` or `after_resting_at`".to_string()),
            };
            Disturbance::MoveCube { cube, to, when }
        }
        RawDisturbance::Emergency { at, duration } => Disturbance::Emergency {
            at: check_time(at, "at")?,
            duration: check_time(duration.unwrap_or(8.0), "duration")?,
        },
        RawDisturbance::Person { at, speed, size, path } => {
            let speed = speed.unwrap_or(0.8);
            if !(speed > 0.0 && speed <= 3.0) {
                return Err(format!("`speed` = {speed} must be between 0 and 3 m/s"));
            }
            let size = size.unwrap_or(0.5);
            if !(size > 0.05 && size < 2.0) {
                return Err(format!("`size` = {size} must be between 0.05 and 2 m"));
            }
            if path.iter().flatten().any(|v| !v.is_finite()) {
                return Err("`path` points must be finite [x, y] pairs".to_string());
            }
            Disturbance::Person { at: check_time(at.unwrap_or(0.0), "at")?, speed, size, path }
        }
    })
}
