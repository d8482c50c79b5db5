//! The statistics of simulated episodes, shared by `policyc batch` (its own records) and
//! `policyc report` (records merged from any number of batch or shard files): one
//! [`EpisodeRecord`] per episode, grouped into target × scenario [`Cell`]s with the success
//! rate's Wilson interval, time quantiles, recoveries, distance, lowest battery, outcomes and
//! failure reasons, plus paired comparisons of targets run on the same seeds.
//!
//! Everything here is a pure function of the records sorted by episode index, so the table a
//! batch prints and the table `policyc report` prints for its shards are the same bytes.

pub mod chart;
pub mod render;

use policyc_runtime::{merge_failures, FailureCount, Outcome};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One episode's result: a line of `policyc batch --out`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct EpisodeRecord {
    /// Index over targets × scenarios × episodes of the whole batch (all shards).
    pub episode: u64,
    /// Episodes in the whole batch, so a merge knows which are missing.
    pub batch_episodes: u64,
    pub target: String,
    pub scenario: String,
    /// The same for every target on the same (scenario, episode): what pairs targets.
    pub seed: u64,
    pub outcome: Outcome,
    /// The outcome is `success`: the goal holds at the end.
    pub success: bool,
    pub reason: String,
    /// Simulated seconds, rounded to the microsecond.
    pub sim_time: f64,
    pub ticks: u64,
    pub skill_starts: u64,
    pub skill_failures: u64,
    pub preemptions: u64,
    pub recoveries: u64,
    /// Metres driven, rounded to the millimetre.
    pub distance_driven: f64,
    pub recharges: u32,
    /// Lowest battery level of the run (0–1), rounded to 1e-6.
    pub battery_min: f64,
    /// Why skills failed, one entry per (skill, reason), sorted.
    pub failures: Vec<FailureCount>,
}

/// `value` rounded to `1 / per_unit` (`per_unit` 1000: millimetres): binary floating-point
/// noise is not information. Dividing by a whole number gives the double nearest the decimal,
/// which prints as that decimal.
pub fn round_to(value: f64, per_unit: f64) -> f64 {
    (value * per_unit).round() / per_unit
}

/// The two-sided 95 % normal quantile.
const Z95: f64 = 1.959_963_984_540_054;

/// The 95 % Wilson score interval of `successes` out of `n` (`[0, 1]` for no episodes): unlike
/// the normal approximation it stays inside [0, 1] and is sensible at 0 % and 100 %.
pub fn wilson_interval(successes: u64, n: u64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n = n as f64;
    let p = successes as f64 / n;
    let z2 = Z95 * Z95;
    let centre = p + z2 / (2.0 * n);
    let spread = Z95 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    let denominator = 1.0 + z2 / n;
    (((centre - spread) / denominator).max(0.0), ((centre + spread) / denominator).min(1.0))
}

/// Mean, median and 95th percentile (nearest rank) of episode times, in seconds.
#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct TimeStats {
    pub mean: f64,
    pub median: f64,
    pub p95: f64,
}

impl TimeStats {
    fn of(times: &mut [f64]) -> TimeStats {
        if times.is_empty() {
            return TimeStats { mean: 0.0, median: 0.0, p95: 0.0 };
        }
        times.sort_by(f64::total_cmp);
        let n = times.len();
        let mean = times.iter().sum::<f64>() / n as f64;
        let median = if n % 2 == 1 { times[n / 2] } else { (times[n / 2 - 1] + times[n / 2]) / 2.0 };
        let p95 = times[((0.95 * n as f64).ceil() as usize).clamp(1, n) - 1];
        TimeStats { mean, median, p95 }
    }
}

/// Everything one target × scenario cell says.
#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct Cell {
    pub target: String,
    pub scenario: String,
    pub episodes: u64,
    pub successes: u64,
    /// successes / episodes.
    pub rate: f64,
    /// 95 % Wilson interval of the rate.
    pub interval: (f64, f64),
    pub time: TimeStats,
    /// Episode times in seconds, sorted: the distribution the chart draws.
    #[serde(skip)]
    pub times: Vec<f64>,
    /// Mean recoveries per episode.
    pub recoveries: f64,
    /// Mean metres driven per episode.
    pub distance: f64,
    /// The lowest battery level any episode of the cell reached (0–1).
    pub lowest_battery: f64,
    /// How many episodes ended with each outcome, in [`Outcome::ALL`] order.
    pub outcomes: BTreeMap<Outcome, u64>,
    /// Skill failures over the cell's episodes, one entry per (skill, reason), sorted.
    pub failures: Vec<FailureCount>,
}

