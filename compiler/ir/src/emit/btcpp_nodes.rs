//! `--emit btcpp-nodes`: a C++17 header of BehaviorTree.CPP 4 node skeletons for the XML of
//! `--emit btcpp` — what a Nav2 / ROS 2 user fills in to run a policy on a robot.
//!
//! For every skill the trees use, a `BT::StatefulActionNode` subclass; for every condition, a
//! `BT::ConditionNode` subclass; each with `providedPorts()` from the declaration (one
//! `BT::InputPort<std::string>` per parameter, under the port names of the XML — see
//! [`super::btcpp_names`] — whose value is an entity's name), and the declaration itself
//! (parameters and types, `pre` / `post` / `del`) as the class's comment. Then
//! `inline void registerNodes(BT::BehaviorTreeFactory&)` registers them under exactly the IDs
//! the XML uses, with the `policyc_name` metadata of a renamed node as in the XML's
//! `<TreeNodesModel>`.
//!
//! It is a skeleton by design, and says so at its top: `onStart` reads the input ports and
//! returns RUNNING, `onRunning` returns FAILURE (an unimplemented skill fails on its second
//! tick instead of running forever), `onHalted` does nothing, and a condition's `tick` reads
//! its ports and returns FAILURE, each under a `TODO` saying what to write. With the stubs the
//! XML loads and ticks, which the BT.CPP test crate checks by compiling the header against the
//! real library for every example.
//!
//! Classes are named after policyc's names with the kind as suffix, as Nav2 names its nodes:
//! skill `MoveTo` is `MoveToAction`, condition `RobotAt` is `RobotAtCondition`. Class and
//! variable names are ASCII (a non-ASCII character becomes `_uXXXX`, runs of `_` become one and
//! a leading `_` is dropped; a C++ keyword gets a trailing `_`; a clash gets a number), so the
//! header compiles with any C++17 compiler. Everything is in one namespace, by default
//! `policyc::<task>` ([`default_namespace`]).

use std::collections::BTreeSet;
use std::fmt::Write as _;

use super::bt::{used_nodes, UsedNode};
use super::btcpp_names::{BtcppNames, METADATA_KEY};
use crate::bt::Bt;
use crate::model::{AtomPattern, Model, ParamDef, PatternArg, SkillDef};

/// C++20's keywords and alternative tokens, and a few macros of the C and POSIX headers that a
/// variable of that name would collide with.
const CPP_RESERVED: &[&str] = &[
    "alignas",
    "alignof",
    "and",
    "and_eq",
    "asm",
    "auto",
    "bitand",
    "bitor",
    "bool",
    "break",
    "case",
    "catch",
    "char",
    "char8_t",
    "char16_t",
    "char32_t",
    "class",
    "compl",
    "concept",
    "const",
    "consteval",
    "constexpr",
    "constinit",
    "const_cast",
    "continue",
    "co_await",
    "co_return",
    "co_yield",
    "decltype",
    "default",
    "delete",
    "do",
    "double",
    "dynamic_cast",
    "else",
    "enum",
    "explicit",
    "export",
    "extern",
    "false",
    "float",
    "for",
    "friend",
    "goto",
    "if",
    "inline",
    "int",
    "long",
    "mutable",
    "namespace",
    "new",
    "noexcept",
    "not",
    "not_eq",
    "nullptr",
    "operator",
    "or",
    "or_eq",
    "private",
    "protected",
    "public",
    "register",
    "reinterpret_cast",
    "requires",
    "return",
    "short",
    "signed",
    "sizeof",
    "static",
    "static_assert",
    "static_cast",
    "struct",
    "switch",
    "template",
    "this",
    "thread_local",
    "throw",
    "true",
    "try",
    "typedef",
    "typeid",
    "typename",
    "union",
    "unsigned",
    "using",
    "virtual",
    "void",
    "volatile",
    "wchar_t",
    "while",
    "xor",
    "xor_eq",
    "final",
    "override",
    "import",
    "module",
    "errno",
    "assert",
    "NULL",
    "EOF",
    "linux",
    "unix",
    "stdin",
    "stdout",
    "stderr",
    "BT",
    "std",
    "policyc",
    "requireInput",
];

