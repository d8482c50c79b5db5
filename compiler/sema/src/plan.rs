//! The backchaining planner of SPEC §3.1: goals → reactive BT.

use policyc_ir::{
    bt::Bt,
    model::{Model, Task},
};
use policyc_syntax::Diagnostic;

use crate::Options;

pub struct Planned {
    /// `None` when planning hit an error (no achiever, cycle, chattering without `--allow`).
    pub bt: Option<Bt>,
    pub diagnostics: Vec<Diagnostic>,
}

pub fn plan(_model: &Model, _task: &Task, _options: Options) -> Planned {
    Planned { bt: None, diagnostics: Vec::new() }
}
