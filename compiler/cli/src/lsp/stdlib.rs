//! Where the editor finds the embedded standard library: a read-only copy of `stdlib/moma.pol`
//! written once to a temporary folder, so "go to definition" on `MoveTo` opens a real file in
//! every editor (VS Code, Neovim and Helix all open `file://` locations with no extra setup;
//! a custom URI scheme would need a content provider in each editor).

use lsp_types::Uri;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The stdlib copy the server points definitions at.
#[derive(Clone, Debug)]
pub struct StdlibDocument {
    pub uri: Uri,
    /// Where the copy is on disk (the URI is made from it; tests read it back).
    #[cfg_attr(not(test), allow(dead_code))]
    pub path: PathBuf,
}

impl StdlibDocument {
    /// Write (or reuse) the read-only copy of `moma.pol` in the temporary folder.
    /// A failure to write is logged and not fatal: only jumps into the stdlib are affected.
    /// `None` only if the path cannot be written as a URI.
    pub fn materialize() -> Option<StdlibDocument> {
        let folder = std::env::temp_dir().join(format!("policyc-{}-stdlib", env!("CARGO_PKG_VERSION")));
        let mut path = folder.join("moma.pol");
        if let Err(err) = write_read_only(&folder, &path) {
            // Another user's copy with other contents, or an unwritable folder: try a private one.
            let private = std::env::temp_dir().join(format!(
                "policyc-{}-stdlib-{}",
                env!("CARGO_PKG_VERSION"),
                std::process::id()
            ));
            let private_path = private.join("moma.pol");
            match write_read_only(&private, &private_path) {
                Ok(()) => path = private_path,
                Err(second) => eprintln!(
                    "policyc lsp: cannot write the stdlib copy ({err}; {second}); \
                     go to definition into the stdlib will not open"
                ),
            }
        }
        let uri = file_uri(&path)?;
        Some(StdlibDocument { uri, path })
    }

    pub fn is(&self, uri: &Uri) -> bool {
        uri.as_str() == self.uri.as_str()
    }
}

fn write_read_only(folder: &Path, path: &Path) -> std::io::Result<()> {
    if std::fs::read_to_string(path).is_ok_and(|existing| existing == policyc_sema::MOMA_SOURCE) {
        return Ok(());
    }
    std::fs::create_dir_all(folder)?;
    // Written beside and renamed, so a concurrent server never sees half a file; renaming also
    // replaces an older read-only copy without having to make it writable first.
    let temporary = folder.join(format!(".moma.pol.{}.tmp", std::process::id()));
    std::fs::write(&temporary, policyc_sema::MOMA_SOURCE)?;
    let mut permissions = std::fs::metadata(&temporary)?.permissions();
    permissions.set_readonly(true);
    std::fs::set_permissions(&temporary, permissions)?;
    std::fs::rename(&temporary, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&temporary);
    })
}

/// `file:///…` for an absolute path, percent-encoding what a URI path may not contain.
pub fn file_uri(path: &Path) -> Option<Uri> {
    let absolute = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().map(|dir| dir.join(path)).unwrap_or_else(|_| path.to_path_buf())
    };
    let text = absolute.to_string_lossy().replace('\\', "/");
    let mut encoded = String::with_capacity(text.len() + 8);
    if !text.starts_with('/') {
        // Windows paths (`C:/…`) need a leading slash in a file URI.
        encoded.push('/');
    }
    for byte in text.bytes() {
        let keep = byte.is_ascii_alphanumeric() || b"/-._~:".contains(&byte);
        if keep {
            encoded.push(byte as char);
        } else {
            encoded.push_str(&format!("%{byte:02X}"));
        }
    }
    // Every byte is now unreserved, `/`, `:` or an escape, so this parses; `None` keeps it total.
    Uri::from_str(&format!("file://{encoded}")).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris_escape_spaces_and_non_ascii() {
        let uri = file_uri(Path::new("/tmp/my dir/café.pol"));
        assert_eq!(
            uri.map(|u| u.as_str().to_string()).as_deref(),
            Some("file:///tmp/my%20dir/caf%C3%A9.pol")
        );
    }

    #[test]
    fn the_stdlib_copy_holds_the_embedded_text_and_is_read_only() {
        let Some(stdlib) = StdlibDocument::materialize() else {
            panic!("the stdlib copy has no URI");
        };
        let text = std::fs::read_to_string(&stdlib.path).unwrap_or_default();
        assert_eq!(text, policyc_sema::MOMA_SOURCE);
        let read_only = std::fs::metadata(&stdlib.path).map(|m| m.permissions().readonly()).unwrap_or(false);
        assert!(read_only);
        assert!(stdlib.uri.as_str().starts_with("file:///"));
        assert!(stdlib.uri.as_str().ends_with("/moma.pol"));
    }
}
