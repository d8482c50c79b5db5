//! `policyc view`, `policyc run --view` and `--serve`, as a user meets them: the page in a real
//! browser (headless Chromium) at a chosen tick shows the node the trace says is running; the
//! page asks the network for nothing; a long five-cube run's page stays small; a served run
//! streams its ticks to a plain HTTP client, does not mind the client leaving, and stops
//! cleanly on Ctrl-C.

mod common;

use common::{policyc, root, stderr, stdout};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("view", name)
}

fn text(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn events(trace: &str) -> Vec<Value> {
    trace.lines().map(|line| serde_json::from_str(line).expect("a JSON line")).collect()
}

/// The status of every node at `tick`, from the trace's `statuses` deltas (idle when unlisted).
fn statuses_at(events: &[Value], tick: u64) -> BTreeMap<u64, String> {
    let mut now = BTreeMap::new();
    for event in events {
        if event["event"] == "statuses" && event["tick"].as_u64().is_some_and(|t| t <= tick) {
            for pair in event["set"].as_array().expect("set") {
                now.insert(pair[0].as_u64().expect("id"), pair[1].as_str().expect("status").to_string());
            }
        }
    }
    now.retain(|_, status| status != "idle");
    now
}

/// Run `policyc ARGS`; panics with its output unless it exits with `code`.
fn run_ok(args: &[&str], code: i32) -> String {
    let out = policyc(args);
    assert_eq!(out.status.code(), Some(code), "{args:?}\n{}{}", stdout(&out), stderr(&out));
    stdout(&out)
}

/// Debian's `chromium` (or another name on PATH). `None` prints a loud SKIPPED line, and in CI
/// (`CI` set) is a failure: CI installs Chromium in `.ci/run`.
fn chromium(test: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        for dir in std::env::split_paths(&path) {
            let candidate = dir.join(name);
            if candidate.is_file() {
                return Some(candidate);
            }
        }
    }
    let message = format!("SKIPPED {test}: no Chromium on PATH (apt-get install chromium)");
    eprintln!("\n=========================================================\n{message}\n=========================================================\n");
    assert!(std::env::var_os("CI").is_none(), "{message}; CI must have it (.ci/run installs it)");
    None
}

