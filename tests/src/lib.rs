//! Helpers shared by the end-to-end tests (the tests themselves are under `tests/`).

pub mod fuzzing;

use policyc_sema::{analyze, Analysis, Options, Stdlib};
use std::path::PathBuf;

/// The repository's `examples/` folder.
pub fn examples_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples")
}

/// Names of every `.pol` file in `examples/`, sorted.
pub fn example_names() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(examples_dir())
        .unwrap_or_else(|e| panic!("examples/: {e}"))
        .filter_map(Result::ok)
        .map(|entry| entry.file_name().to_string_lossy().into_owned())
        .filter(|name| name.ends_with(".pol"))
        .collect();
    names.sort();
    names
}

/// Read and analyze `examples/NAME` with the embedded stdlib.
pub fn analyze_example(name: &str, options: Options) -> Analysis {
    let path = examples_dir().join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    analyze(name, &text, &Stdlib, options)
}
