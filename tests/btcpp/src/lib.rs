//! policyc's BehaviorTree.CPP XML in the real BehaviorTree.CPP 4.10.
//!
//! `policyc compile FILE --target bt --emit btcpp` writes BehaviorTree.CPP v4 XML. This crate
//! builds the library itself from `third_party/BehaviorTree.CPP-4.10.0.tar.gz` (see
//! `build.rs`) with a small C++ loader (`loader.cpp`), and lets Rust tests load that XML and
//! tick it:
//!
//! - The loader reads the XML's `<TreeNodesModel>` and registers every `<Action>` as a
//!   `BT::StatefulActionNode` and every `<Condition>` as a `BT::ConditionNode`, each with
//!   exactly the declared `BT::InputPort<std::string>`s; then `createTreeFromText` builds the
//!   main tree (`main_tree_to_execute`). Everything else in the tree (`ReactiveSequence`,
//!   `ReactiveFallback`, `RetryUntilSuccessful`, `Timeout`, `Delay`, …) is BT.CPP's own node.
//! - A tick is `Tree::tickExactlyOnce()`. Every node callback comes to a [`ScriptedWorld`] with
//!   the node's policyc name (its registration ID, or the `policyc_name` metadata of a node
//!   policyc renamed for BT.CPP) and its port values in declaration order: a condition's
//!   `tick` → [`ScriptedWorld::condition`], an action's `onStart` → [`ScriptedWorld::start`],
//!   `onRunning` → [`ScriptedWorld::running`], `onHalted` → [`ScriptedWorld::halted`].
//! - Every C++ exception is caught at the FFI boundary and returned as `Err(text)`: a malformed
//!   XML, an unregistered node, a port missing from the model or an attribute BT.CPP does not
//!   accept is an error, never an abort. A panic in the world (a failed assertion in a test's
//!   world) abandons the tick and is re-raised in Rust.
//!
//! ```no_run
//! use policyc_btcpp::{run, ScriptedWorld, Status};
//!
//! /// Every condition is false; every action succeeds on its second tick.
//! struct Patient { ticks: u32 }
//! impl ScriptedWorld for Patient {
//!     fn condition(&mut self, _name: &str, _args: &[String]) -> bool { false }
//!     fn start(&mut self, _name: &str, _args: &[String]) -> Status { self.ticks = 1; Status::Running }
//!     fn running(&mut self, _name: &str, _args: &[String]) -> Status {
//!         self.ticks += 1;
//!         if self.ticks >= 2 { Status::Success } else { Status::Running }
//!     }
//!     fn halted(&mut self, _name: &str, _args: &[String]) {}
//! }
//!
//! let xml = std::fs::read_to_string("fetch.xml").unwrap();
//! let log = run(&xml, &mut Patient { ticks: 0 }, 100).unwrap();
//! println!("{:?} after {} ticks", log.starts(), log.statuses.len());
//! ```
//!
//! [`check`] only loads (no callbacks) and returns BT.CPP's view of the tree; [`run_with`]
//! spaces ticks in wall time ([`RunOptions::tick_interval`]), which BT.CPP's `Timeout` and
//! `Delay` need, since they use wall-clock timers. [`model_world::ModelWorld`] is a symbolic
//! world driven by a policyc model's declared effects, for conformance tests against policyc's
//! own runtime.
//!
//! When the archive is missing the crate still builds (`cfg(btcpp_missing)`): every function
//! that needs BT.CPP returns an error, and tests start with [`skip_without_btcpp`].

#[cfg(not(btcpp_missing))]
mod ffi;
pub mod model_world;

use std::fmt;
use std::time::Duration;

/// Where the build looked for the BehaviorTree.CPP archive.
pub const ARCHIVE: &str = env!("POLICYC_BTCPP_ARCHIVE");

/// Whether this build has BehaviorTree.CPP (the archive was there when it was built).
pub const fn btcpp_available() -> bool {
    cfg!(not(btcpp_missing))
}

/// Call first in every test that needs BT.CPP: returns `true` (skip the test) after printing a
/// loud `SKIPPED` line when the archive was missing at build time, and panics instead when the
/// environment variable `CI` is set, so CI can never pass without running these tests.
pub fn skip_without_btcpp(test: &str) -> bool {
    if btcpp_available() {
        return false;
    }
    let message = format!(
        "SKIPPED: BehaviorTree.CPP tarball missing at {ARCHIVE} ({test} did not run; restore \
         third_party/ from git)"
    );
    if std::env::var_os("CI").is_some() {
        panic!("{message}, and CI is set: failing instead");
    }
    // Straight to the process's stderr: the test harness captures `println!` and `eprintln!`
    // of a passing test, and this line must be seen.
    use std::io::Write as _;
    let _ = writeln!(std::io::stderr().lock(), "{message}");
    true
}

