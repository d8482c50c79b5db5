//! Laying out the policy's graph and drawing it as SVG markup, done here once so the page only
//! recolours: the BT as a tidy tree (root on the left, one row per leaf, each parent centred on
//! its children), an FSM in columns by the role of its states (SELECTOR, the plan's steps in
//! order with SUCCESS / FAILURE under them, alternatives beside their primary, connected states),
//! the HFSM as nested containers (a Sequence's children side by side — stacked when that row
//! would be too wide —, a Fallback's stacked, the wires between them as arrows).
//!
//! Every node is one `<g class="node …" data-id="ID" data-status="idle">`, with the ids the
//! executors report; edges are `<path class="edge …" data-from data-to>`. Nothing here needs
//! graphviz; labels are monospace so their widths are known without a font.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write;

use crate::trace::{Graph, GraphEdge, GraphNode};

/// Width of one character of the 12 px monospace label font.
const CHAR_WIDTH: f64 = 7.3;
/// Labels longer than this are cut (the full text is in the node's tooltip).
const MAX_LABEL_CHARS: usize = 44;
const BOX_HEIGHT: f64 = 24.0;
const MARGIN: f64 = 16.0;
/// Edges drawn at most: beyond, the page says how many were left out.
pub const MAX_DRAWN_EDGES: usize = 4_000;
/// Nesting drawn at most (a deeper subtree is cut, and the page says so).
const MAX_DEPTH: usize = 400;

/// A drawn graph: SVG markup to put inside an `<svg>` of this size.
#[derive(Clone, Debug, PartialEq)]
pub struct Drawing {
    pub width: f64,
    pub height: f64,
    pub body: String,
    /// What was left out, for a note on the page (empty when everything is drawn).
    pub notes: Vec<String>,
}

/// Lay out and draw `graph` by its shape.
pub fn draw(graph: &Graph) -> Drawing {
    let mut drawing = match graph.shape.as_str() {
        "fsm" => draw_fsm(graph),
        "hfsm" => draw_hfsm(graph),
        _ => draw_bt(graph),
    };
    if graph.truncated {
        drawing
            .notes
            .push("the policy is larger than the trace's graph limit: only its first part is drawn".into());
    }
    drawing
}

pub(crate) fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

fn clipped(label: &str) -> String {
    if label.chars().count() <= MAX_LABEL_CHARS {
        return label.to_string();
    }
    let mut text: String = label.chars().take(MAX_LABEL_CHARS - 1).collect();
    text.push('…');
    text
}

fn text_width(text: &str) -> f64 {
    text.chars().count() as f64 * CHAR_WIDTH
}

/// The glyph of a control node: `→` Sequence, `?` Fallback.
fn glyph(kind: &str) -> &'static str {
    match kind {
        "sequence" => "→",
        "fallback" => "?",
        _ => "",
    }
}

fn kind_title(kind: &str) -> &'static str {
    match kind {
        "sequence" => "Sequence",
        "fallback" => "Fallback",
        "condition" => "Condition",
        "action" => "Action",
        "step" => "Step",
        "alternative" => "Alternative",
        "connected" => "Connected",
        "selector" => "Selector",
        "success" => "Success",
        "failure" => "Failure",
        _ => "Node",
    }
}

/// CSS-safe kind class (`k-action`); anything unexpected becomes `k-other`.
fn kind_class(kind: &str) -> String {
    if !kind.is_empty() && kind.chars().all(|c| c.is_ascii_lowercase() || c == '_') {
        format!("k-{kind}")
    } else {
        "k-other".to_string()
    }
}

fn tooltip(node: &GraphNode) -> String {
    if node.label.is_empty() {
        format!("#{} {}", node.id, kind_title(&node.kind))
    } else {
        format!("#{} {} {}", node.id, kind_title(&node.kind), node.label)
    }
}

/// The size of a leaf-like box for `node`.
fn box_size(node: &GraphNode) -> (f64, f64) {
    let label = clipped(&node.label);
    match node.kind.as_str() {
        "sequence" | "fallback" if label.is_empty() => (28.0, BOX_HEIGHT),
        _ => ((text_width(&label) + 16.0).max(36.0), BOX_HEIGHT),
    }
}

