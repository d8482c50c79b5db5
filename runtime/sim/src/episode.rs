//! One simulated episode, start to end: the single way `policyc run`, `policyc batch`, the
//! benchmarks and the tests run a compiled policy against the physics lab.
//!
//! ```
//! use policyc_runtime::{NoTrace, Policy, RunConfig};
//! use policyc_sim::episode::run_episode;
//! use policyc_sim::{Lab, Scenario};
//!
//! let text = "use moma\nentity cube: Object\nentity delivery: Location\n\
//!             task Fetch { goal ObjectAt(cube, delivery) }\n";
//! let analysis = policyc_sema::analyze("fetch.pol", text, &policyc_sema::Stdlib, Default::default());
//! let bt = analysis.bts[0].as_ref().expect("the task has a BT");
//! let lab = Lab::default_lab().expect("the embedded lab loads");
//! let scenario = Scenario::named("grasp-failure").expect("a built-in scenario");
//! let config = RunConfig { max_ticks: policyc_sim::ticks_for(900.0), ..RunConfig::default() };
//!
//! let episode = run_episode(&Policy::Bt(bt), &analysis.model, lab, &scenario, 0, &config, &mut NoTrace)
//!     .expect("the lab has every object and skill the policy names");
//! assert!(episode.summary.is_success());
//! assert_eq!(episode.stats.grasp_failures, 1);
//! ```
//!
//! Everything that can go wrong before the first tick is an [`EpisodeError`]: a scenario that
//! names objects the world lacks, policy entities the world lacks, skills or conditions the
//! lab does not implement with the policy's signature (name, arity, argument kinds; every
//! mismatch, as diagnostics through [`BindingError::diagnostics`]). What happens during the run (failures, tick limit, chattering) is in the
//! [`RunSummary`], not an error.

use crate::record::RunStats;
use crate::scenario::{Scenario, ScenarioError};
use crate::world::{BindError, SimWorld};
use crate::Lab;
use policyc_ir::model::Model;
use policyc_runtime::{BindingError, Policy, RunConfig, RunSummary, Session, Step, TraceSink};
use std::fmt;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::time::Instant;

/// What one episode produced.
#[derive(Debug)]
pub struct EpisodeResult {
    /// How the run ended and what the policy did (the runtime's view).
    pub summary: RunSummary,
    /// What the robot did in the world: distance, recharges, grasps, battery (the world's view).
    pub stats: RunStats,
    /// The world at the end: its recorder holds the path and events for [`crate::plot::render_svg`].
    pub world: SimWorld,
    /// Wall-clock seconds the episode took (binding included), for the real-time factor.
    pub wall_seconds: f64,
}

impl EpisodeResult {
    /// Simulated seconds per wall-clock second (0 when too fast to measure).
    pub fn real_time_factor(&self) -> f64 {
        if self.wall_seconds > 0.0 {
            self.stats.sim_time / self.wall_seconds
        } else {
            0.0
        }
    }
}

/// Why an episode could not start.
#[derive(Clone, Debug, PartialEq)]
pub enum EpisodeError {
    /// The scenario names a cube or surface the world does not have (with its file and line).
    Scenario(ScenarioError),
    /// Policy entities that name nothing in the world (listing what the world offers).
    Binding(BindError),
    /// Skills or conditions the policy uses that the lab does not implement as declared
    /// (unknown name, other arity, other argument kinds): every mismatch.
    Signatures { task: String, error: BindingError },
}

impl fmt::Display for EpisodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EpisodeError::Scenario(error) => write!(f, "{error}"),
            EpisodeError::Binding(error) => write!(f, "{error}"),
            EpisodeError::Signatures { task, error } => write!(f, "cannot run `{task}`: {error}"),
        }
    }
}

impl std::error::Error for EpisodeError {}

/// Run `policy` (compiled from `model`) in a fresh world built from `lab` under `scenario`
/// with `seed`, until the runtime ends it (goal, failure, chattering, or
/// `config.max_ticks`; see [`crate::ticks_for`] for a time budget), recording into `trace`
/// (pass [`policyc_runtime::NoTrace`] for speed).
pub fn run_episode(
    policy: &Policy<'_>,
    model: &Model,
    lab: Arc<Lab>,
    scenario: &Scenario,
    seed: u64,
    config: &RunConfig,
    trace: &mut dyn TraceSink,
) -> Result<EpisodeResult, EpisodeError> {
    run_episode_observed(policy, model, lab, scenario, seed, config, trace, &mut |_, _| {})
}