/// `name` as an ASCII C++ identifier (not yet checked against keywords or other names).
fn cpp_ident(name: &str) -> String {
    let mut raw = String::with_capacity(name.len());
    for c in name.chars() {
        if c.is_ascii_alphanumeric() || c == '_' {
            raw.push(c);
        } else {
            let _ = write!(raw, "_u{:04X}", c as u32);
        }
    }
    let mut out = String::with_capacity(raw.len());
    for c in raw.chars() {
        if c == '_' && (out.is_empty() || out.ends_with('_')) {
            continue;
        }
        out.push(c);
    }
    if out.is_empty() || out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert(0, 'n');
    }
    out
}

/// `base`, or `base` with a trailing `_` when it is reserved, made unique in `taken` with a
/// number before `suffix` (`base` + `suffix`, `base2` + `suffix`, …).
fn unique(base: &str, suffix: &str, taken: &mut BTreeSet<String>) -> String {
    let base =
        if suffix.is_empty() && CPP_RESERVED.contains(&base) { format!("{base}_") } else { base.to_string() };
    let mut candidate = format!("{base}{suffix}");
    let mut n = 2u32;
    while taken.contains(&candidate) || CPP_RESERVED.contains(&candidate.as_str()) {
        candidate = format!("{base}{n}{suffix}");
        n += 1;
    }
    taken.insert(candidate.clone());
    candidate
}

