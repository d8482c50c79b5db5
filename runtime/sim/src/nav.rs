//! Navigation: an occupancy grid of the lab, distance-to-goal fields and planned paths.
//!
//! The grid stores, for every 10 cm cell, the distance from its centre to the nearest fixed
//! body (walls, tables, stations). A cell is free for a profile when that distance is at
//! least the robot's radius plus the profile's clearance, so MoveTo and SafeMoveTo share one
//! grid. A plan is a Dijkstra field from the goal (integer costs, so ties break the same way
//! on every machine), cached per goal cell and profile while no temporary obstacle stands in
//! the room; the path descends the field and is shortened by line-of-sight checks.

use crate::geometry::{Footprint, Point, Pose2};
use crate::spec::WorldSpec;
use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};
use std::sync::{Arc, Mutex};

/// Grid resolution in metres.
pub const CELL: f64 = 0.1;

/// The base's footprint, as a circle for planning (Ridgeback-sized).
pub const ROBOT_RADIUS: f64 = 0.45;

/// Near the start and the goal the path may use cells that only the bare footprint fits
/// (a robot docked close to a table must be able to leave it).
const ENDPOINT_SLACK_RADIUS: f64 = 0.35;

/// How a navigation skill drives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavProfile {
    /// Extra distance kept from obstacles, beyond the robot's radius.
    pub clearance: f64,
    /// Cruise speed, m/s.
    pub speed: f64,
    /// Turning rate, rad/s.
    pub yaw_rate: f64,
}

/// MoveTo: normal speed and clearance.
pub const MOVE_PROFILE: NavProfile = NavProfile { clearance: 0.12, speed: 0.8, yaw_rate: 1.2 };
/// SafeMoveTo: slower, and allowed closer to obstacles.
pub const SAFE_MOVE_PROFILE: NavProfile = NavProfile { clearance: 0.04, speed: 0.35, yaw_rate: 0.6 };

/// The lab's static occupancy, shared by every episode run in it.
#[derive(Debug)]
pub struct NavGrid {
    /// World coordinates of the centre of cell (0, 0).
    origin: Point,
    pub width: usize,
    pub height: usize,
    /// Distance from each cell centre to the nearest fixed body.
    clearance: Vec<f32>,
    /// Fields already computed, by (clearance in mm, goal cell).
    fields: Mutex<FieldCache>,
}

/// Distance fields by (clearance in mm, goal cell).
type FieldCache = BTreeMap<(u32, usize), Arc<Vec<u32>>>;

/// Something temporary that blocks the floor (a person, a cart).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TemporaryObstacle {
    pub footprint: Footprint,
}

const UNREACHED: u32 = u32::MAX;
const STRAIGHT_COST: u32 = 10;
const DIAGONAL_COST: u32 = 14;

impl NavGrid {
    /// Rasterise the room's fixed bodies.
    pub fn new(spec: &WorldSpec) -> NavGrid {
        let width = (spec.room_size.x / CELL).ceil().max(1.0) as usize;
        let height = (spec.room_size.y / CELL).ceil().max(1.0) as usize;
        let origin =
            Point::new(-(width as f64) * CELL / 2.0 + CELL / 2.0, -(height as f64) * CELL / 2.0 + CELL / 2.0);
        let bodies: Vec<Footprint> = spec
            .room_walls()
            .into_iter()
            .chain(spec.walls.iter().map(|w| w.footprint))
            .chain(spec.surfaces.iter().map(|s| s.footprint))
            .collect();
        let mut clearance = Vec::with_capacity(width * height);
        for row in 0..height {
            for col in 0..width {
                let p = origin + Point::new(col as f64 * CELL, row as f64 * CELL);
                let d = bodies.iter().map(|b| b.distance(p)).fold(f64::INFINITY, f64::min);
                clearance.push(d as f32);
            }
        }
        NavGrid { origin, width, height, clearance, fields: Mutex::new(BTreeMap::new()) }
    }

    /// The cell containing `p`, if it is in the room.
    pub fn cell_of(&self, p: Point) -> Option<usize> {
        let col = ((p.x - self.origin.x) / CELL + 0.5).floor();
        let row = ((p.y - self.origin.y) / CELL + 0.5).floor();
        if col < 0.0 || row < 0.0 || col >= self.width as f64 || row >= self.height as f64 {
            return None;
        }
        Some(row as usize * self.width + col as usize)
    }

    pub fn center_of(&self, cell: usize) -> Point {
        self.origin + Point::new((cell % self.width) as f64 * CELL, (cell / self.width) as f64 * CELL)
    }

    /// Distance from `p` to the nearest fixed body (read from the grid).
    pub fn static_clearance(&self, p: Point) -> f64 {
        self.cell_of(p).map_or(0.0, |c| self.clearance[c] as f64)
    }

    /// Distance from `p` to the nearest fixed body or temporary obstacle.
    fn clearance_at(&self, cell: usize, obstacles: &[TemporaryObstacle]) -> f64 {
        let p = self.center_of(cell);
        obstacles.iter().map(|o| o.footprint.distance(p)).fold(self.clearance[cell] as f64, f64::min)
    }

