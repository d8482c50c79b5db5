//! `policyc fmt FILE... [--check]`: rewrite files in the canonical layout.
//!
//! The formatter works on LF text without a byte-order mark; the file's own conventions are
//! restored at this edge: a file whose first line ends in CRLF keeps CRLF line endings, and a
//! file that starts with a UTF-8 BOM keeps it. `fmt` analyses no task, so it takes neither
//! `--allow` nor `--task`.

use super::print_diagnostic_list;
use crate::io::{read_source, write_atomically, CliError};
use crate::render::MessageFormat;
use policyc_syntax::SourceMap;
use std::path::PathBuf;
use std::process::ExitCode;

const BOM: &str = "\u{feff}";

/// The line-ending and byte-order-mark conventions of a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Conventions {
    bom: bool,
    crlf: bool,
}

impl Conventions {
    /// The conventions of `text` and the text the formatter sees (no BOM, LF line endings).
    fn split(text: &str) -> (Conventions, String) {
        let (bom, body) = match text.strip_prefix(BOM) {
            Some(body) => (true, body),
            None => (false, text),
        };
        let crlf = body.find('\n').is_some_and(|newline| body[..newline].ends_with('\r'));
        let normalized = if crlf { body.replace("\r\n", "\n") } else { body.to_string() };
        (Conventions { bom, crlf }, normalized)
    }

    /// `formatted` (LF, no BOM) written with these conventions.
    fn restore(self, formatted: &str) -> String {
        let mut out = String::with_capacity(formatted.len() + formatted.len() / 16 + BOM.len());
        if self.bom {
            out.push_str(BOM);
        }
        if self.crlf {
            out.push_str(&formatted.replace('\n', "\r\n"));
        } else {
            out.push_str(formatted);
        }
        out
    }
}

pub fn run(files: &[PathBuf], check_only: bool, format: MessageFormat) -> Result<ExitCode, CliError> {
    let mut would_change = Vec::new();
    let mut any_errors = false;
    for path in files {
        let original = read_source(path)?;
        let (conventions, text) = Conventions::split(&original);
        let mut sources = SourceMap::new();
        let file = sources.add(path.display().to_string(), text.as_str());
        match policyc_syntax::format::format_source(file, &text) {
            Ok(formatted) => {
                let formatted = conventions.restore(&formatted);
                if formatted == original {
                    continue;
                }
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

#[cfg(test)]
mod tests {
    use super::Conventions;

    #[test]
    fn conventions_round_trip() {
        for text in ["a\nb\n", "a\r\nb\r\n", "\u{feff}a\r\nb\r\n", "\u{feff}a\n", "", "no newline"] {
            let (conventions, normalized) = Conventions::split(text);
            assert!(!normalized.contains('\r') && !normalized.starts_with('\u{feff}'));
            assert_eq!(conventions.restore(&normalized), text);
        }
    }
}