/// What a node returns to BT.CPP (`BT::NodeStatus` without `IDLE` and `SKIPPED`, which
/// policyc's trees never produce: the loader reports them as errors).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    Running,
    Success,
    Failure,
}

/// The world the tree's Actions and Conditions act on. Each method gets the node's policyc name
/// (`MoveTo`: its registration ID, or for a node policyc renamed for BT.CPP the `policyc_name`
/// of its `<MetadataFields>` in the `<TreeNodesModel>` — `Sleep` for the node `Sleep_Action`)
/// and its input ports' values in the order the `<TreeNodesModel>` declares them (`["cube"]`).
/// A panic in any of them abandons the tick and is re-raised by the function that ticked.
pub trait ScriptedWorld {
    /// A condition node is ticked (`BT::ConditionNode::tick`): does it hold?
    fn condition(&mut self, name: &str, args: &[String]) -> bool;
    /// An idle action is ticked (`onStart`): begin, and say how it stands after this tick.
    fn start(&mut self, name: &str, args: &[String]) -> Status;
    /// A running action is ticked again (`onRunning`).
    fn running(&mut self, name: &str, args: &[String]) -> Status;
    /// A running action is halted (`onHalted`): its parent no longer ticks it, or the run ended.
    fn halted(&mut self, name: &str, args: &[String]);
    /// Called after every tick [`run`] executes: the world's time moves on by one tick.
    fn advance(&mut self) {}
}

/// What happened to an action.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EventKind {
    /// `onStart` was called.
    Start,
    /// `onStart` or `onRunning` returned SUCCESS.
    Success,
    /// `onStart` or `onRunning` returned FAILURE.
    Failure,
    /// `onHalted` was called.
    Halt,
}

/// One action event, in the order BT.CPP caused them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Event {
    /// The tick (0-based) during which it happened. A halt between two ticks ([`Tree::halt`],
    /// the end of a run) belongs to the tick before it, as policyc's runtime counts the cancel
    /// at the end of a run.
    pub tick: usize,
    pub kind: EventKind,
    /// The action's policyc name (see [`ScriptedWorld`]).
    pub name: String,
    /// Its port values, in declaration order.
    pub args: Vec<String>,
}

impl Event {
    /// `MoveTo(cube)`, `Recharge`: the action as policyc's traces name ground actions.
    pub fn label(&self) -> String {
        label(&self.name, &self.args)
    }
}

/// `Name(a, b)`, or `Name` without arguments: how policyc names ground atoms and actions.
pub fn label(name: &str, args: &[String]) -> String {
    if args.is_empty() {
        name.to_string()
    } else {
        format!("{name}({})", args.join(", "))
    }
}

/// Everything a run recorded.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RunLog {
    /// The status the root returned, per tick.
    pub statuses: Vec<Status>,
    /// Every action event, in order.
    pub events: Vec<Event>,
    /// `events[..during_ticks]` happened while ticking; the rest are the halts of the run's
    /// end (the tree halted after the last tick, its running action, if any, halted).
    pub during_ticks: usize,
}

impl RunLog {
    /// The actions started, in order (`["MoveTo(cube)", "Pick(cube)", …]`).
    pub fn starts(&self) -> Vec<String> {
        self.of_kind(EventKind::Start)
    }

    /// The actions halted, in order.
    pub fn halts(&self) -> Vec<String> {
        self.of_kind(EventKind::Halt)
    }

    /// `(tick, label)` of every start: when each action began.
    pub fn timed_starts(&self) -> Vec<(usize, String)> {
        self.events.iter().filter(|e| e.kind == EventKind::Start).map(|e| (e.tick, e.label())).collect()
    }

    fn of_kind(&self, kind: EventKind) -> Vec<String> {
        self.events.iter().filter(|e| e.kind == kind).map(Event::label).collect()
    }
}

/// When [`run_with`] stops ticking (besides [`RunOptions::max_ticks`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StopWhen {
    /// After the first tick whose root returns SUCCESS (a reactive tree keeps going after a
    /// FAILURE, as policyc's runtime does: the next tick retries).
    #[default]
    Success,
    /// After the first tick whose root returns SUCCESS or FAILURE.
    Completed,
    /// Tick exactly `max_ticks` times.
    Never,
}

/// How [`run_with`] ticks.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunOptions {
    /// At most this many ticks.
    pub max_ticks: usize,
    /// Sleep this long between two ticks (BT.CPP's `Timeout` and `Delay` count wall time).
    pub tick_interval: Option<Duration>,
    pub stop_when: StopWhen,
}

impl RunOptions {
    /// Up to `max_ticks` ticks back to back, stopping at the first SUCCESS.
    pub fn new(max_ticks: usize) -> RunOptions {
        RunOptions { max_ticks, tick_interval: None, stop_when: StopWhen::Success }
    }
}