    /// Can the robot stand at `p` at all (bare footprint, fixed bodies and obstacles)?
    pub fn fits(&self, p: Point, obstacles: &[TemporaryObstacle]) -> bool {
        self.cell_of(p).is_some_and(|c| self.clearance_at(c, obstacles) >= ROBOT_RADIUS)
    }

    /// Is the segment clear for the profile (sampled every half cell)?
    pub fn segment_clear(&self, a: Point, b: Point, required: f64, obstacles: &[TemporaryObstacle]) -> bool {
        let steps = ((b - a).norm() / (CELL / 2.0)).ceil().max(1.0) as usize;
        (0..=steps).all(|i| {
            let p = a + (b - a) * (i as f64 / steps as f64);
            self.cell_of(p).is_some_and(|c| self.clearance_at(c, obstacles) >= required)
        })
    }

    /// Distance-to-goal field over cells free for `clearance` (integer costs).
    fn field(&self, goal: usize, clearance: f64, obstacles: &[TemporaryObstacle]) -> Arc<Vec<u32>> {
        let key = ((clearance * 1000.0).round() as u32, goal);
        if obstacles.is_empty() {
            if let Ok(cache) = self.fields.lock() {
                if let Some(field) = cache.get(&key) {
                    return Arc::clone(field);
                }
            }
        }
        let goal_point = self.center_of(goal);
        let required = ROBOT_RADIUS + clearance;
        let passable: Vec<bool> = (0..self.clearance.len())
            .map(|c| {
                let d = self.clearance_at(c, obstacles);
                d >= required
                    || (d >= ROBOT_RADIUS && (self.center_of(c) - goal_point).norm() <= ENDPOINT_SLACK_RADIUS)
            })
            .collect();
        let mut dist = vec![UNREACHED; self.clearance.len()];
        let mut heap = BinaryHeap::new();
        if passable[goal] {
            dist[goal] = 0;
            heap.push(Reverse((0u32, goal)));
        }
        // Each cell is settled once; the heap holds at most 8 entries per cell.
        while let Some(Reverse((d, cell))) = heap.pop() {
            if d > dist[cell] {
                continue;
            }
            for (next, cost) in self.neighbours(cell, &passable) {
                let nd = d + cost;
                if nd < dist[next] {
                    dist[next] = nd;
                    heap.push(Reverse((nd, next)));
                }
            }
        }
        let field = Arc::new(dist);
        if obstacles.is_empty() {
            if let Ok(mut cache) = self.fields.lock() {
                cache.insert(key, Arc::clone(&field));
            }
        }
        field
    }

