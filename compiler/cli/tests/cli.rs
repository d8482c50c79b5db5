//! End-to-end tests of the `policyc` binary: exit codes, I/O errors, output files, and every
//! command on the examples, as a user runs them.

mod common;
use common::{policyc, root, stderr, stdout};
use std::path::{Path, PathBuf};
use std::process::Output;

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("cli", name)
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
    assert_eq!(value["labeled"]["ged"], 8);
    // One mapping realizes both distances: one script.
    assert_eq!(value["scripts"].as_array().map(Vec::len), Some(1));
    assert_eq!(value["scripts"][0]["distances"], serde_json::json!(["unlabeled", "labeled"]));
    let script = value["scripts"][0]["edits"].as_array().expect("edit script");
    assert_eq!(script.len(), 8);
    assert!(script.iter().any(|s| s == "add node Recharge [Connected Recharge]"), "{script:?}");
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
            &format!("--chatter={chatter}"),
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
        let seven = policyc(&[
            "run",
            "examples/recharge.pol",
            "--target",
            target,
            "--scenario",
            "random-faults",
            "--seed",
            "7",
        ]);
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

/// `policyc batch examples/fetch.pol --out FILE` on bt and seq-fsm × nominal and
/// grasp-failure, `episodes` each, with `extra` options: its output, after checking it exited `code`.
fn batch_to(file: &Path, episodes: &str, extra: &[&str], code: i32) -> Output {
    batch_of(file, "bt,seq-fsm", "nominal,grasp-failure", episodes, extra, code)
}

fn batch_of(
    file: &Path,
    targets: &str,
    scenarios: &str,
    episodes: &str,
    extra: &[&str],
    code: i32,
) -> Output {
    let out_path = file.display().to_string();
    let mut args = vec![
        "batch",
        "examples/fetch.pol",
        "--targets",
        targets,
        "--scenarios",
        scenarios,
        "--episodes",
        episodes,
        "--jobs",
        "2",
        "--out",
        &out_path,
    ];
    args.extend_from_slice(extra);
    let output = policyc(&args);
    assert_eq!(output.status.code(), Some(code), "{}{}", stdout(&output), stderr(&output));
    output
}

#[test]
fn report_on_shards_in_reverse_order_prints_what_the_unsharded_batch_prints() {
    let dir = temp_dir("report");
    let full = batch_to(&dir.join("all.jsonl"), "2", &[], 0);
    for shard in 0..3 {
        batch_to(&dir.join(format!("shard-{shard}.jsonl")), "2", &["--shard", &format!("{shard}/3")], 0);
    }
    let shard = |i: u32| dir.join(format!("shard-{i}.jsonl")).display().to_string();
    let report = policyc(&["report", &shard(2), &shard(1), &shard(0)]);
    assert_eq!(report.status.code(), Some(0), "{}", stderr(&report));
    assert_eq!(stdout(&report), stdout(&full), "the same table through the same code");
    assert_eq!(stderr(&report), "", "nothing missing");
    let table = stdout(&full);
    assert!(table.contains("seq-fsm  grasp-failure") && table.contains("0/2"), "{table}");
    assert!(table.contains("Pick(cube): 2 failed — grasp slipped ×2"), "failure reasons: {table}");
    assert!(table.contains("bt only 2, seq-fsm only 0, both 0, of 2 seeds"), "paired: {table}");

    // A shard given twice counts once; a shard left out is reported by episode index.
    let partial = policyc(&["report", &shard(0), &shard(2), &shard(0)]);
    assert_eq!(partial.status.code(), Some(0), "{}", stderr(&partial));
    assert_eq!(
        stderr(&partial),
        "warning: 3 of 8 episodes are missing (a shard did not run or was not given): 1, 4, 7\n"
    );
    assert_ne!(stdout(&partial), stdout(&full));
}

