//! `policyc view TRACE.jsonl [-o PAGE.html]`: the page of a recorded run; and what
//! `policyc run` records for it — `--trace OUT.jsonl`, `--view PAGE.html` (the same page, written
//! when the run ends) and `--serve ADDR` (the live page and its event stream while it runs).
//!
//! Exit codes of `view`: 0 written; 1 the file is not a trace this policyc can show (a message
//! with the line); 2 I/O errors.

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use policyc_ir::model::Model;
use policyc_runtime::trace::PolicyGraph;
use policyc_runtime::{JsonlTrace, NoTrace, Policy, TickRate, TraceEvent, TraceSink, ViewTrace};
use policyc_view::live::{Finish, Hub, LiveServer};
use policyc_view::page::{self, Mode};
use policyc_view::watch::{map_event, LineWriter};
use policyc_view::Trace;

use crate::io::{write_atomically, CliError};

#[derive(clap::Args, Clone)]
pub struct ViewArgs {
    /// A trace written by `policyc run --trace` (JSON Lines, trace format 2).
    pub trace: PathBuf,
    /// Where to write the page (default: the trace's name with `.html`; `-` for stdout).
    #[arg(short = 'o', long = "out")]
    pub out: Option<PathBuf>,
}

pub fn run(args: &ViewArgs) -> Result<ExitCode, CliError> {
    let out = match &args.out {
        Some(out) => out.clone(),
        None if args.trace.extension().is_some_and(|e| e == "html") => {
            return Err(CliError(format!(
                "`{}` ends in .html, so the page would replace it: give the page's name with -o",
                args.trace.display()
            )))
        }
        None => args.trace.with_extension("html"),
    };
    let text = read_trace(&args.trace)?;
    let trace = match Trace::parse(&text) {
        Ok(trace) => trace,
        Err(error) => {
            eprintln!("error: `{}` is not a trace policyc can show: {error}", args.trace.display());
            return Ok(ExitCode::from(1));
        }
    };
    let html = page::render(&trace, Mode::Replay);
    write_atomically(&out, html.as_bytes())?;
    if out.as_os_str() != "-" {
        eprintln!("{}", written(&out, &trace, html.len()));
    }
    Ok(ExitCode::SUCCESS)
}

fn written(out: &Path, trace: &Trace, bytes: usize) -> String {
    let ticks = trace.last_tick.map_or(0, |t| t + 1);
    format!("wrote {} ({ticks} ticks, {} KB)", out.display(), bytes.div_ceil(1024))
}

fn read_trace(path: &Path) -> Result<String, CliError> {
    crate::io::read_text(path, "trace")
}

/// `--serve ADDR`: `PORT` alone is on the loopback interface.
pub fn parse_serve_address(text: &str) -> Result<SocketAddr, String> {
    if let Ok(port) = text.trim().parse::<u16>() {
        return Ok(SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), port));
    }
    text.trim().parse::<SocketAddr>().map_err(|_| {
        format!("`{text}` is not an address to serve on: give HOST:PORT (`127.0.0.1:8000`, port 0 picks a free one) or a PORT")
    })
}

/// Set by Ctrl-C while a run is served: the run stops before its next tick.
static STOP: AtomicBool = AtomicBool::new(false);

/// What `policyc run` records for `--trace`, `--view` and `--serve`: one trace, written through
/// [`ViewTrace`] so it carries the graph, the map and the node statuses; kept in memory for the
/// files and streamed live when serving.
pub struct Watch {
    sink: Option<ViewTrace<JsonlTrace<LineWriter>>>,
    none: NoTrace,
    server: Option<(LiveServer, Arc<Hub>)>,
    trace_file: Option<PathBuf>,
    view_file: Option<PathBuf>,
}

impl Watch {
    /// Start recording (and serving, with `--serve`) for `policy`; `lab` is the simulated lab
    /// the run is in, if any (for the map).
    pub fn start(
        trace_file: Option<&Path>,
        view_file: Option<&Path>,
        serve: Option<SocketAddr>,
        policy: &Policy<'_>,
        model: &Model,
        lab: Option<&policyc_sim::Lab>,
    ) -> Result<Watch, CliError> {
        let mut watch = Watch {
            sink: None,
            none: NoTrace,
            server: None,
            trace_file: trace_file.map(Path::to_path_buf),
            view_file: view_file.map(Path::to_path_buf),
        };
        if trace_file.is_none() && view_file.is_none() && serve.is_none() {
            return Ok(watch);
        }
        let graph = PolicyGraph::of(policy, model).into_event();
        let map = match lab {
            Some(lab) => Some(map_event(lab).map_err(|e| CliError(format!("cannot draw the lab: {e}")))?),
            None => None,
        };
        let hub = serve.map(|_| Hub::new());
        let mut sink =
            ViewTrace::new(JsonlTrace::new(LineWriter::new(hub.clone()))).with_header(graph.clone());
        if let Some(map) = &map {
            sink = sink.with_header(map.clone());
        }
        watch.sink = Some(sink);
        if let (Some(addr), Some(hub)) = (serve, hub) {
            let page = live_page(policy, &graph, map.as_ref())?;
            let server = LiveServer::start(&addr.to_string(), page, Arc::clone(&hub))
                .map_err(|e| CliError(format!("--serve: {e}")))?;
            STOP.store(false, Ordering::Relaxed);
            ctrlc::set_handler(|| {
                if STOP.swap(true, Ordering::Relaxed) {
                    // A second Ctrl-C: the run did not stop at its next tick; leave now.
                    std::process::exit(130);
                }
            })
            .map_err(|e| CliError(format!("--serve: cannot handle Ctrl-C: {e}")))?;
            if !server.addr().ip().is_loopback() {
                eprintln!(
                    "warning: serving on {}, which is not the loopback interface: anyone who can reach it sees the run",
                    server.addr()
                );
            }
            // The one line a user (and the live test) reads: the page's address.
            eprintln!("serving the run at http://{}/ (Ctrl-C stops it)", server.addr());
            watch.server = Some((server, hub));
        }
        Ok(watch)
    }