    /// Passable 8-neighbours; diagonals only when both orthogonal cells are passable, so
    /// paths never cut an obstacle's corner.
    fn neighbours(&self, cell: usize, passable: &[bool]) -> impl Iterator<Item = (usize, u32)> + '_ {
        let (w, h) = (self.width as i64, self.height as i64);
        let (col, row) = ((cell % self.width) as i64, (cell / self.width) as i64);
        let ok = move |c: i64, r: i64| c >= 0 && r >= 0 && c < w && r < h && passable[(r * w + c) as usize];
        const STEPS: [(i64, i64); 8] = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)];
        let mut out = Vec::with_capacity(8);
        for (dc, dr) in STEPS {
            let (c, r) = (col + dc, row + dr);
            if !ok(c, r) {
                continue;
            }
            let diagonal = dc != 0 && dr != 0;
            if diagonal && !(ok(col + dc, row) && ok(col, row + dr)) {
                continue;
            }
            out.push(((r * w + c) as usize, if diagonal { DIAGONAL_COST } else { STRAIGHT_COST }));
        }
        out.into_iter()
    }

    /// Plan from `start` to `goal`: waypoints ending exactly at the goal's position.
    /// `Err` with a reason when no path exists.
    pub fn plan(
        &self,
        start: Point,
        goal: Pose2,
        profile: &NavProfile,
        obstacles: &[TemporaryObstacle],
    ) -> Result<Vec<Point>, String> {
        let goal_point = goal.position();
        let goal_cell = self.cell_of(goal_point).ok_or("path blocked: the goal is outside the room")?;
        if !self.fits(goal_point, obstacles) {
            return Err("path blocked: the goal is occupied".to_string());
        }
        let field = self.field(goal_cell, profile.clearance, obstacles);
        let start_cell = self.cell_of(start).ok_or("path blocked: the robot is outside the room")?;

        // A robot closer to a body than the profile allows (docked, or after SafeMoveTo)
        // first backs out to the nearest cell the field reaches.
        let entry = if field[start_cell] != UNREACHED {
            start_cell
        } else {
            self.maybe_escape_cell(start_cell, &field, obstacles).ok_or("path blocked")?
        };

        let mut cells = vec![entry];
        let mut current = entry;
        // Bounded: the field strictly decreases along the descent.
        for _ in 0..self.clearance.len() {
            if field[current] == 0 {
                break;
            }
            let next = self
                .descent_neighbours(current, &field)
                .filter(|&n| field[n] < field[current])
                .min_by_key(|&n| (field[n], n));
            match next {
                Some(n) => {
                    cells.push(n);
                    current = n;
                }
                None => return Err("path blocked".to_string()),
            }
        }
        if field[current] != 0 {
            return Err("path blocked".to_string());
        }

        // Line-of-sight shortening: from each kept point, jump to the farthest cell that
        // a straight segment reaches with the endpoint slack near start and goal.
        let required = ROBOT_RADIUS + profile.clearance;
        let mut points: Vec<Point> = cells.iter().map(|&c| self.center_of(c)).collect();
        points[0] = start;
        if let Some(last) = points.last_mut() {
            *last = goal_point;
        }
        let mut path = vec![start];
        let mut i = 0;
        while i + 1 < points.len() {
            let mut j = i + 1;
            while j + 1 < points.len()
                && self.shortcut_clear(points[i], points[j + 1], required, start, goal_point, obstacles)
            {
                j += 1;
            }
            path.push(points[j]);
            i = j;
        }
        // Start and goal in one cell: the descent is that cell alone, and the path must still
        // end at the goal (without it the drive had nowhere to go and never arrived).
        if path.last() != Some(&goal_point) {
            path.push(goal_point);
        }
        Ok(path)
    }

    fn shortcut_clear(
        &self,
        a: Point,
        b: Point,
        required: f64,
        start: Point,
        goal: Point,
        obstacles: &[TemporaryObstacle],
    ) -> bool {
        let steps = ((b - a).norm() / (CELL / 2.0)).ceil().max(1.0) as usize;
        (0..=steps).all(|i| {
            let p = a + (b - a) * (i as f64 / steps as f64);
            let Some(c) = self.cell_of(p) else { return false };
            let d = self.clearance_at(c, obstacles);
            let near_end =
                (p - start).norm() <= ENDPOINT_SLACK_RADIUS || (p - goal).norm() <= ENDPOINT_SLACK_RADIUS;
            d >= required || (near_end && d >= ROBOT_RADIUS)
        })
    }

    /// Neighbours a descent may step to: diagonals only past two reached orthogonal cells.
    fn descent_neighbours<'a>(&'a self, cell: usize, field: &'a [u32]) -> impl Iterator<Item = usize> + 'a {
        let w = self.width as i64;
        let (col, row) = ((cell % self.width) as i64, (cell / self.width) as i64);
        self.all_neighbours(cell).filter(move |&n| {
            let (c, r) = ((n % self.width) as i64, (n / self.width) as i64);
            if c == col || r == row {
                return true;
            }
            field[(row * w + c) as usize] != UNREACHED && field[(r * w + col) as usize] != UNREACHED
        })
    }

    fn all_neighbours(&self, cell: usize) -> impl Iterator<Item = usize> + '_ {
        let (w, h) = (self.width as i64, self.height as i64);
        let (col, row) = ((cell % self.width) as i64, (cell / self.width) as i64);
        [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]
            .into_iter()
            .map(move |(dc, dr)| (col + dc, row + dr))
            .filter(move |&(c, r)| c >= 0 && r >= 0 && c < w && r < h)
            .map(move |(c, r)| (r * w + c) as usize)
    }

    /// Nearest cell (breadth-first, within a metre) that the field reaches and that the
    /// bare footprint can drive to.
    fn maybe_escape_cell(
        &self,
        start: usize,
        field: &[u32],
        obstacles: &[TemporaryObstacle],
    ) -> Option<usize> {
        let limit = (1.0 / CELL) as usize;
        let mut seen = vec![false; self.clearance.len()];
        let mut frontier = vec![start];
        seen[start] = true;
        for _ in 0..=limit {
            let mut next = Vec::new();
            for &cell in &frontier {
                if field[cell] != UNREACHED {
                    return Some(cell);
                }
                for n in self.all_neighbours(cell) {
                    if !seen[n] && self.clearance_at(n, obstacles) >= ROBOT_RADIUS {
                        seen[n] = true;
                        next.push(n);
                    }
                }
            }
            frontier = next;
        }
        None
    }

    /// Is `goal` reachable from `start` for the profile (ignoring temporary obstacles)?
    pub fn reachable(&self, start: Point, goal: Pose2, profile: &NavProfile) -> bool {
        self.plan(start, goal, profile, &[]).is_ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_goal_in_the_start_cell_still_ends_the_path() {
        let spec = WorldSpec::default_lab().expect("lab");
        let grid = NavGrid::new(&spec);
        let start = Point::new(0.02, 0.02);
        let goal = Pose2::new(0.08, 0.07, 1.0);
        assert_eq!(grid.cell_of(start), grid.cell_of(goal.position()));
        let path = grid.plan(start, goal, &MOVE_PROFILE, &[]).expect("a path");
        assert_eq!(path.first(), Some(&start));
        assert_eq!(path.last(), Some(&goal.position()), "{path:?}");
    }
}
