//! Real-time runs: ticks paced on the wall clock ([`RunConfig::rate`](crate::RunConfig::rate),
//! `policyc run --rate HZ`).
//!
//! Tick `k` of a run is due `k / rate` seconds after the first tick started: the schedule is a
//! fixed grid anchored at the first tick, so the time a tick's work takes never shifts the
//! ticks after it (no drift). Before each tick the runtime sleeps until the tick is due. A tick
//! that is still working when the next one is due has *overrun* its period: the next tick then
//! starts at once, the overrun is counted and its lateness (how long after its due time the
//! next tick started) measured, and when it was late by whole periods those slots of the grid
//! are skipped rather than run back to back to catch up — so each overrun is counted once and
//! the schedule keeps its phase. The counts are in [`RunSummary::real_time`](crate::RunSummary)
//! and `policyc run` prints them; nothing of it reaches the trace, which stays byte-identical
//! to the unpaced run's.
//!
//! Without a rate (the default) a run goes as fast as it can: the simulators' mode.

use std::fmt;
use std::time::{Duration, Instant};

/// The largest rate accepted: a period under a microsecond is below what sleeping can keep.
pub const MAX_RATE_HZ: f64 = 1_000_000.0;

/// A tick rate in ticks per second: finite, above zero and at most [`MAX_RATE_HZ`].
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct TickRate(f64);

impl TickRate {
    /// `hz` ticks per second, or why it is not a rate.
    pub fn new(hz: f64) -> Result<TickRate, String> {
        Self::check(hz).map_err(|why| format!("{hz} is not a tick rate: {why}"))
    }

    /// Parse `--rate HZ`: a number of ticks per second such as `10` or `2.5`.
    pub fn parse(text: &str) -> Result<TickRate, String> {
        let hz: f64 = text.trim().parse().map_err(|_| {
            format!("`{text}` is not a tick rate: give a number of ticks per second, e.g. `--rate 10`")
        })?;
        Self::check(hz).map_err(|why| format!("`{text}` is not a tick rate: {why}"))
    }

    fn check(hz: f64) -> Result<TickRate, String> {
        if !hz.is_finite() || hz <= 0.0 {
            return Err("give a positive, finite number of ticks per second".to_string());
        }
        if hz > MAX_RATE_HZ {
            return Err(format!(
                "at most {MAX_RATE_HZ} ticks per second can be paced on the wall clock (leave the rate \
                 out to run as fast as possible)"
            ));
        }
        Ok(TickRate(hz))
    }

    /// Ticks per second.
    pub fn hz(self) -> f64 {
        self.0
    }

    /// Seconds per tick.
    pub fn period(self) -> f64 {
        1.0 / self.0
    }
}

impl fmt::Display for TickRate {
    /// `10 Hz`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} Hz", self.0)
    }
}

/// How well a paced run kept its schedule (wall-clock measurements: they differ between runs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RealTimeStats {
    /// The rate the run was paced at.
    pub rate: TickRate,
    /// Ticks paced (every tick of the run, including those waiting for a skill to stop).
    pub ticks: u64,
    /// Ticks that were still working when the next tick was due.
    pub overruns: u64,
    /// The largest lateness of an overrun, in seconds: how long after its due time the tick
    /// after it started (0 without overruns).
    pub worst_lateness: f64,
    /// Slots of the schedule skipped because an overrun lasted whole periods.
    pub skipped: u64,
}

impl fmt::Display for RealTimeStats {
    /// `10 Hz: 2 of 20 ticks overran their period (worst 153.2 ms late, 1 period skipped)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: ", self.rate)?;
        if self.overruns == 0 {
            return write!(f, "all {} ticks on time", self.ticks);
        }
        write!(
            f,
            "{} of {} ticks overran their period (worst {:.1} ms late",
            self.overruns,
            self.ticks,
            self.worst_lateness * 1000.0
        )?;
        match self.skipped {
            0 => write!(f, ")"),
            1 => write!(f, ", 1 period skipped)"),
            n => write!(f, ", {n} periods skipped)"),
        }
    }
}

/// The wall-clock schedule of one run.
#[derive(Debug)]
pub(crate) struct Pacer {
    rate: TickRate,
    /// When the first tick started: slot `n` is due `n / rate` seconds after it.
    anchor: Option<Instant>,
    /// The slot of the tick that runs now.
    slot: u64,
    stats: RealTimeStats,
}

impl Pacer {
    pub(crate) fn new(rate: TickRate) -> Pacer {
        Pacer {
            rate,
            anchor: None,
            slot: 0,
            stats: RealTimeStats { rate, ticks: 0, overruns: 0, worst_lateness: 0.0, skipped: 0 },
        }
    }

    fn due(&self, anchor: Instant, slot: u64) -> Instant {
        // From the anchor each time, not by adding periods: rounding never accumulates.
        anchor + Duration::from_secs_f64(slot as f64 / self.rate.hz())
    }

    /// Wait until the next tick is due (the first tick starts the schedule at once), or count
    /// the overrun when it is already late.
    pub(crate) fn before_tick(&mut self) {
        self.stats.ticks += 1;
        let now = Instant::now();
        let Some(anchor) = self.anchor else {
            self.anchor = Some(now);
            return;
        };
        self.slot += 1;
        let due = self.due(anchor, self.slot);
        if now <= due {
            std::thread::sleep(due - now);
        } else {
            self.record_overrun(now - due);
            // Late by whole periods: those slots have passed; this tick takes the latest one
            // that has begun, and the next is due at the following one.
            let behind = ((now - due).as_secs_f64() * self.rate.hz()).floor() as u64;
            self.slot += behind;
            self.stats.skipped += behind;
        }
    }

    /// The run ended: count the last tick too if it overran its period.
    pub(crate) fn finish(&mut self) {
        let Some(anchor) = self.anchor else { return };
        let due = self.due(anchor, self.slot + 1);
        let now = Instant::now();
        if now > due {
            self.record_overrun(now - due);
        }
    }

    fn record_overrun(&mut self, late: Duration) {
        self.stats.overruns += 1;
        self.stats.worst_lateness = self.stats.worst_lateness.max(late.as_secs_f64());
    }

    pub(crate) fn stats(&self) -> RealTimeStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_are_validated() {
        assert!(TickRate::new(10.0).is_ok());
        assert!(TickRate::new(0.5).is_ok());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 2.0 * MAX_RATE_HZ] {
            assert!(TickRate::new(bad).is_err(), "{bad} accepted");
        }
        assert_eq!(TickRate::parse(" 20 ").map(TickRate::hz), Ok(20.0));
        let message = TickRate::parse("fast").expect_err("not a number");
        assert!(message.contains("`fast` is not a tick rate"), "{message}");
        let message = TickRate::parse("0").expect_err("zero");
        assert!(message.contains("positive, finite"), "{message}");
        let message = TickRate::parse("nan").expect_err("not finite");
        assert!(message.contains("positive, finite"), "{message}");
    }

    #[test]
    fn stats_read_as_a_sentence() {
        let rate = TickRate(10.0);
        let on_time = RealTimeStats { rate, ticks: 20, overruns: 0, worst_lateness: 0.0, skipped: 0 };
        assert_eq!(on_time.to_string(), "10 Hz: all 20 ticks on time");
        let late = RealTimeStats { rate, ticks: 20, overruns: 2, worst_lateness: 0.1532, skipped: 1 };
        assert_eq!(
            late.to_string(),
            "10 Hz: 2 of 20 ticks overran their period (worst 153.2 ms late, 1 period skipped)"
        );
    }
}
