//! The page: one HTML file with its CSS, script, the policy's graph (laid out by [`crate::layout`])
//! and the lab's top view inline, and the trace's events as JSON for the script to replay. It
//! opens from disk and asks the network for nothing: there is no external URL in it at all (the
//! SVG namespace is implied by inline SVG, and any `http` in a label or a reason is written as a
//! character reference or a JSON escape), which a test checks.

use std::collections::BTreeMap;
use std::fmt::Write;

use serde_json::{json, Value};

use crate::layout::{self, escape};
use crate::trace::Trace;

const CSS: &str = include_str!("../assets/view.css");
const SCRIPT: &str = include_str!("../assets/view.js");

/// What the page is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// A finished (or stopped) run, everything inline: `policyc view`, `policyc run --view`.
    Replay,
    /// Served by `policyc run --serve`: the script reads the events from the server's `events`
    /// stream as they happen (the inline header only draws the graph and the lab).
    Live,
}

/// The whole page for `trace`.
pub fn render(trace: &Trace, mode: Mode) -> String {
    let drawing = layout::draw(&trace.graph);
    let title = format!("{} ({}) — policyc view", trace.task, trace.target);
    let mut html = String::with_capacity(4096 + trace.events.len() * 96);
    html.push_str("<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
    html.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">");
    let _ = writeln!(html, "<title>{}</title><style>{CSS}</style></head>", markup(&escape(&title)));
    let live = mode == Mode::Live;
    let _ = writeln!(html, "<body data-tick=\"0\" data-mode=\"{}\">", if live { "live" } else { "replay" });
    let _ = writeln!(
        html,
        "<header><h1>{} <span class=\"target\">{}</span></h1><span id=\"banner\"></span></header>",
        markup(&escape(&trace.task)),
        markup(&escape(&trace.target))
    );
    html.push_str(
        "<div id=\"controls\"><button id=\"play\" type=\"button\">▶ play</button>\
         <input id=\"slider\" type=\"range\" min=\"0\" max=\"0\" value=\"0\" aria-label=\"tick\">\
         <span id=\"tickinfo\">tick 0</span>\
         <label>speed <select id=\"speed\"><option value=\"1\">0.1×</option><option value=\"5\">0.5×</option>\
         <option value=\"10\" selected>1× (real time)</option><option value=\"20\">2×</option>\
         <option value=\"50\">5×</option><option value=\"200\">20×</option></select></label>",
    );
    if live {
        html.push_str("<label><input id=\"follow\" type=\"checkbox\" checked> follow the run</label><span id=\"connection\">connecting…</span>");
    }
    html.push_str("</div>\n<div id=\"statusline\"></div>\n<main>\n");

    // The graph.
    let _ = write!(
        html,
        "<section id=\"graph-panel\"><h2>Policy <span class=\"muted\">{} · {} nodes</span>\
         <span class=\"zoom\"><button type=\"button\" data-zoom=\"0.8\">−</button><button type=\"button\" data-zoom=\"1.25\">+</button>\
         <button type=\"button\" data-zoom=\"fit\">fit</button></span></h2>",
        markup(&escape(&trace.graph.shape)),
        trace.graph.nodes.len()
    );
    html.push_str(
        "<div class=\"legend\"><span class=\"swatch running\"></span>running <span class=\"swatch success\"></span>success \
         <span class=\"swatch failure\"></span>failure <span class=\"swatch halted\"></span>halted \
         <span class=\"swatch idle\"></span>not ticked <span class=\"swatch active\"></span>active path</div>",
    );
    let _ = write!(
        html,
        "<div class=\"scroll\" id=\"graph-scroll\"><svg id=\"graph\" class=\"shape-{}\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.0} {h:.0}\" data-width=\"{w:.0}\" data-height=\"{h:.0}\">{}</svg></div>",
        if matches!(trace.graph.shape.as_str(), "bt" | "fsm" | "hfsm") { trace.graph.shape.as_str() } else { "bt" },
        markup(&drawing.body),
        w = drawing.width,
        h = drawing.height,
    );
    for note in &drawing.notes {
        let _ = write!(html, "<p class=\"note\">{}</p>", markup(&escape(note)));
    }
    html.push_str("</section>\n<aside>\n");

    // The lab.
    if let Some(map) = &trace.map {
        let _ = writeln!(
            html,
            "<section id=\"lab-panel\"><h2>Lab <span class=\"muted\" id=\"pose\"></span></h2><div id=\"lab\">{}</div></section>",
            map_markup(&map.svg, map.cubes.len())
        );
    }
    html.push_str(
        "<section id=\"conditions-panel\"><h2>Conditions <span class=\"muted\" id=\"conditions-tick\"></span></h2>\
         <table id=\"conditions\"><thead><tr><th>condition</th><th>value</th><th>since tick</th></tr></thead><tbody></tbody></table></section>\n\
         <section id=\"events-panel\"><h2>Events <span class=\"muted\">(click one to go to its tick)</span></h2>\
         <div class=\"filters\"><label><input type=\"checkbox\" data-filter=\"skill\" checked> skills</label>\
         <label><input type=\"checkbox\" data-filter=\"transition\" checked> transitions</label>\
         <label><input type=\"checkbox\" data-filter=\"condition\"> conditions</label>\
         <label><input type=\"checkbox\" data-filter=\"world\" checked> world</label></div>\
         <ol id=\"events\"></ol></section>\n</aside>\n</main>\n",
    );

    // The data, then the script that replays it.
    let data = page_data(trace, mode);
    let _ = writeln!(
        html,
        "<script type=\"application/json\" id=\"policyc-data\">{}</script>",
        json_for_script(&data)
    );
    let _ = writeln!(html, "<script>{SCRIPT}</script>\n</body></html>");
    html
}