/// Two targets run on the same scenario and seeds: how many episodes each solved that the
/// other did not.
#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct Paired {
    pub scenario: String,
    pub first: String,
    pub second: String,
    /// Seeds both targets ran.
    pub pairs: u64,
    pub first_only: u64,
    pub second_only: u64,
    pub both: u64,
}

/// The comparison of a set of episodes: cells in the batch's target × scenario order.
#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct Evaluation {
    pub episodes: u64,
    pub cells: Vec<Cell>,
    pub paired: Vec<Paired>,
}

/// Names in the order they first appear.
fn first_appearance<'a>(names: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    for name in names {
        if !seen.iter().any(|s| s == name) {
            seen.push(name.to_string());
        }
    }
    seen
}

impl Evaluation {
    /// Group `records` (sorted by episode index, as a batch produces them) into cells.
    pub fn of(records: &[EpisodeRecord]) -> Evaluation {
        let targets = first_appearance(records.iter().map(|r| r.target.as_str()));
        let scenarios = first_appearance(records.iter().map(|r| r.scenario.as_str()));
        let mut cells = Vec::new();
        for target in &targets {
            for scenario in &scenarios {
                let rows: Vec<&EpisodeRecord> =
                    records.iter().filter(|r| &r.target == target && &r.scenario == scenario).collect();
                if !rows.is_empty() {
                    cells.push(cell(target, scenario, &rows));
                }
            }
        }
        let mut paired = Vec::new();
        for scenario in &scenarios {
            for (index, first) in targets.iter().enumerate() {
                for second in &targets[index + 1..] {
                    if let Some(pair) = paired_comparison(records, scenario, first, second) {
                        paired.push(pair);
                    }
                }
            }
        }
        Evaluation { episodes: records.len() as u64, cells, paired }
    }
}

fn cell(target: &str, scenario: &str, rows: &[&EpisodeRecord]) -> Cell {
    let episodes = rows.len() as u64;
    let successes = rows.iter().filter(|r| r.success).count() as u64;
    let mut times: Vec<f64> = rows.iter().map(|r| r.sim_time).collect();
    let time = TimeStats::of(&mut times);
    let n = episodes as f64;
    let mut outcomes = BTreeMap::new();
    for row in rows {
        *outcomes.entry(row.outcome).or_insert(0) += 1;
    }
    Cell {
        target: target.to_string(),
        scenario: scenario.to_string(),
        episodes,
        successes,
        rate: successes as f64 / n,
        interval: wilson_interval(successes, episodes),
        time,
        times,
        recoveries: rows.iter().map(|r| r.recoveries as f64).sum::<f64>() / n,
        distance: rows.iter().map(|r| r.distance_driven).sum::<f64>() / n,
        lowest_battery: rows.iter().map(|r| r.battery_min).fold(f64::INFINITY, f64::min),
        outcomes,
        failures: merge_failures(rows.iter().flat_map(|r| &r.failures)),
    }
}

fn paired_comparison(records: &[EpisodeRecord], scenario: &str, first: &str, second: &str) -> Option<Paired> {
    let solved = |target: &str| -> BTreeMap<u64, bool> {
        records
            .iter()
            .filter(|r| r.target == target && r.scenario == scenario)
            .map(|r| (r.seed, r.success))
            .collect()
    };
    let (a, b) = (solved(first), solved(second));
    let mut pair = Paired {
        scenario: scenario.to_string(),
        first: first.to_string(),
        second: second.to_string(),
        pairs: 0,
        first_only: 0,
        second_only: 0,
        both: 0,
    };
    for (seed, &a_solved) in &a {
        let Some(&b_solved) = b.get(seed) else { continue };
        pair.pairs += 1;
        match (a_solved, b_solved) {
            (true, true) => pair.both += 1,
            (true, false) => pair.first_only += 1,
            (false, true) => pair.second_only += 1,
            (false, false) => {}
        }
    }
    (pair.pairs > 0).then_some(pair)
}

/// Records merged from several files: deduplicated, sorted by episode, with what is wrong.
#[derive(Debug, Default)]
pub struct Merged {
    pub records: Vec<EpisodeRecord>,
    /// Episode indices below the batch size that no file has.
    pub missing: Vec<u64>,
    /// Episode indices two files give different results for (`file:line` of each).
    pub conflicts: Vec<(u64, String, String)>,
}

