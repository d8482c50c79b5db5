//! The names of policyc's BehaviorTree.CPP output: node IDs, port names and tree IDs, shared by
//! `--emit btcpp` (the XML, [`super::bt::btcpp`]) and `--emit btcpp-nodes` (the C++ header,
//! [`super::btcpp_nodes::btcpp_nodes`]), so the header registers exactly the IDs the XML uses.
//!
//! A policyc name is used as it is unless BehaviorTree.CPP 4.10 refuses it:
//!
//! - **Node IDs** (skills and conditions). BT.CPP has one namespace of node IDs, which already
//!   holds its built-in nodes ([`BUILTIN_NODE_IDS`]), and its XML parser reads a few element
//!   names itself wherever they appear ([`RESERVED_ELEMENT_NAMES`]). A skill or condition named
//!   like one of those, or a condition and a skill that share a name, get a suffix: a skill
//!   `Sleep` is the node `Sleep_Action`, a condition `Script` is `Script_Condition`; a condition
//!   `A` and a skill `A` are `A_Condition` and `A_Action`.
//! - **Tree IDs** (tasks). A `<BehaviorTree ID>` must not be the ID of a registered node: a task
//!   named like a built-in, a reserved element, or any skill or condition of the file gets the
//!   suffix `_Task` (`task Recharge` with a skill `Recharge` is the tree `Recharge_Task`).
//! - **Port names** (parameters). A port name must start with an ASCII letter and must not be
//!   `name` or `ID` ([`RESERVED_PORT_NAMES`]; the others start with `_`): such a parameter gets
//!   the prefix `arg_` (`name` → `arg_name`, `_x` → `arg__x`).
//!
//! A new name never collides: when the suffixed name is already taken (by a name kept as it is,
//! a reserved name, or an earlier new name) a number is appended, `Sleep_Action2`,
//! `Sleep_Action3`, …. Names kept as they are are reserved first; then conditions, skills and
//! tasks are renamed in declaration order, so the same file always gives the same names, and a
//! name depends only on the model (not on which nodes a tree uses). Ports are renamed per node
//! in parameter order, the same way.
//!
//! The original name stays visible: the XML starts with a comment listing every renaming, a
//! renamed node's `<TreeNodesModel>` entry carries `<MetadataFields><Metadata
//! policyc_name="Sleep"/></MetadataFields>` and a renamed port the original parameter name as
//! its description; the C++ header has the same metadata and descriptions, and a comment.

use std::collections::{BTreeMap, BTreeSet};

use crate::model::{ConditionId, Model, ParamDef, SkillId};

/// Every node ID BehaviorTree.CPP 4.10.0 registers itself: the `registerNodeType` calls of the
/// `BehaviorTreeFactory` constructor in `src/bt_factory.cpp`, in that order, including
/// `SequenceStar`, which is registered only when BT.CPP is built with `USE_BTCPP3_OLD_NAMES`.
/// (A test reads that file of the vendored archive and compares.)
pub const BUILTIN_NODE_IDS: &[&str] = &[
    "Fallback",
    "AsyncFallback",
    "Sequence",
    "AsyncSequence",
    "SequenceWithMemory",
    "SequenceStar",
    "Parallel",
    "ParallelAll",
    "ReactiveSequence",
    "ReactiveFallback",
    "IfThenElse",
    "WhileDoElse",
    "TryCatch",
    "Inverter",
    "RetryUntilSuccessful",
    "KeepRunningUntilFailure",
    "Repeat",
    "Timeout",
    "Delay",
    "RunOnce",
    "ForceSuccess",
    "ForceFailure",
    "AlwaysSuccess",
    "AlwaysFailure",
    "Script",
    "ScriptCondition",
    "SetBlackboard",
    "Sleep",
    "UnsetBlackboard",
    "SubTree",
    "Precondition",
    "Switch2",
    "Switch3",
    "Switch4",
    "Switch5",
    "Switch6",
    "LoopInt",
    "LoopBool",
    "LoopDouble",
    "LoopString",
    "WasEntryUpdated",
    "SkipUnlessUpdated",
    "WaitValueUpdate",
];

/// Element names BT.CPP 4.10's XML parser (`src/xml_parsing.cpp`) treats itself inside a tree,
/// so no node can be used under them: the node-type tags `<Action ID="…">`, `<Condition>`,
/// `<Control>`, `<Decorator>`, `<SubTree>` (`convertFromString<NodeType>`), `<BehaviorTree>`
/// (`VerifyXML`), and the model names `validateModelName` refuses, `Root` and `root`.
pub const RESERVED_ELEMENT_NAMES: &[&str] =
    &["Action", "Condition", "Control", "Decorator", "SubTree", "BehaviorTree", "Root", "root"];

