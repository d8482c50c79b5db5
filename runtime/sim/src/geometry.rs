//! Planar geometry of the lab: robot poses and oriented boxes (walls, tables, stations).
//!
//! The simulator is 3-D (rapier), but navigation, reach checks and regions are planar: the
//! robot drives on the floor and every fixed body is an upright box. nalgebra's `Vector2`
//! carries the planar points so the maths reads like the textbook.

use nalgebra::Vector2;
use std::f64::consts::PI;

/// A planar point in metres.
pub type Point = Vector2<f64>;

/// A robot base pose: position and heading (radians, counter-clockwise from +x).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

impl Pose2 {
    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Pose2 { x, y, yaw: wrap_angle(yaw) }
    }

    pub fn position(&self) -> Point {
        Point::new(self.x, self.y)
    }

    /// Unit vector the robot faces.
    pub fn heading(&self) -> Point {
        Point::new(self.yaw.cos(), self.yaw.sin())
    }

    /// A point given in the robot's frame (x forward, y left), expressed in the world.
    pub fn to_world(&self, local: Point) -> Point {
        let (s, c) = self.yaw.sin_cos();
        Point::new(self.x + c * local.x - s * local.y, self.y + s * local.x + c * local.y)
    }

    /// A world point expressed in the robot's frame.
    pub fn to_local(&self, world: Point) -> Point {
        let (s, c) = self.yaw.sin_cos();
        let d = world - self.position();
        Point::new(c * d.x + s * d.y, -s * d.x + c * d.y)
    }

    /// Is `other` within `position_tolerance` metres and `yaw_tolerance` radians of `self`?
    pub fn is_near(&self, other: &Pose2, position_tolerance: f64, yaw_tolerance: f64) -> bool {
        (self.position() - other.position()).norm() <= position_tolerance
            && wrap_angle(self.yaw - other.yaw).abs() <= yaw_tolerance
    }
}

/// The angle in (-π, π].
pub fn wrap_angle(angle: f64) -> f64 {
    if !angle.is_finite() {
        return 0.0;
    }
    let mut a = angle % (2.0 * PI);
    if a > PI {
        a -= 2.0 * PI;
    } else if a <= -PI {
        a += 2.0 * PI;
    }
    a
}

/// An upright box seen from above: centre, half extents along its own axes, and yaw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    pub center: Point,
    pub half: Point,
    pub yaw: f64,
}

impl Footprint {
    pub fn new(center: Point, size: Point, yaw: f64) -> Self {
        Footprint { center, half: size / 2.0, yaw }
    }

    /// `p` in the box's own frame.
    pub fn to_local(&self, p: Point) -> Point {
        let (s, c) = self.yaw.sin_cos();
        let d = p - self.center;
        Point::new(c * d.x + s * d.y, -s * d.x + c * d.y)
    }

    /// A point of the box's own frame in the world.
    pub fn to_world(&self, local: Point) -> Point {
        let (s, c) = self.yaw.sin_cos();
        Point::new(self.center.x + c * local.x - s * local.y, self.center.y + s * local.x + c * local.y)
    }

    /// Is `p` inside the box shrunk by `margin` on every side (grown when negative)?
    pub fn contains(&self, p: Point, margin: f64) -> bool {
        let l = self.to_local(p);
        l.x.abs() <= self.half.x - margin && l.y.abs() <= self.half.y - margin
    }

    /// Distance from `p` to the box (0 inside).
    pub fn distance(&self, p: Point) -> f64 {
        let l = self.to_local(p);
        let dx = (l.x.abs() - self.half.x).max(0.0);
        let dy = (l.y.abs() - self.half.y).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }

    /// The four corners, counter-clockwise.
    pub fn corners(&self) -> [Point; 4] {
        let h = self.half;
        [
            self.to_world(Point::new(-h.x, -h.y)),
            self.to_world(Point::new(h.x, -h.y)),
            self.to_world(Point::new(h.x, h.y)),
            self.to_world(Point::new(-h.x, h.y)),
        ]
    }

    /// Do the two boxes overlap by more than `slack` metres? Separating-axis test, so
    /// boxes that only touch (a table against a wall) do not count.
    pub fn overlaps(&self, other: &Footprint, slack: f64) -> bool {
        let axes = [self.yaw, self.yaw + PI / 2.0, other.yaw, other.yaw + PI / 2.0];
        axes.iter().all(|&angle| {
            let axis = Point::new(angle.cos(), angle.sin());
            let (a_min, a_max) = project(&self.corners(), axis);
            let (b_min, b_max) = project(&other.corners(), axis);
            a_max.min(b_max) - a_min.max(b_min) > slack
        })
    }
}

fn project(corners: &[Point; 4], axis: Point) -> (f64, f64) {
    corners.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
        let d = c.dot(&axis);
        (lo.min(d), hi.max(d))
    })
}

/// A side of a box in its own frame: the robot works at a table from this side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
pub enum Side {
    #[serde(rename = "+x")]
    PlusX,
    #[serde(rename = "-x")]
    MinusX,
    #[serde(rename = "+y")]
    PlusY,
    #[serde(rename = "-y")]
    MinusY,
}

impl Side {
    /// Outward normal of the side, in the box's frame.
    pub fn normal(self) -> Point {
        match self {
            Side::PlusX => Point::new(1.0, 0.0),
            Side::MinusX => Point::new(-1.0, 0.0),
            Side::PlusY => Point::new(0.0, 1.0),
            Side::MinusY => Point::new(0.0, -1.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_stays_in_range() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-9);
        assert!((wrap_angle(-PI / 2.0 - 2.0 * PI) + PI / 2.0).abs() < 1e-9);
    }

    #[test]
    fn touching_boxes_do_not_overlap_but_crossing_ones_do() {
        let a = Footprint::new(Point::new(0.0, 0.0), Point::new(1.0, 1.0), 0.0);
        let touching = Footprint::new(Point::new(1.0, 0.0), Point::new(1.0, 1.0), 0.0);
        let crossing = Footprint::new(Point::new(0.8, 0.8), Point::new(1.0, 1.0), PI / 4.0);
        assert!(!a.overlaps(&touching, 0.001));
        assert!(a.overlaps(&crossing, 0.001));
    }

    #[test]
    fn local_and_world_frames_round_trip() {
        let pose = Pose2::new(1.0, 2.0, PI / 2.0);
        let world = pose.to_world(Point::new(1.0, 0.0));
        assert!((world - Point::new(1.0, 3.0)).norm() < 1e-9);
        assert!((pose.to_local(world) - Point::new(1.0, 0.0)).norm() < 1e-9);
    }
}
