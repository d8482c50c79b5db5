//! policyc's `--emit py-trees` modules in the real py_trees 2.x.
//!
//! The tests of this crate need Python and py_trees. [`environment`] makes them: a virtual
//! environment under the target directory (`target/tmp/pytrees-venv`, made with
//! `python3 -m venv`, or the interpreter in `POLICYC_PYTHON`) into which pip installs
//! [`REQUIREMENT`] from the registry; later runs reuse it (a marker file records a finished
//! install, so an interrupted one is made again). When Python, venv or the registry is missing,
//! [`skip_without_py_trees`] prints a loud `SKIPPED` line and the test returns — or panics when
//! the environment variable `CI` is set, so CI cannot pass without running them.
//!
//! The one Python script, `driver.py` beside this crate's manifest, imports generated modules
//! and answers a job of requests (its docstring is the protocol):
//! - [`PyTrees::outlines`]: build each module's tree with stub factories and describe it node by
//!   node (py_trees class, attributes, name), then tick it once;
//! - [`PyTrees::contract_errors`]: what `create_tree` raises for factories that break its
//!   contract;
//! - [`PyTrees::runs`]: build it with the factories of a symbolic world of the policy's model
//!   ([`world_spec`]: policyc's `SymbolicWorld` rule, on names) and tick it, recording every
//!   skill start, success, failure and cancel with its tick.
//!
//! The tests compare those runs with policyc's own runtime on its symbolic world.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use policyc_ir::model::{AtomPattern, GoalKind, Model, PatternArg};
use serde_json::{json, Value};

/// What pip installs into the environment.
pub const REQUIREMENT: &str = "py_trees>=2.2,<3";

/// The driver script the tests run.
pub const DRIVER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/driver.py");

/// A Python with py_trees, ready to run the driver.
#[derive(Debug)]
pub struct PyTrees {
    /// The environment's interpreter.
    pub python: PathBuf,
    /// py_trees' version, as it reports it.
    pub version: String,
    /// The working directory for jobs and generated modules.
    pub work: PathBuf,
    /// How long making the environment took (`None`: it was reused).
    pub setup: Option<Duration>,
}

fn venv_python(venv: &Path) -> PathBuf {
    if cfg!(windows) {
        venv.join("Scripts").join("python.exe")
    } else {
        venv.join("bin").join("python")
    }
}

/// Run `command`, `Ok(stdout)` when it exits 0, else `Err` with what it said.
fn output(command: &mut Command, what: &str) -> Result<String, String> {
    let out = command.output().map_err(|err| format!("{what}: cannot run {command:?}: {err}"))?;
    if out.status.success() {
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    } else {
        let stderr = String::from_utf8_lossy(&out.stderr);
        let stdout = String::from_utf8_lossy(&out.stdout);
        let tail: Vec<&str> = stderr.lines().chain(stdout.lines()).rev().take(12).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        Err(format!("{what}: {command:?} failed ({}):\n{}", out.status, tail.join("\n")))
    }
}

fn py_trees_version(python: &Path) -> Result<String, String> {
    output(
        Command::new(python).args(["-c", "import py_trees.version as v; print(v.__version__)"]),
        "importing py_trees",
    )
    .map(|text| text.trim().to_string())
}

