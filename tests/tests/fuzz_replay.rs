//! Replays the fuzz corpora and every minimized crash kept in the repository
//! (`fuzz/corpus/<target>/*`, `fuzz/artifacts/<target>/*`) through the same checks the fuzz
//! targets run (`policyc_tests::fuzzing`), on stable, so CI guards them without nightly.

use std::path::{Path, PathBuf};

use policyc_tests::fuzzing::{check_compile_all, check_ged, check_parse};

fn fuzz_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fuzz")
}

/// Every file under `fuzz/corpus/<target>` and `fuzz/artifacts/<target>`, sorted.
fn inputs(target: &str) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for kind in ["corpus", "artifacts"] {
        let dir = fuzz_dir().join(kind).join(target);
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        files.extend(entries.filter_map(Result::ok).map(|e| e.path()).filter(|p| {
            // `.gitkeep` keeps an empty artifacts folder in git; it is no input.
            p.is_file() && !p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.'))
        }));
    }
    files.sort();
    files
}

fn replay(target: &str, check: fn(&[u8])) -> usize {
    let files = inputs(target);
    for path in &files {
        let data = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let outcome = std::panic::catch_unwind(|| check(&data));
        if outcome.is_err() {
            panic!("fuzz input {} fails `{target}` again", relative(path));
        }
    }
    files.len()
}

fn relative(path: &Path) -> String {
    path.strip_prefix(fuzz_dir()).unwrap_or(path).display().to_string()
}

#[test]
fn parse_check_corpus_and_crashes_replay() {
    assert!(replay("parse_check", check_parse) > 0, "fuzz/corpus/parse_check is empty");
}

#[test]
fn compile_all_corpus_and_crashes_replay() {
    assert!(replay("compile_all", check_compile_all) > 0, "fuzz/corpus/compile_all is empty");
}

#[test]
fn ged_corpus_and_crashes_replay() {
    assert!(replay("ged", check_ged) > 0, "fuzz/corpus/ged is empty");
}

/// The generator makes the reproducers of the lowering bugs fuzzing found (issue 13): the
/// alternative the SELECTOR could not reach and the `always` goal deleted by the last step.
#[test]
fn the_generator_reaches_the_reproduced_lowering_bugs() {
    // alt_unreached: C0 = G, C1 = P, C2 = Q; S0 pre P post G; S1 pre Q post G; goal G; Q true.
    let alt = [1, 1, 0b10, 0b1, 0, 0b100, 0b1, 0, 0, 0, 1, 0b100];
    let (text, scenario) = policyc_tests::fuzzing::generate_policy(&alt);
    assert!(text.contains("skill S1 {\n    pre  C2\n    post C0\n}"), "{text}");
    assert_eq!(scenario, "initial = [\"C2\"]\n");
    check_compile_all(&alt);
}
