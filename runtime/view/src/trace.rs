//! Reading a trace (`policyc run --trace OUT.jsonl`) for the page: every line is kept as JSON
//! for the page's script, and the header — `begin` with its `trace_version`, the `graph`, the
//! optional `map` — is checked and decoded here, with a line number for anything wrong.

use std::fmt;

use serde::Deserialize;
use serde_json::Value;

/// The trace format this page reads (`begin`'s `trace_version`).
pub const SUPPORTED_TRACE_VERSION: u32 = policyc_runtime::trace::TRACE_VERSION;

/// The policy's graph as the trace's `graph` event carries it
/// ([`policyc_runtime::trace::PolicyGraph`]).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct Graph {
    pub shape: String,
    pub target: String,
    pub root: u32,
    pub nodes: Vec<GraphNode>,
    #[serde(default)]
    pub edges: Vec<GraphEdge>,
    #[serde(default)]
    pub truncated: bool,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct GraphNode {
    pub id: u32,
    pub kind: String,
    #[serde(default)]
    pub label: String,
    #[serde(default)]
    pub children: Vec<u32>,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct GraphEdge {
    pub from: u32,
    #[serde(default)]
    pub to: Option<u32>,
    pub kind: String,
    #[serde(default)]
    pub label: String,
    #[serde(default)]
    pub parent: Option<u32>,
}

/// The top view of the world (the trace's `map` event).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct Map {
    pub svg: String,
    pub width: f64,
    pub height: f64,
    pub origin: [f64; 2],
    pub scale: f64,
    pub robot_radius: f64,
    #[serde(default)]
    pub cubes: Vec<String>,
}

/// A trace ready for the page.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    pub version: u32,
    pub target: String,
    pub task: String,
    pub graph: Graph,
    pub map: Option<Map>,
    /// Every event, in order, as written (the page's script replays them).
    pub events: Vec<Value>,
    /// The last `tick` event's tick, if any.
    pub last_tick: Option<u64>,
    /// Whether the trace has its `end` event (a run that was stopped has none).
    pub ended: bool,
}

/// Why a file is not a trace the page can show.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TraceError {
    /// 1-based line, when one line is to blame.
    pub line: Option<usize>,
    pub message: String,
}

impl fmt::Display for TraceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "line {line}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for TraceError {}

fn error(line: Option<usize>, message: impl Into<String>) -> TraceError {
    TraceError { line, message: message.into() }
}

impl Trace {
    /// Read a JSON Lines trace. Blank lines are skipped; everything else must be a JSON object
    /// with a string `event`, the first one `begin` with a supported `trace_version`, and one
    /// `graph` event must follow.
    pub fn parse(text: &str) -> Result<Trace, TraceError> {
        let mut events = Vec::new();
        let mut header: Option<(u32, String, String)> = None;
        let mut graph = None;
        let mut map = None;
        let mut last_tick = None;
        let mut ended = false;
        for (number, line) in text.lines().enumerate() {
            let number = number + 1;
            let line = line.trim();
            if line.is_empty() {
                continue;
            }
            let value: Value = serde_json::from_str(line)
                .map_err(|e| error(Some(number), format!("not a JSON object: {e}")))?;
            let Some(kind) = value.get("event").and_then(Value::as_str) else {
                return Err(error(Some(number), "not a trace event (no string `event` field)"));
            };
            match (kind, &header) {
                ("begin", None) => header = Some(begin(&value, number)?),
                ("begin", Some(_)) => return Err(error(Some(number), "a second `begin`: one run per trace")),
                (_, None) => {
                    return Err(error(
                        Some(number),
                        format!("the trace must start with a `begin` event, not `{kind}`"),
                    ))
                }
                ("graph", Some(_)) if graph.is_none() => {
                    let decoded: Graph = serde_json::from_value(value.clone())
                        .map_err(|e| error(Some(number), format!("a malformed `graph` event: {e}")))?;
                    graph = Some(decoded);
                }
                ("map", Some(_)) if map.is_none() => {
                    let decoded: Map = serde_json::from_value(value.clone())
                        .map_err(|e| error(Some(number), format!("a malformed `map` event: {e}")))?;
                    if !(decoded.scale.is_finite() && decoded.scale > 0.0) {
                        return Err(error(Some(number), "the `map` event's scale must be positive"));
                    }
                    map = Some(decoded);
                }
                ("tick", Some(_)) => {
                    let tick = value
                        .get("tick")
                        .and_then(Value::as_u64)
                        .ok_or_else(|| error(Some(number), "a `tick` event without a whole `tick` number"))?;
                    if last_tick.is_some_and(|last| tick <= last) {
                        return Err(error(
                            Some(number),
                            format!("tick {tick} comes after tick {}", last_tick.unwrap_or(0)),
                        ));
                    }
                    last_tick = Some(tick);
                }
                ("end", Some(_)) => ended = true,
                _ => {}
            }
            events.push(value);
        }
        let Some((version, target, task)) = header else {
            return Err(error(None, "the file is empty: no trace events"));
        };
        let Some(graph) = graph else {
            return Err(error(
                None,
                "the trace has no `graph` event, so there is no policy to draw: write it with \
                 `policyc run --trace` (or, from the library, through `ViewTrace`)",
            ));
        };
        Ok(Trace { version, target, task, graph, map, events, last_tick, ended })
    }
}

