//! World files: the TOML schema of a lab (room, walls, tables, stations, cubes, robot start,
//! battery), its validation, and the default lab embedded in the binary.
//!
//! Every mistake is reported with the line it is on: syntax errors and unknown keys come
//! from `toml` (its errors carry byte spans), semantic ones (overlapping bodies, a cube on no
//! surface, duplicate names) from the span of the offending entry's `name`. Reachability of
//! the stations needs the navigation grid, so [`crate::Lab::new`] checks it.

use crate::geometry::{Footprint, Point, Pose2, Side};
use serde::Deserialize;
use std::fmt;
use toml::Spanned;

/// The paper's lab, embedded so `policyc run` needs no file.
pub const DEFAULT_WORLD_TOML: &str = include_str!("../worlds/lab.toml");

/// Name under which the embedded lab is known (`--world lab`).
pub const DEFAULT_WORLD_NAME: &str = "lab";

/// A world or scenario file that cannot be used, with the line of the mistake.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileError {
    /// The file name (or `lab` for the embedded world), for the message.
    pub origin: String,
    /// 1-based line of the mistake, when it has one.
    pub line: Option<usize>,
    pub message: String,
}

/// Errors of world files.
pub type WorldError = FileError;

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{}: {}", self.origin, line, self.message),
            None => write!(f, "{}: {}", self.origin, self.message),
        }
    }
}

impl std::error::Error for FileError {}

impl FileError {
    pub(crate) fn at(origin: &str, source: &str, offset: Option<usize>, message: String) -> Self {
        FileError { origin: origin.to_string(), line: offset.map(|o| line_of(source, o)), message }
    }

    /// A `toml` parse or schema error, located by its span.
    pub(crate) fn from_toml(origin: &str, source: &str, err: &toml::de::Error) -> Self {
        let message = err.message().trim_end().to_string();
        FileError::at(origin, source, err.span().map(|s| s.start), message)
    }
}

/// 1-based line number of a byte offset.
pub(crate) fn line_of(source: &str, offset: usize) -> usize {
    let end = offset.min(source.len());
    source.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count() + 1
}

/// What a table or station is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// A fetch table: cubes lie on it; Search inspects it.
    Fetch,
    /// Where cubes are delivered.
    Delivery,
    /// Where Recharge refills the battery.
    Recharge,
    /// Where Dock docks (the inspection table).
    Dock,
}

/// A fixed obstacle without a surface to work at.
#[derive(Clone, Debug, PartialEq)]
pub struct Wall {
    pub name: String,
    pub footprint: Footprint,
    pub height: f64,
    pub line: usize,
}

/// A table or a station: a box with a top the robot can pick from or place on.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    pub name: String,
    pub role: Role,
    pub footprint: Footprint,
    /// Height of the top above the floor.
    pub height: f64,
    /// The side, in the box's frame, the robot works from.
    pub approach: Side,
    pub line: usize,
}

/// A cube with a marker, lying on a surface at the start.
#[derive(Clone, Debug, PartialEq)]
pub struct CubeSpec {
    pub name: String,
    /// Other names of the same cube (`cube` for `cube1` in the lab).
    pub aliases: Vec<String>,
    pub position: Point,
    pub yaw: f64,
    /// Edge length in metres.
    pub size: f64,
    /// AprilTag id of its marker.
    pub marker: u32,
    pub line: usize,
}

/// How the battery drains and refills; levels are fractions of a full battery.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatteryParams {
    pub initial: f64,
    /// `BatteryOk` is false below this level (the paper's 20 %).
    pub low: f64,
    pub idle_per_second: f64,
    pub drive_per_metre: f64,
    pub arm_per_second: f64,
    pub recharge_per_second: f64,
}

impl Default for BatteryParams {
    fn default() -> Self {
        BatteryParams {
            initial: 1.0,
            low: 0.2,
            idle_per_second: 0.0004,
            drive_per_metre: 0.002,
            arm_per_second: 0.0004,
            recharge_per_second: 0.05,
        }
    }
}

/// A validated world description (before the navigation grid is built).
#[derive(Clone, Debug, PartialEq)]
pub struct WorldSpec {
    pub name: String,
    /// The file it came from, for messages.
    pub origin: String,
    /// Inner extent of the room; the origin is its centre.
    pub room_size: Point,
    pub wall_thickness: f64,
    pub wall_height: f64,
    pub robot_start: Pose2,
    pub robot_start_line: Option<usize>,
    pub battery: BatteryParams,
    pub walls: Vec<Wall>,
    pub surfaces: Vec<Surface>,
    pub cubes: Vec<CubeSpec>,
}

