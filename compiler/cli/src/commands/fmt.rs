//! `policyc fmt FILE... [--check]`: rewrite files in the canonical layout.

use super::print_diagnostic_list;
use crate::io::{read_source, write_atomically, CliError};
use crate::render::MessageFormat;
use policyc_syntax::SourceMap;
use std::path::PathBuf;
use std::process::ExitCode;

pub fn run(files: &[PathBuf], check_only: bool, format: MessageFormat) -> Result<ExitCode, CliError> {
    let mut would_change = Vec::new();
    let mut any_errors = false;
    for path in files {
        let text = read_source(path)?;
        let mut sources = SourceMap::new();
        let file = sources.add(path.display().to_string(), text.as_str());
        match policyc_syntax::format::format_source(file, &text) {
            Ok(formatted) if formatted == text => {}
            Ok(formatted) => {
                if check_only {
                    would_change.push(path.display().to_string());
                } else {
                    write_atomically(path, formatted.as_bytes())?;
                }
            }
            Err(diagnostics) => {
                // A file that does not parse is left untouched.
                any_errors = true;
                print_diagnostic_list(&sources, &diagnostics, format);
            }
        }
    }
    for name in &would_change {
        println!("would reformat {name}");
    }
    Ok(if any_errors || !would_change.is_empty() { ExitCode::from(1) } else { ExitCode::SUCCESS })
}
