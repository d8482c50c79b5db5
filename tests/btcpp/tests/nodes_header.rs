//! `--emit btcpp-nodes` against the real BehaviorTree.CPP 4.10: the header of every example,
//! and of policies with the names BT.CPP or C++ refuse (built-ins, reserved attributes, C++
//! keywords, non-ASCII names), is compiled into one C++ program with the compiler and flags the
//! loader is built with (`policyc_btcpp::cxx`, warnings as errors). For each policy the program
//! calls the header's `registerNodes` on a fresh factory, checks that the factory now has
//! exactly the Actions and Conditions of the XML's `<TreeNodesModel>` (same IDs, kinds, input
//! ports of type `std::string`, and `policyc_name` metadata), loads the `--emit btcpp` XML
//! with `createTreeFromText`, and ticks it with the skeleton's stubs (which read their input
//! ports) up to 20 times without an exception.

mod common;

use std::fmt::Write as _;
use std::path::PathBuf;

use common::{examples, Example};
use policyc_btcpp::{cxx, skip_without_btcpp};
use policyc_ir::emit::btcpp_names::{BUILTIN_NODE_IDS, RESERVED_ELEMENT_NAMES};
use policyc_ir::emit::btcpp_nodes::default_namespace;

/// The C++ program: checks one policy per header (see the module documentation).
const MAIN: &str = r#"
namespace
{

struct Node
{
  std::string kind;
  std::set<std::string> ports;
  std::string policyc_name;

  bool operator==(const Node& other) const
  {
    return kind == other.kind && ports == other.ports && policyc_name == other.policyc_name;
  }
};

std::string describe(const std::map<std::string, Node>& nodes)
{
  std::ostringstream out;
  for(const auto& [id, node] : nodes)
  {
    out << "\n    " << node.kind << ' ' << id << " (";
    for(const auto& port : node.ports)
    {
      out << ' ' << port;
    }
    out << " )";
    if(!node.policyc_name.empty())
    {
      out << " policyc_name=" << node.policyc_name;
    }
  }
  return out.str();
}

// The Actions and Conditions of the XML's <TreeNodesModel>.
std::map<std::string, Node> declared(const std::string& xml)
{
  tinyxml2::XMLDocument document;
  if(document.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS)
  {
    throw std::runtime_error(std::string("the XML does not parse: ") + document.ErrorStr());
  }
  std::map<std::string, Node> out;
  const auto* model = document.RootElement()->FirstChildElement("TreeNodesModel");
  for(const auto* element = model->FirstChildElement(); element != nullptr;
      element = element->NextSiblingElement())
  {
    Node node;
    node.kind = element->Name();
    for(const auto* child = element->FirstChildElement(); child != nullptr;
        child = child->NextSiblingElement())
    {
      if(std::string(child->Name()) == "input_port")
      {
        node.ports.insert(std::string(child->Attribute("name")) + ":" + child->Attribute("type"));
      }
      else if(std::string(child->Name()) == "MetadataFields")
      {
        node.policyc_name = child->FirstChildElement("Metadata")->Attribute("policyc_name");
      }
    }
    out[element->Attribute("ID")] = node;
  }
  return out;
}

// What the factory has registered besides its built-ins.
std::map<std::string, Node> registered(const BT::BehaviorTreeFactory& factory)
{
  std::map<std::string, Node> out;
  for(const auto& [id, manifest] : factory.manifests())
  {
    if(factory.builtinNodes().count(id) != 0)
    {
      continue;
    }
    Node node;
    node.kind = BT::toStr(manifest.type);
    for(const auto& [port, info] : manifest.ports)
    {
      const std::string direction =
          info.direction() == BT::PortDirection::INPUT ? "" : " (not an input port)";
      node.ports.insert(port + ":" + BT::demangle(info.type()) + direction);
    }
    for(const auto& [key, value] : manifest.metadata)
    {
      if(key == "policyc_name")
      {
        node.policyc_name = value;
      }
    }
    out[id] = node;
  }
  return out;
}

std::string readFile(const std::string& path)
{
  std::ifstream file(path);
  if(!file)
  {
    throw std::runtime_error("cannot read " + path);
  }
  std::ostringstream text;
  text << file.rdbuf();
  return text.str();
}

// Register, compare, load, tick; "ok …" or the reason it failed.
std::string check(const std::string& name, void (*registerNodes)(BT::BehaviorTreeFactory&),
                  const std::string& xml)
{
  BT::BehaviorTreeFactory factory;
  registerNodes(factory);
  const auto want = declared(xml);
  const auto have = registered(factory);
  if(!(want == have))
  {
    return name + " FAILED: the header registers" + describe(have) +
           "\n  but the XML's <TreeNodesModel> declares" + describe(want);
  }
  auto tree = factory.createTreeFromText(xml);
  // The stubs run: each skill starts (RUNNING) and fails on its next tick, each condition is
  // false; a reactive Fallback of two skills then alternates between them for ever, so the
  // ticks are bounded.
  size_t ticks = 0;
  BT::NodeStatus status = BT::NodeStatus::RUNNING;
  while(status == BT::NodeStatus::RUNNING && ticks < 20)
  {
    status = tree.tickExactlyOnce();
    ++ticks;
  }
  tree.haltTree();
  return name + " ok " + std::to_string(have.size()) + " nodes; " + BT::toStr(status) +
         " after " + std::to_string(ticks) + " ticks";
}

}  // namespace

