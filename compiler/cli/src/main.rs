//! The `policyc` command-line interface: the only I/O shell of the compiler besides the
//! language server. Every command reads files, calls the compiler crates (which do no I/O),
//! renders diagnostics and exits 0 (ok), 1 (errors in the input) or 2 (usage or I/O error).

mod commands;
mod evaluation;
mod io;
mod lsp;
mod render;

use clap::{Parser, Subcommand};
use render::MessageFormat;
use std::path::PathBuf;
use std::process::ExitCode;

/// mimalloc instead of glibc malloc: see the workspace Cargo.toml (allocation-heavy trees).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[derive(Parser)]
#[command(name = "policyc", version, about = "A language and compiler for robot task policies")]
struct Cli {
    /// How diagnostics are printed.
    #[arg(long, global = true, value_enum, default_value = "human")]
    message_format: MessageFormat,
    #[command(subcommand)]
    command: Command,
}

/// Checks that can be downgraded from errors to warnings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Allow {
    /// Compile a chattering pre-condition order as written (to show the chattering at run time).
    Chattering,
}

#[derive(Subcommand)]
enum Command {
    /// Check files and print diagnostics (exit 1 on errors).
    Check {
        /// Policy files (.pol).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Turn these errors into warnings.
        #[arg(long, value_enum)]
        allow: Vec<Allow>,
        /// Also require that each file declares this task.
        #[arg(long)]
        task: Option<String>,
    },
    /// Format files in place with the canonical layout (comments are kept).
    Fmt {
        /// Policy files (.pol).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Change nothing; exit 1 naming the files that would change.
        #[arg(long)]
        check: bool,
    },
    /// Compile a policy to a target and print it (or write it to `-o OUT`).
    Compile(commands::compile::CompileArgs),
    /// Run the policy on the simulated lab (default) or the symbolic world.
    Run(commands::run::RunArgs),
    /// Run many simulated episodes in parallel and summarise them per target and scenario.
    Batch(commands::batch::BatchArgs),
    /// Merge batch or shard record files and print the target × scenario table, or draw it.
    Report(commands::report::ReportArgs),
    /// List the named scenarios of the simulated lab, one line each.
    Scenarios,
    /// The paper's metrics (nodes, edges, cyclomatic complexity, graphical/active elements, effort).
    Metrics(commands::metrics::MetricsArgs),
    /// Exact graph edit distance between two policies' compiled structures, with edit scripts.
    Diff(commands::diff::DiffArgs),
    /// Check that the BT, the FSM and the HFSM choose the same action in every valuation.
    Verify(commands::verify::VerifyArgs),
    /// Write the page of a recorded run (`run --trace`): the policy's graph coloured tick by
    /// tick, the lab, the conditions and the events, in one self-contained HTML file.
    View(commands::view::ViewArgs),
    /// Run the language server on stdio (for editors).
    Lsp,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let format = cli.message_format;
    let result = match cli.command {
        Command::Check { files, allow, task } => {
            commands::check::run(&files, &allow, task.as_deref(), format)
        }
        Command::Fmt { files, check } => commands::fmt::run(&files, check, format),
        Command::Compile(args) => commands::compile::run(&args, format),
        Command::Run(args) => commands::run::run(&args, format),
        Command::Batch(args) => commands::batch::run(&args, format),
        Command::Report(args) => commands::report::run(&args),
        Command::Scenarios => commands::scenarios::run(),
        Command::Metrics(args) => commands::metrics::run(&args, format),
        Command::Diff(args) => commands::diff::run(&args, format),
        Command::Verify(args) => commands::verify::run(&args, format),
        Command::View(args) => commands::view::run(&args),
        Command::Lsp => lsp::run(),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::from(2)
        }
    }
}
