//! Command-line consistency: `--allow` and `--task` wherever a task is analysed, usage errors
//! for meaningless numbers (`verify --samples 0`, `--max-time nan`), `check` going on past an
//! unreadable file, and `fmt` keeping a file's line endings and byte-order mark.

mod common;
use common::{policyc, stderr, stdout};
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("consistency", name)
}

const CHATTERING: &str = "examples/chattering.pol";

#[test]
fn allow_chattering_is_accepted_by_every_command_that_analyses_a_task() {
    let commands: [&[&str]; 5] = [
        &["verify", CHATTERING],
        &["metrics", CHATTERING],
        &["diff", CHATTERING, CHATTERING],
        &["compile", CHATTERING, "--target", "fsm"],
        &["check", CHATTERING],
    ];
    for command in commands {
        let refused = policyc(command);
        assert_eq!(refused.status.code(), Some(1), "{command:?} refuses the chattering order");
        assert!(stderr(&refused).contains("chattering-order"), "{command:?}: {}", stderr(&refused));
        let mut allowed: Vec<&str> = command.to_vec();
        allowed.extend(["--allow", "chattering"]);
        let out = policyc(&allowed);
        assert_eq!(out.status.code(), Some(0), "{allowed:?}: {}", stderr(&out));
    }
}

#[test]
fn batch_accepts_allow() {
    let out = policyc(&[
        "batch",
        CHATTERING,
        "--targets",
        "bt",
        "--episodes",
        "1",
        "--max-time",
        "1",
        "--allow",
        "chattering",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
}

#[test]
fn fmt_takes_no_allow_because_it_analyses_nothing() {
    let out = policyc(&["fmt", "--check", "examples/fetch.pol", "--allow", "chattering"]);
    assert_eq!(out.status.code(), Some(2), "a usage error: {}", stderr(&out));
}

#[test]
fn task_is_accepted_by_check_and_diff() {
    let out = policyc(&["check", "examples/fetch.pol", "--task", "Fetch"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let out = policyc(&["check", "examples/fetch.pol", "--task", "Nope"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("no task named `Nope`"), "{}", stderr(&out));
    assert!(stderr(&out).contains("Fetch"), "the help names the file's tasks: {}", stderr(&out));

    let out = policyc(&["diff", "examples/fetch.pol", "examples/fetch.pol", "--task", "Fetch"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(stdout(&out).contains("no changes"), "{}", stdout(&out));
    let out = policyc(&["diff", "examples/fetch.pol", "examples/fetch.pol", "--task", "Nope"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("no task named `Nope`"), "{}", stderr(&out));
}

#[test]
fn verify_refuses_zero_samples() {
    let out = policyc(&["verify", "examples/fetch.pol", "--samples", "0"]);
    assert_eq!(out.status.code(), Some(2), "a usage error: {}", stdout(&out));
    assert!(stderr(&out).contains("--samples"), "{}", stderr(&out));
    assert_eq!(stdout(&out), "", "nothing is claimed verified");
    let out = policyc(&["verify", "examples/fetch.pol", "--samples", "1"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
}

#[test]
fn max_time_must_be_a_positive_finite_number() {
    for bad in ["nan", "NaN", "inf", "-inf", "-1", "0", "soon"] {
        for command in ["run", "batch"] {
            // `--max-time=-1`: a separate `-1` would be read as a flag.
            let option = format!("--max-time={bad}");
            let mut args = vec![command, "examples/fetch.pol", option.as_str()];
            if command == "run" {
                args.extend(["--target", "bt"]);
            }
            let out = policyc(&args);
            assert_eq!(out.status.code(), Some(2), "{command} --max-time {bad}: {}", stdout(&out));
            assert!(stderr(&out).contains("--max-time"), "{}", stderr(&out));
            assert!(stderr(&out).contains("seconds"), "{}", stderr(&out));
        }
    }
}

#[test]
fn check_reports_an_unreadable_file_and_checks_the_others() {
    let out = policyc(&["check", "/nonexistent.pol", CHATTERING, "examples/fetch.pol"]);
    assert_eq!(out.status.code(), Some(2), "an unreadable file is an I/O error");
    let err = stderr(&out);
    assert!(err.contains("cannot read `/nonexistent.pol`: no such file"), "{err}");
    assert!(err.contains("chattering-order"), "the next file is still checked: {err}");

    let out = policyc(&["check", "examples/fetch.pol", "/nonexistent.pol"]);
    assert_eq!(out.status.code(), Some(2));
    let out = policyc(&["--message-format", "json", "check", "/nonexistent.pol", CHATTERING]);
    assert_eq!(out.status.code(), Some(2));
    let records: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON array");
    assert!(records.as_array().is_some_and(|all| all.iter().any(|d| d["code"] == "chattering-order")));
}

const MESSY: &str = "entity   cube :Object\n// a comment\nentity delivery:Location\n";
const TIDY: &str = "entity cube: Object\n// a comment\nentity delivery: Location\n";

#[test]
fn fmt_keeps_crlf_line_endings_and_a_byte_order_mark() {
    let dir = temp_dir("fmt-conventions");
    let cases = [
        ("lf.pol", MESSY.to_string(), TIDY.to_string()),
        ("crlf.pol", MESSY.replace('\n', "\r\n"), TIDY.replace('\n', "\r\n")),
        ("bom.pol", format!("\u{feff}{MESSY}"), format!("\u{feff}{TIDY}")),
        (
            "bom-crlf.pol",
            format!("\u{feff}{}", MESSY.replace('\n', "\r\n")),
            format!("\u{feff}{}", TIDY.replace('\n', "\r\n")),
        ),
    ];
    for (name, before, after) in &cases {
        let path = dir.join(name);
        std::fs::write(&path, before).expect("written");
        let out = policyc(&["fmt", "--check", path.to_str().expect("utf-8 path")]);
        assert_eq!(out.status.code(), Some(1), "{name} needs formatting: {}", stderr(&out));
        let out = policyc(&["fmt", path.to_str().expect("utf-8 path")]);
        assert_eq!(out.status.code(), Some(0), "{name}: {}", stderr(&out));
        assert_eq!(&std::fs::read_to_string(&path).expect("read"), after, "{name}");
        // Formatted text in the file's own conventions is clean.
        let out = policyc(&["fmt", "--check", path.to_str().expect("utf-8 path")]);
        assert_eq!(out.status.code(), Some(0), "{name} is formatted: {}", stdout(&out));
    }
}
