//! `policyc view`: watch a run. One self-contained HTML page — inline CSS, script and SVG, no
//! network — that replays a trace over the compiled policy's graph and the lab's top view, and
//! the live server of `policyc run --serve`, which streams the same events as they happen.
//!
//! ```
//! # let text = "use moma\nentity cube: Object\nentity delivery: Location\n\
//! #             task Fetch { goal ObjectAt(cube, delivery) }\n";
//! # let analysis = policyc_sema::analyze("fetch.pol", text, &policyc_sema::Stdlib, Default::default());
//! # let bt = analysis.bts[0].as_ref().expect("a BT");
//! use policyc_runtime::{trace::PolicyGraph, JsonlTrace, Policy, RunConfig, ViewTrace};
//! use policyc_sim::{episode::run_episode, Lab, Scenario};
//!
//! let policy = Policy::Bt(bt);
//! let lab = Lab::default_lab().expect("the embedded lab");
//! // The trace carries the graph, the lab's map and every node's status per tick.
//! let mut trace = ViewTrace::new(JsonlTrace::new(Vec::new()))
//!     .with_header(PolicyGraph::of(&policy, &analysis.model).into_event())
//!     .with_header(policyc_view::watch::map_event(&lab).expect("the lab draws"));
//! let config = RunConfig { max_ticks: 300, ..RunConfig::default() };
//! run_episode(&policy, &analysis.model, lab, &Scenario::nominal(), 0, &config, &mut trace).expect("runs");
//! let jsonl = String::from_utf8(trace.into_inner().finish().expect("in memory")).expect("UTF-8");
//!
//! let trace = policyc_view::Trace::parse(&jsonl).expect("a trace of this policyc");
//! let html = policyc_view::page::render(&trace, policyc_view::page::Mode::Replay);
//! assert!(html.contains("data-status=") && !html.contains("http"));
//! ```
//!
//! - [`trace`]: reading a trace file, checking its `trace_version` and header;
//! - [`layout`]: the graph's layout and SVG (BT tidy tree, FSM columns, HFSM nested containers);
//! - [`page`]: the HTML page and the data its script replays (`assets/view.js`: statuses, the
//!   conditions, the robot and the events at the slider's tick; it computes no tick itself —
//!   every status comes from the runtime's executors through the trace);
//! - [`watch`]: recording a run for the page (the map, poses, cubes, disturbances, the stop);
//! - [`live`]: the server of `--serve` (the page, a server-sent-event stream of trace lines).

pub mod layout;
pub mod live;
pub mod page;
pub mod trace;
pub mod watch;

pub use trace::{Trace, TraceError};