fn make_environment(tmp: &Path) -> Result<PyTrees, String> {
    let work = tmp.join("pytrees");
    std::fs::create_dir_all(&work).map_err(|err| format!("{}: {err}", work.display()))?;
    let venv = tmp.join("pytrees-venv");
    let marker = venv.join("policyc-ready");
    let python = venv_python(&venv);
    if std::fs::read_to_string(&marker).is_ok_and(|text| text.lines().next() == Some(REQUIREMENT)) {
        if let Ok(version) = py_trees_version(&python) {
            return Ok(PyTrees { python, version, work, setup: None });
        }
    }
    let begun = Instant::now();
    let system = std::env::var_os("POLICYC_PYTHON").unwrap_or_else(|| "python3".into());
    output(Command::new(&system).arg("--version"), "python3 is missing")
        .map_err(|err| format!("{err}\n(install Python 3, or point POLICYC_PYTHON at an interpreter)"))?;
    if venv.exists() {
        std::fs::remove_dir_all(&venv).map_err(|err| format!("{}: {err}", venv.display()))?;
    }
    output(Command::new(&system).arg("-m").arg("venv").arg(&venv), "python3 -m venv failed")
        .map_err(|err| format!("{err}\n(on Debian or Ubuntu: apt-get install python3-venv)"))?;
    output(
        Command::new(&python).args([
            "-m",
            "pip",
            "install",
            "--disable-pip-version-check",
            "--no-input",
            "--quiet",
            REQUIREMENT,
        ]),
        "pip could not install py_trees from the registry",
    )?;
    let version = py_trees_version(&python)?;
    std::fs::write(&marker, format!("{REQUIREMENT}\n{version}\n"))
        .map_err(|err| format!("{}: {err}", marker.display()))?;
    Ok(PyTrees { python, version, work, setup: Some(begun.elapsed()) })
}

/// The environment, made (or found) once per test process in `tmp` (pass
/// `env!("CARGO_TARGET_TMPDIR")`); `Err` says what is missing.
pub fn environment(tmp: &Path) -> Result<&'static PyTrees, String> {
    static ENVIRONMENT: OnceLock<Result<PyTrees, String>> = OnceLock::new();
    let made = ENVIRONMENT.get_or_init(|| {
        let made = make_environment(tmp);
        if let Ok(env) = &made {
            let how = match env.setup {
                Some(took) => format!("venv created and py_trees installed in {:.1} s", took.as_secs_f64()),
                None => "reused".to_string(),
            };
            loud(&format!("py_trees {} in {} ({how})", env.version, env.python.display()));
        }
        made
    });
    made.as_ref().map_err(Clone::clone)
}

/// Straight to the process's stderr: the test harness captures `eprintln!` of a passing test.
fn loud(line: &str) {
    use std::io::Write as _;
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

/// Call first in every test that needs py_trees: the environment, or `None` (skip the test)
/// after printing a loud `SKIPPED` line when it cannot be made; panics instead when the
/// environment variable `CI` is set, so CI can never pass without running these tests.
pub fn skip_without_py_trees(test: &str, tmp: &Path) -> Option<&'static PyTrees> {
    match environment(tmp) {
        Ok(env) => Some(env),
        Err(why) => {
            let message = format!("SKIPPED: {test} did not run: no py_trees environment: {why}");
            if std::env::var_os("CI").is_some() {
                panic!("{message}\nCI is set: failing instead");
            }
            loud(&message);
            None
        }
    }
}

/// `MoveTo(cube)`, or `Recharge` without arguments: policyc's label of a ground action or atom.
pub fn label(name: &str, args: &[String]) -> String {
    if args.is_empty() {
        name.to_string()
    } else {
        format!("{name}({})", args.join(", "))
    }
}

fn pattern_json(model: &Model, pattern: &AtomPattern) -> Value {
    let args: Vec<Value> = pattern
        .args
        .iter()
        .map(|arg| match *arg {
            PatternArg::Param(i) => json!(["param", i]),
            PatternArg::Entity(entity) => json!(["entity", model.entity(entity).name]),
            PatternArg::Wildcard => json!(["any"]),
        })
        .collect();
    json!([model.condition(pattern.condition).name, args])
}