/// BT.CPP's view of a loaded tree.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outline {
    /// Nodes BT.CPP instantiated, over every subtree.
    pub nodes: usize,
    /// One node per line in pre-order, indented by four spaces per depth: the registration ID,
    /// then ` port=value` for each input port (the model's order for our nodes, sorted by name
    /// for BT.CPP's own), e.g. `        MoveTo target=cube`.
    pub text: String,
}

/// Load `xml` in BT.CPP without ticking it (no callbacks are registered): `Ok` with the tree
/// as BT.CPP built it, or BT.CPP's (or the loader's) error.
pub fn check(xml: &str) -> Result<Outline, String> {
    #[cfg(not(btcpp_missing))]
    {
        let handle = ffi::Handle::load(xml, None)?;
        Ok(Outline { nodes: handle.node_count(), text: handle.outline()? })
    }
    #[cfg(btcpp_missing)]
    {
        let _ = xml;
        Err(missing())
    }
}

/// The node IDs BT.CPP's `BehaviorTreeFactory` registers itself (`builtinNodes()` of a fresh
/// factory), sorted.
pub fn builtin_node_ids() -> Result<Vec<String>, String> {
    #[cfg(not(btcpp_missing))]
    {
        ffi::builtin_ids()
    }
    #[cfg(btcpp_missing)]
    {
        Err(missing())
    }
}

/// BT.CPP's `ReactiveSequence::EnableException(enable)` and
/// `ReactiveFallback::EnableException(enable)`: with `true`, a reactive node whose child other
/// than the running one returns RUNNING throws (`only a single child can return RUNNING`)
/// instead of halting the others. Off by default, which is BT.CPP's default mode. The setting
/// is static in BT.CPP, so it holds for every tree of the process: set it only in a test binary
/// of its own, with one test.
pub fn set_reactive_exceptions(enable: bool) {
    #[cfg(not(btcpp_missing))]
    ffi::set_reactive_exceptions(enable);
    #[cfg(btcpp_missing)]
    let _ = enable;
}

#[cfg(btcpp_missing)]
fn missing() -> String {
    format!("BehaviorTree.CPP is not built: tarball missing at {ARCHIVE}")
}

/// A tree loaded in BT.CPP whose nodes act on a borrowed world; ticked one tick at a time.
/// [`run`] and [`run_with`] are the usual entry points. Dropping it halts the tree (a running
/// action gets [`ScriptedWorld::halted`]).
pub struct Tree<'w> {
    #[cfg(not(btcpp_missing))]
    handle: ffi::Handle<'w>,
    #[cfg(btcpp_missing)]
    _world: std::marker::PhantomData<&'w mut ()>,
    ticks: usize,
}

impl fmt::Debug for Tree<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Tree").field("ticks", &self.ticks).finish_non_exhaustive()
    }
}