/// Attribute names BT.CPP 4.10 reserves for itself (`IsReservedAttribute` in
/// `src/basic_types.cpp`): a node's instance `name` and `ID`, `_autoremap`, and the pre- and
/// post-condition scripts (`PreCondNames`, `PostCondNames` in `tree_node.h`). No port may have
/// one of these names, nor a name whose first character is not an ASCII letter
/// (`IsAllowedPortName`).
pub const RESERVED_PORT_NAMES: &[&str] = &[
    "name",
    "ID",
    "_autoremap",
    "_failureIf",
    "_successIf",
    "_skipIf",
    "_while",
    "_onHalted",
    "_onFailure",
    "_onSuccess",
    "_post",
];

/// The metadata key of a renamed node's original name (`<Metadata policyc_name="Sleep"/>`).
pub const METADATA_KEY: &str = "policyc_name";

/// Whether BT.CPP accepts `name` as a port name (`IsAllowedPortName`: an ASCII letter first,
/// and not reserved; policyc's identifiers have none of its forbidden characters).
pub fn is_allowed_port_name(name: &str) -> bool {
    name.as_bytes().first().is_some_and(u8::is_ascii_alphabetic) && !RESERVED_PORT_NAMES.contains(&name)
}

/// Whether `name` is a BT.CPP built-in node ID or an element name its parser reserves.
pub fn is_reserved_node_id(name: &str) -> bool {
    BUILTIN_NODE_IDS.contains(&name) || RESERVED_ELEMENT_NAMES.contains(&name)
}

/// What a renamed name was.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RenamedKind {
    Condition,
    Skill,
    Task,
    /// A parameter of a condition (`false`) or skill (`true`), by index.
    Parameter {
        skill: bool,
        owner: u32,
        index: u32,
    },
}

/// One name BT.CPP could not take as it is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Renamed {
    pub kind: RenamedKind,
    /// policyc's name.
    pub original: String,
    /// The name in BT.CPP's files.
    pub renamed: String,
    /// Why, in a few words (`a BehaviorTree.CPP built-in node`).
    pub reason: &'static str,
}

/// The BT.CPP names of one model's skills, conditions, parameters and tasks (see the module
/// documentation for the scheme).
#[derive(Clone, Debug)]
pub struct BtcppNames {
    conditions: Vec<String>,
    skills: Vec<String>,
    condition_ports: Vec<Vec<String>>,
    skill_ports: Vec<Vec<String>>,
    trees: BTreeMap<String, String>,
    renamed: Vec<Renamed>,
}

/// The first of `base`, `base2`, `base3`, … that is not in `taken`, now taken.
fn fresh(base: String, taken: &mut BTreeSet<String>) -> String {
    let mut candidate = base.clone();
    let mut n = 2u32;
    while taken.contains(&candidate) {
        candidate = format!("{base}{n}");
        n += 1;
    }
    taken.insert(candidate.clone());
    candidate
}

/// Port names of one node's parameters (see the module documentation).
fn ports(params: &[ParamDef], skill: bool, owner: u32, renamed: &mut Vec<Renamed>) -> Vec<String> {
    let mut taken: BTreeSet<String> = params
        .iter()
        .filter(|p| is_allowed_port_name(&p.name))
        .map(|p| p.name.clone())
        .chain(RESERVED_PORT_NAMES.iter().map(|name| name.to_string()))
        .collect();
    params
        .iter()
        .enumerate()
        .map(|(index, param)| {
            if is_allowed_port_name(&param.name) {
                return param.name.clone();
            }
            let port = fresh(format!("arg_{}", param.name), &mut taken);
            let reason = if RESERVED_PORT_NAMES.contains(&param.name.as_str()) {
                "a port name BehaviorTree.CPP reserves"
            } else {
                "a port name must start with an ASCII letter"
            };
            renamed.push(Renamed {
                kind: RenamedKind::Parameter { skill, owner, index: index as u32 },
                original: param.name.clone(),
                renamed: port.clone(),
                reason,
            });
            port
        })
        .collect()
}

