//! A top-down SVG of a run, like the paper's figure of the lab run: the room, its walls,
//! tables and stations, the cubes where they ended, the robot's path coloured by the skill
//! that was driving, and the events (failures, disturbances) marked and listed.
//!
//! Drawn with plotters' SVG backend straight in pixel coordinates, so no font files are
//! needed (the backend writes `<text>` elements).

use crate::record::EventKind;
use crate::spec::Role;
use crate::world::SimWorld;
use plotters::prelude::*;
use std::fmt;

/// Pixels per metre.
const SCALE: f64 = 80.0;
const MARGIN: f64 = 40.0;
const LEGEND_WIDTH: u32 = 330;
/// Events listed in the legend at most.
const MAX_LISTED_EVENTS: usize = 18;

/// The plot could not be drawn.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlotError(pub String);

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot draw the plot: {}", self.0)
    }
}

impl std::error::Error for PlotError {}

/// The colour of the path while `skill` runs (idle: grey).
pub fn skill_colour(skill: Option<&str>) -> RGBColor {
    match skill {
        Some("MoveTo") => RGBColor(31, 119, 180),
        Some("SafeMoveTo") => RGBColor(23, 190, 207),
        Some("Pick") => RGBColor(44, 160, 44),
        Some("Place") => RGBColor(148, 103, 189),
        Some("TuckArm") => RGBColor(127, 127, 127),
        Some("Search") => RGBColor(255, 127, 14),
        Some("Recharge") => RGBColor(188, 189, 34),
        Some("Dock") => RGBColor(140, 86, 75),
        Some("ShutDown") => RGBColor(214, 39, 40),
        Some(_) => RGBColor(227, 119, 194),
        None => RGBColor(190, 190, 190),
    }
}

fn role_colour(role: Role) -> RGBColor {
    match role {
        Role::Fetch => RGBColor(222, 196, 150),
        Role::Delivery => RGBColor(170, 220, 160),
        Role::Recharge => RGBColor(250, 230, 120),
        Role::Dock => RGBColor(160, 200, 235),
    }
}

fn draw_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> PlotError {
    PlotError(e.to_string())
}

/// Where a map puts world coordinates: pixel `(origin[0] + x·scale, origin[1] − y·scale)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    pub origin: [f64; 2],
    /// Pixels per metre.
    pub scale: f64,
}

/// The lab's top view without a run — floor, walls, tables and stations with their names — as
/// an SVG of `width × height` pixels, and where it puts world coordinates (for `policyc view`,
/// which draws the robot, the cubes and the path over it tick by tick).
pub fn map_svg(lab: &crate::Lab) -> Result<(String, u32, u32, Projection), PlotError> {
    let spec = &lab.spec;
    let (room_w, room_d) = (spec.room_size.x, spec.room_size.y);
    let width = (room_w * SCALE + 2.0 * MARGIN).ceil() as u32;
    let height = (room_d * SCALE + 2.0 * MARGIN).ceil() as u32;
    let projection =
        Projection { origin: [MARGIN + room_w / 2.0 * SCALE, MARGIN + room_d / 2.0 * SCALE], scale: SCALE };
    let px = |x: f64, y: f64| -> (i32, i32) {
        ((projection.origin[0] + x * SCALE).round() as i32, (projection.origin[1] - y * SCALE).round() as i32)
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        draw_room(&root, spec, &px)?;
        root.present().map_err(draw_err)?;
    }
    Ok((svg, width, height, projection))
}

/// Floor, walls, tables and stations with their names.
fn draw_room(
    root: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    spec: &crate::spec::WorldSpec,
    px: &dyn Fn(f64, f64) -> (i32, i32),
) -> Result<(), PlotError> {
    let (room_w, room_d) = (spec.room_size.x, spec.room_size.y);
    let floor = [px(-room_w / 2.0, room_d / 2.0), px(room_w / 2.0, -room_d / 2.0)];
    root.draw(&Rectangle::new(floor, RGBColor(248, 248, 244).filled())).map_err(draw_err)?;
    let polygon = |corners: [crate::geometry::Point; 4]| -> Vec<(i32, i32)> {
        corners.iter().map(|c| px(c.x, c.y)).collect()
    };
    for wall in spec.room_walls().iter().chain(spec.walls.iter().map(|w| &w.footprint)) {
        root.draw(&Polygon::new(polygon(wall.corners()), RGBColor(60, 60, 60).filled())).map_err(draw_err)?;
    }
    let label_font = ("sans-serif", 12).into_font();
    for s in &spec.surfaces {
        let corners = polygon(s.footprint.corners());
        root.draw(&Polygon::new(corners.clone(), role_colour(s.role).filled())).map_err(draw_err)?;
        let mut outline = corners;
        outline.push(outline[0]);
        root.draw(&PathElement::new(outline, BLACK.stroke_width(1))).map_err(draw_err)?;
        let (cx, cy) = px(s.footprint.center.x, s.footprint.center.y);
        let half_height = (s.footprint.half.y * SCALE) as i32;
        let label_y = if s.footprint.center.y > 0.0 { cy + half_height + 4 } else { cy - half_height - 16 };
        root.draw(&Text::new(s.name.clone(), (cx - 3 * s.name.len() as i32, label_y), label_font.clone()))
            .map_err(draw_err)?;
    }
    Ok(())
}

