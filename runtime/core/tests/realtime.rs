//! Real-time runs (`RunConfig::rate`): ticks paced on the wall clock, overruns reported.
//! Bounds are generous — these are wall-clock tests on a shared machine; the precision of the
//! schedule is measured by `benches/jitter.rs`, not here.

mod common;

use std::time::{Duration, Instant};

use common::Compiled;
use policyc_ir::model::EntityId;
use policyc_runtime::skill::{ConditionFn, Skill, Status, World};
use policyc_runtime::{
    run, Implemented, JsonlTrace, Outcome, RunConfig, RunSummary, Scenario, SymbolicWorld, TickRate,
};

/// The symbolic world, but `advance` sleeps `sleep` on the ticks `slow` selects: a tick whose
/// work takes longer than its period.
struct Sleepy {
    inner: SymbolicWorld,
    slow: fn(u64) -> bool,
    sleep: Duration,
}

struct Delegate(Box<dyn Skill<SymbolicWorld>>);

impl Skill<Sleepy> for Delegate {
    fn start(&mut self, world: &mut Sleepy, args: &[EntityId]) {
        self.0.start(&mut world.inner, args)
    }
    fn poll(&mut self, world: &mut Sleepy) -> Status {
        self.0.poll(&mut world.inner)
    }
    fn cancel(&mut self, world: &mut Sleepy) {
        self.0.cancel(&mut world.inner)
    }
}

impl World for Sleepy {
    fn description(&self) -> String {
        "the sleepy world".to_string()
    }
    fn implemented(&self) -> Implemented {
        self.inner.implemented()
    }
    fn maybe_skill(&self, name: &str) -> Option<Box<dyn Skill<Self>>> {
        Some(Box::new(Delegate(self.inner.maybe_skill(name)?)))
    }
    fn maybe_condition(&self, name: &str) -> Option<ConditionFn<Self>> {
        let inner = self.inner.maybe_condition(name)?;
        Some(Box::new(move |world: &Sleepy, args: &[EntityId]| inner(&world.inner, args)))
    }
    fn advance(&mut self) {
        if (self.slow)(self.inner.time() as u64) {
            std::thread::sleep(self.sleep);
        }
        self.inner.advance()
    }
    fn time(&self) -> f64 {
        self.inner.time()
    }
}

fn fetch() -> Compiled {
    Compiled::new("hand-built baseline", common::baseline_model(), common::baseline_bt())
}

/// A fetch that needs more than 20 ticks: driving takes 20.
fn slow_drive(case: &Compiled) -> Scenario {
    Scenario::parse("durations = { MoveTo = 20 }\n", &case.model).expect("scenario")
}

/// 20 ticks of the baseline fetch (it needs more) at `hz`, timed.
fn paced(hz: f64, slow: fn(u64) -> bool, sleep: Duration) -> (RunSummary, Duration) {
    let case = fetch();
    let mut world = Sleepy { inner: SymbolicWorld::new(&case.model, &slow_drive(&case), 0), slow, sleep };
    let config =
        RunConfig { max_ticks: 20, rate: Some(TickRate::new(hz).expect("rate")), ..RunConfig::default() };
    let started = Instant::now();
    let summary = run(&case.policy("bt"), &case.model, &mut world, &config, &mut policyc_runtime::NoTrace)
        .expect("binds");
    (summary, started.elapsed())
}

#[test]
fn twenty_ticks_at_10_hz_take_about_two_seconds() {
    let (summary, elapsed) = paced(10.0, |_| false, Duration::ZERO);
    assert_eq!(summary.outcome, Outcome::TickLimit, "{}", summary.reason);
    assert_eq!(summary.ticks, 20);
    // Tick k starts k / 10 s after the first: 1.9 s until the last one starts.
    let seconds = elapsed.as_secs_f64();
    assert!((1.8..4.0).contains(&seconds), "20 ticks at 10 Hz took {seconds:.3} s");
    let real_time = summary.real_time.expect("a paced run reports its schedule");
    assert_eq!(real_time.rate.hz(), 10.0);
    assert_eq!(real_time.ticks, 20);
    // Microseconds of work in a 100 ms period; a stall of the whole machine counts once.
    assert!(real_time.overruns <= 1, "{real_time}");
}

#[test]
fn without_a_rate_the_run_goes_as_fast_as_it_can() {
    let case = fetch();
    let mut world = Sleepy {
        inner: SymbolicWorld::new(&case.model, &slow_drive(&case), 0),
        slow: |_| false,
        sleep: Duration::ZERO,
    };
    let config = RunConfig { max_ticks: 20, ..RunConfig::default() };
    let started = Instant::now();
    let summary = run(&case.policy("bt"), &case.model, &mut world, &config, &mut policyc_runtime::NoTrace)
        .expect("binds");
    assert!(started.elapsed() < Duration::from_millis(500), "{:?}", started.elapsed());
    assert_eq!(summary.real_time, None);
}

#[test]
fn a_tick_that_overruns_its_period_is_counted_once_and_the_schedule_keeps_its_grid() {
    // Tick 5 works for 250 ms of a 100 ms period: the tick after it starts 150 ms late, one
    // slot is skipped, and the ticks after that are on the grid again.
    let (summary, elapsed) = paced(10.0, |tick| tick == 5, Duration::from_millis(250));
    let real_time = summary.real_time.expect("paced");
    assert_eq!(real_time.ticks, 20);
    assert!((1..=3).contains(&real_time.overruns), "{real_time}");
    assert!((0.1..1.0).contains(&real_time.worst_lateness), "{real_time}");
    assert!(real_time.skipped >= 1, "{real_time}");
    // 19 periods plus the skipped slot: about 2 s, not 1.9 s plus a drift of every late tick.
    let seconds = elapsed.as_secs_f64();
    assert!((1.9..4.5).contains(&seconds), "{seconds:.3} s");
    assert!(real_time.to_string().contains("overran their period"), "{real_time}");
}

#[test]
fn ticks_that_all_overrun_are_all_reported() {
    // Every tick works 150 ms at 20 Hz (50 ms periods).
    let (summary, _) = paced(20.0, |_| true, Duration::from_millis(150));
    let real_time = summary.real_time.expect("paced");
    assert!(real_time.overruns >= 19, "{real_time}");
    assert!(real_time.worst_lateness >= 0.09, "{real_time}");
    assert!(real_time.skipped >= 19, "{real_time}");
}

#[test]
fn a_paced_run_writes_the_same_trace_bytes_as_an_unpaced_one() {
    let case = fetch();
    let trace_of = |rate: Option<TickRate>| {
        let mut world = SymbolicWorld::new(&case.model, &Scenario::default(), 0);
        let config = RunConfig { max_ticks: 30, rate, ..RunConfig::default() };
        let mut bytes = Vec::new();
        let mut trace = JsonlTrace::new(&mut bytes);
        run(&case.policy("fsm"), &case.model, &mut world, &config, &mut trace).expect("binds");
        trace.finish().expect("in memory");
        bytes
    };
    let paced = trace_of(Some(TickRate::new(200.0).expect("rate")));
    let unpaced = trace_of(None);
    assert!(!paced.is_empty());
    assert_eq!(String::from_utf8_lossy(&paced), String::from_utf8_lossy(&unpaced));
}
