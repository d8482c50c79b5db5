//! Output files of every command (`compile -o`, `run --trace/--plot`, `batch --out`, `fmt`):
//! devices and FIFOs are written in place, not replaced by a regular file; symbolic links are
//! followed and kept; an existing file keeps its permissions; `-` means stdout.

#![cfg(unix)]
#![allow(clippy::unwrap_used)] // Test code: a failed set-up step is a test failure.

mod common;
use common::{policyc, root, stderr};
use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("outputs", name)
}

fn is_root() -> bool {
    Command::new("id").arg("-u").output().is_ok_and(|out| String::from_utf8_lossy(&out.stdout).trim() == "0")
}

/// The BT text of examples/fetch.pol, as `compile` prints it to stdout.
fn fetch_bt() -> String {
    let out = policyc(&["compile", "examples/fetch.pol", "--target", "bt"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    String::from_utf8(out.stdout).unwrap()
}

/// Files of `dir`, so a test can assert that no temporary file was left behind.
fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|entry| entry.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// Run `args` (with `{}` replaced by a FIFO's path) while a thread reads the FIFO; the bytes read.
fn through_fifo(dir: &Path, args: &[&str]) -> (Output, Vec<u8>) {
    let fifo = dir.join("pipe");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let reader_path = fifo.clone();
    let reader = std::thread::spawn(move || std::fs::read(reader_path).unwrap());
    let fifo_text = fifo.display().to_string();
    let args: Vec<&str> = args.iter().map(|a| if *a == "{}" { fifo_text.as_str() } else { a }).collect();
    let out = policyc(&args);
    if out.status.code() != Some(0) {
        // Unblock the reader, which waits for a writer that never came.
        let _ = std::fs::write(&fifo, b"");
    }
    let read = reader.join().unwrap();
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "the FIFO was replaced");
    (out, read)
}

#[test]
fn compile_writes_into_a_fifo_instead_of_replacing_it() {
    let dir = temp_dir("fifo");
    let (out, read) = through_fifo(&dir, &["compile", "examples/fetch.pol", "--target", "bt", "-o", "{}"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(String::from_utf8(read).unwrap(), fetch_bt());
    assert_eq!(names_in(&dir), ["pipe"]);
}

#[test]
fn trace_writes_into_a_fifo() {
    let dir = temp_dir("trace-fifo");
    let args = ["run", "examples/fetch.pol", "--target", "bt", "--world", "symbolic", "--trace", "{}"];
    let (out, read) = through_fifo(&dir, &args);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8(read).unwrap();
    assert!(text.lines().count() > 1 && text.lines().all(|l| l.starts_with('{')), "{text}");
}

/// A character device made with `mknod` (a copy of /dev/null) stays a device: as root the old
/// code renamed a regular file over it.
#[test]
fn a_character_device_stays_a_device() {
    if !is_root() {
        eprintln!("skipped: mknod needs root");
        return;
    }
    let dir = temp_dir("device");
    let device = dir.join("null");
    let made = Command::new("mknod").arg(&device).args(["c", "1", "3"]).status().unwrap();
    assert!(made.success());
    let device_text = device.display().to_string();
    for args in [
        vec!["compile", "examples/fetch.pol", "--target", "fsm", "-o", device_text.as_str()],
        vec!["run", "examples/fetch.pol", "--target", "bt", "--world", "symbolic", "--trace", &device_text],
    ] {
        let out = policyc(&args);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", stderr(&out));
        let kind = std::fs::symlink_metadata(&device).unwrap().file_type();
        assert!(kind.is_char_device(), "{args:?} replaced the device");
        assert_eq!(std::fs::read(&device).unwrap(), b"", "still reads as /dev/null");
    }
    assert_eq!(names_in(&dir), ["null"]);
}

#[test]
fn dash_and_dev_stdout_mean_stdout() {
    let dir = temp_dir("dash");
    for target in ["-", "/dev/stdout"] {
        let out = Command::new(env!("CARGO_BIN_EXE_policyc"))
            .args(["compile", "examples/fetch.pol", "--target", "bt", "-o", target])
            .current_dir(root())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{target}: {}", stderr(&out));
        assert_eq!(String::from_utf8(out.stdout).unwrap(), fetch_bt(), "{target}");
    }
    // `-` is not a file name in the current folder.
    let out = Command::new(env!("CARGO_BIN_EXE_policyc"))
        .args(["run"])
        .arg(root().join("examples/fetch.pol"))
        .args(["--target", "bt", "--world", "symbolic", "--trace", "-"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.starts_with("{\""), "the trace comes first on stdout: {text}");
    assert!(text.contains("outcome: success"), "{text}");
    assert!(names_in(&dir).is_empty(), "{:?}", names_in(&dir));
    assert!(std::fs::symlink_metadata("/dev/stdout").unwrap().file_type().is_symlink());
}

#[test]
fn stdout_redirected_to_a_file_is_written_through_the_descriptor() {
    let dir = temp_dir("redirect");
    let file = dir.join("out.txt");
    std::fs::write(&file, "kept\n").unwrap();
    let append = std::fs::OpenOptions::new().append(true).open(&file).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_policyc"))
        .args(["compile", "examples/fetch.pol", "--target", "bt", "-o", "/dev/stdout"])
        .current_dir(root())
        .stdout(append)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), format!("kept\n{}", fetch_bt()), "`>>` appends");
}

#[test]
fn fmt_through_a_symlink_formats_the_real_file_and_keeps_the_link() {
    let dir = temp_dir("fmt-link");
    let real = dir.join("real.pol");
    std::fs::write(&real, "entity   cube :Object\n").unwrap();
    let link = dir.join("linked.pol");
    std::os::unix::fs::symlink("real.pol", &link).unwrap();
    let out = policyc(&["fmt", link.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link was replaced");
    assert_eq!(std::fs::read_to_string(&real).unwrap(), "entity cube: Object\n");
    assert_eq!(names_in(&dir), ["linked.pol", "real.pol"]);
}

#[test]
fn compile_through_a_chain_of_links_and_a_dangling_link() {
    let dir = temp_dir("links");
    std::fs::create_dir(dir.join("sub")).unwrap();
    std::os::unix::fs::symlink("sub/second", dir.join("first")).unwrap();
    std::os::unix::fs::symlink("target.txt", dir.join("sub/second")).unwrap();
    let first = dir.join("first");
    let out = policyc(&["compile", "examples/fetch.pol", "--target", "bt", "-o", first.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    // The dangling chain's final target is created, relative to the folder of each link.
    assert_eq!(std::fs::read_to_string(dir.join("sub/target.txt")).unwrap(), fetch_bt());
    assert!(std::fs::symlink_metadata(&first).unwrap().file_type().is_symlink());
    assert!(std::fs::symlink_metadata(dir.join("sub/second")).unwrap().file_type().is_symlink());

    let cycle = dir.join("cycle");
    std::os::unix::fs::symlink("cycle", &cycle).unwrap();
    let out = policyc(&["compile", "examples/fetch.pol", "--target", "bt", "-o", cycle.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("symbolic links"), "{}", stderr(&out));
}

#[test]
fn a_private_output_file_stays_private() {
    let dir = temp_dir("mode");
    let out_file = dir.join("fsm.txt");
    let trace = dir.join("trace.jsonl");
    for file in [&out_file, &trace] {
        std::fs::write(file, "old").unwrap();
        std::fs::set_permissions(file, std::fs::Permissions::from_mode(0o600)).unwrap();
    }
    let out =
        policyc(&["compile", "examples/fetch.pol", "--target", "fsm", "-o", out_file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let out = policyc(&[
        "run",
        "examples/fetch.pol",
        "--target",
        "bt",
        "--world",
        "symbolic",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    for file in [&out_file, &trace] {
        let metadata = std::fs::metadata(file).unwrap();
        assert_eq!(metadata.permissions().mode() & 0o777, 0o600, "{}", file.display());
        assert_ne!(std::fs::read_to_string(file).unwrap(), "old");
    }
    // A new file gets the usual mode, not the private one of another file.
    let fresh = dir.join("fresh.txt");
    let out = policyc(&["compile", "examples/fetch.pol", "--target", "bt", "-o", fresh.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_ne!(std::fs::metadata(&fresh).unwrap().permissions().mode() & 0o077, 0);
    assert_eq!(names_in(&dir), ["fresh.txt", "fsm.txt", "trace.jsonl"]);
}

#[test]
fn a_directory_is_refused_with_a_clear_message() {
    let dir = temp_dir("directory");
    let out = policyc(&["compile", "examples/fetch.pol", "--target", "bt", "-o", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("is a directory"), "{}", stderr(&out));
}

/// `--plot` and `batch --out` go through the same writer: a short simulated run each.
#[test]
fn plot_and_batch_out_keep_a_link_and_a_mode() {
    let dir = temp_dir("sim-outputs");
    let plot = dir.join("plot.svg");
    std::os::unix::fs::symlink("real-plot.svg", &plot).unwrap();
    let out = policyc(&[
        "run",
        "examples/fetch.pol",
        "--target",
        "bt",
        "--max-time",
        "2",
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(matches!(out.status.code(), Some(0 | 3)), "{}", stderr(&out));
    assert!(std::fs::symlink_metadata(&plot).unwrap().file_type().is_symlink());
    assert!(std::fs::read_to_string(dir.join("real-plot.svg")).unwrap().contains("<svg"));

    let records = dir.join("records.jsonl");
    std::fs::write(&records, "old").unwrap();
    std::fs::set_permissions(&records, std::fs::Permissions::from_mode(0o640)).unwrap();
    let out = policyc(&[
        "batch",
        "examples/fetch.pol",
        "--targets",
        "bt",
        "--episodes",
        "1",
        "--max-time",
        "2",
        "--out",
        records.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(std::fs::metadata(&records).unwrap().permissions().mode() & 0o777, 0o640);
    assert!(std::fs::read_to_string(&records).unwrap().starts_with("{\"episode\":0"));
}