#[test]
fn report_writes_json_csv_svg_and_html_and_rejects_a_line_that_is_not_a_record() {
    let dir = temp_dir("report-formats");
    let records = dir.join("all.jsonl");
    batch_to(&records, "1", &[], 0);
    let records = records.display().to_string();
    let json = policyc(&["report", &records, "--format", "json"]);
    let value: serde_json::Value = serde_json::from_str(&stdout(&json)).expect("JSON");
    assert_eq!(value["cells"].as_array().map(Vec::len), Some(4), "{value}");
    assert_eq!(value["cells"][0]["interval"][1], serde_json::json!(1.0));
    let csv = policyc(&["report", &records, "--format", "csv"]);
    assert_eq!(stdout(&csv).lines().count(), 5, "{}", stdout(&csv));
    for name in ["report.svg", "report.html"] {
        let path = dir.join(name);
        let out = policyc(&["report", &records, "-o", &path.display().to_string()]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        let text = std::fs::read_to_string(&path).expect("written");
        assert!(text.contains("<svg") && text.contains("success rate with 95% Wilson interval"), "{name}");
    }
    let wrong = policyc(&["report", &records, "-o", &dir.join("report.png").display().to_string()]);
    assert_eq!(wrong.status.code(), Some(2));
    assert!(stderr(&wrong).contains(".svg or .html"), "{}", stderr(&wrong));

    let bad = dir.join("bad.jsonl");
    std::fs::write(&bad, "{\"episode\": 0}\n").expect("write");
    let out = policyc(&["report", &bad.display().to_string()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("bad.jsonl:1: not a `policyc batch` record"), "{}", stderr(&out));
}

#[test]
fn batch_require_success_exits_3_naming_the_cell_below_it() {
    let dir = temp_dir("require");
    // Five simulated seconds are not enough to fetch the cube: the BT cell has no success.
    let run = |name: &str, required: &str, code: i32| {
        batch_of(
            &dir.join(name),
            "bt",
            "nominal",
            "2",
            &["--max-time", "5", "--require-success", required],
            code,
        )
    };
    let below = run("a.jsonl", "0.99", 3);
    assert!(
        stderr(&below).contains("bt × nominal: 0/2 = 0.0% is below the required 99.0%"),
        "{}",
        stderr(&below)
    );
    assert!(stdout(&below).contains("tick-limit 2"), "{}", stdout(&below));
    run("b.jsonl", "0.0", 0);
    run("c.jsonl", "fsm=0.99", 0);
    run("d.jsonl", "bt=0.5,fsm=0.99", 3);
    let twice = batch_of(&dir.join("e.jsonl"), "bt,fsm,bt", "nominal", "1", &[], 2);
    assert!(stderr(&twice).contains("`bt` is given twice"), "{}", stderr(&twice));
    let bad = policyc(&["batch", "examples/fetch.pol", "--require-success", "2"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("not a success rate"), "{}", stderr(&bad));
}

#[test]
fn batch_records_agree_on_the_outcome_and_give_failure_reasons() {
    let dir = temp_dir("records");
    let path = dir.join("r.jsonl");
    batch_to(&path, "1", &[], 0);
    let text = std::fs::read_to_string(&path).expect("records");
    let records: Vec<serde_json::Value> =
        text.lines().map(|line| serde_json::from_str(line).expect("JSON")).collect();
    for record in &records {
        assert_eq!(record["success"] == true, record["outcome"] == "success", "{record}");
        let time = record["sim_time"].to_string();
        assert!(time.len() <= 8, "no floating-point noise: {time}");
    }
    let seq = records
        .iter()
        .find(|r| r["target"] == "seq-fsm" && r["scenario"] == "grasp-failure")
        .expect("record");
    assert_eq!(seq["outcome"], "failure");
    assert_eq!(
        seq["failures"],
        serde_json::json!([{"skill": "Pick(cube)", "reason": "grasp slipped", "count": 1}])
    );
    // The same (scenario, episode) gets the same seed for every target.
    let seed = |target: &str| {
        records
            .iter()
            .find(|r| r["target"] == target && r["scenario"] == "grasp-failure")
            .map(|r| r["seed"].clone())
    };
    assert_eq!(seed("bt"), seed("seq-fsm"));
}

#[test]
fn every_named_scenario_is_listed_by_scenarios_and_run_help() {
    let list = policyc(&["scenarios"]);
    assert_eq!(list.status.code(), Some(0));
    let help = policyc(&["run", "--help"]);
    let via_run = policyc(&["run", "examples/fetch.pol", "--target", "bt", "--scenario", "help"]);
    assert_eq!(stdout(&via_run), stdout(&list));
    for name in policyc_sim::NAMED_SCENARIOS {
        assert!(stdout(&list).lines().any(|line| line.starts_with(name)), "{name}: {}", stdout(&list));
        assert!(stdout(&help).contains(&format!("{name}:")), "run --help lists {name}");
    }
}

#[test]
fn the_symbolic_scenario_example_runs_and_the_summary_gives_failure_reasons() {
    let out = policyc(&[
        "run",
        "examples/recharge.pol",
        "--target",
        "bt",
        "--world",
        "symbolic",
        "--scenario",
        "examples/recharge_symbolic.toml",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}{}", stdout(&out), stderr(&out));
    let text = stdout(&out);
    assert!(text.starts_with("outcome: success"), "{text}");
    assert!(text.contains("failure reasons:\n  MoveTo(cube): 1 failed — path blocked ×1\n"), "{text}");
    assert!(text.contains("Recharge"), "the battery drop was answered: {text}");
}

#[test]
fn an_fsm_that_ends_with_the_goal_false_says_so_in_one_outcome() {
    let dir = temp_dir("outcome");
    let trace = dir.join("t.jsonl");
    let out = policyc(&[
        "run",
        "examples/chattering.pol",
        "--target",
        "fsm",
        "--allow",
        "chattering",
        "--trace",
        &trace.display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(3), "{}{}", stdout(&out), stderr(&out));
    let text = stdout(&out);
    assert!(
        text.starts_with(
            "outcome: plan-ended-goal-false — the FSM reached SUCCESS, but the goal does not hold"
        ),
        "{text}"
    );
    let trace = std::fs::read_to_string(&trace).expect("trace");
    let end: serde_json::Value =
        serde_json::from_str(trace.lines().last().expect("an end event")).expect("JSON");
    assert_eq!(end["summary"]["outcome"], "plan-ended-goal-false");
    for line in trace.lines() {
        let event: serde_json::Value = serde_json::from_str(line).expect("JSON");
        if let Some(time) = event.get("time") {
            assert!(time.to_string().len() <= 8, "no floating-point noise: {line}");
        }
    }
}

#[test]
fn a_run_that_ends_during_the_emergency_stop_is_stopped_by_emergency() {
    let out = policyc(&[
        "run",
        "examples/emergency_stop.pol",
        "--target",
        "bt",
        "--scenario",
        "emergency",
        "--max-time",
        "10",
    ]);
    assert_eq!(out.status.code(), Some(3), "{}{}", stdout(&out), stderr(&out));
    assert!(stdout(&out).starts_with("outcome: stopped-by-emergency"), "{}", stdout(&out));
    let tick_limit = policyc(&["run", "examples/fetch.pol", "--target", "bt", "--max-time", "5"]);
    assert!(stdout(&tick_limit).starts_with("outcome: tick-limit"), "{}", stdout(&tick_limit));
}