/// The JSON the script reads: the graph's labels, the map's geometry, the skill colours and
/// (for a replay) every event except the `graph` and `map`, which are drawn already.
fn page_data(trace: &Trace, mode: Mode) -> Value {
    let nodes: Vec<Value> =
        trace.graph.nodes.iter().map(|n| json!({"id": n.id, "kind": n.kind, "label": n.label})).collect();
    let map = trace.map.as_ref().map(|m| {
        json!({"width": m.width, "height": m.height, "origin": m.origin, "scale": m.scale,
               "robot_radius": m.robot_radius, "cubes": m.cubes})
    });
    let mut colours = BTreeMap::new();
    let runs_a_skill = |kind: &str| matches!(kind, "action" | "step" | "alternative" | "connected");
    for node in trace.graph.nodes.iter().filter(|n| runs_a_skill(&n.kind)) {
        if let Some(skill) = skill_of(&node.label) {
            colours.entry(skill.to_string()).or_insert_with(|| colour(Some(skill)));
        }
    }
    colours.insert(String::new(), colour(None));
    let events: Vec<&Value> = match mode {
        Mode::Live => Vec::new(),
        Mode::Replay => trace
            .events
            .iter()
            .filter(|e| !matches!(e.get("event").and_then(Value::as_str), Some("graph" | "map")))
            .collect(),
    };
    json!({
        "live": mode == Mode::Live,
        "version": trace.version,
        "target": trace.target,
        "task": trace.task,
        "shape": trace.graph.shape,
        "nodes": nodes,
        "map": map,
        "colours": colours,
        "events": events,
    })
}

/// `MoveTo` of `MoveTo(cube)`, `MoveTo(cube)#2` or `Recharge` (the page's script reads it the
/// same way).
fn skill_of(label: &str) -> Option<&str> {
    let end = label.find(['(', '#']).unwrap_or(label.len());
    let skill = &label[..end];
    (!skill.is_empty() && skill.chars().all(|c| c.is_alphanumeric() || c == '_')).then_some(skill)
}

/// The colour of the path while `skill` drives, as in the run's SVG plot.
fn colour(skill: Option<&str>) -> String {
    let rgb = policyc_sim::plot::skill_colour(skill);
    format!("#{:02x}{:02x}{:02x}", rgb.0, rgb.1, rgb.2)
}

