//! Human diagnostics stay small on huge inputs: long lines are cut to a window around the
//! span, long texts are capped, and a long list ends in "… and N more". Each case once wrote
//! tens of megabytes (and took minutes); the tests bound the output's size and check what it
//! still says (times are for the criterion bench, not for tests).

use std::path::PathBuf;
use std::process::{Command, Output};

/// The bound of every case's human output.
const ONE_MB: usize = 1 << 20;

fn temp_file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("policyc-render-scale-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(name);
    std::fs::write(&path, text).expect("written");
    path
}

fn check(path: &PathBuf, format: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_policyc"))
        .args(["--message-format", format, "check"])
        .arg(path)
        .env("NO_COLOR", "1")
        .output()
        .expect("the policyc binary starts")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[test]
fn a_400_kb_line_of_comment_markers_is_shown_as_a_window() {
    let text = "/*".repeat(100_000) + &"*/".repeat(100_000);
    let path = temp_file("comments.pol", &text);
    let out = check(&path, "human");
    let err = stderr(&out);
    assert!(out.status.code().is_some_and(|code| code <= 1), "no crash: {err}");
    assert!(err.len() < ONE_MB, "{} bytes of diagnostics", err.len());
    assert!(
        err.lines().all(|line| line.chars().count() < 400),
        "every snippet line is cut: longest {}",
        err.lines().map(|l| l.chars().count()).max().unwrap_or(0)
    );
    assert!(err.contains('…'), "the cut is marked: {err}");
}

#[test]
fn a_5_mb_identifier_gives_a_short_warning() {
    let name = "x".repeat(5 << 20);
    let text = format!("use moma\n\nentity {name}: Object\nentity cube: Object\n\ntask Fetch {{ goal ObjectAt(cube, delivery) }}\n");
    let path = temp_file("long-name.pol", &text);
    let short = check(&path, "short");
    let short_err = stderr(&short);
    assert!(!short_err.is_empty(), "the input has something to report");
    let out = check(&path, "human");
    let err = stderr(&out);
    assert_eq!(out.status.code(), short.status.code());
    assert!(err.len() < ONE_MB, "{} bytes of diagnostics", err.len());
    // Every diagnostic of the short format is still there, by code.
    for line in short_err.lines() {
        let code = line.split('[').nth(1).and_then(|rest| rest.split(']').next()).expect("a code");
        assert!(err.contains(&format!("[{code}]")), "missing {code}: {err}");
    }
    assert!(err.contains("characters"), "a capped text says how long it was: {err}");
}

#[test]
fn ten_thousand_unknown_types_end_in_a_count() {
    let mut text = String::from("use moma\n\n");
    for i in 0..10_000 {
        text += &format!("entity thing{i}: NoSuchType{i}\n");
    }
    let path = temp_file("unknown-types.pol", &text);
    let out = check(&path, "human");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1));
    assert!(err.len() < ONE_MB, "{} bytes of diagnostics", err.len());
    let shown = err.matches("[unknown-type]").count();
    assert_eq!(shown, 50, "a bounded number of reports");
    let more = 10_000 - shown;
    assert!(
        err.contains(&format!("… and {more} more (use `--message-format short` to see all)")),
        "{}",
        &err[err.len().saturating_sub(300)..]
    );
    // The reports shown are the first ones, with the file's own line numbers.
    assert!(err.contains("NoSuchType0`"), "{}", &err[..err.len().min(2000)]);
    assert!(err.contains("unknown-types.pol:52:"), "the 50th report is on line 52");

    let short = check(&path, "short");
    assert_eq!(stderr(&short).lines().filter(|l| l.contains("[unknown-type]")).count(), 10_000);
}
