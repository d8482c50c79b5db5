//! File input and output for the commands: clear one-line errors for unreadable input, and
//! output files that never end half-written (regular files are replaced atomically) and never
//! replace what is not a regular file (devices, FIFOs, `/dev/stdout`, `-`), a link, or a
//! file's permissions.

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
    read_text(path, "policy file")
}

/// Read a file as UTF-8 text; `what` names it in the error for a directory (`a trace`).
pub fn read_text(path: &Path, what: &str) -> Result<String, CliError> {
    let shown = path.display();
    if path.is_dir() {
        return Err(CliError(format!("`{shown}` is a directory, not a {what}")));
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

/// Write `contents` to the output file `path`, as every command's output option does.
///
/// - `-` means stdout.
/// - Anything that is not a regular file — a character device (`/dev/null`), a FIFO, a
///   terminal, `/dev/stdout` and the other `/dev/fd/N` links — is written in place: replacing
///   it would turn `/dev/null` into a regular file or break the caller's redirection.
/// - A regular file is replaced atomically (a temporary file in the same folder, then a rename),
///   so an error never leaves a half-written file behind. Symbolic links are followed and the
///   final target is replaced, the link is kept; the replaced file's permissions (and owner,
///   when the process may set it) are kept.
pub fn write_atomically(path: &Path, contents: &[u8]) -> Result<(), CliError> {
    // The process's own stdout, also when it is redirected to a regular file: writing through
    // our descriptor keeps the caller's `>` or `>>` as it is.
    if ["-", "/dev/stdout", "/dev/fd/1", "/proc/self/fd/1"].iter().any(|name| path.as_os_str() == *name) {
        return write_stdout(contents);
    }
    let shown = path.display();
    let cannot = |err: std::io::Error| CliError(format!("cannot write `{shown}`: {err}"));
    let target = resolve_links(path).map_err(cannot)?;
    let names_open_file = target.starts_with("/dev") || target.starts_with("/proc");
    match std::fs::metadata(&target) {
        Ok(metadata) if !metadata.is_file() || names_open_file => {
            if metadata.is_dir() {
                return Err(CliError(format!("cannot write `{shown}`: it is a directory")));
            }
            write_in_place(&target, contents).map_err(cannot)
        }
        Ok(metadata) => replace_file(&target, contents, Some(&metadata)).map_err(cannot),
        Err(err) if err.kind() == std::io::ErrorKind::NotFound => {
            replace_file(&target, contents, None).map_err(cannot)
        }
        Err(err) => Err(cannot(err)),
    }
}

/// The path a write to `path` should replace: `path` with every symbolic link followed (also
/// a link to a file that does not exist yet). Links into `/proc` and `/dev` (`/dev/stdout` →
/// `/proc/self/fd/1` → `pipe:[…]`) are not followed further: they name open files, and are
/// written through the link itself.
fn resolve_links(path: &Path) -> std::io::Result<std::path::PathBuf> {
    /// As the kernel's limit on nested links, so a link cycle ends with an error.
    const MAX_LINKS: usize = 40;
    let mut current = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        let is_link = std::fs::symlink_metadata(&current).is_ok_and(|m| m.file_type().is_symlink());
        if !is_link || current.starts_with("/proc") || current.starts_with("/dev") {
            return Ok(current);
        }
        let destination = std::fs::read_link(&current)?;
        current = match current.parent() {
            Some(folder) if destination.is_relative() => folder.join(destination),
            _ => destination,
        };
    }
    Err(std::io::Error::other("too many levels of symbolic links"))
}

/// Write into an existing non-regular file (device, FIFO, terminal) without replacing it.
fn write_in_place(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let mut file = std::fs::OpenOptions::new().write(true).open(path)?;
    file.write_all(contents)?;
    file.flush()
}

/// Replace the regular file `path` (or create it) through a temporary file and a rename,
/// keeping `existing`'s permissions and owner.
fn replace_file(path: &Path, contents: &[u8], existing: Option<&std::fs::Metadata>) -> std::io::Result<()> {
    use std::io::Write;
    let folder = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let file_name = path
        .file_name()
        .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file name"))?;
    let mut temporary_name = std::ffi::OsString::from(".");
    temporary_name.push(file_name);
    temporary_name.push(format!(".{}.tmp", std::process::id()));
    let temporary = folder.join(temporary_name);
    let written = (|| {
        let mut options = std::fs::OpenOptions::new();
        options.write(true).create(true).truncate(true);
        #[cfg(unix)]
        if let Some(metadata) = existing {
            // Created with the old mode, so a private file is never readable by others, even
            // for the moment before the rename.
            use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
            options.mode(metadata.permissions().mode() & 0o7777);
        }
        let mut file = options.open(&temporary)?;
        if let Some(metadata) = existing {
            // `mode` above is filtered by the umask; set the exact bits.
            file.set_permissions(metadata.permissions())?;
            #[cfg(unix)]
            {
                use std::os::unix::fs::MetadataExt;
                // Only root may give a file away; for others the file keeps their owner.
                let _ = std::os::unix::fs::fchown(&file, Some(metadata.uid()), Some(metadata.gid()));
            }
        }
        file.write_all(contents)?;
        file.sync_all()?;
        std::fs::rename(&temporary, path)
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    written
}

/// Write to stdout; a closed pipe (`policyc compile … | head`) is not an error worth reporting.
fn write_stdout(contents: &[u8]) -> Result<(), CliError> {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    match stdout.write_all(contents).and_then(|()| stdout.flush()) {
        Err(err) if err.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(CliError(format!("cannot write to stdout: {err}")))
        }
        _ => Ok(()),
    }
}

/// Write to `-o OUT` when given (see [`write_atomically`]), else to stdout.
pub fn write_output(out: Option<&Path>, contents: &str) -> Result<(), CliError> {
    match out {
        Some(path) => write_atomically(path, contents.as_bytes()),
        None => write_stdout(contents.as_bytes()),
    }
}
