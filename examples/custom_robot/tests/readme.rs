//! The README's "Your own robot" code is this crate's code, not a copy that drifts: every
//! `<!-- include: PATH -->` or `<!-- include: PATH#NAME -->` line of the README must be followed
//! by a fenced block equal to the file (or to its region between `// ANCHOR: NAME` and
//! `// ANCHOR_END: NAME`). `POLICYC_UPDATE_README=1` rewrites the blocks from the files instead.

use std::path::{Path, PathBuf};

const MARKER: &str = "<!-- include: ";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The text a marker names: the whole file, or the lines of one anchored region.
fn included(spec: &str) -> Result<String, String> {
    let (path, anchor) = match spec.split_once('#') {
        Some((path, anchor)) => (path, Some(anchor)),
        None => (spec, None),
    };
    let text = std::fs::read_to_string(root().join(path)).map_err(|e| format!("{path}: {e}"))?;
    let Some(anchor) = anchor else { return Ok(text) };
    let (begin, end) = (format!("// ANCHOR: {anchor}"), format!("// ANCHOR_END: {anchor}"));
    let lines: Vec<&str> = text.lines().collect();
    let start = lines.iter().position(|l| l.trim() == begin).ok_or(format!("{path}: no `{begin}`"))?;
    let stop = lines[start..].iter().position(|l| l.trim() == end).ok_or(format!("{path}: no `{end}`"))?;
    let region = &lines[start + 1..start + stop];
    if region.iter().any(|l| l.contains("// ANCHOR")) {
        return Err(format!("{path}: region `{anchor}` contains another anchor"));
    }
    Ok(region.iter().map(|l| format!("{l}\n")).collect())
}

fn fence(spec: &str) -> &'static str {
    if spec.contains(".rs") {
        "```rust"
    } else {
        "```"
    }
}

/// The README with every included block as the files have it, and the names of the blocks
/// that differed.
fn expected_readme(readme: &str) -> Result<(String, Vec<String>, usize), String> {
    let lines: Vec<&str> = readme.split_inclusive('\n').collect();
    let mut out = String::with_capacity(readme.len());
    let mut differing = Vec::new();
    let mut markers = 0;
    let mut index = 0;
    while index < lines.len() {
        let line = lines[index];
        out.push_str(line);
        index += 1;
        let Some(spec) = line.trim().strip_prefix(MARKER).and_then(|rest| rest.strip_suffix("-->")) else {
            continue;
        };
        markers += 1;
        let spec = spec.trim();
        let wanted = included(spec)?;
        // The block that follows, if any: its fence, its body, its closing fence.
        let mut current = None;
        if lines.get(index).is_some_and(|l| l.starts_with("```")) {
            let close = lines[index + 1..].iter().position(|l| l.trim_end() == "```");
            let close = close.ok_or(format!("the block after `{spec}` is not closed"))?;
            current = Some(lines[index + 1..index + 1 + close].concat());
            index += close + 2;
        }
        if current.as_deref() != Some(wanted.as_str()) {
            differing.push(spec.to_string());
        }
        out.push_str(fence(spec));
        out.push('\n');
        out.push_str(&wanted);
        out.push_str("```\n");
    }
    Ok((out, differing, markers))
}

#[test]
fn the_readme_shows_the_examples_code() {
    let path = root().join("README.md");
    let readme = std::fs::read_to_string(&path).expect("README.md");
    let (expected, differing, markers) = expected_readme(&readme).unwrap_or_else(|e| panic!("{e}"));
    assert!(markers >= 5, "the README includes the policy, compile, drive, world and run ({markers} found)");
    if differing.is_empty() {
        return;
    }
    if std::env::var_os("POLICYC_UPDATE_README").is_some() {
        std::fs::write(&path, expected).expect("write README.md");
        return;
    }
    panic!(
        "README.md's copies of {} differ from the files; run \
         `POLICYC_UPDATE_README=1 cargo test -p policyc-example-custom-robot --test readme`",
        differing.join(", ")
    );
}

/// The check itself can fail: a README whose block was edited is caught.
#[test]
fn an_edited_block_is_caught() {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README.md");
    let (expected, _, _) = expected_readme(&readme).expect("includes");
    let edited = expected.replacen("fn poll_cancel", "fn poll_cancel_renamed", 1);
    assert_ne!(edited, expected, "the drive block shows poll_cancel");
    let (_, differing, _) = expected_readme(&edited).expect("includes");
    assert_eq!(differing, ["examples/custom_robot/src/lib.rs#drive"]);
}