int main(int argc, char** argv)
{
  if(argc != 2)
  {
    std::cerr << "usage: nodes DIR\n";
    return 2;
  }
  const std::string dir = argv[1];
  int failed = 0;
  for(const auto& [name, registerNodes] : CASES)
  {
    std::string line;
    try
    {
      line = check(name, registerNodes, readFile(dir + "/" + name + ".xml"));
    }
    catch(const std::exception& error)
    {
      line = std::string(name) + " FAILED: " + error.what();
    }
    if(line.find(" FAILED: ") != std::string::npos)
    {
      ++failed;
    }
    std::cout << line << std::endl;
  }
  return failed == 0 ? 0 : 1;
}
"#;

/// Policies beyond the examples: BT.CPP's reserved names, and names C++ refuses.
fn policies() -> Vec<(&'static str, String)> {
    let reserved: std::collections::BTreeSet<&str> =
        BUILTIN_NODE_IDS.iter().chain(RESERVED_ELEMENT_NAMES).copied().collect();
    // Every reserved name as a skill (achieving a condition of its own)…
    let mut skills = String::new();
    let mut goals = Vec::new();
    for (i, name) in reserved.iter().enumerate() {
        let _ = writeln!(skills, "condition Done{i}\nskill {name} {{ post Done{i} }}");
        goals.push(format!("goal Done{i}"));
    }
    let skills = format!("{skills}task T {{\n    {}\n}}\n", goals.join("\n    "));
    // …and as a condition and a skill at once.
    let mut both = String::new();
    let mut goals = Vec::new();
    for name in &reserved {
        let _ = writeln!(both, "condition {name}\nskill {name} {{ post {name} }}");
        goals.push(format!("goal {name}"));
    }
    let both = format!("{both}task Sequence {{\n    {}\n}}\n", goals.join("\n    "));
    vec![
        ("builtin_skills", skills),
        ("builtin_conditions_and_skills", both),
        (
            "reserved_ports",
            "type P\nentity bob: P\ncondition Greeted(name: P, ID: P, _x: P, été: P)\n\
             skill Greet(name: P, ID: P, _x: P, été: P) { post Greeted(name, ID, _x, été) }\n\
             task T { goal Greeted(bob, bob, bob, bob) }\n"
                .to_string(),
        ),
        (
            "cpp_names",
            "type P\nentity bob: P\ncondition class(int: P, errno: P, requireInput: P)\ncondition Müde\ncondition _x\n\
             skill delete(new: P, errno: P, requireInput: P) { post class(new, errno, requireInput) }\n\
             skill Müde { post Müde }\nskill _x { post _x }\n\
             task delete { goal class(bob, bob, bob)\n goal Müde\n goal _x }\n"
                .to_string(),
        ),
        ("task_named_like_its_skill", "condition Charged\nskill Recharge { post Charged }\ntask Recharge { goal Charged }\n".to_string()),
        (
            "decorated",
            "type Location\ncondition RobotAt(target: Location) exclusive\nentity cube: Location\n\
             skill MoveTo(target: Location) {\n    post RobotAt(target)\n    retry 2\n    backoff 30ms\n    timeout 2s\n}\n\
             task Go { goal RobotAt(cube) }\n"
                .to_string(),
        ),
    ]
}

