//! Unit tests of the evaluation: the Wilson interval against independently computed values,
//! merging shards, the required success rate, and snapshots of the table, JSON and CSV.

use super::*;
use policyc_runtime::{FailureCount, Outcome};

/// A record of `target` on `scenario`, episode `k` of a batch of `total`, with `seed`.
fn record(k: u64, target: &str, scenario: &str, seed: u64, outcome: Outcome, time: f64) -> EpisodeRecord {
    EpisodeRecord {
        episode: k,
        batch_episodes: 12,
        target: target.to_string(),
        scenario: scenario.to_string(),
        seed,
        outcome,
        success: outcome == Outcome::Success,
        reason: format!("{outcome}"),
        sim_time: time,
        ticks: (time * 10.0) as u64,
        skill_starts: 4,
        skill_failures: u64::from(outcome != Outcome::Success),
        preemptions: 0,
        recoveries: u64::from(outcome == Outcome::Success && time > 20.0),
        distance_driven: 10.25 + k as f64 / 10.0,
        recharges: 0,
        battery_min: 0.9 - k as f64 / 100.0,
        failures: if outcome == Outcome::Success && time <= 20.0 {
            Vec::new()
        } else {
            vec![FailureCount {
                skill: "Pick(cube)".to_string(),
                reason: "grasp slipped".to_string(),
                count: 1,
            }]
        },
    }
}

/// A batch of bt, fsm × nominal, grasp-failure × 3 episodes, with seeds paired by
/// (scenario, episode) as `policyc batch` assigns them.
fn batch() -> Vec<EpisodeRecord> {
    use Outcome::*;
    let plan = [
        ("bt", "nominal", [Success, Success, Success], [15.1, 15.2, 15.1]),
        ("bt", "grasp-failure", [Success, Success, Success], [21.0, 22.5, 21.7]),
        ("fsm", "nominal", [Success, Success, Success], [15.1, 15.2, 15.1]),
        ("fsm", "grasp-failure", [Success, TickLimit, PlanEndedGoalFalse], [21.3, 900.0, 30.2]),
    ];
    let mut records = Vec::new();
    let mut k = 0;
    for (target, scenario, outcomes, times) in plan {
        let scenario_index = u64::from(scenario != "nominal");
        for episode in 0..3 {
            let seed = 7 + scenario_index * 3 + episode;
            records.push(record(
                k,
                target,
                scenario,
                seed,
                outcomes[episode as usize],
                times[episode as usize],
            ));
            k += 1;
        }
    }
    records
}

fn jsonl(records: &[EpisodeRecord]) -> String {
    records.iter().map(|r| serde_json::to_string(r).expect("serialises") + "\n").collect()
}

#[test]
fn wilson_interval_matches_independently_computed_values() {
    // References: roots of (p̂ − p)² = z² p (1 − p) / n found by bisection (not this formula).
    let cases = [
        (8, 10, 0.490162, 0.943318),
        (0, 10, 0.0, 0.277533),
        (10, 10, 0.722467, 1.0),
        (50, 100, 0.403832, 0.596168),
        (1, 3, 0.061492, 0.792340),
        (95, 100, 0.888250, 0.978456),
    ];
    for (successes, n, low, high) in cases {
        let (l, h) = wilson_interval(successes, n);
        assert!((l - low).abs() < 1e-6 && (h - high).abs() < 1e-6, "{successes}/{n}: [{l}, {h}]");
    }
    assert_eq!(wilson_interval(0, 0), (0.0, 1.0), "no episodes: nothing is known");
}

#[test]
fn merging_shards_in_any_order_gives_the_records_of_one_run() {
    let records = batch();
    let shard = |index: u64| -> String {
        jsonl(&records.iter().filter(|r| r.episode % 3 == index).cloned().collect::<Vec<_>>())
    };
    let files = vec![
        ("s2".to_string(), shard(2)),
        ("s1".to_string(), shard(1)),
        ("s0".to_string(), shard(0)),
        ("again".to_string(), shard(1)),
    ];
    let merged = merge_records(&files).expect("records");
    assert_eq!(merged.records, records, "sorted by episode, duplicates counted once");
    assert!(merged.missing.is_empty() && merged.conflicts.is_empty());
    assert_eq!(Evaluation::of(&merged.records), Evaluation::of(&records));
}

