//! End-to-end tests of the `policyc` binary: exit codes, I/O errors, output files, and every
//! command on the examples, as a user runs them.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn policyc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_policyc"))
        .args(args)
        .current_dir(root())
        .env("NO_COLOR", "1")
        .output()
        .expect("the policyc binary starts")
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("policyc-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn check_baseline_is_silent_and_succeeds() {
    let out = policyc(&["check", "examples/fetch.pol"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(stdout(&out), "");
    assert_eq!(stderr(&out), "");
}

#[test]
fn check_every_example_except_the_chattering_one() {
    for entry in std::fs::read_dir(root().join("examples")).expect("examples/") {
        let path = entry.expect("entry").path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
        if !name.ends_with(".pol") {
            continue;
        }
        let relative = format!("examples/{name}");
        let out = policyc(&["check", &relative]);
        if name == "chattering.pol" {
            assert_eq!(out.status.code(), Some(1), "{name} must be refused");
            let allowed = policyc(&["check", &relative, "--allow", "chattering"]);
            assert_eq!(allowed.status.code(), Some(0), "{}", stderr(&allowed));
            assert!(stderr(&allowed).contains("Warning"), "the chattering is still reported as a warning");
        } else {
            assert_eq!(out.status.code(), Some(0), "{name}: {}", stderr(&out));
        }
    }
}

#[test]
fn io_problems_exit_2_with_one_clear_line() {
    let dir = temp_dir("io");
    let binary = dir.join("binary.pol");
    std::fs::write(&binary, [0x66u8, 0xff, 0xfe, 0x00]).expect("write");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["check".into(), "no/such/file.pol".into()], "no such file"),
        (vec!["check".into(), "examples".into()], "is a directory"),
        (vec!["check".into(), binary.display().to_string()], "not UTF-8"),
    ];
    for (args, expected) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = policyc(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = stderr(&out);
        assert!(err.contains(expected), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "one line: {err}");
    }
    let usage = policyc(&["compile", "examples/fetch.pol", "--target", "quantum"]);
    assert_eq!(usage.status.code(), Some(2));
}

#[test]
fn message_formats_short_and_json() {
    let short = policyc(&["check", "examples/chattering.pol", "--message-format", "short"]);
    assert_eq!(short.status.code(), Some(1));
    let line = stderr(&short);
    assert!(
        line.starts_with("examples/chattering.pol:33:23: error[chattering-order]: "),
        "short format: {line}"
    );
    assert_eq!(line.lines().count(), 1);

    let json = policyc(&["check", "examples/chattering.pol", "--message-format", "json"]);
    assert_eq!(json.status.code(), Some(1));
    let value: serde_json::Value = serde_json::from_str(&stdout(&json)).expect("one JSON array");
    let first = &value[0];
    assert_eq!(first["code"], "chattering-order");
    assert_eq!(first["severity"], "error");
    assert_eq!(first["file"], "examples/chattering.pol");
    assert_eq!(first["line"], 33);
    assert_eq!(first["column"], 23);
    assert!(first["labels"].as_array().is_some_and(|l| !l.is_empty()));
    assert!(first["help"].as_str().is_some_and(|h| h.contains("InHand(o), RobotAt(at)")));
    assert!(first["fix"]["edits"].as_array().is_some_and(|e| !e.is_empty()));
}

