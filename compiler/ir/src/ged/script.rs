//! Edit scripts: the readable edits of a node mapping.

use super::graph::Graph;
use crate::HashMap;

/// Readable edits that turn g1 into g2 under `mapping`, with labels compared when `labeled`:
/// `substitute node Step MoveTo(cube) -> Step SafeMoveTo(cube)`, `remove node Step Place(...)`,
/// `add node Connected Recharge`, `remove edge Place(cube, delivery) -> SUCCESS [success]`,
/// `add edge Recharge -> SELECTOR [failure,success]`, `relabel edge A -> B [x] => [y]`.
/// Nodes first (g1 order, then inserted g2 nodes), then edges (g1 pair order, then g2).
pub fn edit_script(g1: &Graph, g2: &Graph, mapping: &[Option<usize>], labeled: bool) -> Vec<String> {
    let mut script = Vec::new();
    let mut inverse: Vec<Option<usize>> = vec![None; g2.nodes.len()];
    for (u, target) in mapping.iter().enumerate() {
        if let Some(v) = target {
            if let Some(slot) = inverse.get_mut(*v) {
                *slot = Some(u);
            }
        }
    }
    for (u, target) in mapping.iter().enumerate() {
        let Some(node) = g1.nodes.get(u) else { continue };
        match target.and_then(|v| g2.nodes.get(v)) {
            Some(other) if labeled && other.label != node.label => {
                script.push(format!("substitute node {} -> {}", node.label, other.label))
            }
            Some(_) => {}
            None => script.push(format!("remove node {}", node.label)),
        }
    }
    for (v, preimage) in inverse.iter().enumerate() {
        if preimage.is_none() {
            script.push(format!("add node {}", g2.nodes[v].label));
        }
    }
    // Bundles in first-edge order, per graph.
    let bundles = |graph: &Graph| {
        let mut order: Vec<(usize, usize)> = Vec::new();
        let mut labels: HashMap<(usize, usize), Vec<String>> = HashMap::default();
        for edge in &graph.edges {
            let key = (edge.source, edge.target);
            labels
                .entry(key)
                .or_insert_with(|| {
                    order.push(key);
                    Vec::new()
                })
                .push(if labeled { edge.label.clone() } else { String::new() });
        }
        for list in labels.values_mut() {
            list.sort();
        }
        (order, labels)
    };
    let (order1, labels1) = bundles(g1);
    let (order2, labels2) = bundles(g2);
    let name1 = |u: usize| g1.nodes.get(u).map_or("?", |n| n.name.as_str()).to_string();
    let name2 = |v: usize| g2.nodes.get(v).map_or("?", |n| n.name.as_str()).to_string();
    let show = |label: &str| if label.is_empty() { String::new() } else { format!(" [{label}]") };
    let empty: Vec<String> = Vec::new();
    for key in &order1 {
        let a = &labels1[key];
        let image = match (mapping.get(key.0).copied().flatten(), mapping.get(key.1).copied().flatten()) {
            (Some(c), Some(d)) => Some((c, d)),
            _ => None,
        };
        let b = image.and_then(|k| labels2.get(&k)).unwrap_or(&empty);
        let (only_a, only_b) = multiset_difference(a, b);
        let substituted = only_a.len().min(only_b.len());
        for i in 0..substituted {
            script.push(format!(
                "relabel edge {} -> {}{} =>{}",
                name1(key.0),
                name1(key.1),
                show(&only_a[i]),
                show(&only_b[i])
            ));
        }
        for label in &only_a[substituted..] {
            script.push(format!("remove edge {} -> {}{}", name1(key.0), name1(key.1), show(label)));
        }
        if let Some((c, d)) = image {
            for label in &only_b[substituted..] {
                script.push(format!("add edge {} -> {}{}", name2(c), name2(d), show(label)));
            }
        }
    }
    for key in &order2 {
        let covered = match (inverse[key.0], inverse[key.1]) {
            (Some(a), Some(b)) => labels1.contains_key(&(a, b)),
            _ => false,
        };
        if !covered {
            for label in &labels2[key] {
                script.push(format!("add edge {} -> {}{}", name2(key.0), name2(key.1), show(label)));
            }
        }
    }
    script
}

/// Elements of `a` not matched in `b` and of `b` not matched in `a` (sorted multisets).
fn multiset_difference(a: &[String], b: &[String]) -> (Vec<String>, Vec<String>) {
    let (mut i, mut j) = (0, 0);
    let (mut only_a, mut only_b) = (Vec::new(), Vec::new());
    while i < a.len() || j < b.len() {
        match (a.get(i), b.get(j)) {
            (Some(x), Some(y)) if x == y => {
                i += 1;
                j += 1;
            }
            (Some(x), Some(y)) if x < y => {
                only_a.push(x.clone());
                i += 1;
            }
            (Some(_), Some(y)) => {
                only_b.push(y.clone());
                j += 1;
            }
            (Some(x), None) => {
                only_a.push(x.clone());
                i += 1;
            }
            (None, Some(y)) => {
                only_b.push(y.clone());
                j += 1;
            }
            (None, None) => break,
        }
    }
    (only_a, only_b)
}