/// Merge the records of `files` (`(name, text)`, any order): identical records of the same
/// episode count once; an episode with two different records is a conflict (the first one
/// read is kept). Fails on a line that is not a record, naming its file and line.
pub fn merge_records(files: &[(String, String)]) -> Result<Merged, String> {
    let mut by_episode: BTreeMap<u64, (EpisodeRecord, String)> = BTreeMap::new();
    let mut merged = Merged::default();
    let mut batch_size: Option<(u64, String)> = None;
    for (name, text) in files {
        for (line_index, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let place = format!("{name}:{}", line_index + 1);
            let record: EpisodeRecord = serde_json::from_str(line)
                .map_err(|err| format!("{place}: not a `policyc batch` record: {err}"))?;
            match &batch_size {
                Some((size, first)) if *size != record.batch_episodes => {
                    return Err(format!(
                        "{place}: a batch of {} episodes, but {first} is from a batch of {size}: these files are not shards of one batch",
                        record.batch_episodes
                    ))
                }
                Some(_) => {}
                None => batch_size = Some((record.batch_episodes, place.clone())),
            }
            match by_episode.get(&record.episode) {
                Some((kept, _)) if *kept == record => {}
                Some((_, kept_place)) => merged.conflicts.push((record.episode, kept_place.clone(), place)),
                None => {
                    by_episode.insert(record.episode, (record, place));
                }
            }
        }
    }
    if let Some((size, _)) = batch_size {
        merged.missing = (0..size).filter(|k| !by_episode.contains_key(k)).collect();
    }
    merged.records = by_episode.into_values().map(|(record, _)| record).collect();
    Ok(merged)
}

/// `0-3, 7, 9-10`: episode indices, compressed into ranges.
pub fn ranges(indices: &[u64]) -> String {
    let mut parts = Vec::new();
    let mut index = 0;
    while index < indices.len() {
        let start = indices[index];
        let mut end = start;
        while index + 1 < indices.len() && indices[index + 1] == end + 1 {
            index += 1;
            end = indices[index];
        }
        parts.push(if start == end { start.to_string() } else { format!("{start}-{end}") });
        index += 1;
    }
    parts.join(", ")
}

/// A minimum success rate for reactive cells: one for every reactive target, or per target.
#[derive(Clone, Debug, PartialEq)]
pub enum RequiredSuccess {
    /// Every cell of `bt`, `fsm` and `hfsm` (the seq-FSM is not reactive: it is a baseline).
    Reactive(f64),
    /// `bt=0.9,fsm=0.8`: only the named targets, each with its own rate.
    PerTarget(Vec<(String, f64)>),
}

/// The targets a single `--require-success RATE` applies to.
const REACTIVE_TARGETS: [&str; 3] = ["bt", "fsm", "hfsm"];

/// Parse `--require-success`: `0.9`, or `bt=0.9,fsm=0.8`; rates between 0 and 1.
pub fn parse_required_success(text: &str) -> Result<RequiredSuccess, String> {
    let rate = |value: &str| -> Result<f64, String> {
        match value.trim().parse::<f64>() {
            Ok(rate) if (0.0..=1.0).contains(&rate) => Ok(rate),
            _ => Err(format!("`{value}` is not a success rate: write a number from 0 to 1, e.g. 0.9")),
        }
    };
    if !text.contains('=') {
        return rate(text).map(RequiredSuccess::Reactive);
    }
    let mut per_target = Vec::new();
    for part in text.split(',') {
        let (target, value) = part
            .split_once('=')
            .ok_or_else(|| format!("`{part}`: write TARGET=RATE, e.g. bt=0.9,fsm=0.8"))?;
        let target = target.trim();
        if !["bt", "fsm", "seq-fsm", "hfsm"].contains(&target) {
            return Err(format!("`{target}` is not a target: use bt, fsm, seq-fsm or hfsm"));
        }
        per_target.push((target.to_string(), rate(value)?));
    }
    Ok(RequiredSuccess::PerTarget(per_target))
}

impl RequiredSuccess {
    fn rate_for(&self, target: &str) -> Option<f64> {
        match self {
            RequiredSuccess::Reactive(rate) => REACTIVE_TARGETS.contains(&target).then_some(*rate),
            RequiredSuccess::PerTarget(rates) => {
                rates.iter().find(|(t, _)| t == target).map(|(_, rate)| *rate)
            }
        }
    }

    /// One line per cell whose success rate is below what is required (empty: all pass).
    pub fn cells_below(&self, evaluation: &Evaluation) -> Vec<String> {
        evaluation
            .cells
            .iter()
            .filter_map(|cell| {
                let required = self.rate_for(&cell.target)?;
                (cell.rate < required).then(|| {
                    format!(
                        "{} × {}: {}/{} = {:.1}% is below the required {:.1}%",
                        cell.target,
                        cell.scenario,
                        cell.successes,
                        cell.episodes,
                        100.0 * cell.rate,
                        100.0 * required
                    )
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests;