#[test]
fn compile_writes_nothing_on_error_and_the_file_on_success() {
    let dir = temp_dir("compile");
    let out_file = dir.join("tree.xml");
    let refused = policyc(&[
        "compile",
        "examples/chattering.pol",
        "--target",
        "bt",
        "--emit",
        "btcpp",
        "-o",
        &out_file.display().to_string(),
    ]);
    assert_eq!(refused.status.code(), Some(1));
    assert!(!out_file.exists(), "no partial output on error");
    let leftovers: Vec<_> = std::fs::read_dir(&dir).expect("dir").collect();
    assert!(leftovers.is_empty(), "no temporary files left behind");

    let ok = policyc(&[
        "compile",
        "examples/fetch.pol",
        "--target",
        "bt",
        "--emit",
        "btcpp",
        "-o",
        &out_file.display().to_string(),
    ]);
    assert_eq!(ok.status.code(), Some(0), "{}", stderr(&ok));
    let xml = std::fs::read_to_string(&out_file).expect("written");
    assert!(xml.contains("<root BTCPP_format=\"4\" main_tree_to_execute=\"Fetch\">"));
    assert_eq!(stdout(&ok), "", "with -o nothing goes to stdout");
}

#[test]
fn compile_text_of_the_baseline_bt() {
    let out = policyc(&["compile", "examples/fetch.pol", "--target", "bt"]);
    assert_eq!(out.status.code(), Some(0));
    let expected = "\
[o] Fallback
    ? ObjectAt(cube, delivery)
    [-] Sequence
        [o] Fallback
            ? InHand(cube)
            [-] Sequence
                [o] Fallback
                    ? RobotAt(cube)
                    ! MoveTo(cube)
                ! Pick(cube)
        [o] Fallback
            ? RobotAt(delivery)
            ! MoveTo(delivery)
        ! Place(cube, delivery)
";
    assert_eq!(stdout(&out), expected);
}

#[test]
fn compile_every_target_and_emit_that_applies() {
    for target in ["bt", "fsm", "seq-fsm", "hfsm"] {
        for emit in ["text", "dot", "json", "btcpp", "scxml"] {
            let out = policyc(&["compile", "examples/recharge_dock.pol", "--target", target, "--emit", emit]);
            let applies = match emit {
                "btcpp" => target == "bt",
                "scxml" => target != "bt",
                _ => true,
            };
            if applies {
                assert_eq!(out.status.code(), Some(0), "{target}/{emit}: {}", stderr(&out));
                assert!(!stdout(&out).is_empty());
                if emit == "json" {
                    serde_json::from_str::<serde_json::Value>(&stdout(&out)).expect("valid JSON");
                }
            } else {
                assert_eq!(out.status.code(), Some(2), "{target}/{emit} is a usage error");
                assert!(stderr(&out).contains("not available"));
            }
        }
    }
}

#[test]
fn metrics_json_of_the_baseline() {
    let out = policyc(&["metrics", "examples/fetch.pol", "--format", "json"]);
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(
        stdout(&out).trim(),
        r#"{"bt":{"nodes":14,"edges":13,"cyclomatic_complexity":1,"graphical_elements":27,"active_elements":14},"fsm":{"nodes":6,"edges":18,"cyclomatic_complexity":14,"graphical_elements":24,"active_elements":24},"seq-fsm":{"nodes":5,"edges":4,"cyclomatic_complexity":1,"graphical_elements":9,"active_elements":9},"hfsm":{"nodes":17,"edges":44,"cyclomatic_complexity":29,"graphical_elements":61,"active_elements":61},"effort":15}"#
    );
}

