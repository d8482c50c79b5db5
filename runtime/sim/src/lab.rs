//! A validated lab: the world description plus what every episode in it shares — the
//! navigation grid (with its cache of planned fields) and the poses the robot works from.
//!
//! Built once per world and shared (`Arc`) by all episodes of a batch.

use crate::geometry::{Point, Pose2};
use crate::nav::{NavGrid, MOVE_PROFILE, ROBOT_RADIUS};
use crate::spec::{FileError, Role, Surface, WorldError, WorldSpec};
use std::sync::Arc;

/// Distance from a table's edge to the robot's centre when it works at the table.
pub const STANDOFF: f64 = 0.65;
/// Docked at the inspection table, the robot stands closer than when it works at a table.
pub const DOCK_STANDOFF: f64 = 0.5;
/// Search inspects a table from farther back, so the whole top is in the camera's view.
pub const VIEW_STANDOFF: f64 = 1.1;

/// A world ready to run episodes in.
#[derive(Debug)]
pub struct Lab {
    pub spec: WorldSpec,
    pub grid: NavGrid,
    /// Per surface: where the robot stands to work at it.
    approach: Vec<Pose2>,
    /// Per surface: where Search looks at it from.
    viewpoint: Vec<Pose2>,
}

impl Lab {
    /// Build the grid and check that the robot can start and reach every table and station.
    pub fn new(spec: WorldSpec) -> Result<Lab, WorldError> {
        let grid = NavGrid::new(&spec);
        let start = spec.robot_start.position();
        if !grid.fits(start, &[]) {
            return Err(FileError {
                origin: spec.origin.clone(),
                line: spec.robot_start_line,
                message: format!(
                    "the robot's start ({}, {}) is too close to an obstacle (it needs {ROBOT_RADIUS} m around it)",
                    start.x, start.y
                ),
            });
        }
        let approach: Vec<Pose2> = spec.surfaces.iter().map(|s| work_pose(s, STANDOFF)).collect();
        for (surface, pose) in spec.surfaces.iter().zip(&approach) {
            if !grid.reachable(start, *pose, &MOVE_PROFILE) {
                return Err(FileError {
                    origin: spec.origin.clone(),
                    line: Some(surface.line),
                    message: format!(
                        "the robot cannot reach `{}` from its start: the place it works from, ({:.2}, {:.2}), is blocked or walled off",
                        surface.name, pose.x, pose.y
                    ),
                });
            }
        }
        let viewpoint = spec
            .surfaces
            .iter()
            .zip(&approach)
            .map(|(s, near)| {
                let far = work_pose(s, VIEW_STANDOFF);
                if grid.reachable(start, far, &MOVE_PROFILE) {
                    far
                } else {
                    *near
                }
            })
            .collect();
        Ok(Lab { spec, grid, approach, viewpoint })
    }

    /// The embedded lab of the paper.
    pub fn default_lab() -> Result<Arc<Lab>, WorldError> {
        Ok(Arc::new(Lab::new(WorldSpec::default_lab()?)?))
    }

    /// Load a world: `lab` is the embedded one, anything else is TOML text with its origin.
    pub fn from_toml(source: &str, origin: &str) -> Result<Arc<Lab>, WorldError> {
        Ok(Arc::new(Lab::new(WorldSpec::from_toml(source, origin)?)?))
    }

    pub fn approach_pose(&self, surface: usize) -> Pose2 {
        self.approach[surface]
    }

    pub fn viewpoint(&self, surface: usize) -> Pose2 {
        self.viewpoint[surface]
    }

    pub fn dock_pose(&self, surface: usize) -> Pose2 {
        work_pose(&self.spec.surfaces[surface], DOCK_STANDOFF)
    }

    /// Surfaces with `role`, in file order.
    pub fn surfaces_with(&self, role: Role) -> impl Iterator<Item = usize> + '_ {
        self.spec.surfaces.iter().enumerate().filter(move |(_, s)| s.role == role).map(|(i, _)| i)
    }

    /// Where to stand to pick a cube lying at `p` on `surface`: at the working side, slid
    /// along the edge to face the cube (and back towards the middle if a wall is in the way).
    pub fn pose_facing_on_surface(&self, surface: usize, p: Point) -> Pose2 {
        let s = &self.spec.surfaces[surface];
        let (normal, half_depth, tangent, half_width) = side_axes(s);
        let lateral = (p - s.footprint.center).dot(&tangent).clamp(-half_width, half_width);
        let facing = (-normal.y).atan2(-normal.x);
        let base = s.footprint.center + normal * (half_depth + STANDOFF);
        // Bounded: at most 2 × half_width / 5 cm candidates.
        let steps = (half_width / 0.05).ceil() as usize + 1;
        for k in 0..=steps {
            let l = lateral - lateral.signum() * (k as f64 * 0.05).min(lateral.abs());
            let candidate = base + tangent * l;
            if self.grid.static_clearance(candidate) >= ROBOT_RADIUS + MOVE_PROFILE.clearance {
                return Pose2::new(candidate.x, candidate.y, facing);
            }
        }
        self.approach[surface]
    }

    /// Where to stand to pick a cube lying on the floor at `p`: the first of eight directions,
    /// starting with the one towards the room's centre, where the robot fits.
    pub fn pose_facing_on_floor(&self, p: Point) -> Pose2 {
        let towards_centre = if p.norm() > 1e-6 { (-p.y).atan2(-p.x) } else { 0.0 };
        const OFFSETS_DEG: [f64; 8] = [0.0, 45.0, -45.0, 90.0, -90.0, 135.0, -135.0, 180.0];
        let candidates: Vec<Pose2> = OFFSETS_DEG
            .iter()
            .map(|offset| {
                let angle = towards_centre + offset.to_radians();
                let at = p + Point::new(angle.cos(), angle.sin()) * (STANDOFF - 0.05);
                Pose2::new(at.x, at.y, angle + std::f64::consts::PI)
            })
            .collect();
        let roomy = candidates
            .iter()
            .find(|c| self.grid.static_clearance(c.position()) >= ROBOT_RADIUS + MOVE_PROFILE.clearance);
        let fits = candidates.iter().find(|c| self.grid.static_clearance(c.position()) >= ROBOT_RADIUS);
        *roomy.or(fits).unwrap_or(&candidates[0])
    }
}

/// Outward normal of the working side, half depth along it, the edge's direction and half
/// width along it (world frame).
fn side_axes(s: &Surface) -> (Point, f64, Point, f64) {
    let local = s.approach.normal();
    let (sin, cos) = s.footprint.yaw.sin_cos();
    let normal = Point::new(cos * local.x - sin * local.y, sin * local.x + cos * local.y);
    let tangent = Point::new(-normal.y, normal.x);
    let (half_depth, half_width) = if local.x != 0.0 {
        (s.footprint.half.x, s.footprint.half.y)
    } else {
        (s.footprint.half.y, s.footprint.half.x)
    };
    (normal, half_depth, tangent, half_width)
}

/// The robot's pose `standoff` metres out from the middle of the working side, facing it.
fn work_pose(s: &Surface, standoff: f64) -> Pose2 {
    let (normal, half_depth, _, _) = side_axes(s);
    let p = s.footprint.center + normal * (half_depth + standoff);
    Pose2::new(p.x, p.y, (-normal.y).atan2(-normal.x))
}