/// [`run_episode`], calling `after_tick(world, ticks_so_far)` after every tick that does not
/// end the run: for a live progress line (`world.live_status()`) or checks in tests.
#[allow(clippy::too_many_arguments)] // run_episode's arguments plus the observer
pub fn run_episode_observed(
    policy: &Policy<'_>,
    model: &Model,
    lab: Arc<Lab>,
    scenario: &Scenario,
    seed: u64,
    config: &RunConfig,
    trace: &mut dyn TraceSink,
    after_tick: &mut dyn FnMut(&SimWorld, u64),
) -> Result<EpisodeResult, EpisodeError> {
    let (mut world, mut session, started) = start(policy, model, lab, scenario, seed, config)?;
    // Bounded: `Session::step` ends the run after `config.max_ticks` ticks at the latest.
    let summary = loop {
        match session.step(&mut world, trace) {
            Step::Ended(summary) => break summary,
            Step::Continue(_) => after_tick(&world, session.ticks()),
        }
    };
    Ok(EpisodeResult { summary, stats: world.stats(), world, wall_seconds: started.elapsed().as_secs_f64() })
}

/// A fresh world under `scenario` with `policy` bound to it, and when that began.
fn start(
    policy: &Policy<'_>,
    model: &Model,
    lab: Arc<Lab>,
    scenario: &Scenario,
    seed: u64,
    config: &RunConfig,
) -> Result<(SimWorld, Session<SimWorld>, Instant), EpisodeError> {
    let started = Instant::now();
    let mut world = SimWorld::new(lab, scenario, seed).map_err(EpisodeError::Scenario)?;
    world.bind(model).map_err(EpisodeError::Binding)?;
    let session = Session::new(policy, model, &world, config)
        .map_err(|error| EpisodeError::Signatures { task: policy.task_name().to_string(), error })?;
    Ok((world, session, started))
}

/// Watches an episode tick by tick ([`run_episode_watched`]): `policyc run --view` and
/// `--serve` record the robot's pose into the trace, pace a served run and stop it on Ctrl-C.
pub trait Observer {
    /// Once, when the world is built and bound, before the first tick.
    fn started(&mut self, world: &SimWorld, trace: &mut dyn TraceSink) {
        let _ = (world, trace);
    }
    /// After every tick that does not end the run (`ticks` executed so far, the world advanced);
    /// `Break` stops the run here, before the next tick.
    fn after_tick(&mut self, world: &SimWorld, ticks: u64, trace: &mut dyn TraceSink) -> ControlFlow<()>;
}

/// How a watched episode ended.
#[derive(Debug)]
pub enum Watched {
    /// The runtime ended it (goal, failure, chattering, tick limit).
    Ended(Box<EpisodeResult>),
    /// The observer stopped it after `ticks` ticks: there is no outcome, and the trace has no
    /// `end` event.
    Stopped { ticks: u64, world: Box<SimWorld>, wall_seconds: f64 },
}

/// [`run_episode`] with an [`Observer`] that sees the world before the first tick and after
/// every tick, may record into the same trace, and may stop the run between two ticks.
#[allow(clippy::too_many_arguments)] // run_episode's arguments plus the observer
pub fn run_episode_watched(
    policy: &Policy<'_>,
    model: &Model,
    lab: Arc<Lab>,
    scenario: &Scenario,
    seed: u64,
    config: &RunConfig,
    trace: &mut dyn TraceSink,
    observer: &mut dyn Observer,
) -> Result<Watched, EpisodeError> {
    let (mut world, mut session, started) = start(policy, model, lab, scenario, seed, config)?;
    observer.started(&world, trace);
    // Bounded: `Session::step` ends the run after `config.max_ticks` ticks at the latest.
    let summary = loop {
        match session.step(&mut world, trace) {
            Step::Ended(summary) => break summary,
            Step::Continue(_) => {
                if observer.after_tick(&world, session.ticks(), trace).is_break() {
                    let (ticks, wall_seconds) = (session.ticks(), started.elapsed().as_secs_f64());
                    return Ok(Watched::Stopped { ticks, world: Box::new(world), wall_seconds });
                }
            }
        }
    };
    let wall_seconds = started.elapsed().as_secs_f64();
    Ok(Watched::Ended(Box::new(EpisodeResult { summary, stats: world.stats(), world, wall_seconds })))
}

#[cfg(test)]
mod tests {
    use super::*;
    use policyc_runtime::NoTrace;