/// Wait for `child` at most `limit`; kill it and panic past that.
fn wait_for(child: &mut Child, limit: Duration, what: &str) -> std::process::ExitStatus {
    let deadline = Instant::now() + limit;
    loop {
        if let Some(status) = child.try_wait().expect("waits") {
            return status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `chromium --headless --dump-dom URL`: the DOM after the page's script ran.
fn dump_dom(browser: &Path, url: &str, profile: &Path) -> String {
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--disable-dev-shm-usage",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--dump-dom")
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("chromium starts");
    let mut dom = String::new();
    let mut out = child.stdout.take().expect("stdout");
    let reader = std::thread::spawn(move || {
        let _ = out.read_to_string(&mut dom);
        dom
    });
    let status = wait_for(&mut child, Duration::from_secs(120), "chromium --dump-dom");
    let dom = reader.join().expect("reader");
    assert!(status.success(), "chromium failed on {url}");
    dom
}

/// Every `<g … data-id="N" … data-status="S">` of the dumped DOM: the graph's nodes.
fn dom_statuses(dom: &str) -> BTreeMap<u64, String> {
    let attribute = |tag: &str, name: &str| -> Option<String> {
        let key = format!(" {name}=\"");
        let start = tag.find(&key)? + key.len();
        Some(tag[start..start + tag[start..].find('"')?].to_string())
    };
    let mut nodes = BTreeMap::new();
    for piece in dom.split("<g ").skip(1) {
        let tag = &piece[..piece.find('>').unwrap_or(piece.len())];
        let tag = format!(" {tag}");
        if let (Some(id), Some(status)) = (attribute(&tag, "data-id"), attribute(&tag, "data-status")) {
            nodes.insert(id.parse().expect("a numeric id"), status);
        }
    }
    nodes
}

#[test]
fn the_page_of_a_fetch_run_shows_in_chromium_the_node_the_trace_says_is_running() {
    let Some(browser) =
        chromium("the_page_of_a_fetch_run_shows_in_chromium_the_node_the_trace_says_is_running")
    else {
        return;
    };
    let dir = temp_dir("browser");
    for target in ["bt", "fsm", "hfsm"] {
        let trace_path = dir.join(format!("{target}.jsonl"));
        let page = dir.join(format!("{target}.html"));
        run_ok(
            &[
                "run",
                "examples/fetch.pol",
                "--target",
                target,
                "--trace",
                &trace_path.display().to_string(),
                "--view",
                &page.display().to_string(),
            ],
            0,
        );
        let events = events(&text(&trace_path));
        let nodes: BTreeMap<u64, Value> = events.iter().find(|e| e["event"] == "graph").expect("a graph")
            ["nodes"]
            .as_array()
            .expect("nodes")
            .iter()
            .map(|n| (n["id"].as_u64().expect("id"), n.clone()))
            .collect();
        // Ten ticks into the carry to the delivery station, and the first tick of the run.
        let carry = events
            .iter()
            .find(|e| e["event"] == "skill_start" && e["action"] == "MoveTo(delivery)")
            .and_then(|e| e["tick"].as_u64())
            .expect("the robot drives to the delivery station");
        for tick in [carry, carry + 10, 0] {
            let tick_event = events
                .iter()
                .find(|e| e["event"] == "tick" && e["tick"] == tick)
                .expect("the tick is in the trace");
            let expected = statuses_at(&events, tick);
            let profile = dir.join(format!("profile-{target}-{tick}"));
            let url = format!("file://{}#tick={tick}", page.canonicalize().expect("page").display());
            let dom = dump_dom(&browser, &url, &profile);
            assert!(dom.contains(&format!("data-tick=\"{tick}\"")), "{target}: the page went to tick {tick}");
            let shown: BTreeMap<u64, String> =
                dom_statuses(&dom).into_iter().filter(|(_, status)| status != "idle").collect();
            assert_eq!(shown, expected, "{target} tick {tick}: the DOM's data-status against the trace");
            // The running leaf (or state) is the one running the tick's active action.
            let active = tick_event["active"].as_str().expect("active");
            let running_leaf: Vec<&str> = shown
                .iter()
                .filter(|(id, status)| {
                    *status == "running"
                        && matches!(
                            nodes[*id]["kind"].as_str(),
                            Some("action" | "step" | "alternative" | "connected")
                        )
                })
                .map(|(id, _)| nodes[id]["label"].as_str().expect("label"))
                .collect();
            assert_eq!(running_leaf, [active], "{target} tick {tick}");
            if tick > 0 {
                assert_eq!(active, "MoveTo(delivery)", "{target}");
            }
        }
    }
}

#[test]
fn the_page_asks_the_network_for_nothing() {
    let dir = temp_dir("offline");
    // A name with `http` in it: shown on the page, but never as the letters of a URL.
    let policy = dir.join("proxy.pol");
    std::fs::write(
        &policy,
        "use moma\nentity http_cube: Object\nentity delivery: Location\ntask Fetch { goal ObjectAt(http_cube, delivery) }\n",
    )
    .expect("writes");
    let symbolic = dir.join("symbolic.html");
    run_ok(
        &[
            "run",
            &policy.display().to_string(),
            "--target",
            "bt",
            "--world",
            "symbolic",
            "--view",
            &symbolic.display().to_string(),
        ],
        0,
    );
    let lab = dir.join("lab.html");
    run_ok(&["run", "examples/fetch.pol", "--target", "hfsm", "--view", &lab.display().to_string()], 0);
    for page in [&symbolic, &lab] {
        let html = text(page);
        assert!(html.starts_with("<!doctype html>"), "{}", page.display());
        let lower = html.to_ascii_lowercase();
        assert!(!lower.contains("http"), "{}: an `http` in the file", page.display());
        for external in
            ["src=", "href=", "<link", "@import", "<iframe", "fetch(", "xmlhttprequest", "websocket"]
        {
            assert!(!lower.contains(external), "{}: `{external}`", page.display());
        }
        // CSS only refers to the page's own markers.
        assert!(lower.matches("url(").count() == lower.matches("url(#").count(), "{}", page.display());
    }
    // The name is still there, written with a character reference.
    assert!(text(&symbolic).contains("&#104;ttp_cube"));
}

#[test]
fn policyc_view_writes_the_page_of_a_trace_and_refuses_what_is_not_one() {
    let dir = temp_dir("command");
    let trace = dir.join("run.jsonl");
    run_ok(&["run", "examples/fetch.pol", "--target", "fsm", "--trace", &trace.display().to_string()], 0);
    let out = policyc(&["view", &trace.display().to_string()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(stderr(&out).contains("run.html (149 ticks"), "{}", stderr(&out));
    let page = text(&dir.join("run.html"));
    assert!(page.contains("data-status=\"idle\"") && page.contains("id=\"map\""));
    // The same page as `run --view`: one builder.
    let direct = dir.join("direct.html");
    run_ok(&["run", "examples/fetch.pol", "--target", "fsm", "--view", &direct.display().to_string()], 0);
    assert_eq!(text(&direct), page);

    let cases: [(&str, &str, i32, &str); 4] = [
        ("notes.jsonl", "hello\n", 1, "line 1: not a JSON object"),
        (
            "old.jsonl",
            "{\"event\":\"begin\",\"target\":\"bt\",\"task\":\"Fetch\"}\n{\"event\":\"tick\",\"tick\":0}\n",
            1,
            "has no `trace_version`",
        ),
        (
            "plain.jsonl",
            "{\"event\":\"begin\",\"trace_version\":2,\"target\":\"bt\",\"task\":\"Fetch\"}\n",
            1,
            "no `graph` event",
        ),
        ("trace.html", "", 2, "give the page's name with -o"),
    ];
    for (name, contents, code, message) in cases {
        let path = dir.join(name);
        std::fs::write(&path, contents).expect("writes");
        let out = policyc(&["view", &path.display().to_string()]);
        assert_eq!(out.status.code(), Some(code), "{name}: {}", stderr(&out));
        assert!(stderr(&out).contains(message), "{name}: {}", stderr(&out));
    }
    let missing = policyc(&["view", "no-such-trace.jsonl"]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(stderr(&missing).contains("no such file"), "{}", stderr(&missing));
}

#[test]
fn a_nine_thousand_tick_five_cube_run_gives_a_page_under_five_megabytes() {
    let dir = temp_dir("large");
    // Grasps nearly always slip and carried cubes drop: the robot is busy for the whole 900 s.
    let scenario = dir.join("busy.toml");
    std::fs::write(
        &scenario,
        "name = \"busy\"\n[[disturbance]]\nkind = \"grasp-slip\"\nprobability = 0.99\n\
         [[disturbance]]\nkind = \"drop-cube\"\nprobability = 0.5\nafter_carrying = 0.8\n\
         [[disturbance]]\nkind = \"battery-level\"\nlevel = 0.15\nat = 400.0\n",
    )
    .expect("writes");
    let page = dir.join("large.html");
    let trace = dir.join("large.jsonl");
    let summary = run_ok(
        &[
            "run",
            "examples/five_cubes_recharge.pol",
            "--target",
            "bt",
            "--scenario",
            &scenario.display().to_string(),
            "--max-ticks",
            "9000",
            "--trace",
            &trace.display().to_string(),
            "--view",
            &page.display().to_string(),
        ],
        3,
    );
    assert!(
        summary.contains("in 9000 ticks"),
        "the scenario keeps the robot busy to the tick limit:\n{summary}"
    );
    let size = std::fs::metadata(&page).expect("page").len();
    eprintln!(
        "a 9000-tick five-cube page: {size} bytes (trace {} bytes)",
        std::fs::metadata(&trace).expect("trace").len()
    );
    assert!(size < 5_000_000, "{size} bytes");
    let events = events(&text(&trace));
    let statuses = events.iter().filter(|e| e["event"] == "statuses").count();
    assert!(statuses < 9000 / 2, "statuses are deltas, not one event per tick: {statuses}");
    // The last tick opens too.
    if let Some(browser) =
        chromium("a_nine_thousand_tick_five_cube_run_gives_a_page_under_five_megabytes (browser part)")
    {
        let url = format!("file://{}#tick=8999", page.canonicalize().expect("page").display());
        let dom = dump_dom(&browser, &url, &dir.join("profile"));
        assert!(dom.contains("data-tick=\"8999\""));
        assert_eq!(
            dom_statuses(&dom).into_iter().filter(|(_, s)| s != "idle").collect::<BTreeMap<_, _>>(),
            statuses_at(&events, 8999)
        );
    }
}

/// `policyc run ARGS --serve 127.0.0.1:0`, and the address it says it serves on.
fn serve(args: &[&str]) -> (Child, SocketAddr, std::thread::JoinHandle<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_policyc"))
        .args(args)
        .args(["--serve", "127.0.0.1:0"])
        .current_dir(root())
        .env("NO_COLOR", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("policyc starts");
    let mut lines = BufReader::new(child.stderr.take().expect("stderr")).lines();
    let mut seen = String::new();
    let addr = loop {
        let line = lines.next().unwrap_or_else(|| panic!("no address in: {seen}")).expect("stderr");
        seen.push_str(&line);
        seen.push('\n');
        if let Some(rest) = line.strip_prefix("serving the run at http://") {
            break rest.split('/').next().expect("an address").parse().expect("a socket address");
        }
    };
    // Keep reading stderr so the child never blocks on it.
    let rest = std::thread::spawn(move || lines.map_while(Result::ok).collect::<Vec<_>>().join("\n"));
    (child, addr, rest)
}

fn get(addr: SocketAddr, path: &str) -> TcpStream {
    let mut stream = TcpStream::connect(addr).expect("connects");
    stream.set_read_timeout(Some(Duration::from_secs(20))).expect("timeout");
    write!(stream, "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n").expect("request");
    stream
}

/// Read the event stream until `count` tick events came; their tick numbers.
fn read_ticks(stream: &mut BufReader<TcpStream>, count: usize) -> Vec<u64> {
    let mut ticks = Vec::new();
    let mut line = String::new();
    while ticks.len() < count {
        line.clear();
        assert!(stream.read_line(&mut line).expect("reads") > 0, "the stream ended after {ticks:?}");
        if let Some(data) = line.strip_prefix("data: ") {
            let event: Value = serde_json::from_str(data.trim()).expect("a trace line");
            if event["event"] == "tick" {
                ticks.push(event["tick"].as_u64().expect("tick"));
            }
        }
    }
    ticks
}

#[test]
fn a_served_run_streams_its_ticks_and_a_client_that_leaves_does_not_stop_it() {
    let dir = temp_dir("serve");
    let trace = dir.join("served.jsonl");
    let (mut child, addr, rest) = serve(&[
        "run",
        "examples/fetch.pol",
        "--target",
        "bt",
        "--max-ticks",
        "40",
        "--trace",
        &trace.display().to_string(),
    ]);
    let mut page = String::new();
    get(addr, "/").read_to_string(&mut page).expect("the page");
    assert!(page.starts_with("HTTP/1.1 200"), "{page}");
    assert!(
        page.contains("data-mode=\"live\"") && page.contains("class=\"node"),
        "the live page draws the graph"
    );
    assert!(!page.to_ascii_lowercase().contains("http://"), "no URL in the page");

    let mut events = BufReader::new(get(addr, "/events"));
    let started = Instant::now();
    let ticks = read_ticks(&mut events, 6);
    assert!(ticks.windows(2).all(|w| w[0] < w[1]), "tick numbers increase: {ticks:?}");
    // The client leaves mid-run; the run goes on to its end, at real time.
    drop(events);
    let status = wait_for(&mut child, Duration::from_secs(60), "the served run");
    let out = {
        let mut out = String::new();
        child.stdout.take().expect("stdout").read_to_string(&mut out).expect("stdout");
        out
    };
    let stderr_rest = rest.join().expect("stderr");
    assert_eq!(status.code(), Some(3), "{out}{stderr_rest}");
    assert!(out.starts_with("outcome: tick-limit") && out.contains("in 40 ticks"), "{out}");
    assert!(started.elapsed() >= Duration::from_secs(2), "40 ticks at real time take about 4 s");
    let trace = text(&trace);
    assert!(trace.lines().last().is_some_and(|l| l.contains("\"event\":\"end\"")), "the run ended normally");
}

#[test]
fn ctrl_c_stops_a_served_run_cleanly() {
    let dir = temp_dir("interrupt");
    let (trace, page) = (dir.join("stopped.jsonl"), dir.join("stopped.html"));
    let (mut child, addr, rest) = serve(&[
        "run",
        "examples/fetch.pol",
        "--target",
        "fsm",
        "--max-ticks",
        "3000",
        "--trace",
        &trace.display().to_string(),
        "--view",
        &page.display().to_string(),
    ]);
    let mut events = BufReader::new(get(addr, "/events"));
    let ticks = read_ticks(&mut events, 3);
    let kill = Command::new("kill").args(["-INT", &child.id().to_string()]).status().expect("kill runs");
    assert!(kill.success());
    let status = wait_for(&mut child, Duration::from_secs(30), "the interrupted run");
    let mut out = String::new();
    child.stdout.take().expect("stdout").read_to_string(&mut out).expect("stdout");
    let stderr_rest = rest.join().expect("stderr");
    assert_eq!(status.code(), Some(130), "{out}{stderr_rest}");
    assert!(out.starts_with("stopped: Ctrl-C after "), "{out}");
    // The stream told the client, then closed.
    let mut tail = String::new();
    events.read_to_string(&mut tail).expect("the rest of the stream");
    assert!(tail.contains("event: done\ndata: {\"how\":\"stopped\"}"), "{tail}");
    // What ran is kept: the trace (without an `end`) and its page.
    let trace = text(&trace);
    let last_tick = trace.lines().filter(|l| l.contains("\"event\":\"tick\"")).count() as u64;
    assert!(last_tick > *ticks.last().expect("ticks") && last_tick < 3000, "{last_tick} ticks");
    assert!(!trace.contains("\"event\":\"end\""));
    assert!(text(&page).contains("data-mode=\"replay\""));
}
