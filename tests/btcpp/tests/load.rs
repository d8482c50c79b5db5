//! Every example's btcpp XML loads in the real BehaviorTree.CPP 4.10 and BT.CPP builds exactly
//! policyc's tree from it (same kinds, IDs and port values, same node count), and so does
//! every tree of the UI suite that compiles; malformed XML
//! and XML that does not match its `<TreeNodesModel>` are errors, never aborts.

mod common;

use common::{examples, expected_outline};
use policyc_btcpp::{check, skip_without_btcpp};

#[test]
fn every_example_loads_as_policyc_built_it() {
    if skip_without_btcpp("every_example_loads_as_policyc_built_it") {
        return;
    }
    let examples = examples();
    for example in &examples {
        let xml = example.xml();
        let outline = check(&xml)
            .unwrap_or_else(|err| panic!("{}: BT.CPP refused the XML: {err}\n{xml}", example.file));
        let (nodes, text) = expected_outline(example.model(), example.bt());
        assert_eq!(outline.text, text, "{}: BT.CPP's tree differs from policyc's", example.file);
        assert_eq!(outline.nodes, nodes, "{}: node count", example.file);
        assert_eq!(outline.nodes, example.bt().len(), "{}: BT.CPP counts policyc's nodes", example.file);
    }
    // The paper's baseline: 14 nodes.
    let fetch = examples.iter().find(|e| e.file == "fetch.pol").expect("examples/fetch.pol");
    assert_eq!(check(&fetch.xml()).expect("fetch loads").nodes, 14);
}

#[test]
fn every_suite_file_that_compiles_loads_as_policyc_built_it() {
    if skip_without_btcpp("every_suite_file_that_compiles_loads_as_policyc_built_it") {
        return;
    }
    // tests/suite holds the odd shapes (side effects, unreached achievers, several tasks...).
    let mut files = Vec::new();
    collect_pol_files(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../suite"), &mut files);
    files.sort();
    let mut loaded = 0;
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap_or_else(|err| panic!("{}: {err}", path.display()));
        let options = policyc_sema::Options { allow_chattering: true };
        let analysis = policyc_sema::analyze("suite.pol", &text, &policyc_sema::Stdlib, options);
        if analysis.has_errors() {
            continue;
        }
        let bts: Vec<&policyc_ir::bt::Bt> = analysis.bts.iter().flatten().collect();
        for bt in &bts {
            let xml = policyc_ir::emit::bt::btcpp(&analysis.model, &bts, &bt.task);
            let outline = check(&xml).unwrap_or_else(|err| {
                panic!("{} ({}): BT.CPP refused the XML: {err}\n{xml}", path.display(), bt.task)
            });
            let (nodes, text) = expected_outline(&analysis.model, bt);
            assert_eq!((outline.nodes, outline.text), (nodes, text), "{} ({})", path.display(), bt.task);
            loaded += 1;
        }
    }
    assert!(loaded >= 20, "only {loaded} trees of tests/suite compiled");
}

fn collect_pol_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|err| panic!("{}: {err}", dir.display())) {
        let path = entry.unwrap_or_else(|err| panic!("{}: {err}", dir.display())).path();
        if path.is_dir() {
            collect_pol_files(&path, out);
        } else if path.extension().is_some_and(|ext| ext == "pol") {
            out.push(path);
        }
    }
}

/// A small valid file to break in the tests below.
const VALID: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="Fetch">
    <BehaviorTree ID="Fetch">
        <ReactiveFallback>
            <RobotAt target="cube"/>
            <MoveTo target="cube"/>
        </ReactiveFallback>
    </BehaviorTree>
    <TreeNodesModel>
        <Action ID="MoveTo">
            <input_port name="target" type="std::string"/>
        </Action>
        <Condition ID="RobotAt">
            <input_port name="target" type="std::string"/>
        </Condition>
    </TreeNodesModel>
</root>
"#;

#[test]
fn the_valid_sample_loads() {
    if skip_without_btcpp("the_valid_sample_loads") {
        return;
    }
    let outline = check(VALID).expect("the sample loads");
    assert_eq!(outline.text, "ReactiveFallback\n    RobotAt target=cube\n    MoveTo target=cube\n");
    assert_eq!(outline.nodes, 3);
}

#[test]
fn malformed_or_inconsistent_xml_is_an_error() {
    if skip_without_btcpp("malformed_or_inconsistent_xml_is_an_error") {
        return;
    }
    let cases: Vec<(&str, String, &str)> = vec![
        ("empty text", String::new(), "does not parse"),
        ("truncated", VALID[..VALID.len() / 2].to_string(), "does not parse"),
        ("not XML", "ReactiveFallback { MoveTo(cube) }".to_string(), "does not parse"),
        ("another root", VALID.replace("<root ", "<tree ").replace("</root>", "</tree>"), "not <root>"),
        ("no model", cut(VALID, "    <TreeNodesModel>", "    </TreeNodesModel>\n"), "no <TreeNodesModel>"),
        ("a node the model lacks", VALID.replace("<MoveTo target=\"cube\"/>", "<Pick o=\"cube\"/>"), "Pick"),
        ("an attribute that is not a port", VALID.replace("<RobotAt target=", "<RobotAt place="), "place"),
        (
            "a port type that is not a string",
            VALID.replace("type=\"std::string\"/>\n        </Action>", "type=\"int\"/>\n        </Action>"),
            "not std::string",
        ),
        ("a model node without ID", VALID.replace("<Action ID=\"MoveTo\">", "<Action>"), "no ID"),
        (
            "a model entry that is not Action or Condition",
            VALID
                .replace("<Action ID=\"MoveTo\">", "<Decorator ID=\"MoveTo\">")
                .replace("</Action>", "</Decorator>"),
            "only Action and Condition",
        ),
        (
            "an ID declared twice",
            VALID.replace("<Condition ID=\"RobotAt\">", "<Condition ID=\"MoveTo\">"),
            "ID [MoveTo] already registered",
        ),
        (
            "a built-in ID redeclared",
            VALID.replace("<Condition ID=\"RobotAt\">", "<Condition ID=\"Sequence\">"),
            "ID [Sequence] already registered",
        ),
        (
            "a missing main tree",
            VALID.replace("main_tree_to_execute=\"Fetch\"", "main_tree_to_execute=\"Deliver\""),
            "Deliver",
        ),
        (
            "a composite without children",
            VALID.replace("<RobotAt target=\"cube\"/>\n            <MoveTo target=\"cube\"/>\n", ""),
            "ReactiveFallback",
        ),
    ];
    for (what, xml, needle) in cases {
        match check(&xml) {
            Ok(outline) => panic!("{what}: BT.CPP accepted it:\n{}", outline.text),
            Err(error) => {
                assert!(error.contains(needle), "{what}: the error does not mention {needle:?}: {error}")
            }
        }
    }
}

/// `text` without the part from `from` to the end of `to`.
fn cut(text: &str, from: &str, to: &str) -> String {
    let start = text.find(from).expect("from");
    let end = text[start..].find(to).expect("to") + start + to.len();
    format!("{}{}", &text[..start], &text[end..])
}