/// One node as a box at (x, y) of size (w, h).
fn node_box(out: &mut String, node: &GraphNode, x: f64, y: f64, w: f64, h: f64) {
    let label = clipped(&node.label);
    let class = kind_class(&node.kind);
    let _ = write!(
        out,
        "<g class=\"node {class}\" data-id=\"{}\" data-status=\"idle\" transform=\"translate({x:.1},{y:.1})\">",
        node.id
    );
    let radius = if node.kind == "condition" { h / 2.0 } else { 3.0 };
    let _ = write!(out, "<rect width=\"{w:.1}\" height=\"{h:.1}\" rx=\"{radius:.1}\"/>");
    let text = if label.is_empty() { glyph(&node.kind).to_string() } else { label };
    let anchor_x = if node.label.is_empty() { w / 2.0 } else { 8.0 };
    let anchor = if node.label.is_empty() { " text-anchor=\"middle\"" } else { "" };
    let _ = write!(
        out,
        "<text x=\"{anchor_x:.1}\" y=\"{:.1}\"{anchor}>{}</text><title>{}</title></g>",
        h / 2.0 + 4.0,
        escape(&text),
        escape(&tooltip(node))
    );
}

fn edge_path(out: &mut String, class: &str, from: u32, to: Option<u32>, d: &str, title: &str) {
    let to_attr = to.map(|t| format!(" data-to=\"{t}\"")).unwrap_or_default();
    let _ = write!(out, "<path class=\"edge {class}\" data-from=\"{from}\"{to_attr} d=\"{d}\">");
    if !title.is_empty() {
        let _ = write!(out, "<title>{}</title>", escape(title));
    }
    out.push_str("</path>");
}

const DEFS: &str = "<defs><marker id=\"arrow\" viewBox=\"0 0 10 10\" refX=\"9\" refY=\"5\" \
    markerWidth=\"7\" markerHeight=\"7\" orient=\"auto-start-reverse\"><path d=\"M0,0 L10,5 L0,10 z\"/></marker></defs>";

fn index_of(graph: &Graph) -> BTreeMap<u32, usize> {
    graph.nodes.iter().enumerate().map(|(index, node)| (node.id, index)).collect()
}

// ---------------------------------------------------------------------------------------------
// BT: a tidy tree, root on the left.

