//! `policyc run --rate HZ`: ticks paced on the wall clock, the schedule reported in the
//! summary, and bad rates refused as usage errors.

mod common;
use common::{policyc, stderr, stdout};

#[test]
fn a_paced_run_reports_its_schedule() {
    let started = std::time::Instant::now();
    let out =
        policyc(&["run", "examples/fetch.pol", "--target", "fsm", "--world", "symbolic", "--rate", "50"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = stdout(&out);
    let line = text.lines().find(|l| l.starts_with("real time: ")).unwrap_or_else(|| panic!("{text}"));
    assert!(line.starts_with("real time: 50 Hz: "), "{line}");
    // The fetch takes a dozen ticks of the symbolic world at 50 Hz: at least 0.2 s.
    assert!(started.elapsed().as_secs_f64() >= 0.18, "{:?}", started.elapsed());

    let unpaced = policyc(&["run", "examples/fetch.pol", "--target", "fsm", "--world", "symbolic"]);
    assert!(!stdout(&unpaced).contains("real time"), "{}", stdout(&unpaced));
}

#[test]
fn bad_rates_are_usage_errors() {
    for (rate, says) in [
        ("0", "`0` is not a tick rate: give a positive, finite number of ticks per second"),
        ("-5", "`-5` is not a tick rate: give a positive, finite number"),
        ("nan", "`nan` is not a tick rate: give a positive, finite number"),
        ("inf", "`inf` is not a tick rate: give a positive, finite number"),
        ("fast", "`fast` is not a tick rate: give a number of ticks per second"),
        ("1e9", "at most 1000000 ticks per second"),
    ] {
        let flag = format!("--rate={rate}");
        let out = policyc(&["run", "examples/fetch.pol", "--target", "bt", "--world", "symbolic", &flag]);
        assert_eq!(out.status.code(), Some(2), "--rate {rate}: {}", stderr(&out));
        assert!(stderr(&out).contains(says), "--rate {rate}: {}", stderr(&out));
        assert!(!stderr(&out).contains("panicked"), "{}", stderr(&out));
    }
}