/// The driver's description of the symbolic world of `model`: every condition (arity,
/// exclusive), every skill (arity, `pre`, `post`, `del` patterns), and the facts that hold at the
/// start — every `always` goal of every task, as in policyc's `SymbolicWorld::new`.
pub fn world_spec(model: &Model) -> Value {
    let conditions: serde_json::Map<String, Value> = model
        .conditions
        .iter()
        .map(|c| (c.name.clone(), json!({"arity": c.params.len(), "exclusive": c.exclusive})))
        .collect();
    let skills: serde_json::Map<String, Value> = model
        .skills
        .iter()
        .map(|s| {
            let patterns = |list: &[AtomPattern]| list.iter().map(|p| pattern_json(model, p)).collect::<Vec<_>>();
            (
                s.name.clone(),
                json!({"arity": s.params.len(), "pre": patterns(&s.pre), "post": patterns(&s.post), "del": patterns(&s.del)}),
            )
        })
        .collect();
    let mut initial = Vec::new();
    for task in &model.tasks {
        for goal in task.goals.iter().filter(|goal| goal.kind == GoalKind::Always) {
            let args: Vec<&str> = goal.atom.args.iter().map(|&e| model.entity(e).name.as_str()).collect();
            initial.push(json!([model.condition(goal.atom.condition).name, args]));
        }
    }
    json!({"conditions": conditions, "skills": skills, "initial": initial})
}

/// When a run stops (besides its tick limit).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// After the first tick whose root returns SUCCESS (as policyc's BT run ends).
    Success,
    /// After the first tick whose root returns SUCCESS or FAILURE.
    Completed,
    /// After exactly `max_ticks` ticks.
    Never,
}

/// One run of a generated module against the symbolic world.
#[derive(Clone, Debug)]
pub struct RunRequest {
    pub module: PathBuf,
    /// [`world_spec`] of the policy's model.
    pub world: Value,
    /// Ticks per call by skill name; others take `default_duration`.
    pub durations: BTreeMap<String, u32>,
    pub default_duration: u32,
    /// (skill, exact arguments or any, how many of its next calls fail).
    pub failures: Vec<(String, Option<Vec<String>>, u32)>,
    pub max_ticks: u64,
    pub stop: Stop,
}

/// One action event: `(tick, kind, label)`, kinds as policyc's trace spells them (`start`,
/// `success`, `failure`, `cancel`).
pub type Timed = (u64, String, String);

/// A start that came while another call was still running.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Overlap {
    pub tick: u64,
    pub started: String,
    pub still_running: Vec<String>,
}

/// What the driver recorded of a run.
#[derive(Clone, Debug)]
pub struct PyRun {
    pub events: Vec<Timed>,
    /// `events[..during_ticks]` happened in ticks; the rest when the tree was stopped at the end.
    pub during_ticks: usize,
    /// The root's status per tick: `RUNNING`, `SUCCESS`, `FAILURE`.
    pub statuses: Vec<String>,
    pub overlaps: Vec<Overlap>,
    /// The facts that hold at the end, as labels, sorted.
    pub facts: Vec<String>,
}

/// A module's tree as py_trees built it (the driver's outline format).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outline {
    pub text: String,
    pub nodes: usize,
}

impl PyTrees {
    /// Write `text` as module `name` (made a safe file name) in the work directory.
    pub fn write_module(&self, name: &str, text: &str) -> PathBuf {
        let safe: String =
            name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' }).collect();
        let dir = self.work.join("modules");
        std::fs::create_dir_all(&dir).unwrap_or_else(|err| panic!("{}: {err}", dir.display()));
        let path = dir.join(format!("{safe}.py"));
        std::fs::write(&path, text).unwrap_or_else(|err| panic!("{}: {err}", path.display()));
        path
    }

    /// Run the driver on `job`: its answers, in order, or why the driver itself failed.
    fn drive(&self, job: Vec<Value>) -> Result<Vec<Value>, String> {
        static JOBS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let count = job.len();
        let n = JOBS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = self.work.join(format!("job-{}-{n}.json", std::process::id()));
        std::fs::write(&path, Value::Array(job).to_string())
            .map_err(|err| format!("{}: {err}", path.display()))?;
        let stdout = output(Command::new(&self.python).arg(DRIVER).arg(&path), "the py_trees driver")?;
        let _ = std::fs::remove_file(&path);
        let value: Value =
            serde_json::from_str(&stdout).map_err(|err| format!("driver output: {err}\n{stdout}"))?;
        let answers = value["answers"].as_array().cloned().unwrap_or_default();
        if answers.len() != count {
            return Err(format!("the driver answered {} of {count} requests", answers.len()));
        }
        Ok(answers)
    }