fn draw_bt(graph: &Graph) -> Drawing {
    let index = index_of(graph);
    let mut notes = Vec::new();
    // Pre-order from the root with depths; a node met twice (a malformed graph) is drawn once.
    let mut order: Vec<(usize, usize)> = Vec::new();
    let mut seen = BTreeSet::new();
    let mut stack: Vec<(u32, usize)> = vec![(graph.root, 0)];
    let mut cut = false;
    while let Some((id, depth)) = stack.pop() {
        let Some(&i) = index.get(&id) else { continue };
        if !seen.insert(id) {
            continue;
        }
        if depth > MAX_DEPTH {
            cut = true;
            continue;
        }
        order.push((i, depth));
        for &child in graph.nodes[i].children.iter().rev() {
            stack.push((child, depth + 1));
        }
    }
    if cut {
        notes.push(format!("the tree is deeper than {MAX_DEPTH} levels: deeper nodes are not drawn"));
    }
    let depth_count = order.iter().map(|&(_, d)| d + 1).max().unwrap_or(0);
    let mut column_width = vec![0.0f64; depth_count];
    for &(i, depth) in &order {
        column_width[depth] = column_width[depth].max(box_size(&graph.nodes[i]).0);
    }
    let mut column_x = vec![MARGIN; depth_count];
    for depth in 1..depth_count {
        column_x[depth] = column_x[depth - 1] + column_width[depth - 1] + 36.0;
    }
    // Rows: leaves in pre-order; a parent sits in the middle of its drawn children.
    const ROW: f64 = 32.0;
    let drawn: BTreeSet<usize> = order.iter().map(|&(i, _)| i).collect();
    let depth_of: BTreeMap<usize, usize> = order.iter().copied().collect();
    let mut y = vec![0.0f64; graph.nodes.len()];
    let mut next_row = 0.0f64;
    // Post-order over the pre-order list: children come after their parent, so walk it backwards
    // for the parents, after placing the leaves in forward order.
    let children_of = |i: usize| -> Vec<usize> {
        graph.nodes[i]
            .children
            .iter()
            .filter_map(|c| index.get(c).copied())
            .filter(|c| drawn.contains(c) && depth_of.get(c) == depth_of.get(&i).map(|d| d + 1).as_ref())
            .collect()
    };
    let mut kids: Vec<Vec<usize>> = vec![Vec::new(); graph.nodes.len()];
    for &(i, _) in &order {
        kids[i] = children_of(i);
    }
    for &(i, _) in &order {
        if kids[i].is_empty() {
            y[i] = MARGIN + next_row * ROW;
            next_row += 1.0;
        }
    }
    for &(i, _) in order.iter().rev() {
        if let (Some(&first), Some(&last)) = (kids[i].first(), kids[i].last()) {
            y[i] = (y[first] + y[last]) / 2.0;
        }
    }
    let mut edges = String::new();
    let mut nodes = String::new();
    for &(i, depth) in &order {
        let node = &graph.nodes[i];
        let (w, h) = box_size(node);
        let x = column_x[depth];
        for &child in &kids[i] {
            let child_depth = depth + 1;
            let (x1, y1) = (x + w, y[i] + h / 2.0);
            let (x2, y2) = (column_x[child_depth], y[child] + h / 2.0);
            let mid = (x1 + x2) / 2.0;
            let d = format!("M{x1:.1},{y1:.1} C{mid:.1},{y1:.1} {mid:.1},{y2:.1} {x2:.1},{y2:.1}");
            edge_path(&mut edges, "tree", node.id, Some(graph.nodes[child].id), &d, "");
        }
        node_box(&mut nodes, node, x, y[i], w, h);
    }
    let width =
        column_x.last().copied().unwrap_or(MARGIN) + column_width.last().copied().unwrap_or(0.0) + MARGIN;
    let height = MARGIN + next_row.max(1.0) * ROW + MARGIN;
    Drawing {
        width,
        height,
        body: format!("{DEFS}<g class=\"edges\">{edges}</g><g class=\"nodes\">{nodes}</g>"),
        notes,
    }
}

// ---------------------------------------------------------------------------------------------
// FSM: columns by role.