/// The map's SVG for inline use: no XML declaration, no namespace attributes (inline SVG has
/// its namespace implied), an id, scaling with the panel, and the groups the script fills.
fn map_markup(svg: &str, cubes: usize) -> String {
    let mut svg = svg.trim();
    if let Some(start) = svg.find("<svg") {
        svg = &svg[start..];
    }
    let mut out = strip_namespaces(svg);
    let overlay = {
        let mut o = String::from(
            "<g id=\"overlay\"><g id=\"trail-all\"></g><g id=\"trail\"></g><g id=\"marks\"></g><g id=\"cubes\">",
        );
        for cube in 0..cubes {
            let _ = write!(o, "<g class=\"cube\" data-cube=\"{cube}\" visibility=\"hidden\"><rect x=\"-5\" y=\"-5\" width=\"10\" height=\"10\"/><text x=\"8\" y=\"-7\"></text></g>");
        }
        o.push_str(
            "</g><g id=\"robot\" visibility=\"hidden\"><circle r=\"10\"/><line x1=\"0\" y1=\"0\" x2=\"10\" y2=\"0\"/></g></g>",
        );
        o
    };
    match out.rfind("</svg>") {
        Some(end) => out.insert_str(end, &overlay),
        None => {
            out.push_str(&overlay);
            out.push_str("</svg>");
        }
    }
    out = out.replacen("<svg", "<svg id=\"map\"", 1);
    markup(&out)
}

/// Remove every `xmlns…="…"` attribute.
fn strip_namespaces(svg: &str) -> String {
    let mut out = String::with_capacity(svg.len());
    let mut rest = svg;
    while let Some(at) = rest.find(" xmlns") {
        out.push_str(&rest[..at]);
        let after = &rest[at + 1..];
        // Skip `xmlns[:name]="…"`.
        let Some(quote) = after.find('"') else {
            rest = after;
            continue;
        };
        let Some(close) = after[quote + 1..].find('"') else {
            rest = "";
            break;
        };
        rest = &after[quote + 1 + close + 1..];
    }
    out.push_str(rest);
    out
}

/// Markup with every `http` (any case) written with a character reference for its first
/// letter: the same text on screen, and no URL-looking string anywhere in the file.
pub(crate) fn markup(text: &str) -> String {
    replace_http(text, |c| format!("&#{};", c as u32))
}

/// JSON safe inside `<script>`: `<`, `>` and `&` as `\u` escapes (they only occur in strings),
/// and the first letter of every `http` too.
fn json_for_script(value: &Value) -> String {
    let text = value.to_string();
    let mut out = String::with_capacity(text.len() + 64);
    for c in text.chars() {
        match c {
            '<' => out.push_str("\\u003c"),
            '>' => out.push_str("\\u003e"),
            '&' => out.push_str("\\u0026"),
            _ => out.push(c),
        }
    }
    replace_http(&out, |c| format!("\\u{:04x}", c as u32))
}

fn replace_http(text: &str, escape_first: impl Fn(char) -> String) -> String {
    let bytes = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut last = 0;
    let mut i = 0;
    while i + 4 <= bytes.len() {
        if bytes[i..i + 4].eq_ignore_ascii_case(b"http") {
            out.push_str(&text[last..i]);
            out.push_str(&escape_first(bytes[i] as char));
            last = i + 1;
            i += 4;
        } else {
            i += 1;
        }
    }
    out.push_str(&text[last..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_http_survives_in_markup_or_json() {
        assert_eq!(markup("see HTTP and http_proxy"), "see &#72;TTP and &#104;ttp_proxy");
        let json = json_for_script(&json!({"reason": "http://x </script> & <!--"}));
        assert!(!json.to_ascii_lowercase().contains("http"), "{json}");
        assert!(!json.contains('<') && !json.contains('&'));
        let back: Value = serde_json::from_str(&json).expect("still JSON");
        assert_eq!(back["reason"], "http://x </script> & <!--");
    }

    #[test]
    fn the_map_loses_its_namespace_and_gains_the_overlay() {
        let svg = "<?xml version=\"1.0\"?>\n<svg width=\"10\" height=\"10\" xmlns=\"http://www.w3.org/2000/svg\" xmlns:xlink=\"http://www.w3.org/1999/xlink\"><rect/></svg>";
        let out = map_markup(svg, 2);
        assert!(
            out.starts_with("<svg id=\"map\" width=\"10\" height=\"10\"><rect/><g id=\"overlay\">"),
            "{out}"
        );
        assert_eq!(out.matches("class=\"cube\"").count(), 2);
        assert!(out.ends_with("</svg>"));
        assert!(!out.contains("xmlns") && !out.contains("http"));
    }

    #[test]
    fn skills_are_read_from_action_labels() {
        assert_eq!(skill_of("MoveTo(cube)#2"), Some("MoveTo"));
        assert_eq!(skill_of("Recharge"), Some("Recharge"));
        assert_eq!(skill_of("Dock#2"), Some("Dock"));
        assert_eq!(skill_of("(x)"), None);
    }
}