impl<'w> Tree<'w> {
    /// Load `xml`, registering its `<TreeNodesModel>` with callbacks into `world`.
    pub fn load(xml: &str, world: &'w mut dyn ScriptedWorld) -> Result<Tree<'w>, String> {
        #[cfg(not(btcpp_missing))]
        {
            Ok(Tree { handle: ffi::Handle::load(xml, Some(world))?, ticks: 0 })
        }
        #[cfg(btcpp_missing)]
        {
            let _ = (xml, world);
            Err(missing())
        }
    }

    /// Ticks executed so far.
    pub fn ticks(&self) -> usize {
        self.ticks
    }

    /// One `tickExactlyOnce()`; the world's [`ScriptedWorld::advance`] is the caller's job.
    pub fn tick(&mut self) -> Result<Status, String> {
        #[cfg(not(btcpp_missing))]
        {
            self.handle.context().tick = self.ticks;
            let status = self.handle.tick();
            self.ticks += 1;
            status
        }
        #[cfg(btcpp_missing)]
        {
            Err(missing())
        }
    }

    /// `haltTree()`: every running action gets [`ScriptedWorld::halted`].
    pub fn halt(&mut self) -> Result<(), String> {
        #[cfg(not(btcpp_missing))]
        {
            self.handle.context().tick = self.ticks.saturating_sub(1);
            self.handle.halt()
        }
        #[cfg(btcpp_missing)]
        {
            Err(missing())
        }
    }

    /// The events recorded since the last call.
    pub fn take_events(&mut self) -> Vec<Event> {
        #[cfg(not(btcpp_missing))]
        {
            std::mem::take(&mut self.handle.context().events)
        }
        #[cfg(btcpp_missing)]
        {
            Vec::new()
        }
    }

    /// BT.CPP's view of the tree (see [`Outline`]).
    pub fn outline(&self) -> Result<Outline, String> {
        #[cfg(not(btcpp_missing))]
        {
            Ok(Outline { nodes: self.handle.node_count(), text: self.handle.outline()? })
        }
        #[cfg(btcpp_missing)]
        {
            Err(missing())
        }
    }

    /// The borrowed world's [`ScriptedWorld::advance`], to call between two ticks.
    pub fn advance(&mut self) {
        #[cfg(not(btcpp_missing))]
        {
            if let Some(world) = self.handle.context().world.as_mut() {
                world.advance();
            }
        }
    }
}

/// Load `xml` in BT.CPP with callbacks into `world` and tick it back to back until the root
/// returns SUCCESS or `max_ticks` ticks have run; then halt the tree (a running action gets
/// [`ScriptedWorld::halted`]). [`ScriptedWorld::advance`] is called after every tick but the
/// last. `Err` is what BT.CPP or the loader threw, loading or ticking.
pub fn run(xml: &str, world: &mut dyn ScriptedWorld, max_ticks: usize) -> Result<RunLog, String> {
    run_with(xml, world, &RunOptions::new(max_ticks))
}

/// [`run`] with options: when to stop, and a wall-clock pause between ticks.
pub fn run_with(xml: &str, world: &mut dyn ScriptedWorld, options: &RunOptions) -> Result<RunLog, String> {
    let mut tree = Tree::load(xml, world)?;
    let mut log = RunLog::default();
    while tree.ticks() < options.max_ticks {
        if tree.ticks() > 0 {
            if let Some(interval) = options.tick_interval {
                std::thread::sleep(interval);
            }
        }
        let status = tree.tick();
        log.events.extend(tree.take_events());
        let status = status?;
        log.statuses.push(status);
        let stop = match options.stop_when {
            StopWhen::Success => status == Status::Success,
            StopWhen::Completed => status != Status::Running,
            StopWhen::Never => false,
        };
        if stop || tree.ticks() >= options.max_ticks {
            break;
        }
        tree.advance();
    }
    log.during_ticks = log.events.len();
    tree.halt()?;
    log.events.extend(tree.take_events());
    Ok(log)
}

/// C++ programs of a test's own against the BT.CPP this crate built (a test that compiles the
/// `--emit btcpp-nodes` header, say): the compiler and flags the loader is compiled with (the
/// `cc` crate's, recorded by `build.rs`), BT.CPP's headers, and its static library.
pub mod cxx {
    use std::path::{Path, PathBuf};
    use std::process::Command;

    /// The folder of the built library (`libbehaviortree_cpp.a`).
    pub const OUT_DIR: &str = env!("POLICYC_BTCPP_OUT_DIR");
    /// The unpacked BehaviorTree.CPP 4.10.0 source tree.
    pub const SOURCE: &str = env!("POLICYC_BTCPP_SOURCE");
    const CXX: &str = env!("POLICYC_BTCPP_CXX");
    const CXX_ARGS: &str = env!("POLICYC_BTCPP_CXX_ARGS");

    /// The compiler command the loader is compiled with: the program, then its arguments
    /// (language standard, optimisation, BT.CPP's include paths and definitions).
    pub fn compiler() -> Result<(PathBuf, Vec<String>), String> {
        if CXX.is_empty() {
            return Err("no C++ compiler was recorded: this build did not compile BT.CPP".to_string());
        }
        let args = CXX_ARGS.split('\u{1f}').filter(|arg| !arg.is_empty()).map(str::to_string).collect();
        Ok((PathBuf::from(CXX), args))
    }

    /// Compile `sources` with that command, warnings as errors (`-Wall -Wextra -Werror`; BT.CPP's
    /// own headers are system headers, so only the test's code is judged), `include` on the
    /// include path, and link them with BT.CPP into the executable `output`. `Err` has the
    /// compiler's output.
    pub fn build_program(sources: &[&Path], include: &[&Path], output: &Path) -> Result<(), String> {
        let (program, args) = compiler()?;
        let mut command = Command::new(&program);
        command.args(&args);
        command.arg("-isystem").arg(Path::new(SOURCE).join("include"));
        for dir in include {
            command.arg("-I").arg(dir);
        }
        command.args(["-Wall", "-Wextra", "-Werror"]);
        command.args(sources);
        command.arg("-o").arg(output);
        command.arg("-L").arg(OUT_DIR).args(["-lbehaviortree_cpp", "-pthread", "-ldl"]);
        let result = command.output().map_err(|err| format!("run {}: {err}", program.display()))?;
        if result.status.success() {
            return Ok(());
        }
        Err(format!(
            "{command:?} failed ({}):\n{}{}",
            result.status,
            String::from_utf8_lossy(&result.stdout),
            String::from_utf8_lossy(&result.stderr)
        ))
    }
}