fn draw_fsm(graph: &Graph) -> Drawing {
    let index = index_of(graph);
    let mut notes = Vec::new();
    // Column of each state: 0 SELECTOR, 1 the plan (steps, then SUCCESS and FAILURE),
    // 2 alternatives (and anything else), 3 connected states.
    let column_of = |kind: &str| match kind {
        "selector" => 0usize,
        "step" | "success" | "failure" => 1,
        "connected" => 3,
        _ => 2,
    };
    let mut rows: BTreeMap<usize, f64> = BTreeMap::new();
    let mut column_rows: [Vec<usize>; 4] = Default::default();
    let plan: Vec<usize> = (0..graph.nodes.len()).filter(|&i| graph.nodes[i].kind == "step").collect();
    let ends: Vec<usize> = (0..graph.nodes.len())
        .filter(|&i| matches!(graph.nodes[i].kind.as_str(), "success" | "failure"))
        .collect();
    for (row, &i) in plan.iter().chain(&ends).enumerate() {
        rows.insert(i, row as f64);
        column_rows[1].push(i);
    }
    // An alternative sits beside its primary: the state whose failure leads to it.
    let mut primary_row: BTreeMap<usize, f64> = BTreeMap::new();
    for edge in &graph.edges {
        if edge.kind != "failure" {
            continue;
        }
        let (Some(&from), Some(&to)) = (index.get(&edge.from), edge.to.and_then(|t| index.get(&t))) else {
            continue;
        };
        if graph.nodes[to].kind == "alternative" {
            if let Some(&row) = rows.get(&from) {
                primary_row.entry(to).or_insert(row);
            }
        }
    }
    let mut taken: BTreeSet<i64> = BTreeSet::new();
    for i in 0..graph.nodes.len() {
        let column = column_of(&graph.nodes[i].kind);
        if column != 2 {
            continue;
        }
        let mut row = primary_row.get(&i).copied().unwrap_or(0.0) as i64;
        while taken.contains(&row) {
            row += 1;
        }
        taken.insert(row);
        rows.insert(i, row as f64);
        column_rows[2].push(i);
    }
    let mut connected_row = 0.0;
    for i in 0..graph.nodes.len() {
        if column_of(&graph.nodes[i].kind) == 3 {
            rows.insert(i, connected_row);
            connected_row += 1.0;
            column_rows[3].push(i);
        }
    }
    let plan_rows = column_rows[1].len().max(1) as f64;
    for i in 0..graph.nodes.len() {
        if column_of(&graph.nodes[i].kind) == 0 {
            let row = (plan_rows - 1.0) / 2.0 + column_rows[0].len() as f64;
            rows.insert(i, row);
            column_rows[0].push(i);
        }
    }
    const ROW: f64 = 46.0;
    const GAP: f64 = 120.0;
    let mut column_x = [MARGIN; 4];
    let mut column_w = [0.0f64; 4];
    for (column, members) in column_rows.iter().enumerate() {
        column_w[column] = members.iter().map(|&i| box_size(&graph.nodes[i]).0).fold(0.0, f64::max);
    }
    let mut x = MARGIN;
    for column in 0..4 {
        column_x[column] = x;
        if column_w[column] > 0.0 {
            x += column_w[column] + GAP;
        }
    }
    let width = x - GAP + MARGIN + 40.0;
    let max_row = rows.values().copied().fold(0.0, f64::max);
    let height = MARGIN + (max_row + 1.0) * ROW + MARGIN;
    // Box geometry per node index.
    let geometry = |i: usize| -> (f64, f64, f64, f64) {
        let (w, h) = box_size(&graph.nodes[i]);
        let column = column_of(&graph.nodes[i].kind);
        (column_x[column], MARGIN + rows.get(&i).copied().unwrap_or(0.0) * ROW, w, h)
    };
    let mut edges = String::new();
    let mut drawn = 0;
    for edge in &graph.edges {
        let (Some(&from), Some(&to)) = (index.get(&edge.from), edge.to.and_then(|t| index.get(&t))) else {
            continue;
        };
        if drawn >= MAX_DRAWN_EDGES {
            break;
        }
        drawn += 1;
        let (fx, fy, fw, fh) = geometry(from);
        let (tx, ty, tw, th) = geometry(to);
        let d = if from == to {
            // A self-loop above the box.
            let (x0, y0) = (fx + fw - 10.0, fy);
            format!(
                "M{:.1},{:.1} C{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}",
                x0 - 12.0,
                y0,
                x0 - 12.0,
                y0 - 22.0,
                x0 + 12.0,
                y0 - 22.0,
                x0 + 4.0,
                y0
            )
        } else if column_of(&graph.nodes[from].kind) == column_of(&graph.nodes[to].kind) {
            // Same column: the next row straight down, others as an arc on the left.
            if (ty - fy - ROW).abs() < 0.5 && fx == tx {
                let x0 = fx + 14.0;
                format!("M{x0:.1},{:.1} L{x0:.1},{:.1}", fy + fh, ty)
            } else {
                let bulge = 24.0 + ((ty - fy).abs() / ROW).min(12.0) * 6.0;
                let (y1, y2) = (fy + fh / 2.0, ty + th / 2.0);
                format!(
                    "M{fx:.1},{y1:.1} C{:.1},{y1:.1} {:.1},{y2:.1} {tx:.1},{y2:.1}",
                    fx - bulge,
                    tx - bulge
                )
            }
        } else if tx > fx {
            let (x1, y1, x2, y2) = (fx + fw, fy + fh / 2.0, tx, ty + th / 2.0);
            let mid = (x1 + x2) / 2.0;
            format!("M{x1:.1},{y1:.1} C{mid:.1},{y1:.1} {mid:.1},{y2:.1} {x2:.1},{y2:.1}")
        } else {
            let (x1, y1, x2, y2) = (fx, fy + fh / 2.0, tx + tw, ty + th / 2.0);
            let mid = (x1 + x2) / 2.0;
            format!("M{x1:.1},{y1:.1} C{mid:.1},{y1:.1} {mid:.1},{y2:.1} {x2:.1},{y2:.1}")
        };
        let title = transition_title(graph, edge);
        edge_path(&mut edges, &kind_class(&edge.kind), edge.from, edge.to, &d, &title);
    }
    let valid = graph
        .edges
        .iter()
        .filter(|e| index.contains_key(&e.from) && e.to.is_some_and(|t| index.contains_key(&t)))
        .count();
    if valid > drawn {
        notes.push(format!("{} of {valid} transitions drawn", drawn));
    }
    let mut nodes = String::new();
    for i in 0..graph.nodes.len() {
        let (x, y, w, h) = geometry(i);
        node_box(&mut nodes, &graph.nodes[i], x, y, w, h);
    }
    Drawing {
        width,
        height,
        body: format!("{DEFS}<g class=\"edges\">{edges}</g><g class=\"nodes\">{nodes}</g>"),
        notes,
    }
}

