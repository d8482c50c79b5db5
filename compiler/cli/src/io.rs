//! File input and output for the commands: clear one-line errors for unreadable input, and
//! atomic output files (written to a temporary file and renamed, so an error never leaves a
//! half-written file behind).

use std::path::Path;

/// An I/O or usage problem: printed as one line, exit code 2.
#[derive(Debug)]
pub struct CliError(pub String);

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Read a policy file as UTF-8 text.
pub fn read_source(path: &Path) -> Result<String, CliError> {
    let shown = path.display();
    if path.is_dir() {
        return Err(CliError(format!("`{shown}` is a directory, not a policy file")));
    }
    let bytes = std::fs::read(path).map_err(|err| match err.kind() {
        std::io::ErrorKind::NotFound => CliError(format!("cannot read `{shown}`: no such file")),
        _ => CliError(format!("cannot read `{shown}`: {err}")),
    })?;
    String::from_utf8(bytes).map_err(|err| {
        let offset = err.utf8_error().valid_up_to();
        CliError(format!("cannot read `{shown}`: not UTF-8 text (invalid byte at offset {offset})"))
    })
}

/// Write `contents` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomically(path: &Path, contents: &[u8]) -> Result<(), CliError> {
    let shown = path.display();
    let folder = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let file_name =
        path.file_name().ok_or_else(|| CliError(format!("cannot write `{shown}`: not a file name")))?;
    let mut temporary_name = std::ffi::OsString::from(".");
    temporary_name.push(file_name);
    temporary_name.push(format!(".{}.tmp", std::process::id()));
    let temporary = folder.join(temporary_name);
    std::fs::write(&temporary, contents).map_err(|err| CliError(format!("cannot write `{shown}`: {err}")))?;
    std::fs::rename(&temporary, path).map_err(|err| {
        let _ = std::fs::remove_file(&temporary);
        CliError(format!("cannot write `{shown}`: {err}"))
    })
}

/// Write to `-o OUT` when given, else to stdout.
pub fn write_output(out: Option<&Path>, contents: &str) -> Result<(), CliError> {
    match out {
        Some(path) => write_atomically(path, contents.as_bytes()),
        None => {
            use std::io::Write;
            let mut stdout = std::io::stdout().lock();
            // A closed pipe (`policyc compile … | head`) is not an error worth reporting.
            match stdout.write_all(contents.as_bytes()).and_then(|()| stdout.flush()) {
                Err(err) if err.kind() != std::io::ErrorKind::BrokenPipe => {
                    Err(CliError(format!("cannot write to stdout: {err}")))
                }
                _ => Ok(()),
            }
        }
    }
}
