//! Recording a run for the page: the trace's lines kept in memory and handed to the live
//! stream ([`LineWriter`]), the lab's header ([`map_event`]), and the world's side of each
//! tick — the robot's pose, the cubes, the disturbances — with the stop of a served run
//! ([`SimObserver`]).

use std::io::{self, Write};
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use policyc_runtime::{TraceEvent, TraceSink};
use policyc_sim::episode::Observer;
use policyc_sim::{EventKind, Lab, SimWorld};

use crate::live::Hub;

/// A pose is recorded again once the robot moved this far (metres) or turned this much (radians).
const POSE_STEP: f64 = 0.005;
const YAW_STEP: f64 = 0.01;
/// A cube's position is recorded again once it moved this far.
const CUBE_STEP: f64 = 0.01;

/// The `Write` under a [`policyc_runtime::JsonlTrace`]: keeps the bytes (for `--trace` and
/// `--view`) and publishes each complete line to a live [`Hub`].
#[derive(Default)]
pub struct LineWriter {
    bytes: Vec<u8>,
    line_start: usize,
    hub: Option<Arc<Hub>>,
}

impl LineWriter {
    pub fn new(hub: Option<Arc<Hub>>) -> LineWriter {
        LineWriter { bytes: Vec::new(), line_start: 0, hub }
    }

    /// Everything written so far.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }

    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }
}

impl Write for LineWriter {
    fn write(&mut self, data: &[u8]) -> io::Result<usize> {
        let from = self.bytes.len();
        self.bytes.extend_from_slice(data);
        if let Some(hub) = &self.hub {
            let mut scan = from;
            while let Some(offset) = self.bytes[scan..].iter().position(|&b| b == b'\n') {
                let end = scan + offset;
                // serde_json writes UTF-8; a line is whole by the time its newline comes.
                hub.publish(&String::from_utf8_lossy(&self.bytes[self.line_start..end]));
                self.line_start = end + 1;
                scan = end + 1;
            }
        }
        Ok(data.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// The lab's top view for the trace's header: the room as the run's plot draws it, where it
/// puts world coordinates, the robot's radius and the cubes' names (the `cube` events' order).
pub fn map_event(lab: &Lab) -> Result<TraceEvent<'static>, policyc_sim::plot::PlotError> {
    let (svg, width, height, projection) = policyc_sim::plot::map_svg(lab)?;
    Ok(TraceEvent::Map {
        svg: svg.into(),
        width,
        height,
        origin: projection.origin,
        scale: projection.scale,
        robot_radius: policyc_sim::nav::ROBOT_RADIUS,
        cubes: lab.spec.cubes.iter().map(|c| c.name.clone()).collect::<Vec<_>>().into(),
    })
}

/// Watches a simulated episode for the page: records the robot's pose and the cubes' positions
/// when they changed (`pose`, `cube`) and the world's disturbances and notes (`world`), and
/// stops the run when `stop` is set (Ctrl-C); `progress` is called after every tick (the CLI's
/// live line). A served run's pace is the runtime's tick rate (`RunConfig::rate`).
pub struct SimObserver<'a> {
    stop: Option<&'a AtomicBool>,
    progress: &'a mut dyn FnMut(&SimWorld, u64),
    last_pose: Option<[f64; 3]>,
    cubes: Vec<Option<[f64; 2]>>,
    events_seen: usize,
}

impl<'a> SimObserver<'a> {
    pub fn new(stop: Option<&'a AtomicBool>, progress: &'a mut dyn FnMut(&SimWorld, u64)) -> SimObserver<'a> {
        SimObserver { stop, progress, last_pose: None, cubes: Vec::new(), events_seen: 0 }
    }

    /// Record what changed in the world since the last call, as of the start of tick `tick`.
    fn record(&mut self, world: &SimWorld, tick: u64, trace: &mut dyn TraceSink) {
        if !trace.enabled() {
            return;
        }
        let pose = world.robot_pose();
        let moved = self.last_pose.is_none_or(|[x, y, yaw]| {
            (pose.x - x).hypot(pose.y - y) >= POSE_STEP || angle_between(pose.yaw, yaw) >= YAW_STEP
        });
        if moved {
            let rounded = [millis(pose.x), millis(pose.y), millis(pose.yaw)];
            trace.record(&TraceEvent::Pose { tick, x: rounded[0], y: rounded[1], yaw: rounded[2] });
            self.last_pose = Some([pose.x, pose.y, pose.yaw]);
        }
        let count = world.lab().spec.cubes.len();
        self.cubes.resize(count, None);
        for cube in 0..count {
            let [x, y, _] = world.cube_position(cube);
            if self.cubes[cube].is_none_or(|[cx, cy]| (x - cx).hypot(y - cy) >= CUBE_STEP) {
                trace.record(&TraceEvent::Cube { tick, cube: cube as u32, x: millis(x), y: millis(y) });
                self.cubes[cube] = Some([x, y]);
            }
        }
        let events = &world.recorder().events;
        for event in events.iter().skip(self.events_seen) {
            let kind = match event.kind {
                EventKind::Disturbance => "disturbance",
                EventKind::Note => "note",
                _ => continue,
            };
            // Things that happened while tick `tick - 1` ran and the world advanced after it.
            trace.record(&TraceEvent::World {
                tick: tick.saturating_sub(1),
                kind: kind.into(),
                text: event.text.as_str().into(),
            });
        }
        self.events_seen = events.len();
    }
}

impl Observer for SimObserver<'_> {
    fn started(&mut self, world: &SimWorld, trace: &mut dyn TraceSink) {
        self.record(world, 0, trace);
    }

    fn after_tick(&mut self, world: &SimWorld, ticks: u64, trace: &mut dyn TraceSink) -> ControlFlow<()> {
        self.record(world, ticks, trace);
        (self.progress)(world, ticks);
        match self.stop {
            Some(stop) if stop.load(Ordering::Relaxed) => ControlFlow::Break(()),
            _ => ControlFlow::Continue(()),
        }
    }
}

/// Rounded to the thousandth (millimetres, milliradians): what the page can show.
fn millis(value: f64) -> f64 {
    (value * 1000.0).round() / 1000.0
}

fn angle_between(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_published_whole_and_the_bytes_kept() {
        let hub = Hub::new();
        let mut writer = LineWriter::new(Some(Arc::clone(&hub)));
        writer.write_all(b"{\"a\":").expect("in memory");
        assert!(hub.is_empty());
        writer.write_all(b"1}\n{\"b\":2}\n{\"c\"").expect("in memory");
        assert_eq!(hub.snapshot(), "{\"a\":1}\n{\"b\":2}\n");
        assert_eq!(writer.bytes(), b"{\"a\":1}\n{\"b\":2}\n{\"c\"");
    }

    #[test]
    fn angles_wrap() {
        assert!((angle_between(3.1, -3.1) - (std::f64::consts::TAU - 6.2)).abs() < 1e-9);
        assert_eq!(angle_between(1.0, 1.0), 0.0);
    }
}