fn begin(value: &Value, number: usize) -> Result<(u32, String, String), TraceError> {
    let version = match value.get("trace_version") {
        None => {
            return Err(error(
                Some(number),
                format!(
                    "this trace has no `trace_version`: it was written by a policyc older than trace format {SUPPORTED_TRACE_VERSION}, \
                     without the policy's graph or node statuses; run the policy again to view it"
                ),
            ))
        }
        Some(v) => v
            .as_u64()
            .and_then(|v| u32::try_from(v).ok())
            .ok_or_else(|| error(Some(number), "`trace_version` must be a whole number"))?,
    };
    if version != SUPPORTED_TRACE_VERSION {
        return Err(error(
            Some(number),
            format!(
                "trace format {version} is not the one this policyc reads ({SUPPORTED_TRACE_VERSION}); \
                 view it with the policyc that wrote it, or run the policy again"
            ),
        ));
    }
    let text = |key: &str| value.get(key).and_then(Value::as_str).unwrap_or_default().to_string();
    Ok((version, text("target"), text("task")))
}

#[cfg(test)]
mod tests {
    use super::*;

    const GRAPH: &str = r#"{"event":"graph","shape":"bt","target":"bt","root":0,"nodes":[{"id":0,"kind":"action","label":"MoveTo(cube)"}]}"#;

    fn begin_line() -> String {
        format!(
            r#"{{"event":"begin","trace_version":{SUPPORTED_TRACE_VERSION},"target":"bt","task":"Fetch"}}"#
        )
    }

    #[test]
    fn a_trace_with_its_header_parses() {
        let text = format!(
            "{}\n{GRAPH}\n\n{{\"event\":\"tick\",\"tick\":0,\"time\":0.1,\"status\":\"running\",\"active\":\"MoveTo(cube)\",\"path\":[0]}}\n",
            begin_line()
        );
        let trace = Trace::parse(&text).expect("parses");
        assert_eq!((trace.target.as_str(), trace.task.as_str()), ("bt", "Fetch"));
        assert_eq!(trace.graph.nodes.len(), 1);
        assert_eq!(trace.events.len(), 3);
        assert_eq!(trace.last_tick, Some(0));
        assert!(!trace.ended);
    }

    #[test]
    fn bad_input_is_an_error_with_its_line() {
        let cases = [
            (String::new(), "empty"),
            ("not json\n".to_string(), "line 1: not a JSON object"),
            ("[1,2]\n".to_string(), "line 1: not a trace event"),
            (format!("{GRAPH}\n"), "line 1: the trace must start with a `begin` event, not `graph`"),
            (r#"{"event":"begin","target":"bt","task":"T"}"#.to_string(), "no `trace_version`"),
            (
                r#"{"event":"begin","trace_version":99,"target":"bt","task":"T"}"#.to_string(),
                "trace format 99",
            ),
            (begin_line(), "no `graph` event"),
            (
                format!("{}\n{{\"event\":\"graph\",\"nodes\":3}}", begin_line()),
                "line 2: a malformed `graph` event",
            ),
            (format!("{}\n{}", begin_line(), begin_line()), "line 2: a second `begin`"),
            (
                format!(
                    "{}\n{GRAPH}\n{{\"event\":\"tick\",\"tick\":4}}\n{{\"event\":\"tick\",\"tick\":4}}",
                    begin_line()
                ),
                "line 4: tick 4 comes after tick 4",
            ),
        ];
        for (text, expected) in cases {
            let message = Trace::parse(&text).expect_err(expected).to_string();
            assert!(message.contains(expected), "{expected:?} in {message:?}");
        }
    }
}
