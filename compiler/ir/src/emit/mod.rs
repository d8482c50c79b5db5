//! Emitters: turn a compiled structure into text for people and tools.
//! `bt` writes the BT target (text, dot, json, BehaviorTree.CPP XML); `btcpp_nodes` the C++
//! node skeletons for that XML, under the names of `btcpp_names`; `py_trees` the BT target as a
//! Python module for py_trees 2.x; `fsm` the FSM targets (text, dot, json, SCXML).

pub mod bt;
pub mod btcpp_names;
pub mod btcpp_nodes;
pub mod fsm;
pub mod py_trees;

/// Escape for a double-quoted Graphviz id or label (a carriage return is dropped).
pub(crate) fn dot_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => {}
            c => out.push(c),
        }
    }
    out
}

/// Escape for an XML attribute value or text node (BehaviorTree.CPP and SCXML output).
pub(crate) fn xml_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}