fn label_of(graph: &Graph, id: u32) -> String {
    graph.nodes.iter().find(|n| n.id == id).map(|n| n.label.clone()).unwrap_or_else(|| format!("#{id}"))
}

fn transition_title(graph: &Graph, edge: &GraphEdge) -> String {
    let to = edge.to.map(|t| label_of(graph, t)).unwrap_or_default();
    let guard = if edge.label.is_empty() { String::new() } else { format!(": {}", edge.label) };
    format!("{} → {to} on {}{guard}", label_of(graph, edge.from), edge.kind)
}

// ---------------------------------------------------------------------------------------------
// HFSM: nested containers.

const PAD: f64 = 6.0;
const HEADER: f64 = 18.0;
const SEQUENCE_GAP: f64 = 18.0;
const FALLBACK_GAP: f64 = 14.0;

struct Boxes<'a> {
    graph: &'a Graph,
    index: BTreeMap<u32, usize>,
    size: Vec<(f64, f64)>,
    kids: Vec<Vec<usize>>,
    /// Children side by side (a Sequence that fits in [`MAX_ROW_WIDTH`]) or stacked.
    across: Vec<bool>,
    cut: bool,
}

/// A Sequence lays its children side by side up to this width, and stacks them beyond (the
/// root of a many-goal task would otherwise be one very wide row).
const MAX_ROW_WIDTH: f64 = 1100.0;

