//! Snapshots (insta) of the human rendering of diagnostics: what a user sees in the terminal.

use std::path::Path;
use std::process::Command;

fn human(file: &str, extra: &[&str]) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let output = Command::new(env!("CARGO_BIN_EXE_policyc"))
        .arg("check")
        .arg(file)
        .args(extra)
        .current_dir(root)
        .env("NO_COLOR", "1")
        .output()
        .expect("the policyc binary starts");
    format!("exit code: {:?}\n{}", output.status.code(), String::from_utf8_lossy(&output.stderr))
}

#[test]
fn chattering_order_with_chain_and_fix() {
    insta::assert_snapshot!(human("examples/chattering.pol", &[]));
}

#[test]
fn chattering_allowed_is_a_warning() {
    insta::assert_snapshot!(human("examples/chattering.pol", &["--allow", "chattering"]));
}

#[test]
fn duplicate_definition_points_at_both() {
    insta::assert_snapshot!(human("tests/suite/front/duplicate-definition.pol", &[]));
}

#[test]
fn type_mismatch() {
    insta::assert_snapshot!(human("tests/suite/front/type-mismatch.pol", &[]));
}

#[test]
fn recovery_reports_every_syntax_error_and_the_type_errors() {
    insta::assert_snapshot!(human("tests/suite/front/recovery.pol", &[]));
}