    /// Run the first task of `source` as a BT in the lab under `scenario`.
    fn episode(source: &str, scenario: &Scenario) -> Result<EpisodeResult, EpisodeError> {
        let analysis = policyc_sema::analyze("test.pol", source, &policyc_sema::Stdlib, Default::default());
        assert!(!analysis.has_errors(), "{:?}", analysis.diagnostics);
        let bt = analysis.bts[0].as_ref().expect("a BT");
        let lab = Lab::default_lab().expect("lab");
        let config = RunConfig { max_ticks: crate::ticks_for(300.0), ..RunConfig::default() };
        run_episode(&Policy::Bt(bt), &analysis.model, lab, scenario, 0, &config, &mut NoTrace)
    }

    const FETCH: &str = "use moma\nentity cube: Object\nentity delivery: Location\n\
                         task Fetch { goal ObjectAt(cube, delivery) }\n";

    #[test]
    fn an_episode_returns_the_summary_the_stats_and_the_world() {
        let result = episode(FETCH, &Scenario::nominal()).expect("runs");
        assert!(result.summary.is_success(), "{}", result.summary.reason);
        assert_eq!(result.stats.sim_time, result.summary.time);
        assert_eq!(result.stats.grasps, 1);
        assert!(result.world.recorder().path.len() > 10, "the path for the plot");
        assert!(result.wall_seconds > 0.0 && result.real_time_factor() > 1.0);
    }

    #[test]
    fn a_watched_episode_is_seen_from_before_its_first_tick_and_stops_when_its_observer_says() {
        struct StopAt {
            at: u64,
            started: bool,
            seen: Vec<u64>,
        }
        impl Observer for StopAt {
            fn started(&mut self, world: &SimWorld, _trace: &mut dyn TraceSink) {
                assert_eq!(policyc_runtime::World::time(world), 0.0);
                self.started = true;
            }
            fn after_tick(
                &mut self,
                _world: &SimWorld,
                ticks: u64,
                trace: &mut dyn TraceSink,
            ) -> ControlFlow<()> {
                assert!(self.started && trace.enabled());
                self.seen.push(ticks);
                if ticks == self.at {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            }
        }
        let analysis = policyc_sema::analyze("test.pol", FETCH, &policyc_sema::Stdlib, Default::default());
        let bt = analysis.bts[0].as_ref().expect("a BT");
        let config = RunConfig { max_ticks: crate::ticks_for(300.0), ..RunConfig::default() };
        let mut trace = policyc_runtime::MemoryTrace::default();
        let mut observer = StopAt { at: 7, started: false, seen: Vec::new() };
        let lab = Lab::default_lab().expect("lab");
        let watched = run_episode_watched(
            &Policy::Bt(bt),
            &analysis.model,
            lab,
            &Scenario::nominal(),
            0,
            &config,
            &mut trace,
            &mut observer,
        )
        .expect("runs");
        let Watched::Stopped { ticks, .. } = watched else { panic!("stopped by the observer") };
        assert_eq!(ticks, 7);
        assert_eq!(observer.seen, (1..=7).collect::<Vec<_>>());
        assert!(trace.summary().is_none(), "a stopped run has no end event");
    }

    #[test]
    fn an_entity_the_lab_lacks_is_a_binding_error_listing_what_it_offers() {
        let source = FETCH.replace("entity delivery", "entity kitchen").replace("delivery)", "kitchen)");
        let error = episode(&source, &Scenario::nominal()).expect_err("no kitchen");
        assert!(matches!(error, EpisodeError::Binding(_)), "{error:?}");
        let message = error.to_string();
        assert!(message.contains("no object named `kitchen`") && message.contains("delivery"), "{message}");
    }

    #[test]
    fn a_skill_the_simulator_lacks_is_listed_before_the_first_tick() {
        let source = "use moma\nentity cube: Object\nentity delivery: Location\n\
                      skill Teleport(o: Object, at: Location) { post ObjectAt(o, at) cost 0 }\n\
                      task Fetch { goal ObjectAt(cube, delivery) }\n";
        let error = episode(source, &Scenario::nominal()).expect_err("no Teleport");
        assert_eq!(
            error.to_string(),
            "cannot run `Fetch`: the lab has no implementation of skill `Teleport`"
        );
    }

    #[test]
    fn a_scenario_naming_a_missing_cube_is_an_error_with_its_line() {
        let scenario = Scenario::from_toml(
            "name = \"odd\"\n[[disturbance]]\nkind = \"move-cube\"\ncube = \"cube9\"\nto = \"delivery\"\nat = 3.0\n",
            "odd.toml",
        )
        .expect("parses");
        let error = episode(FETCH, &scenario).expect_err("no cube9");
        assert!(matches!(error, EpisodeError::Scenario(_)), "{error:?}");
        assert!(error.to_string().starts_with("odd.toml:2: the world `lab` has no cube `cube9`"), "{error}");
    }
}
