//! Seeded variation as evidence: in the disturbance scenarios, different seeds give different
//! episodes on every reactive target, the same seed gives the same bytes, and
//! `randomize = false` is the paper's fixed episode (the traces recorded before the variation
//! and the body existed, pinned by digest), whatever the seed.

use policyc_ir::bt::Bt;
use policyc_ir::fsm::Fsm;
use policyc_ir::hfsm::Hfsm;
use policyc_ir::lower::{lower_fsm, lower_hfsm};
use policyc_ir::model::Model;
use policyc_runtime::{JsonlTrace, Policy, RunConfig};
use policyc_sim::{run_episode, Lab, Scenario};
use std::collections::BTreeSet;
use std::sync::Arc;

struct Compiled {
    model: Model,
    bt: Bt,
    fsm: Fsm,
    hfsm: Hfsm,
}

impl Compiled {
    fn policy(&self, target: &str) -> Policy<'_> {
        match target {
            "bt" => Policy::Bt(&self.bt),
            "fsm" => Policy::Fsm(&self.fsm),
            "hfsm" => Policy::Hfsm(&self.hfsm),
            other => panic!("unknown target {other}"),
        }
    }
}

fn compile(file: &str) -> Compiled {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples").join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
    let analysis =
        policyc_sema::analyze(file, &text, &policyc_sema::Stdlib, policyc_sema::Options::default());
    assert!(!analysis.has_errors(), "{file}: {:?}", analysis.diagnostics);
    let bt = analysis.bts[0].clone().expect("a BT");
    let fsm = lower_fsm(&bt, &analysis.model);
    let hfsm = lower_hfsm(&bt, &analysis.model);
    Compiled { model: analysis.model, bt, fsm, hfsm }
}

const TARGETS: [&str; 3] = ["bt", "fsm", "hfsm"];
const SCENARIOS: [&str; 4] = ["battery-drain", "grasp-failure", "cube-dropped", "nav-blocked"];

/// The JSONL trace of one episode, as `policyc run --trace` writes it (900 s budget).
fn trace(lab: &Arc<Lab>, policy: &Compiled, target: &str, scenario: &Scenario, seed: u64) -> Vec<u8> {
    let config = RunConfig { max_ticks: policyc_sim::ticks_for(900.0), ..RunConfig::default() };
    let mut bytes = Vec::new();
    let mut sink = JsonlTrace::new(&mut bytes);
    run_episode(&policy.policy(target), &policy.model, lab.clone(), scenario, seed, &config, &mut sink)
        .unwrap_or_else(|e| panic!("{target} {}: {e}", scenario.name));
    sink.finish().expect("in memory");
    bytes
}

/// FNV-1a, 64 bits: the digest the fixed traces are pinned by.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

#[test]
fn twenty_seeds_give_twenty_distinct_traces_per_target_in_each_disturbance_scenario() {
    let lab = Lab::default_lab().expect("lab");
    let policy = compile("recharge.pol");
    let cells: Vec<(&str, &str)> =
        SCENARIOS.iter().flat_map(|s| TARGETS.iter().map(move |t| (*s, *t))).collect();
    // Two workers: each takes every other cell.
    let failures: Vec<String> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..2)
            .map(|worker| {
                let (lab, policy, cells) = (&lab, &policy, &cells);
                scope.spawn(move || {
                    let mut failures = Vec::new();
                    for &(scenario_name, target) in cells.iter().skip(worker).step_by(2) {
                        let scenario = Scenario::named(scenario_name).expect("named");
                        assert!(scenario.randomize, "named scenarios vary with the seed");
                        let distinct: BTreeSet<Vec<u8>> =
                            (0..20).map(|seed| trace(lab, policy, target, &scenario, seed)).collect();
                        if distinct.len() != 20 {
                            failures
                                .push(format!("{scenario_name} {target}: {} distinct of 20", distinct.len()));
                        }
                    }
                    failures
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("worker")).collect()
    });
    assert!(failures.is_empty(), "{failures:?}");
}

