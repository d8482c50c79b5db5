//! The README's table of diagnostic codes is the table of `Code::ALL`: same codes, same order,
//! same severities and summaries, so the documentation cannot drift from the compiler.

use policyc_syntax::Code;

#[test]
fn readme_lists_every_diagnostic_code() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).expect("README.md");
    let section = readme.split("## Diagnostic codes").nth(1).expect("a `## Diagnostic codes` section");
    let rows: Vec<String> =
        section.lines().filter(|line| line.starts_with("| `")).map(|line| line.trim().to_string()).collect();
    let expected: Vec<String> = Code::ALL
        .iter()
        .map(|code| {
            format!("| `{}` | {} | {} |", code.as_str(), code.default_severity().as_str(), code.summary())
        })
        .collect();
    assert_eq!(rows, expected, "update the README table from Code::ALL");
}
