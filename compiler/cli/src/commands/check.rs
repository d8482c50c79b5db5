//! `policyc check FILE... [--allow CHECK] [--task NAME]`: run every check and print the
//! diagnostics. A file that cannot be read is reported and the other files are still checked;
//! the exit code is then 2 (an I/O error outranks errors in the input, which give 1).

use super::{analyze_file, options, print_diagnostic_list};
use crate::io::CliError;
use crate::render::MessageFormat;
use crate::Allow;
use std::path::PathBuf;
use std::process::ExitCode;

pub fn run(
    files: &[PathBuf],
    allow: &[Allow],
    task: Option<&str>,
    format: MessageFormat,
) -> Result<ExitCode, CliError> {
    let mut any_errors = false;
    let mut any_unreadable = false;
    // JSON output is one array over all files, so collect first.
    let mut json_records = Vec::new();
    for path in files {
        let analysis = match analyze_file(path, options(allow)) {
            Ok(analysis) => analysis,
            Err(err) => {
                eprintln!("error: {err}");
                any_unreadable = true;
                continue;
            }
        };
        let mut diagnostics = analysis.diagnostics.clone();
        // `--task` says which task the caller means; a file without it is an error, as for
        // the commands that work on one task.
        if task.is_some() {
            if let Err(missing) = policyc_sema::select_task(&analysis, task) {
                diagnostics.push(missing);
            }
        }
        any_errors |= diagnostics.iter().any(policyc_syntax::Diagnostic::is_error);
        if format == MessageFormat::Json {
            json_records.extend(crate::render::json_records(&analysis.sources, &diagnostics));
        } else {
            print_diagnostic_list(&analysis.sources, &diagnostics, format);
        }
    }
    if format == MessageFormat::Json {
        let text = serde_json::to_string_pretty(&json_records)
            .map_err(|err| CliError(format!("cannot render diagnostics: {err}")))?;
        crate::io::write_output(None, &format!("{text}\n"))?;
    }
    Ok(if any_unreadable {
        ExitCode::from(2)
    } else if any_errors {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