// ----- the file schema -------------------------------------------------------------------

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorld {
    name: Option<String>,
    room: RawRoom,
    robot: Option<RawRobot>,
    battery: Option<RawBattery>,
    #[serde(default)]
    walls: Vec<RawWall>,
    #[serde(default)]
    tables: Vec<RawSurface>,
    #[serde(default)]
    stations: Vec<RawSurface>,
    #[serde(default)]
    cubes: Vec<RawCube>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRoom {
    size: [f64; 2],
    wall_thickness: Option<f64>,
    wall_height: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    /// x, y, yaw in degrees.
    start: Spanned<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBattery {
    initial: Option<f64>,
    low: Option<f64>,
    idle_per_second: Option<f64>,
    drive_per_metre: Option<f64>,
    arm_per_second: Option<f64>,
    recharge_per_second: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWall {
    name: Spanned<String>,
    center: [f64; 2],
    size: [f64; 2],
    /// Degrees.
    yaw: Option<f64>,
    height: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSurface {
    name: Spanned<String>,
    role: Option<Role>,
    center: [f64; 2],
    size: [f64; 2],
    height: f64,
    /// Degrees.
    yaw: Option<f64>,
    approach: Side,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCube {
    name: Spanned<String>,
    #[serde(default)]
    aliases: Vec<String>,
    position: [f64; 2],
    yaw: Option<f64>,
    size: Option<f64>,
    marker: u32,
}

/// Longest side of a room, in metres.
pub const MAX_ROOM_SIDE: f64 = 100.0;

/// Edge of the lab's cubes (5 cm, as in the paper's pick-and-place).
pub const DEFAULT_CUBE_SIZE: f64 = 0.05;

impl WorldSpec {
    /// The embedded lab. It is tested to load, so failure here is a bug in the crate.
    pub fn default_lab() -> Result<WorldSpec, WorldError> {
        WorldSpec::from_toml(DEFAULT_WORLD_TOML, DEFAULT_WORLD_NAME)
    }

    /// Parse and check a world file; `origin` names it in messages.
    pub fn from_toml(source: &str, origin: &str) -> Result<WorldSpec, WorldError> {
        let raw: RawWorld = toml::from_str(source).map_err(|e| FileError::from_toml(origin, source, &e))?;
        let err = |offset: usize, message: String| FileError::at(origin, source, Some(offset), message);

        let [room_w, room_d] = raw.room.size;
        let plain = |message: &str| FileError {
            origin: origin.to_string(),
            line: None,
            message: message.to_string(),
        };
        if !(room_w > 0.0 && room_d > 0.0 && room_w.is_finite() && room_d.is_finite()) {
            return Err(plain("the room size must be two positive numbers"));
        }
        // The planner keeps a 10 cm grid of the floor: bound it.
        if room_w > MAX_ROOM_SIDE || room_d > MAX_ROOM_SIDE {
            return Err(plain(&format!("the room may be at most {MAX_ROOM_SIDE} m on a side")));
        }
        let room_size = Point::new(room_w, room_d);
        let wall_thickness = raw.room.wall_thickness.unwrap_or(0.1);
        let wall_height = raw.room.wall_height.unwrap_or(1.2);
        if !(wall_thickness > 0.0 && wall_thickness <= 2.0 && wall_height > 0.0 && wall_height <= 10.0) {
            return Err(plain(
                "the room's wall_thickness (up to 2 m) and wall_height (up to 10 m) must be positive",
            ));
        }

        let (robot_start, robot_start_line) = match &raw.robot {
            Some(robot) => {
                let [x, y, yaw] = *robot.start.get_ref();
                (Pose2::new(x, y, yaw.to_radians()), Some(line_of(source, robot.start.span().start)))
            }
            None => (Pose2::new(0.0, 0.0, 0.0), None),
        };
        let inside_room =
            |p: Point, margin: f64| p.x.abs() <= room_w / 2.0 - margin && p.y.abs() <= room_d / 2.0 - margin;
        if !inside_room(robot_start.position(), 0.0) {
            return Err(FileError {
                origin: origin.to_string(),
                line: robot_start_line,
                message: format!(
                    "the robot starts at ({}, {}), outside the room",
                    robot_start.x, robot_start.y
                ),
            });
        }

        let battery = parse_battery(raw.battery.as_ref()).map_err(|message| FileError {
            origin: origin.to_string(),
            line: None,
            message,
        })?;

        let mut names: Vec<(String, usize)> = Vec::new();
        let mut claim = |name: &Spanned<String>, kind: &str| -> Result<(), WorldError> {
            let offset = name.span().start;
            let text = name.get_ref();
            if text.is_empty() || !text.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(err(offset, format!("{kind} name `{text}` must be letters, digits and `_`")));
            }
            if let Some((_, first)) = names.iter().find(|(n, _)| n == text) {
                return Err(err(offset, format!("duplicate name `{text}` (first used on line {first})")));
            }
            names.push((text.clone(), line_of(source, offset)));
            Ok(())
        };

        let mut walls = Vec::new();
        for wall in &raw.walls {
            claim(&wall.name, "wall")?;
            let footprint = footprint_of(wall.center, wall.size, wall.yaw).ok_or_else(|| {
                err(wall.name.span().start, format!("wall `{}` needs a positive size", wall.name.get_ref()))
            })?;
            let height = wall.height.unwrap_or(wall_height);
            if !(height > 0.0 && height <= 10.0) {
                return Err(err(
                    wall.name.span().start,
                    format!("wall `{}` needs a height between 0 and 10 m", wall.name.get_ref()),
                ));
            }
            walls.push(Wall {
                name: wall.name.get_ref().clone(),
                footprint,
                height,
                line: line_of(source, wall.name.span().start),
            });
        }

        let mut surfaces = Vec::new();
        for (raw_surface, is_station) in
            raw.tables.iter().map(|t| (t, false)).chain(raw.stations.iter().map(|s| (s, true)))
        {
            let kind = if is_station { "station" } else { "table" };
            claim(&raw_surface.name, kind)?;
            let offset = raw_surface.name.span().start;
            let name = raw_surface.name.get_ref().clone();
            let role = match (raw_surface.role, is_station) {
                (Some(role), _) => role,
                (None, false) => Role::Fetch,
                (None, true) => {
                    return Err(err(
                        offset,
                        format!("station `{name}` needs a role: \"delivery\", \"recharge\" or \"dock\""),
                    ))
                }
            };
            let footprint = footprint_of(raw_surface.center, raw_surface.size, raw_surface.yaw)
                .ok_or_else(|| err(offset, format!("{kind} `{name}` needs a positive size")))?;
            if !(raw_surface.height > 0.0 && raw_surface.height < 2.0) {
                return Err(err(offset, format!("{kind} `{name}` needs a height between 0 and 2 m")));
            }
            surfaces.push(Surface {
                name,
                role,
                footprint,
                height: raw_surface.height,
                approach: raw_surface.approach,
                line: line_of(source, offset),
            });
        }

        // Bodies must lie in the room and must not overlap one another (touching is fine).
        let bodies: Vec<(&str, &Footprint, usize)> = walls
            .iter()
            .map(|w| (w.name.as_str(), &w.footprint, w.line))
            .chain(surfaces.iter().map(|s| (s.name.as_str(), &s.footprint, s.line)))
            .collect();
        for (i, (name, footprint, line)) in bodies.iter().enumerate() {
            if let Some(corner) = footprint.corners().iter().find(|c| !inside_room(**c, -1e-6)) {
                return Err(FileError {
                    origin: origin.to_string(),
                    line: Some(*line),
                    message: format!(
                        "`{name}` reaches outside the room (corner at ({:.2}, {:.2}))",
                        corner.x, corner.y
                    ),
                });
            }
            if let Some((other, _, other_line)) =
                bodies[..i].iter().find(|(_, f, _)| f.overlaps(footprint, 1e-3))
            {
                return Err(FileError {
                    origin: origin.to_string(),
                    line: Some(*line),
                    message: format!("`{name}` overlaps `{other}` (line {other_line})"),
                });
            }
        }

        let mut cubes: Vec<CubeSpec> = Vec::new();
        for raw_cube in &raw.cubes {
            claim(&raw_cube.name, "cube")?;
            let offset = raw_cube.name.span().start;
            let name = raw_cube.name.get_ref().clone();
            for alias in &raw_cube.aliases {
                claim(&Spanned::new(offset..offset, alias.clone()), "alias")?;
            }
            let size = raw_cube.size.unwrap_or(DEFAULT_CUBE_SIZE);
            if !(size > 0.005 && size < 0.3) {
                return Err(err(offset, format!("cube `{name}` needs a size between 0.005 and 0.3 m")));
            }
            let position = Point::new(raw_cube.position[0], raw_cube.position[1]);
            if !surfaces.iter().any(|s| s.footprint.contains(position, size / 2.0)) {
                return Err(err(
                    offset,
                    format!("cube `{name}` at ({}, {}) is on no table or station", position.x, position.y),
                ));
            }
            let yaw = raw_cube.yaw.unwrap_or(0.0).to_radians();
            let footprint = Footprint::new(position, Point::new(size, size), yaw);
            if let Some(other) = cubes.iter().find(|c| {
                Footprint::new(c.position, Point::new(c.size, c.size), c.yaw).overlaps(&footprint, 1e-4)
            }) {
                return Err(err(
                    offset,
                    format!("cube `{name}` overlaps cube `{}` (line {})", other.name, other.line),
                ));
            }
            cubes.push(CubeSpec {
                name,
                aliases: raw_cube.aliases.clone(),
                position,
                yaw,
                size,
                marker: raw_cube.marker,
                line: line_of(source, offset),
            });
        }

        Ok(WorldSpec {
            name: raw.name.unwrap_or_else(|| origin.to_string()),
            origin: origin.to_string(),
            room_size,
            wall_thickness,
            wall_height,
            robot_start,
            robot_start_line,
            battery,
            walls,
            surfaces,
            cubes,
        })
    }

    /// The four walls around the room, as boxes just outside its inner extent.
    pub fn room_walls(&self) -> [Footprint; 4] {
        let (w, d, t) = (self.room_size.x, self.room_size.y, self.wall_thickness.max(0.01));
        [
            Footprint::new(Point::new(0.0, d / 2.0 + t / 2.0), Point::new(w + 2.0 * t, t), 0.0),
            Footprint::new(Point::new(0.0, -d / 2.0 - t / 2.0), Point::new(w + 2.0 * t, t), 0.0),
            Footprint::new(Point::new(w / 2.0 + t / 2.0, 0.0), Point::new(t, d), 0.0),
            Footprint::new(Point::new(-w / 2.0 - t / 2.0, 0.0), Point::new(t, d), 0.0),
        ]
    }

    /// The surface called `name`.
    pub fn maybe_surface(&self, name: &str) -> Option<usize> {
        self.surfaces.iter().position(|s| s.name == name)
    }

    /// The cube called `name` or with that alias.
    pub fn maybe_cube(&self, name: &str) -> Option<usize> {
        self.cubes.iter().position(|c| c.name == name || c.aliases.iter().any(|a| a == name))
    }

    /// Every name a policy entity can be bound to, sorted.
    pub fn object_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self
            .surfaces
            .iter()
            .map(|s| s.name.clone())
            .chain(
                self.cubes
                    .iter()
                    .flat_map(|c| std::iter::once(c.name.clone()).chain(c.aliases.iter().cloned())),
            )
            .collect();
        names.sort();
        names
    }
}

fn footprint_of(center: [f64; 2], size: [f64; 2], yaw_degrees: Option<f64>) -> Option<Footprint> {
    let ok = |v: f64| v.is_finite();
    if !(size[0] > 0.0 && size[1] > 0.0 && size.iter().chain(center.iter()).all(|&v| ok(v))) {
        return None;
    }
    Some(Footprint::new(
        Point::new(center[0], center[1]),
        Point::new(size[0], size[1]),
        yaw_degrees.unwrap_or(0.0).to_radians(),
    ))
}

fn parse_battery(raw: Option<&RawBattery>) -> Result<BatteryParams, String> {
    let mut params = BatteryParams::default();
    let Some(raw) = raw else { return Ok(params) };
    let fraction = |v: Option<f64>, default: f64, key: &str| match v {
        Some(v) if (0.0..=1.0).contains(&v) => Ok(v),
        Some(v) => Err(format!("battery `{key}` = {v} must be between 0 and 1")),
        None => Ok(default),
    };
    let rate = |v: Option<f64>, default: f64, key: &str| match v {
        Some(v) if v >= 0.0 && v.is_finite() => Ok(v),
        Some(v) => Err(format!("battery `{key}` = {v} must not be negative")),
        None => Ok(default),
    };
    params.initial = fraction(raw.initial, params.initial, "initial")?;
    params.low = fraction(raw.low, params.low, "low")?;
    params.idle_per_second = rate(raw.idle_per_second, params.idle_per_second, "idle_per_second")?;
    params.drive_per_metre = rate(raw.drive_per_metre, params.drive_per_metre, "drive_per_metre")?;
    params.arm_per_second = rate(raw.arm_per_second, params.arm_per_second, "arm_per_second")?;
    params.recharge_per_second =
        rate(raw.recharge_per_second, params.recharge_per_second, "recharge_per_second")?;
    Ok(params)
}
