//! The runtime chattering detector: two actions that keep preempting each other.
//!
//! The compiler rejects pre-condition orders that chatter (SPEC §2), but with
//! `--allow chattering`, a hand-written policy or a world whose effects differ from the
//! declaration, the robot can still loop: `MoveTo(delivery)` is achieved, `MoveTo(cube)` undoes
//! it, `MoveTo(delivery)` runs again, and so on. The runtime sees this without knowing any
//! effects: when an action starts again, it asks what ended its previous call —
//! - it was cancelled when action B started: B preempted it;
//! - it succeeded, and since then action B succeeded last: B's effects undid its work;
//! - it failed, or nothing else ran: a retry, not chattering (tick limits bound retries).
//!
//! Each such restart is one preemption of the unordered pair {A, B}. More than
//! `max_preemptions` of the same pair within `window_ticks` ends the run, naming both actions.
//! The log is a fixed-size ring allocated once, so the detector never allocates per tick.

use serde::Serialize;

/// When the detector fires.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct ChatterLimit {
    /// The run stops when one pair preempts each other more often than this within the window.
    pub max_preemptions: u32,
    pub window_ticks: u64,
}

impl Default for ChatterLimit {
    fn default() -> Self {
        ChatterLimit { max_preemptions: 3, window_ticks: 1_000 }
    }
}

/// How the previous call of an action ended, as far as chattering is concerned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LastEnd {
    Never,
    /// Succeeded; `successes_before` is the global success counter at that moment.
    Succeeded {
        success_serial: u64,
    },
    CancelledBy(u32),
    Other,
}

/// One preemption: tick and the unordered pair (smaller index first).
#[derive(Clone, Copy, Debug, Default)]
struct Preemption {
    tick: u64,
    pair: (u32, u32),
}

/// Ring capacity: enough to see `max_preemptions + 1` events of one pair among a few others.
const MIN_LOG: usize = 64;

#[derive(Debug)]
pub(crate) struct ChatterDetector {
    limit: Option<ChatterLimit>,
    last_end: Vec<LastEnd>,
    /// The action that succeeded most recently and the serial of that success.
    last_success: Option<(u32, u64)>,
    success_serial: u64,
    log: Vec<Preemption>,
    log_next: usize,
    log_len: usize,
}

impl ChatterDetector {
    pub(crate) fn new(limit: Option<ChatterLimit>, action_count: usize) -> Self {
        let capacity = limit.map_or(0, |l| MIN_LOG.max(2 * (l.max_preemptions as usize + 1)));
        ChatterDetector {
            limit,
            last_end: vec![LastEnd::Never; action_count],
            last_success: None,
            success_serial: 0,
            log: vec![Preemption::default(); capacity],
            log_next: 0,
            log_len: 0,
        }
    }

    pub(crate) fn limit(&self) -> Option<ChatterLimit> {
        self.limit
    }

    pub(crate) fn on_success(&mut self, action: u32) {
        self.success_serial += 1;
        self.last_end[action as usize] = LastEnd::Succeeded { success_serial: self.success_serial };
        self.last_success = Some((action, self.success_serial));
    }

    pub(crate) fn on_failure(&mut self, action: u32) {
        self.last_end[action as usize] = LastEnd::Other;
    }

    pub(crate) fn on_cancel(&mut self, action: u32, by: Option<u32>) {
        self.last_end[action as usize] = match by {
            Some(other) if other != action => LastEnd::CancelledBy(other),
            _ => LastEnd::Other,
        };
    }

    /// `action` starts at `tick`: the pair that chatters, if this start crosses the limit.
    pub(crate) fn on_start(&mut self, action: u32, tick: u64) -> Option<(u32, u32)> {
        let limit = self.limit?;
        let culprit = match self.last_end[action as usize] {
            LastEnd::CancelledBy(other) => Some(other),
            LastEnd::Succeeded { success_serial } => match self.last_success {
                Some((other, serial)) if other != action && serial > success_serial => Some(other),
                _ => None,
            },
            LastEnd::Never | LastEnd::Other => None,
        };
        let other = culprit?;
        let pair = if action < other { (action, other) } else { (other, action) };
        let capacity = self.log.len();
        if capacity == 0 {
            return None;
        }
        self.log[self.log_next] = Preemption { tick, pair };
        self.log_next = (self.log_next + 1) % capacity;
        self.log_len = (self.log_len + 1).min(capacity);
        let since = tick.saturating_sub(limit.window_ticks);
        let recent = self.log[..self.log_len].iter().filter(|p| p.pair == pair && p.tick >= since).count();
        (recent > limit.max_preemptions as usize).then_some(pair)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_moves_undoing_each_other_are_reported_after_the_limit() {
        let limit = ChatterLimit { max_preemptions: 2, window_ticks: 100 };
        let mut detector = ChatterDetector::new(Some(limit), 3);
        let mut fired = None;
        // 0 = MoveTo(delivery), 1 = MoveTo(cube), 2 = Pick(cube): the period-3 chattering loop.
        // Rounds 1 and 2 each restart both moves (two preemptions of the pair): the third fires.
        for round in 0..3u64 {
            let base = round * 10;
            assert_eq!(fired, None, "fired too early, round {round}");
            fired = fired.or(detector.on_start(0, base));
            detector.on_success(0);
            fired = fired.or(detector.on_start(1, base + 5));
            detector.on_success(1);
            fired = fired.or(detector.on_start(2, base + 5));
            detector.on_cancel(2, Some(0));
        }
        assert_eq!(fired, Some((0, 1)));
    }

    #[test]
    fn retries_after_failure_are_not_chattering() {
        let mut detector =
            ChatterDetector::new(Some(ChatterLimit { max_preemptions: 1, window_ticks: 100 }), 2);
        for tick in 0..50 {
            assert_eq!(detector.on_start(0, tick), None);
            detector.on_failure(0);
        }
    }

    #[test]
    fn preemptions_outside_the_window_are_forgotten() {
        let mut detector =
            ChatterDetector::new(Some(ChatterLimit { max_preemptions: 1, window_ticks: 10 }), 2);
        for round in 0..10u64 {
            let tick = round * 100;
            assert_eq!(detector.on_start(0, tick), None);
            detector.on_cancel(0, Some(1));
            assert_eq!(detector.on_start(1, tick + 1), None);
            detector.on_success(1);
        }
    }
}