#[test]
fn diff_between_development_steps() {
    let out = policyc(&[
        "diff",
        "examples/fetch.pol",
        "examples/recharge.pol",
        "--target",
        "fsm",
        "--format",
        "json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let value: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("JSON");
    assert_eq!(value["target"], "fsm");
    assert_eq!(value["unlabeled"]["ged"], 8);
    assert_eq!(value["unlabeled"]["exact"], true);
    assert_eq!(value["unlabeled"]["lower"], value["unlabeled"]["upper"]);
    let script = value["edit_script"].as_array().expect("edit script");
    assert!(script.iter().any(|s| s == "add node Connected Recharge"), "{script:?}");
}

#[test]
fn verify_passes_on_the_baseline() {
    let out = policyc(&["verify", "examples/fetch.pol"]);
    assert_eq!(out.status.code(), Some(0));
    assert!(stdout(&out).contains("all 16 valuations of 4 conditions"), "{}", stdout(&out));
}

#[test]
fn fmt_check_names_files_that_would_change_and_fmt_fixes_them() {
    let dir = temp_dir("fmt");
    let file = dir.join("messy.pol");
    std::fs::write(&file, "use moma\nentity cube:Object\nentity delivery : Location\ntask Fetch{goal ObjectAt(cube,delivery)}\n")
        .expect("write");
    let path = file.display().to_string();
    let check = policyc(&["fmt", &path, "--check"]);
    assert_eq!(check.status.code(), Some(1));
    assert!(stdout(&check).contains("messy.pol"));
    let before = std::fs::read_to_string(&file).expect("read");
    assert!(before.contains("cube:Object"), "--check changes nothing");
    let fix = policyc(&["fmt", &path]);
    assert_eq!(fix.status.code(), Some(0), "{}", stderr(&fix));
    let again = policyc(&["fmt", &path, "--check"]);
    assert_eq!(again.status.code(), Some(0), "formatting is idempotent");
    assert_eq!(policyc(&["check", &path]).status.code(), Some(0));
    let stdlib_style = policyc(&["fmt", "--check", "examples/fetch.pol"]);
    assert_eq!(stdlib_style.status.code(), Some(0), "the examples are formatted: {}", stdout(&stdlib_style));
}

#[test]
fn run_symbolic_reaches_the_goal_and_writes_a_trace() {
    let dir = temp_dir("run");
    let trace = dir.join("trace.jsonl");
    let out = policyc(&[
        "run",
        "examples/fetch.pol",
        "--target",
        "fsm",
        "--world",
        "symbolic",
        "--trace",
        &trace.display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}{}", stdout(&out), stderr(&out));
    assert!(stdout(&out).starts_with("outcome: success"));
    let text = std::fs::read_to_string(&trace).expect("trace written");
    for line in text.lines() {
        serde_json::from_str::<serde_json::Value>(line).expect("every line is JSON");
    }
    assert!(text.contains("\"skill_start\""));
}

#[test]
fn run_chattering_policy_is_stopped_by_the_detector() {
    for world in ["symbolic", "lab"] {
        for target in ["bt", "hfsm"] {
            let out = policyc(&[
                "run",
                "examples/chattering.pol",
                "--target",
                target,
                "--world",
                world,
                "--allow",
                "chattering",
            ]);
            assert_eq!(out.status.code(), Some(3), "{world} {target}: {}{}", stdout(&out), stderr(&out));
            let text = stdout(&out);
            let first = text.lines().next().unwrap_or_default();
            assert!(first.starts_with("outcome: chattering — "), "{world} {target}: {text}");
            assert!(
                first.contains("MoveTo(delivery) and MoveTo(cube) keep preempting each other")
                    || first.contains("MoveTo(cube) and MoveTo(delivery) keep preempting each other"),
                "{world} {target}: {text}"
            );
        }
    }
}

#[test]
fn run_chatter_option_sets_the_limit_or_turns_the_detector_off() {
    let run = |chatter: &str| {
        policyc(&[
            "run",
            "examples/chattering.pol",
            "--target",
            "bt",
            "--world",
            "symbolic",
            "--allow",
            "chattering",
            "--max-ticks",
            "400",
            "--chatter",
            chatter,
        ])
    };
    let lenient = run("6/1000");
    assert_eq!(lenient.status.code(), Some(3));
    assert!(stdout(&lenient).contains("(7 times within 1000 ticks)"), "{}", stdout(&lenient));
    let off = run("off");
    assert_eq!(off.status.code(), Some(3));
    let text = stdout(&off);
    assert!(text.starts_with("outcome: tick-limit") || text.starts_with("outcome: tick_limit"), "{text}");
    assert!(!text.contains("preempting each other"), "{text}");
    for bad in ["3", "3/0", "x/10", "-1/5"] {
        let out = run(bad);
        assert_eq!(out.status.code(), Some(2), "{bad}: {}", stderr(&out));
        assert!(stderr(&out).contains("write N/WINDOW"), "{bad}: {}", stderr(&out));
        assert_eq!(stdout(&out), "", "{bad}");
    }
    let batch = policyc(&["batch", "examples/recharge.pol", "--episodes", "1", "--chatter", "1/"]);
    assert_eq!(batch.status.code(), Some(2), "{}", stderr(&batch));
    assert!(stderr(&batch).contains("write N/WINDOW"), "{}", stderr(&batch));
}

/// The issue's false alarm, kept as a regression test: with `random-faults` and seed 7 the cube
/// slipped from the gripper twice and the BT, recovering correctly, was stopped as chattering.
/// Whatever the lab's random faults do to this seed, no BT or HFSM run of it is chattering; a
/// scenario that drops the cube on each of the first three transports shows the same recovery
/// without depending on the seed.
#[test]
fn run_recovering_from_slips_in_the_lab_is_not_chattering() {
    let dir = temp_dir("slips");
    let scenario = dir.join("three-slips.toml");
    let mut text = String::from("name = \"three slips\"\n");
    for nth in 1..=3 {
        text += &format!("[[disturbance]]\nkind = \"drop-cube\"\nnth = {nth}\nafter_carrying = 1.0\n");
    }
    std::fs::write(&scenario, text).expect("scenario file");
    let scenario = scenario.to_string_lossy().into_owned();
    for target in ["bt", "hfsm", "fsm"] {
        let seven = policyc(&["run", "examples/recharge.pol", "--target", target, "--scenario", "random-faults", "--seed", "7"]);
        assert!(!stdout(&seven).contains("chattering"), "{target} seed 7: {}", stdout(&seven));
        let slips = policyc(&["run", "examples/recharge.pol", "--target", target, "--scenario", &scenario]);
        assert_eq!(slips.status.code(), Some(0), "{target}: {}{}", stdout(&slips), stderr(&slips));
        assert!(stdout(&slips).contains("MoveTo(delivery): "), "{}", stdout(&slips));
    }
}

#[test]
fn run_refuses_names_the_world_does_not_have() {
    let dir = temp_dir("names");
    let file = dir.join("kitchen.pol");
    std::fs::write(
        &file,
        "use moma\nentity cube: Object\nentity kitchen: Location\ntask T { goal ObjectAt(cube, kitchen) }\n",
    )
    .expect("write");
    let out = policyc(&["run", &file.display().to_string(), "--target", "bt"]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(err.contains("kitchen") && err.contains("delivery"), "lists what the world offers: {err}");
}

#[test]
fn batch_shards_merge_into_the_full_run() {
    let dir = temp_dir("batch");
    let run = |extra: &[&str], out: &Path| {
        let mut args =
            vec!["batch", "examples/fetch.pol", "--targets", "bt,fsm", "--episodes", "2", "--jobs", "2"];
        args.extend_from_slice(extra);
        let out_path = out.display().to_string();
        args.extend_from_slice(&["--out", &out_path]);
        let output = policyc(&args);
        assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
        output
    };
    let full = run(&[], &dir.join("all.jsonl"));
    assert!(stdout(&full).contains("100%"), "{}", stdout(&full));
    run(&["--shard", "0/2"], &dir.join("s0.jsonl"));
    run(&["--shard", "1/2"], &dir.join("s1.jsonl"));
    let sorted = |text: String| {
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        lines.sort();
        lines
    };
    let read = |name: &str| std::fs::read_to_string(dir.join(name)).expect("records");
    let merged = sorted(read("s0.jsonl") + &read("s1.jsonl"));
    assert_eq!(merged, sorted(read("all.jsonl")));
    assert_eq!(merged.len(), 4);
}