#[test]
fn missing_and_conflicting_episodes_are_reported() {
    let records = batch();
    let some: Vec<EpisodeRecord> =
        records.iter().filter(|r| ![3, 4, 9].contains(&r.episode)).cloned().collect();
    let mut changed = records[0].clone();
    changed.sim_time = 99.0;
    let files = vec![("a.jsonl".to_string(), jsonl(&some)), ("b.jsonl".to_string(), jsonl(&[changed]))];
    let merged = merge_records(&files).expect("records");
    assert_eq!(merged.missing, [3, 4, 9]);
    assert_eq!(ranges(&merged.missing), "3-4, 9");
    assert_eq!(merged.conflicts, [(0, "a.jsonl:1".to_string(), "b.jsonl:1".to_string())]);
}

#[test]
fn a_line_that_is_not_a_record_names_its_file_and_line() {
    let files = vec![("r.jsonl".to_string(), jsonl(&batch()[..2]) + "{\"episode\": 1}\n")];
    let error = merge_records(&files).expect_err("not a record");
    assert!(error.starts_with("r.jsonl:3: not a `policyc batch` record"), "{error}");
    let mixed = vec![
        ("a".to_string(), jsonl(&batch()[..1])),
        ("b".to_string(), jsonl(&[EpisodeRecord { batch_episodes: 99, ..batch()[1].clone() }])),
    ];
    let error = merge_records(&mixed).expect_err("two batches");
    assert!(error.contains("not shards of one batch"), "{error}");
}

#[test]
fn paired_comparison_counts_what_one_target_solved_and_the_other_did_not() {
    let evaluation = Evaluation::of(&batch());
    let grasp = evaluation.paired.iter().find(|p| p.scenario == "grasp-failure").expect("paired");
    assert_eq!((grasp.first.as_str(), grasp.second.as_str()), ("bt", "fsm"));
    assert_eq!((grasp.pairs, grasp.first_only, grasp.second_only, grasp.both), (3, 2, 0, 1));
}

#[test]
fn required_success_names_the_cells_below_it() {
    let evaluation = Evaluation::of(&batch());
    let strict = parse_required_success("0.99").expect("a rate");
    assert_eq!(
        strict.cells_below(&evaluation),
        ["fsm × grasp-failure: 1/3 = 33.3% is below the required 99.0%"]
    );
    assert!(parse_required_success("0.0").expect("a rate").cells_below(&evaluation).is_empty());
    let per_target = parse_required_success("bt=1.0, fsm=0.3").expect("per target");
    assert!(per_target.cells_below(&evaluation).is_empty());
    assert_eq!(parse_required_success("bt=1,fsm=0.5").expect("per target").cells_below(&evaluation).len(), 1);
    assert!(parse_required_success("1.5").is_err());
    assert!(parse_required_success("robot=0.5").expect_err("no such target").contains("not a target"));
}

#[test]
fn the_table_snapshot() {
    insta::assert_snapshot!(render::table(&Evaluation::of(&batch())));
}

#[test]
fn the_json_snapshot() {
    insta::assert_snapshot!(render::json(&Evaluation::of(&batch())).expect("json"));
}

#[test]
fn the_csv_snapshot() {
    insta::assert_snapshot!(render::csv(&Evaluation::of(&batch())));
}

#[test]
fn the_chart_has_a_bar_per_cell_and_the_page_fetches_nothing() {
    let evaluation = Evaluation::of(&batch());
    let svg = chart::svg(&evaluation, "test").expect("draws");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{}", &svg[..80]);
    for label in ["3/3", "1/3", "grasp-failure", "success rate with 95% Wilson interval"] {
        assert!(svg.contains(label), "{label}");
    }
    let html = chart::html(&evaluation, "a <test>").expect("page");
    assert!(html.contains("<svg") && html.contains("a &lt;test&gt;") && html.contains("fsm × grasp-failure"));
    for fetch in ["src=", "href=", "<script", "<link", "url("] {
        assert!(!html.contains(fetch), "self-contained, no `{fetch}`");
    }
}