impl BtcppNames {
    /// The names of `model`'s conditions, skills and tasks, and of the trees `extra_trees`
    /// names besides the model's tasks (BTs built by hand in tests).
    pub fn new<'a>(model: &Model, extra_trees: impl IntoIterator<Item = &'a str>) -> BtcppNames {
        let condition_names: BTreeSet<&str> = model.conditions.iter().map(|c| c.name.as_str()).collect();
        let skill_names: BTreeSet<&str> = model.skills.iter().map(|s| s.name.as_str()).collect();
        let mut tree_names: Vec<&str> = model.tasks.iter().map(|t| t.name.as_str()).collect();
        for name in extra_trees {
            if !tree_names.contains(&name) {
                tree_names.push(name);
            }
        }
        // Why a node name cannot be used as it is, if it cannot.
        let node_problem = |name: &str, other_kind: &BTreeSet<&str>| -> Option<&'static str> {
            if BUILTIN_NODE_IDS.contains(&name) {
                Some("a BehaviorTree.CPP built-in node")
            } else if RESERVED_ELEMENT_NAMES.contains(&name) {
                Some("an element name BehaviorTree.CPP's XML parser reserves")
            } else if other_kind.contains(name) {
                Some("a condition and a skill share the name")
            } else {
                None
            }
        };
        let tree_problem = |name: &str| -> Option<&'static str> {
            if BUILTIN_NODE_IDS.contains(&name) {
                Some("a BehaviorTree.CPP built-in node")
            } else if RESERVED_ELEMENT_NAMES.contains(&name) {
                Some("an element name BehaviorTree.CPP's XML parser reserves")
            } else if condition_names.contains(name) || skill_names.contains(name) {
                Some("a tree ID must not be the ID of a node")
            } else {
                None
            }
        };

        // Every name kept as it is, and every reserved one, is taken before anything is renamed.
        let mut taken: BTreeSet<String> =
            BUILTIN_NODE_IDS.iter().chain(RESERVED_ELEMENT_NAMES).map(|name| name.to_string()).collect();
        let kept_conditions =
            model.conditions.iter().filter(|c| node_problem(&c.name, &skill_names).is_none());
        let kept_skills = model.skills.iter().filter(|s| node_problem(&s.name, &condition_names).is_none());
        taken.extend(kept_conditions.map(|c| c.name.clone()));
        taken.extend(kept_skills.map(|s| s.name.clone()));
        taken.extend(
            tree_names.iter().filter(|name| tree_problem(name).is_none()).map(|name| name.to_string()),
        );

        let mut renamed = Vec::new();
        let conditions = model
            .conditions
            .iter()
            .map(|c| match node_problem(&c.name, &skill_names) {
                None => c.name.clone(),
                Some(reason) => {
                    let id = fresh(format!("{}_Condition", c.name), &mut taken);
                    renamed.push(Renamed {
                        kind: RenamedKind::Condition,
                        original: c.name.clone(),
                        renamed: id.clone(),
                        reason,
                    });
                    id
                }
            })
            .collect();
        let skills = model
            .skills
            .iter()
            .map(|s| match node_problem(&s.name, &condition_names) {
                None => s.name.clone(),
                Some(reason) => {
                    let id = fresh(format!("{}_Action", s.name), &mut taken);
                    renamed.push(Renamed {
                        kind: RenamedKind::Skill,
                        original: s.name.clone(),
                        renamed: id.clone(),
                        reason,
                    });
                    id
                }
            })
            .collect();
        let mut trees = BTreeMap::new();
        for name in tree_names {
            let id = match tree_problem(name) {
                None => name.to_string(),
                Some(reason) => {
                    let id = fresh(format!("{name}_Task"), &mut taken);
                    renamed.push(Renamed {
                        kind: RenamedKind::Task,
                        original: name.to_string(),
                        renamed: id.clone(),
                        reason,
                    });
                    id
                }
            };
            trees.insert(name.to_string(), id);
        }
        let condition_ports = model
            .conditions
            .iter()
            .enumerate()
            .map(|(i, c)| ports(&c.params, false, i as u32, &mut renamed))
            .collect();
        let skill_ports = model
            .skills
            .iter()
            .enumerate()
            .map(|(i, s)| ports(&s.params, true, i as u32, &mut renamed))
            .collect();
        BtcppNames { conditions, skills, condition_ports, skill_ports, trees, renamed }
    }

    /// The node ID of a condition.
    pub fn condition(&self, id: ConditionId) -> &str {
        &self.conditions[id.index()]
    }

    /// The node ID of a skill.
    pub fn skill(&self, id: SkillId) -> &str {
        &self.skills[id.index()]
    }

    /// The port names of a condition's parameters, in order.
    pub fn condition_ports(&self, id: ConditionId) -> &[String] {
        &self.condition_ports[id.index()]
    }

    /// The port names of a skill's parameters, in order.
    pub fn skill_ports(&self, id: SkillId) -> &[String] {
        &self.skill_ports[id.index()]
    }

    /// The tree ID of task (or BT) `name`; a name this was not built with is returned as it is.
    pub fn tree<'a>(&'a self, name: &'a str) -> &'a str {
        self.trees.get(name).map_or(name, String::as_str)
    }

    /// Every name that is not used as it is, conditions first, then skills, tasks and ports,
    /// each in declaration order.
    pub fn renamed(&self) -> &[Renamed] {
        &self.renamed
    }

    /// `skill Sleep is the node Sleep_Action (a BehaviorTree.CPP built-in node)`: one renaming
    /// as a line of the XML's and the header's comments.
    pub fn describe(&self, model: &Model, renamed: &Renamed) -> String {
        let Renamed { kind, original, renamed: new, reason } = renamed;
        match *kind {
            RenamedKind::Condition => format!("condition {original} is the node {new} ({reason})"),
            RenamedKind::Skill => format!("skill {original} is the node {new} ({reason})"),
            RenamedKind::Task => format!("task {original} is the tree {new} ({reason})"),
            RenamedKind::Parameter { skill, owner, .. } => {
                let (what, name) = if skill {
                    ("skill", &model.skills[owner as usize].name)
                } else {
                    ("condition", &model.conditions[owner as usize].name)
                };
                format!("parameter {original} of {what} {name} is the port {new} ({reason})")
            }
        }
    }
}
