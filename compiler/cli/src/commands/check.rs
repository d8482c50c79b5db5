//! `policyc check FILE...`: run every check and print the diagnostics.

use super::{analyze_file, options, print_diagnostic_list};
use crate::io::CliError;
use crate::render::MessageFormat;
use crate::Allow;
use std::path::PathBuf;
use std::process::ExitCode;

pub fn run(files: &[PathBuf], allow: &[Allow], format: MessageFormat) -> Result<ExitCode, CliError> {
    let mut any_errors = false;
    // JSON output is one array over all files, so collect first.
    let mut json_records = Vec::new();
    for path in files {
        let analysis = analyze_file(path, options(allow))?;
        any_errors |= analysis.has_errors();
        if format == MessageFormat::Json {
            json_records.extend(crate::render::json_records(&analysis.sources, &analysis.diagnostics));
        } else {
            print_diagnostic_list(&analysis.sources, &analysis.diagnostics, format);
        }
    }
    if format == MessageFormat::Json {
        let text = serde_json::to_string_pretty(&json_records)
            .map_err(|err| CliError(format!("cannot render diagnostics: {err}")))?;
        crate::io::write_output(None, &format!("{text}\n"))?;
    }
    Ok(if any_errors { ExitCode::from(1) } else { ExitCode::SUCCESS })
}
