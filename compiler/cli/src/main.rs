//! The `policyc` command-line interface: the only I/O shell of the compiler besides the language server.

fn main() {
    std::process::exit(0)
}