    /// Whether the run is served (and may be stopped by Ctrl-C).
    pub fn serving(&self) -> bool {
        self.server.is_some()
    }

    /// The sink the run records into ([`NoTrace`] when nothing is recorded: no cost).
    pub fn sink(&mut self) -> &mut dyn TraceSink {
        match &mut self.sink {
            Some(sink) => sink,
            None => &mut self.none,
        }
    }

    /// The Ctrl-C flag of a served run.
    pub fn stop_flag(&self) -> Option<&'static AtomicBool> {
        self.serving().then_some(&STOP)
    }

    /// The run is over (or was stopped): write `--trace` and `--view`, let the live clients
    /// receive the rest, stop serving.
    pub fn finish(mut self, how: Finish) -> Result<(), CliError> {
        let bytes = match self.sink.take() {
            Some(sink) => sink
                .into_inner()
                .finish()
                .map_err(|e| CliError(format!("cannot record the trace: {e}")))?
                .into_bytes(),
            None => Vec::new(),
        };
        if let Some((server, hub)) = self.server.take() {
            hub.finish(how);
            server.shutdown(Duration::from_secs(3));
        }
        if let Some(path) = &self.trace_file {
            write_atomically(path, &bytes)?;
        }
        if let Some(path) = &self.view_file {
            let text = String::from_utf8_lossy(&bytes);
            let trace = Trace::parse(&text)
                .map_err(|e| CliError(format!("the run's own trace cannot be viewed ({e}): a bug")))?;
            let html = page::render(&trace, Mode::Replay);
            write_atomically(path, html.as_bytes())?;
            if path.as_os_str() != "-" {
                eprintln!("{}", written(path, &trace, html.len()));
            }
        }
        Ok(())
    }
}

impl Drop for Watch {
    fn drop(&mut self) {
        // A run that could not start (a binding error): close the stream for its clients.
        if let Some((server, hub)) = self.server.take() {
            hub.finish(Finish::Stopped);
            server.shutdown(Duration::from_secs(1));
        }
    }
}

/// The tick rate of a run: `--rate` when given; a served run otherwise goes at real time, one
/// tick per world tick (`seconds_per_tick`: 0.1 s in the lab, and a symbolic tick is shown at
/// the same pace); any other run as fast as it can.
pub fn run_rate(rate: Option<TickRate>, serving: bool, seconds_per_tick: f64) -> Option<TickRate> {
    rate.or_else(|| serving.then(|| TickRate::new(1.0 / seconds_per_tick).ok()).flatten())
}

/// The live page: the header (begin, graph, map) drawn, the events to come from the stream.
fn live_page(
    policy: &Policy<'_>,
    graph: &TraceEvent<'_>,
    map: Option<&TraceEvent<'_>>,
) -> Result<String, CliError> {
    let begin = TraceEvent::Begin {
        trace_version: policyc_runtime::trace::TRACE_VERSION,
        target: policy.target_name().into(),
        task: policy.task_name().into(),
    };
    let mut text = String::new();
    for event in std::iter::once(&begin).chain(std::iter::once(graph)).chain(map) {
        text.push_str(
            &serde_json::to_string(event).map_err(|e| CliError(format!("cannot serve the page: {e}")))?,
        );
        text.push('\n');
    }
    let trace = Trace::parse(&text).map_err(|e| CliError(format!("cannot serve the page: {e}")))?;
    Ok(page::render(&trace, Mode::Live))
}

/// Run `policy` on the symbolic world while serving it, stopped by Ctrl-C between two ticks
/// (`Err` with the ticks it ran).
pub fn run_symbolic_served(
    policy: &Policy<'_>,
    model: &Model,
    world: &mut policyc_runtime::SymbolicWorld,
    config: &policyc_runtime::RunConfig,
    watch: &mut Watch,
) -> Result<Result<policyc_runtime::RunSummary, u64>, policyc_runtime::BindingError> {
    let mut session = policyc_runtime::Session::new(policy, model, world, config)?;
    // Bounded: `Session::step` ends the run after `config.max_ticks` ticks at the latest; it
    // waits for each tick's slot of the config's rate.
    loop {
        if let policyc_runtime::Step::Ended(summary) = session.step(world, watch.sink()) {
            return Ok(Ok(summary));
        }
        if STOP.load(Ordering::Relaxed) {
            return Ok(Err(session.ticks()));
        }
    }
}

/// How long a symbolic tick is shown when serving.
pub const SYMBOLIC_TICK_SECONDS: f64 = 0.1;