#[test]
fn the_same_seed_twice_gives_the_same_bytes() {
    let lab = Lab::default_lab().expect("lab");
    let policy = compile("recharge.pol");
    for scenario_name in SCENARIOS {
        let scenario = Scenario::named(scenario_name).expect("named");
        for target in TARGETS {
            let first = trace(&lab, &policy, target, &scenario, 7);
            let second = trace(&lab, &policy, target, &scenario, 7);
            assert!(first == second, "{scenario_name} {target}: two runs of seed 7 differ");
        }
    }
}

/// Digest and length of the traces of `examples/recharge.pol` at seed 0 with `randomize =
/// false`: the paper's fixed episode. First recorded with `policyc run --trace` at commit
/// a5cb4f9, before seeded variation and the base's body; re-recorded when the trace format
/// changed (times rounded to the microsecond, the `end` summary with failure reasons, and
/// conditions logged in the tick a skill's effect is observed), after checking that every
/// skill start / success / failure / cancel, every FSM transition and the last tick and time
/// of all twelve episodes are the same as in the a5cb4f9-format traces; and re-recorded for
/// trace format 2 (`begin` carries `"trace_version":2`), after checking that each trace without
/// those 18 bytes is byte for byte the one pinned before.
const FIXED_EPISODES: &[(&str, &str, u64, usize)] = &[
    ("nominal", "bt", 0xf957_a0d8_1f7b_2a18, 18223),
    ("nominal", "fsm", 0x825b_68bf_033b_73d8, 17071),
    ("nominal", "hfsm", 0xb6dd_9741_9431_e548, 18227),
    ("battery-drain", "bt", 0x5065_8bd6_4cf3_8222, 37633),
    ("battery-drain", "fsm", 0xb4ec_4879_e857_896c, 36204),
    ("battery-drain", "hfsm", 0x3b6e_a42a_cc67_5eea, 37637),
    ("grasp-failure", "bt", 0xc60f_ff8a_c593_8eef, 19447),
    ("grasp-failure", "fsm", 0x071b_662e_9885_a107, 18453),
    ("grasp-failure", "hfsm", 0x55cf_4732_c642_ebd3, 19451),
    ("cube-dropped", "bt", 0x789b_f575_1304_b30a, 21975),
    ("cube-dropped", "fsm", 0xde64_0b9f_91c0_db32, 33528),
    ("cube-dropped", "hfsm", 0x00c4_4af2_7048_35c6, 21979),
];

#[test]
fn randomize_false_gives_the_fixed_episode_recorded_before_the_variation_for_every_seed() {
    let lab = Lab::default_lab().expect("lab");
    let policy = compile("recharge.pol");
    let mut mismatches = Vec::new();
    for &(scenario_name, target, digest, len) in FIXED_EPISODES {
        let scenario = Scenario::named(scenario_name).expect("named").fixed();
        for seed in [0, 24, 99] {
            let bytes = trace(&lab, &policy, target, &scenario, seed);
            if (fnv1a(&bytes), bytes.len()) != (digest, len) {
                mismatches.push(format!(
                    "{scenario_name} {target} seed {seed}: {:#x} ({} bytes)",
                    fnv1a(&bytes),
                    bytes.len()
                ));
            }
        }
    }
    assert!(mismatches.is_empty(), "{mismatches:#?}");
}

#[test]
fn randomize_false_in_a_scenario_file_extending_a_named_one_is_that_fixed_episode() {
    let lab = Lab::default_lab().expect("lab");
    let policy = compile("recharge.pol");
    let file =
        Scenario::from_toml("extends = \"nav-blocked\"\nrandomize = false\n", "fixed.toml").expect("parses");
    assert!(!file.randomize);
    let named = Scenario::named("nav-blocked").expect("named").fixed();
    assert_eq!(file.disturbances, named.disturbances);
    for target in TARGETS {
        let a = trace(&lab, &policy, target, &file, 1);
        let b = trace(&lab, &policy, target, &named, 2);
        assert!(a == b, "{target}: the fixed nav-blocked episode depends on the seed");
    }
    let bad = Scenario::from_toml("extends = \"nav-blockd\"\n", "bad.toml").expect_err("unknown name");
    assert!(
        bad.to_string().starts_with("bad.toml:1: `extends` = \"nav-blockd\" is not a named scenario"),
        "{bad}"
    );
}