#[test]
fn every_header_registers_the_xmls_nodes_and_loads_it_in_btcpp() {
    if skip_without_btcpp("every_header_registers_the_xmls_nodes_and_loads_it_in_btcpp") {
        return;
    }
    let mut cases: Vec<(String, Example)> = Vec::new();
    for example in examples() {
        let name = format!("{}_{}", example.file.trim_end_matches(".pol"), example.bt().task);
        cases.push((name, example));
    }
    for (name, source) in policies() {
        let example =
            Example::from_source(&format!("{name}.pol"), &source, 0).unwrap_or_else(|err| panic!("{err}"));
        cases.push((name.to_string(), example));
    }

    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("btcpp-nodes");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|err| panic!("{}: {err}", dir.display()));
    let mut program = String::from(
        "#include <cstring>\n#include <fstream>\n#include <iostream>\n#include <map>\n#include <set>\n\
         #include <sstream>\n#include <stdexcept>\n#include <string>\n#include <utility>\n#include <vector>\n\n\
         #include \"behaviortree_cpp/bt_factory.h\"\n#include \"tinyxml2.h\"\n\n",
    );
    let mut table = String::from(
        "const std::vector<std::pair<const char*, void (*)(BT::BehaviorTreeFactory&)>> CASES = {\n",
    );
    for (i, (name, example)) in cases.iter().enumerate() {
        // The first header in its default namespace (policyc::<task>), as a user includes it;
        // the others in one of their own, since several examples have tasks of the same name.
        let namespace = if i == 0 { default_namespace(&example.bt().task) } else { format!("case{i}") };
        let header = example.header(&namespace);
        assert!(header.contains("SKELETON BY DESIGN"), "{name}: the header says it is a skeleton");
        std::fs::write(dir.join(format!("{name}.hpp")), &header).expect("write the header");
        std::fs::write(dir.join(format!("{name}.xml")), example.xml()).expect("write the XML");
        let _ = writeln!(program, "#include \"{name}.hpp\"");
        let _ = writeln!(table, "    {{ \"{name}\", &{namespace}::registerNodes }},");
    }
    table.push_str("};\n");
    program.push('\n');
    program.push_str(&table);
    program.push_str(MAIN);
    let main = dir.join("main.cpp");
    std::fs::write(&main, program).expect("write main.cpp");
    let exe = dir.join("nodes");
    let tinyxml2 = PathBuf::from(cxx::SOURCE).join("3rdparty/tinyxml2");
    cxx::build_program(&[&main], &[&dir, &tinyxml2], &exe).unwrap_or_else(|err| panic!("{err}"));

    let output = std::process::Command::new(&exe).arg(&dir).output().expect("run the program");
    let stdout = String::from_utf8_lossy(&output.stdout);
    println!("{stdout}");
    assert!(output.status.success(), "{}\n{}", stdout, String::from_utf8_lossy(&output.stderr));
    let ok = stdout.lines().filter(|line| line.contains(" ok ")).count();
    assert_eq!(ok, cases.len(), "every case reports ok:\n{stdout}");
    assert!(cases.len() >= 15, "only {} cases", cases.len());
}
