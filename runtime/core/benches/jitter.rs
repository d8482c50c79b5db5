//! Tick jitter of paced runs (`RunConfig::rate`): how far each tick starts from its place on
//! the wall-clock schedule. One iteration is a 1 kHz run of 200 ticks of the baseline BT on the
//! symbolic world (a MoveTo that runs for the whole run, so every tick is the same work); the
//! world records when each tick's work is done (`advance`), and a tick's deviation is how far
//! that is from the nearest slot `t_0 + n / rate` of the schedule — the first tick anchors it,
//! as in the runtime, and a tick that overran makes the runtime skip the slots that passed
//! (the overruns the runtime counted are printed too). Criterion
//! times whole runs (200 ticks at 1 kHz are due 199 ms after the first: more is drift or an
//! overrun); the deviations' percentiles over every tick of every iteration, and the runtime's
//! own overrun count, are printed after the measurements.
//!
//! `cargo bench -p policyc-runtime --bench jitter`

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::{Duration, Instant};

use common::*;
use criterion::{criterion_group, criterion_main, Criterion, SamplingMode};
use policyc_ir::model::EntityId;
use policyc_runtime::skill::{ConditionFn, Skill, Status, World};
use policyc_runtime::{run, Implemented, NoTrace, RunConfig, Scenario, SymbolicWorld, TickRate};

const RATE_HZ: f64 = 1_000.0;
const TICKS: u64 = 200;

/// The symbolic world, stamping the wall-clock time at which each tick's work is done.
struct Stamped {
    inner: SymbolicWorld,
    stamps: Vec<Instant>,
}

struct Delegate(Box<dyn Skill<SymbolicWorld>>);

impl Skill<Stamped> for Delegate {
    fn start(&mut self, world: &mut Stamped, args: &[EntityId]) {
        self.0.start(&mut world.inner, args)
    }
    fn poll(&mut self, world: &mut Stamped) -> Status {
        self.0.poll(&mut world.inner)
    }
    fn cancel(&mut self, world: &mut Stamped) {
        self.0.cancel(&mut world.inner)
    }
}

impl World for Stamped {
    fn description(&self) -> String {
        "the stamped symbolic world".to_string()
    }
    fn implemented(&self) -> Implemented {
        self.inner.implemented()
    }
    fn maybe_skill(&self, name: &str) -> Option<Box<dyn Skill<Self>>> {
        Some(Box::new(Delegate(self.inner.maybe_skill(name)?)))
    }
    fn maybe_condition(&self, name: &str) -> Option<ConditionFn<Self>> {
        let inner = self.inner.maybe_condition(name)?;
        Some(Box::new(move |world: &Stamped, args: &[EntityId]| inner(&world.inner, args)))
    }
    fn advance(&mut self) {
        self.stamps.push(Instant::now());
        self.inner.advance()
    }
    fn time(&self) -> f64 {
        self.inner.time()
    }
}

/// Microseconds at the given quantile of sorted `values`.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let index = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[index]
}

fn jitter(c: &mut Criterion) {
    let case = Compiled::new("baseline", baseline_model(), baseline_bt());
    let scenario = Scenario::parse("durations = { MoveTo = 1000000000 }\n", &case.model).expect("scenario");
    let config = RunConfig {
        max_ticks: TICKS,
        rate: Some(TickRate::new(RATE_HZ).expect("rate")),
        ..RunConfig::default()
    };
    let period = 1.0 / RATE_HZ;
    let mut deviations: Vec<f64> = Vec::new();
    let mut overruns = 0;
    let mut runs = 0;

    let mut group = c.benchmark_group("tick_jitter");
    group.sampling_mode(SamplingMode::Flat);
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(6));
    group.bench_function("1khz_200_ticks", |b| {
        b.iter_custom(|iterations| {
            let mut total = Duration::ZERO;
            for _ in 0..iterations {
                let mut world = Stamped {
                    inner: SymbolicWorld::new(&case.model, &scenario, 0),
                    stamps: Vec::with_capacity(TICKS as usize),
                };
                let started = Instant::now();
                let summary =
                    run(&case.policy("bt"), &case.model, &mut world, &config, &mut NoTrace).expect("binds");
                total += started.elapsed();
                let Some(&first) = world.stamps.first() else { continue };
                for stamp in world.stamps.iter().skip(1) {
                    // From the nearest slot of the grid: after an overrun the runtime skips the
                    // slots that passed (counted as overruns), and later ticks keep the phase.
                    let offset = stamp.duration_since(first).as_secs_f64();
                    let slot = (offset / period).round();
                    deviations.push((offset - slot * period) * 1e6);
                }
                overruns += summary.real_time.map_or(0, |r| r.overruns);
                runs += 1;
            }
            total
        })
    });
    group.finish();

    deviations.sort_by(f64::total_cmp);
    if deviations.is_empty() {
        return;
    }
    eprintln!(
        "tick_jitter: {} ticks in {runs} runs at {RATE_HZ} Hz; deviation from the schedule (µs): \
         p50 {:.1}, p90 {:.1}, p99 {:.1}, p99.9 {:.1}, max {:.1}, min {:.1}; overruns counted by \
         the runtime: {overruns}",
        deviations.len(),
        quantile(&deviations, 0.5),
        quantile(&deviations, 0.9),
        quantile(&deviations, 0.99),
        quantile(&deviations, 0.999),
        deviations[deviations.len() - 1],
        deviations[0],
    );
}

criterion_group!(benches, jitter);
criterion_main!(benches);