impl Boxes<'_> {
    fn is_container(&self, i: usize) -> bool {
        matches!(self.graph.nodes[i].kind.as_str(), "sequence" | "fallback")
    }

    fn horizontal(&self, i: usize) -> bool {
        self.across[i]
    }

    /// Sizes bottom-up, children found from the root (each container drawn once).
    fn measure(&mut self, root: usize) {
        let mut order = Vec::new();
        let mut seen = BTreeSet::new();
        let mut stack = vec![(root, 0usize)];
        while let Some((i, depth)) = stack.pop() {
            if !seen.insert(i) {
                continue;
            }
            if depth > MAX_DEPTH {
                self.cut = true;
                continue;
            }
            order.push(i);
            let children: Vec<usize> =
                self.graph.nodes[i].children.iter().filter_map(|c| self.index.get(c).copied()).collect();
            for &child in children.iter().rev() {
                if !seen.contains(&child) {
                    stack.push((child, depth + 1));
                }
            }
            self.kids[i] = children;
        }
        let drawn: BTreeSet<usize> = order.iter().copied().collect();
        for &i in &order {
            let mut unique = BTreeSet::new();
            self.kids[i].retain(|c| drawn.contains(c) && unique.insert(*c) && *c != i);
        }
        // A child listed under two parents is drawn under the first (pre-order) only.
        let mut owner = BTreeSet::new();
        owner.insert(root);
        for &i in &order {
            let kids = std::mem::take(&mut self.kids[i]);
            self.kids[i] = kids.into_iter().filter(|c| owner.insert(*c)).collect();
        }
        for &i in order.iter().rev() {
            let node = &self.graph.nodes[i];
            if !self.is_container(i) {
                self.size[i] = box_size(node);
                continue;
            }
            let header = text_width(&header_text(node)) + 2.0 * PAD;
            let (mut w, mut h): (f64, f64) = (0.0, 0.0);
            let children = &self.kids[i];
            let row: f64 = children.iter().map(|&c| self.size[c].0 + SEQUENCE_GAP).sum();
            self.across[i] = node.kind == "sequence" && row <= MAX_ROW_WIDTH;
            if self.horizontal(i) {
                for (n, &c) in children.iter().enumerate() {
                    w += self.size[c].0 + if n > 0 { SEQUENCE_GAP } else { 0.0 };
                    h = h.max(self.size[c].1);
                }
            } else {
                for (n, &c) in children.iter().enumerate() {
                    h += self.size[c].1 + if n > 0 { FALLBACK_GAP } else { 0.0 };
                    w = w.max(self.size[c].0);
                }
            }
            self.size[i] = ((w + 2.0 * PAD).max(header).max(40.0), h + HEADER + 2.0 * PAD);
        }
    }

    fn place(&self, root: usize, nodes: &mut String, edges: &mut String) {
        let mut stack = vec![(root, MARGIN, MARGIN)];
        while let Some((i, x, y)) = stack.pop() {
            let node = &self.graph.nodes[i];
            let (w, h) = self.size[i];
            if !self.is_container(i) {
                node_box(nodes, node, x, y, w, h);
                continue;
            }
            let class = kind_class(&node.kind);
            let _ = write!(
                nodes,
                "<g class=\"node box {class}\" data-id=\"{}\" data-status=\"idle\" transform=\"translate({x:.1},{y:.1})\">\
                 <rect width=\"{w:.1}\" height=\"{h:.1}\" rx=\"5\"/><text class=\"hdr\" x=\"{PAD:.1}\" y=\"13\">{}</text><title>{}</title></g>",
                node.id,
                escape(&header_text(node)),
                escape(&tooltip(node))
            );
            let (mut cx, mut cy) = (x + PAD, y + HEADER + PAD);
            let mut placed = Vec::new();
            for &c in &self.kids[i] {
                placed.push((c, cx, cy));
                if self.horizontal(i) {
                    cx += self.size[c].0 + SEQUENCE_GAP;
                } else {
                    cy += self.size[c].1 + FALLBACK_GAP;
                }
            }
            // Wires between siblings: arrows in the gaps.
            let position: BTreeMap<u32, (f64, f64, f64, f64)> = placed
                .iter()
                .map(|&(c, cx, cy)| (self.graph.nodes[c].id, (cx, cy, self.size[c].0, self.size[c].1)))
                .collect();
            for edge in self.graph.edges.iter().filter(|e| e.parent == Some(node.id)) {
                let (Some(&(fx, fy, fw, fh)), Some(&(tx, ty, _, _))) =
                    (position.get(&edge.from), edge.to.and_then(|t| position.get(&t)))
                else {
                    continue;
                };
                let d = if self.horizontal(i) {
                    let yy = fy.min(ty) + 12.0;
                    format!("M{:.1},{yy:.1} L{tx:.1},{yy:.1}", fx + fw)
                } else {
                    let xx = fx.min(tx) + 14.0;
                    format!("M{xx:.1},{:.1} L{xx:.1},{ty:.1}", fy + fh)
                };
                let title = format!(
                    "{} → {}",
                    edge.kind,
                    edge.to.map(|t| label_of(self.graph, t)).unwrap_or_default()
                );
                edge_path(edges, &format!("wire {}", kind_class(&edge.kind)), edge.from, edge.to, &d, &title);
            }
            for &(c, cx, cy) in placed.iter().rev() {
                stack.push((c, cx, cy));
            }
        }
    }
}