/// A C++ string literal of `text` (UTF-8 kept as it is).
fn cpp_string(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\x{:02x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// `policyc::Fetch`: the namespace of the header of a file whose main tree is `main_tree`.
pub fn default_namespace(main_tree: &str) -> String {
    let mut taken = BTreeSet::new();
    format!("policyc::{}", unique(&cpp_ident(main_tree), "", &mut taken))
}

/// `RobotAt(target)`, `ObjectAt(o, _)`: a declared pattern with the parameters' names.
fn pattern_text(model: &Model, params: &[ParamDef], pattern: &AtomPattern) -> String {
    let name = &model.condition(pattern.condition).name;
    if pattern.args.is_empty() {
        return name.clone();
    }
    let args: Vec<&str> = pattern
        .args
        .iter()
        .map(|arg| match *arg {
            PatternArg::Param(i) => params.get(i).map_or("?", |p| p.name.as_str()),
            PatternArg::Entity(entity) => model.entity(entity).name.as_str(),
            PatternArg::Wildcard => "_",
        })
        .collect();
    format!("{name}({})", args.join(", "))
}

/// `MoveTo(target: Location)`.
fn signature(model: &Model, name: &str, params: &[ParamDef]) -> String {
    if params.is_empty() {
        return name.to_string();
    }
    let params: Vec<String> = params.iter().map(|p| format!("{}: {}", p.name, model.ty(p.ty).name)).collect();
    format!("{name}({})", params.join(", "))
}

/// `MoveTo(target)`: the call as a comment names it.
fn call_text(name: &str, params: &[ParamDef]) -> String {
    if params.is_empty() {
        return name.to_string();
    }
    let params: Vec<&str> = params.iter().map(|p| p.name.as_str()).collect();
    format!("{name}({})", params.join(", "))
}

/// What a generated class needs.
struct NodeClass<'m> {
    used: UsedNode,
    class: String,
    id: &'m str,
    name: &'m str,
    params: &'m [ParamDef],
    ports: &'m [String],
}

fn write_ports(out: &mut String, model: &Model, class: &NodeClass<'_>) {
    out.push_str("    static BT::PortsList providedPorts()\n    {\n");
    if class.ports.is_empty() {
        out.push_str("        return {};\n    }\n");
        return;
    }
    out.push_str("        return {\n");
    for (param, port) in class.params.iter().zip(class.ports) {
        let description = format!("{}: {}", param.name, model.ty(param.ty).name);
        let _ = writeln!(
            out,
            "            BT::InputPort<std::string>({}, {}),",
            cpp_string(port),
            cpp_string(&description)
        );
    }
    out.push_str("        };\n    }\n");
}

fn write_metadata(out: &mut String, class: &NodeClass<'_>) {
    if class.id == class.name {
        return;
    }
    let _ = writeln!(
        out,
        "\n    /// policyc's name of this node, as in the XML's <TreeNodesModel>.\n    static BT::KeyValueVector metadata()\n    {{\n        return {{ {{ {}, {} }} }};\n    }}",
        cpp_string(METADATA_KEY),
        cpp_string(class.name)
    );
}

/// One `[[maybe_unused]] const std::string target = requireInput(*this, "target");` per port.
fn write_inputs(out: &mut String, class: &NodeClass<'_>) {
    let mut locals = BTreeSet::new();
    for (param, port) in class.params.iter().zip(class.ports) {
        let local = unique(&cpp_ident(&param.name), "", &mut locals);
        let _ = writeln!(
            out,
            "        [[maybe_unused]] const std::string {local} = requireInput(*this, {});",
            cpp_string(port)
        );
    }
}

/// The C++ header of node skeletons for `bts` (see the module documentation), in namespace
/// `namespace` (a C++ namespace name, `a::b` for nested ones; [`default_namespace`] gives
/// `policyc::<main tree>`).
pub fn btcpp_nodes(model: &Model, bts: &[&Bt], main_tree: &str, namespace: &str) -> String {
    let names = BtcppNames::new(model, bts.iter().map(|bt| bt.task.as_str()).chain([main_tree]));
    let mut taken = BTreeSet::new();
    let classes: Vec<NodeClass<'_>> = used_nodes(bts, &names)
        .into_iter()
        .map(|used| match used {
            UsedNode::Skill(s) => {
                let def = model.skill(s);
                NodeClass {
                    used,
                    class: unique(&cpp_ident(&def.name), "Action", &mut taken),
                    id: names.skill(s),
                    name: &def.name,
                    params: &def.params,
                    ports: names.skill_ports(s),
                }
            }
            UsedNode::Condition(c) => {
                let def = model.condition(c);
                NodeClass {
                    used,
                    class: unique(&cpp_ident(&def.name), "Condition", &mut taken),
                    id: names.condition(c),
                    name: &def.name,
                    params: &def.params,
                    ports: names.condition_ports(c),
                }
            }
        })
        .collect();
    let tree = names.tree(main_tree);

    let mut out = String::new();
    let _ = writeln!(
        out,
        "// BehaviorTree.CPP 4 node skeletons for the policy's trees (main tree {tree}), written by\n\
         // `policyc compile FILE --target bt --emit btcpp-nodes`, for the XML of `--emit btcpp`.\n\
         //\n\
         // THIS IS A SKELETON BY DESIGN: fill in every TODO. Until then each skill's onStart returns\n\
         // RUNNING and its onRunning FAILURE (an unimplemented skill fails on its second tick rather\n\
         // than run forever), and each condition's tick returns FAILURE: the tree loads and ticks.\n\
         //\n\
         // - A skill is a BT::StatefulActionNode: onStart begins it (e.g. sends a ROS 2 action goal),\n\
         //   onRunning reports its progress, onHalted stops it. The reactive nodes of the XML halt a\n\
         //   running skill when a higher-priority branch takes over; BT.CPP calls onHalted after it\n\
         //   has started the new skill (README \"BehaviorTree.CPP, for real\").\n\
         // - A condition is a BT::ConditionNode: tick returns SUCCESS when it holds, FAILURE when not.\n\
         // - Every input port is a policyc parameter; its value is an entity's name (std::string).\n\
         //\n\
         // Use:\n\
         //     BT::BehaviorTreeFactory factory;\n\
         //     {namespace}::registerNodes(factory);\n\
         //     auto tree = factory.createTreeFromFile(\"policy.xml\");  // policyc ... --emit btcpp\n\
         //     tree.tickWhileRunning();"
    );
    if !names.renamed().is_empty() {
        out.push_str(
            "//\n// policyc renamed what BehaviorTree.CPP cannot take as it is (the XML uses the same names):\n",
        );
        for renamed in names.renamed() {
            let _ = writeln!(out, "//     {}", names.describe(model, renamed));
        }
    }
    out.push_str("\n#pragma once\n\n#include <string>\n\n#include \"behaviortree_cpp/bt_factory.h\"\n\n");
    let _ = writeln!(out, "namespace {namespace}\n{{\n");
    out.push_str(
        "/// The value of input port `port` of `node` (an entity's name); throws BT::RuntimeError when\n\
         /// the XML gives it none.\n\
         inline std::string requireInput(const BT::TreeNode& node, const char* port)\n\
         {\n    \
             auto value = node.getInput<std::string>(port);\n    \
             if(!value)\n    {\n        \
                 throw BT::RuntimeError(node.registrationName(), \": no value for input port [\", port,\n                               \"]: \", value.error());\n    \
             }\n    \
             return value.value();\n\
         }\n",
    );
    for class in &classes {
        out.push('\n');
        match class.used {
            UsedNode::Condition(c) => write_condition(&mut out, model, model.condition(c).exclusive, class),
            UsedNode::Skill(s) => write_action(&mut out, model, model.skill(s), class),
        }
    }
    out.push_str(
        "\n/// Registers every node above under the ID the XML uses.\n\
         inline void registerNodes(BT::BehaviorTreeFactory& factory)\n{\n",
    );
    for class in &classes {
        let _ = writeln!(out, "    factory.registerNodeType<{}>({});", class.class, cpp_string(class.id));
    }
    if classes.is_empty() {
        out.push_str("    (void)factory;  // the trees use no skill or condition\n");
    }
    let _ = writeln!(out, "}}\n\n}}  // namespace {namespace}");
    out
}

fn write_action(out: &mut String, model: &Model, skill: &SkillDef, class: &NodeClass<'_>) {
    let call = call_text(class.name, class.params);
    let _ = writeln!(out, "/// skill {}", signature(model, class.name, class.params));
    for (clause, patterns) in [("pre ", &skill.pre), ("post", &skill.post), ("del ", &skill.del)] {
        if !patterns.is_empty() {
            let texts: Vec<String> = patterns.iter().map(|p| pattern_text(model, class.params, p)).collect();
            let _ = writeln!(out, "///     {clause} {}", texts.join(", "));
        }
    }
    if !skill.decorators.is_plain() {
        let _ = writeln!(
            out,
            "///     {}\n///     (the XML's BT.CPP decorator nodes around this node do that: nothing to write here)",
            skill.decorators.describe()
        );
    }
    let _ = writeln!(out, "/// Registered as {}.", cpp_string(class.id));
    let name = &class.class;
    let _ = writeln!(
        out,
        "class {name} : public BT::StatefulActionNode\n{{\npublic:\n    \
         {name}(const std::string& name, const BT::NodeConfig& config)\n      : BT::StatefulActionNode(name, config)\n    \
         {{}}\n"
    );
    write_ports(out, model, class);
    write_metadata(out, class);
    out.push_str(
        "\n    /// Ticked while idle: start the skill.\n    BT::NodeStatus onStart() override\n    {\n",
    );
    write_inputs(out, class);
    let _ = writeln!(
        out,
        "        // TODO: start {call}; return RUNNING while it runs, SUCCESS if it is already done,\n        \
         // FAILURE if it cannot start. Keep what onRunning and onHalted need in members.\n        \
         return BT::NodeStatus::RUNNING;\n    }}\n"
    );
    let done = if skill.post.is_empty() {
        String::new()
    } else {
        let posts: Vec<String> = skill.post.iter().map(|p| pattern_text(model, class.params, p)).collect();
        format!("\n        // On SUCCESS, {} should hold.", posts.join(", "))
    };
    let _ = writeln!(
        out,
        "    /// Ticked again while running: report progress.\n    \
         BT::NodeStatus onRunning() override\n    {{\n        \
         // TODO: return RUNNING while {call} runs, SUCCESS once it has finished, FAILURE if\n        \
         // it failed.{done}\n        \
         // The stub fails, so an unimplemented skill never runs forever.\n        \
         return BT::NodeStatus::FAILURE;\n    }}\n"
    );
    let _ = writeln!(
        out,
        "    /// The tree no longer ticks this node (another branch took over, or the tree was halted).\n    \
         void onHalted() override\n    {{\n        \
         // TODO: stop {call} (e.g. cancel the action goal).\n    }}\n}};"
    );
}

fn write_condition(out: &mut String, model: &Model, exclusive: bool, class: &NodeClass<'_>) {
    let exclusive = if exclusive { " exclusive" } else { "" };
    let _ = writeln!(out, "/// condition {}{exclusive}", signature(model, class.name, class.params));
    let _ = writeln!(out, "/// Registered as {}.", cpp_string(class.id));
    let name = &class.class;
    let _ = writeln!(
        out,
        "class {name} : public BT::ConditionNode\n{{\npublic:\n    \
         {name}(const std::string& name, const BT::NodeConfig& config)\n      : BT::ConditionNode(name, config)\n    \
         {{}}\n"
    );
    write_ports(out, model, class);
    write_metadata(out, class);
    out.push_str("\n    BT::NodeStatus tick() override\n    {\n");
    write_inputs(out, class);
    let _ = writeln!(
        out,
        "        // TODO: return SUCCESS when {} holds, FAILURE when it does not.\n        \
         return BT::NodeStatus::FAILURE;\n    }}\n}};",
        call_text(class.name, class.params)
    );
}