    /// Each module's tree as py_trees builds it with stub factories (then ticked once), or the
    /// Python error.
    pub fn outlines(&self, modules: &[PathBuf]) -> Vec<Result<Outline, String>> {
        let job = modules.iter().map(|m| json!({"outline": m.display().to_string()})).collect();
        match self.drive(job) {
            Err(err) => modules.iter().map(|_| Err(err.clone())).collect(),
            Ok(answers) => answers
                .into_iter()
                .map(|answer| match answer["error"].as_str() {
                    Some(error) => Err(error.to_string()),
                    None => Ok(Outline {
                        text: answer["outline"].as_str().unwrap_or_default().to_string(),
                        nodes: answer["nodes"].as_u64().unwrap_or(0) as usize,
                    }),
                })
                .collect(),
        }
    }

    /// What `create_tree` of each module raises for factories that break its contract: by case
    /// (`valid`, `missing`, `not_a_behaviour`, `not_callable`, `shared`), the exception as
    /// `ValueError: …`, or `None` when it raised nothing.
    pub fn contract_errors(
        &self,
        modules: &[PathBuf],
    ) -> Vec<Result<BTreeMap<String, Option<String>>, String>> {
        let job = modules.iter().map(|m| json!({"errors": m.display().to_string()})).collect();
        match self.drive(job) {
            Err(err) => modules.iter().map(|_| Err(err.clone())).collect(),
            Ok(answers) => answers
                .into_iter()
                .map(|answer| match answer["error"].as_str() {
                    Some(error) => Err(error.to_string()),
                    None => Ok(answer["errors"]
                        .as_object()
                        .map(|cases| {
                            cases
                                .iter()
                                .map(|(case, raised)| (case.clone(), raised.as_str().map(str::to_string)))
                                .collect()
                        })
                        .unwrap_or_default()),
                })
                .collect(),
        }
    }

    /// Each run's record, or the Python error.
    pub fn runs(&self, requests: &[RunRequest]) -> Vec<Result<PyRun, String>> {
        let job = requests
            .iter()
            .map(|r| {
                json!({
                    "run": r.module.display().to_string(),
                    "world": r.world,
                    "durations": r.durations,
                    "default_duration": r.default_duration,
                    "failures": r.failures,
                    "max_ticks": r.max_ticks,
                    "stop": match r.stop { Stop::Success => "success", Stop::Completed => "completed", Stop::Never => "never" },
                })
            })
            .collect();
        match self.drive(job) {
            Err(err) => requests.iter().map(|_| Err(err.clone())).collect(),
            Ok(answers) => answers.into_iter().map(parse_run).collect(),
        }
    }
}

fn strings(value: &Value) -> Vec<String> {
    value
        .as_array()
        .map(|items| items.iter().filter_map(|v| v.as_str().map(str::to_string)).collect())
        .unwrap_or_default()
}

fn parse_run(answer: Value) -> Result<PyRun, String> {
    if let Some(error) = answer["error"].as_str() {
        return Err(error.to_string());
    }
    let events = answer["events"]
        .as_array()
        .map(|events| {
            events
                .iter()
                .map(|e| {
                    (
                        e[0].as_u64().unwrap_or(u64::MAX),
                        e[1].as_str().unwrap_or("?").to_string(),
                        e[2].as_str().unwrap_or("?").to_string(),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let overlaps = answer["overlaps"]
        .as_array()
        .map(|overlaps| {
            overlaps
                .iter()
                .map(|o| Overlap {
                    tick: o[0].as_u64().unwrap_or(u64::MAX),
                    started: o[1].as_str().unwrap_or("?").to_string(),
                    still_running: strings(&o[2]),
                })
                .collect()
        })
        .unwrap_or_default();
    Ok(PyRun {
        events,
        during_ticks: answer["during_ticks"].as_u64().unwrap_or(0) as usize,
        statuses: strings(&answer["statuses"]),
        overlaps,
        facts: strings(&answer["facts"]),
    })
}