fn header_text(node: &GraphNode) -> String {
    let title = kind_title(&node.kind);
    format!("{} {title}", glyph(&node.kind))
}

fn draw_hfsm(graph: &Graph) -> Drawing {
    let index = index_of(graph);
    let mut notes = Vec::new();
    let Some(&root) = index.get(&graph.root) else {
        return Drawing { width: 2.0 * MARGIN, height: 2.0 * MARGIN, body: String::new(), notes };
    };
    let mut boxes = Boxes {
        graph,
        index,
        size: vec![(0.0, 0.0); graph.nodes.len()],
        kids: vec![Vec::new(); graph.nodes.len()],
        across: vec![false; graph.nodes.len()],
        cut: false,
    };
    boxes.measure(root);
    if boxes.cut {
        notes.push(format!("the containers nest deeper than {MAX_DEPTH} levels: deeper ones are not drawn"));
    }
    let (mut nodes, mut edges) = (String::new(), String::new());
    boxes.place(root, &mut nodes, &mut edges);
    let (w, h) = boxes.size[root];
    Drawing {
        width: w + 2.0 * MARGIN,
        height: h + 2.0 * MARGIN,
        // Containers before their children, the wires on top.
        body: format!("{DEFS}<g class=\"nodes\">{nodes}</g><g class=\"edges\">{edges}</g>"),
        notes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(id: u32, kind: &str, label: &str, children: &[u32]) -> GraphNode {
        GraphNode { id, kind: kind.into(), label: label.into(), children: children.to_vec() }
    }

    fn bt() -> Graph {
        Graph {
            shape: "bt".into(),
            target: "bt".into(),
            root: 0,
            nodes: vec![
                node(0, "fallback", "", &[1, 2]),
                node(1, "condition", "ObjectAt(cube, delivery)", &[]),
                node(2, "sequence", "", &[3, 4]),
                node(3, "condition", "RobotAt(cube)", &[]),
                node(4, "action", "Pick(cube)", &[]),
            ],
            edges: Vec::new(),
            truncated: false,
        }
    }

    fn translate(body: &str, id: u32) -> (f64, f64) {
        let key = format!("data-id=\"{id}\" data-status=\"idle\" transform=\"translate(");
        let start = body.find(&key).expect("node drawn") + key.len();
        let end = start + body[start..].find(')').expect("closing");
        let mut parts = body[start..end].split(',').map(|p| p.parse::<f64>().expect("number"));
        (parts.next().expect("x"), parts.next().expect("y"))
    }

    #[test]
    fn a_bt_is_a_tidy_tree_with_parents_centred_on_their_children() {
        let drawing = draw(&bt());
        let ys: Vec<f64> = (0..5).map(|id| translate(&drawing.body, id).1).collect();
        let xs: Vec<f64> = (0..5).map(|id| translate(&drawing.body, id).0).collect();
        // Leaves one row each, in order.
        assert!(ys[1] < ys[3] && ys[3] < ys[4], "{ys:?}");
        // Parents halfway between their first and last child.
        assert_eq!(ys[2], (ys[3] + ys[4]) / 2.0);
        assert_eq!(ys[0], (ys[1] + ys[2]) / 2.0);
        // Depth to the right.
        assert!(xs[0] < xs[1] && xs[1] == xs[2] && xs[2] < xs[3]);
        assert_eq!(drawing.body.matches("class=\"edge tree\"").count(), 4);
        assert!(drawing.notes.is_empty());
    }

    #[test]
    fn labels_are_escaped_and_long_ones_cut_with_the_whole_in_the_tooltip() {
        let mut graph = bt();
        graph.nodes[4].label = format!("Pick(<{}>)", "x".repeat(60));
        let drawing = draw(&graph);
        assert!(drawing.body.contains("Pick(&lt;xxx"));
        assert!(drawing.body.contains("…</text>"));
        assert!(drawing.body.contains(&format!("<title>#4 Action Pick(&lt;{}&gt;)</title>", "x".repeat(60))));
        assert!(!drawing.body.contains("<x"));
    }

    #[test]
    fn a_cycle_or_an_unknown_child_does_not_hang_or_panic() {
        let mut graph = bt();
        graph.nodes[2].children.push(0);
        graph.nodes[2].children.push(99);
        for shape in ["bt", "hfsm", "fsm"] {
            graph.shape = shape.into();
            let drawing = draw(&graph);
            assert_eq!(drawing.body.matches("class=\"node ").count(), 5, "{shape}");
        }
    }

    #[test]
    fn an_fsm_puts_selector_plan_alternatives_and_connected_states_in_columns() {
        let edge = |from: u32, to: u32, kind: &str| GraphEdge {
            from,
            to: Some(to),
            kind: kind.into(),
            label: String::new(),
            parent: None,
        };
        let graph = Graph {
            shape: "fsm".into(),
            target: "fsm".into(),
            root: 0,
            nodes: vec![
                node(0, "selector", "SELECTOR", &[]),
                node(1, "step", "MoveTo(cube)", &[]),
                node(2, "step", "Pick(cube)", &[]),
                node(3, "success", "SUCCESS", &[]),
                node(4, "alternative", "SafeMoveTo(cube)", &[]),
                node(5, "connected", "Recharge", &[]),
            ],
            edges: vec![
                edge(0, 1, "select"),
                edge(1, 2, "success"),
                edge(1, 4, "failure"),
                edge(2, 5, "preempt"),
            ],
            truncated: false,
        };
        let drawing = draw(&graph);
        let at = |id| translate(&drawing.body, id);
        assert!(at(0).0 < at(1).0 && at(1).0 == at(2).0 && at(2).0 == at(3).0);
        assert!(at(1).1 < at(2).1 && at(2).1 < at(3).1, "the plan in order, SUCCESS last");
        assert_eq!(at(4).1, at(1).1, "the alternative beside its primary");
        assert!(at(4).0 > at(1).0 && at(5).0 > at(4).0);
        assert_eq!(drawing.body.matches("<path class=\"edge").count(), 4);
    }

    #[test]
    fn hfsm_children_nest_inside_their_container() {
        let mut graph = bt();
        graph.shape = "hfsm".into();
        graph.edges.push(GraphEdge {
            from: 3,
            to: Some(4),
            kind: "success".into(),
            label: String::new(),
            parent: Some(2),
        });
        let drawing = draw(&graph);
        let (x2, y2) = translate(&drawing.body, 2);
        for child in [3, 4] {
            let (x, y) = translate(&drawing.body, child);
            assert!(x > x2 && y > y2, "child {child} inside its container");
        }
        // A Sequence lays its children side by side, a Fallback stacks them.
        assert!(translate(&drawing.body, 4).0 > translate(&drawing.body, 3).0);
        assert!(translate(&drawing.body, 2).1 > translate(&drawing.body, 1).1);
        assert_eq!(drawing.body.matches("class=\"edge wire k-success\"").count(), 1);
    }

    #[test]
    fn a_sequence_too_wide_for_a_row_stacks_its_children() {
        let mut nodes = vec![node(0, "sequence", "", &(1..=30).collect::<Vec<_>>())];
        nodes.extend((1..=30).map(|id| node(id, "action", &format!("Deliver(cube{id}, station)"), &[])));
        let graph = Graph {
            shape: "hfsm".into(),
            target: "hfsm".into(),
            root: 0,
            nodes,
            edges: Vec::new(),
            truncated: false,
        };
        let drawing = draw(&graph);
        let (first, last) = (translate(&drawing.body, 1), translate(&drawing.body, 30));
        assert_eq!(first.0, last.0, "one column");
        assert!(last.1 > first.1);
        assert!(drawing.width < MAX_ROW_WIDTH);
    }
}