/// Render the run so far as an SVG document titled `title`.
pub fn render_svg(world: &SimWorld, title: &str) -> Result<String, PlotError> {
    let lab = world.lab();
    let spec = &lab.spec;
    let (room_w, room_d) = (spec.room_size.x, spec.room_size.y);
    let map_w = (room_w * SCALE + 2.0 * MARGIN).ceil() as u32;
    let map_h = (room_d * SCALE + 2.0 * MARGIN + 30.0).ceil() as u32;
    let height = map_h.max(560);
    // World (x, y) in metres → pixel, y up on the page.
    let px = |x: f64, y: f64| -> (i32, i32) {
        (
            (MARGIN + (x + room_w / 2.0) * SCALE).round() as i32,
            (30.0 + MARGIN + (room_d / 2.0 - y) * SCALE).round() as i32,
        )
    };

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (map_w + LEGEND_WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let font = ("sans-serif", 18).into_font();
        root.draw(&Text::new(title.to_string(), (MARGIN as i32, 12), font)).map_err(draw_err)?;

        draw_room(&root, spec, &px)?;

        // The path, one polyline per stretch of the same skill.
        let path = &world.recorder().path;
        let mut i = 0;
        while i + 1 < path.len() {
            let skill = path[i + 1].skill;
            let mut points = vec![px(path[i].x, path[i].y)];
            let mut j = i + 1;
            while j < path.len() && path[j].skill == skill {
                points.push(px(path[j].x, path[j].y));
                j += 1;
            }
            if j < path.len() {
                points.push(px(path[j].x, path[j].y));
            }
            root.draw(&PathElement::new(points, skill_colour(skill).stroke_width(3))).map_err(draw_err)?;
            i = j.max(i + 1);
            if j >= path.len() {
                break;
            }
        }

        // Start and end of the robot.
        let start = spec.robot_start;
        root.draw(&Circle::new(px(start.x, start.y), 7, BLACK.stroke_width(2))).map_err(draw_err)?;
        let end = world.robot_pose();
        let (ex, ey) = px(end.x, end.y);
        let radius = (crate::nav::ROBOT_RADIUS * SCALE) as i32;
        root.draw(&Circle::new((ex, ey), radius, RGBColor(30, 30, 30).stroke_width(1))).map_err(draw_err)?;
        let nose = px(
            end.x + end.yaw.cos() * crate::nav::ROBOT_RADIUS,
            end.y + end.yaw.sin() * crate::nav::ROBOT_RADIUS,
        );
        root.draw(&PathElement::new(vec![(ex, ey), nose], BLACK.stroke_width(2))).map_err(draw_err)?;

        // Cubes where they are now; cubes lying together share one label.
        let mut labelled: Vec<(f64, f64, Vec<String>)> = Vec::new();
        for c in 0..spec.cubes.len() {
            let [x, y, _] = world.cube_position(c);
            let (cx, cy) = px(x, y);
            root.draw(&Rectangle::new([(cx - 4, cy - 4), (cx + 4, cy + 4)], RGBColor(200, 30, 30).filled()))
                .map_err(draw_err)?;
            match labelled.iter_mut().find(|(lx, ly, _)| (lx - x).hypot(ly - y) < 0.5) {
                Some((_, _, names)) => names.push(spec.cubes[c].name.clone()),
                None => labelled.push((x, y, vec![spec.cubes[c].name.clone()])),
            }
        }
        for (x, y, names) in labelled {
            let (cx, cy) = px(x, y);
            root.draw(&Text::new(names.join(", "), (cx + 8, cy - 14), ("sans-serif", 10).into_font()))
                .map_err(draw_err)?;
        }

        // Grasps and placements as dots in their skill's colour.
        for e in &world.recorder().events {
            if e.kind == EventKind::SkillSucceeded
                && (e.text.starts_with("Pick ") || e.text.starts_with("Place "))
            {
                let skill = if e.text.starts_with("Pick ") { "Pick" } else { "Place" };
                root.draw(&Circle::new(px(e.x, e.y), 5, skill_colour(Some(skill)).filled()))
                    .map_err(draw_err)?;
            }
        }

        // Events: failures as crosses, disturbances as triangles, numbered for the legend.
        let marked: Vec<_> = world
            .recorder()
            .events
            .iter()
            .filter(|e| matches!(e.kind, EventKind::SkillFailed | EventKind::Disturbance))
            .collect();
        for (n, e) in marked.iter().enumerate() {
            let at = px(e.x, e.y);
            match e.kind {
                EventKind::Disturbance => root
                    .draw(&TriangleMarker::new(at, 8, RGBColor(255, 120, 0).filled()))
                    .map_err(draw_err)?,
                _ => root.draw(&Cross::new(at, 6, RED.stroke_width(2))).map_err(draw_err)?,
            }
            if n < MAX_LISTED_EVENTS {
                root.draw(&Text::new(
                    format!("{}", n + 1),
                    (at.0 + 7, at.1 + 2),
                    ("sans-serif", 11).into_font(),
                ))
                .map_err(draw_err)?;
            }
        }

        // Legend: skills seen on the path, then the numbered events.
        let lx = map_w as i32 + 10;
        let mut ly = 40;
        root.draw(&Text::new("Active skill".to_string(), (lx, ly), ("sans-serif", 14).into_font()))
            .map_err(draw_err)?;
        ly += 20;
        let mut seen: Vec<Option<&str>> = Vec::new();
        for sample in path {
            if !seen.contains(&sample.skill) {
                seen.push(sample.skill);
            }
        }
        for e in &world.recorder().events {
            for skill in ["Pick", "Place"] {
                if e.kind == EventKind::SkillSucceeded
                    && e.text.starts_with(skill)
                    && !seen.contains(&Some(skill))
                {
                    seen.push(Some(skill));
                }
            }
        }
        for skill in seen {
            root.draw(&PathElement::new(
                vec![(lx, ly + 6), (lx + 28, ly + 6)],
                skill_colour(skill).stroke_width(4),
            ))
            .map_err(draw_err)?;
            root.draw(&Text::new(
                skill.unwrap_or("idle").to_string(),
                (lx + 36, ly),
                ("sans-serif", 12).into_font(),
            ))
            .map_err(draw_err)?;
            ly += 18;
        }
        ly += 12;
        if !marked.is_empty() {
            root.draw(&Text::new("Events".to_string(), (lx, ly), ("sans-serif", 14).into_font()))
                .map_err(draw_err)?;
            ly += 20;
            for (n, e) in marked.iter().take(MAX_LISTED_EVENTS).enumerate() {
                let text = format!("{}. {:.1} s {}", n + 1, e.time, e.text);
                let clipped: String = text.chars().take(52).collect();
                root.draw(&Text::new(clipped, (lx, ly), ("sans-serif", 11).into_font())).map_err(draw_err)?;
                ly += 16;
            }
            if marked.len() > MAX_LISTED_EVENTS {
                let more = format!("… and {} more", marked.len() - MAX_LISTED_EVENTS);
                root.draw(&Text::new(more, (lx, ly), ("sans-serif", 11).into_font())).map_err(draw_err)?;
                ly += 16;
            }
        }
        let stats = world.stats();
        let summary = [
            format!("sim time {:.1} s", stats.sim_time),
            format!("distance driven {:.1} m", stats.distance_driven),
            format!("recharges {}", stats.recharges),
            format!("battery {:.0} % (min {:.0} %)", stats.battery_final * 100.0, stats.battery_min * 100.0),
        ];
        ly += 12;
        for line in summary {
            root.draw(&Text::new(line, (lx, ly), ("sans-serif", 12).into_font())).map_err(draw_err)?;
            ly += 16;
        }
        if world.recorder().truncated {
            root.draw(&Text::new("(path truncated)".to_string(), (lx, ly), ("sans-serif", 11).into_font()))
                .map_err(draw_err)?;
        }
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}
