//! Event graphs (thesis §4.2): event nodes with a verb, one active and optionally one
//! responsive character, adverb/phrase labels the clips must carry, and each character's
//! sequence of events; the graph's edges are consecutive events of a character.
//!
//! File format (JSON):
//! `{"name", "characters": [..], "events": {"id": {"verb", "active": [c], "responsive": [c],
//! "response", "labels": [..]}}, "sequences": {"c": ["id", ..]}}`.
//! `idle` is always a known verb: a pseudo idle node (§4.3.3) played from filler frames.

use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The verb of pseudo idle nodes.
pub const IDLE: &str = "idle";

#[derive(Debug, thiserror::Error)]
pub enum EventGraphError {
    #[error("reading '{path}': {err}")]
    Io { path: PathBuf, err: std::io::Error },
    #[error("'{path}' at {json_path} (line {line}, column {column}): {message}")]
    Json {
        path: PathBuf,
        json_path: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("'{path}': event '{event}', field '{field}': {message}")]
    Event {
        path: PathBuf,
        event: String,
        field: String,
        message: String,
    },
    #[error("'{path}': {message}")]
    Graph { path: PathBuf, message: String },
}

/// One event as written in the file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventEntry {
    pub verb: String,
    pub active: Vec<String>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub responsive: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub response: Option<String>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub labels: Vec<String>,
}

/// The file as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventGraphFile {
    pub name: String,
    pub characters: Vec<String>,
    pub events: BTreeMap<String, EventEntry>,
    pub sequences: BTreeMap<String, Vec<String>>,
}

/// A validated event node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventNode {
    pub id: String,
    pub verb: String,
    /// Character index of the active (or only) character.
    pub active: usize,
    pub responsive: Option<usize>,
    /// The responsive verb, when named.
    pub response: Option<String>,
    pub labels: Vec<String>,
}

impl EventNode {
    pub fn is_idle(&self) -> bool {
        self.verb == IDLE
    }

    /// The characters taking part, active first.
    pub fn participants(&self) -> impl Iterator<Item = usize> + '_ {
        std::iter::once(self.active).chain(self.responsive)
    }
}

/// A validated event graph: events in file (id) order, per character the event indices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventGraph {
    pub name: String,
    pub characters: Vec<String>,
    pub events: Vec<EventNode>,
    pub sequences: Vec<Vec<usize>>,
}

/// An edge of the event graph: `character` goes from event `from` to event `to`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct EventEdge {
    pub character: usize,
    pub from: usize,
    pub to: usize,
}

impl EventGraph {
    /// Consecutive pairs of every character's sequence.
    pub fn edges(&self) -> Vec<EventEdge> {
        let mut out = Vec::new();
        for (c, seq) in self.sequences.iter().enumerate() {
            for w in seq.windows(2) {
                out.push(EventEdge {
                    character: c,
                    from: w[0],
                    to: w[1],
                });
            }
        }
        out
    }

    /// The event's description for messages, e.g. `e2 (punch: Ann → Bob)`.
    pub fn describe(&self, event: usize) -> String {
        let Some(e) = self.events.get(event) else {
            return format!("#{event}");
        };
        let name = |c: usize| self.characters.get(c).map_or("?", String::as_str);
        match e.responsive {
            Some(r) => format!("{} ({}: {} → {})", e.id, e.verb, name(e.active), name(r)),
            None => format!("{} ({}: {})", e.id, e.verb, name(e.active)),
        }
    }
}

/// Parses an event graph file (syntax; errors name the JSON path).
pub fn parse_event_graph(text: &str, path: &Path) -> Result<EventGraphFile, EventGraphError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let json_path = e.path().to_string();
        let inner = e.into_inner();
        EventGraphError::Json {
            path: path.to_path_buf(),
            json_path,
            line: inner.line(),
            column: inner.column(),
            message: inner.to_string(),
        }
    })
}

/// Reads, parses and validates a file against the verbs and labels the database has.
pub fn load_event_graph(
    path: &Path,
    verbs: &BTreeSet<String>,
    labels: &BTreeSet<String>,
) -> Result<EventGraph, EventGraphError> {
    let text = std::fs::read_to_string(path).map_err(|err| EventGraphError::Io {
        path: path.to_path_buf(),
        err,
    })?;
    let file = parse_event_graph(&text, path)?;
    validate(&file, verbs, labels, path)
}

/// Checks names, participants, verbs (`verbs`: the database's, plus `idle`), labels and that
/// the sequences can be ordered in time (no event must happen both before and after another).
pub fn validate(
    file: &EventGraphFile,
    verbs: &BTreeSet<String>,
    labels: &BTreeSet<String>,
    path: &Path,
) -> Result<EventGraph, EventGraphError> {
    let ev_err = |event: &str, field: &str, message: String| EventGraphError::Event {
        path: path.to_path_buf(),
        event: event.to_string(),
        field: field.to_string(),
        message,
    };
    let graph_err = |message: String| EventGraphError::Graph {
        path: path.to_path_buf(),
        message,
    };
    if file.characters.is_empty() {
        return Err(graph_err("field 'characters': no characters".into()));
    }
    let mut char_index = BTreeMap::new();
    for (i, c) in file.characters.iter().enumerate() {
        if char_index.insert(c.as_str(), i).is_some() {
            return Err(graph_err(format!(
                "field 'characters': '{c}' is listed twice"
            )));
        }
    }
    let known = |verb: &str| verb == IDLE || verbs.contains(verb);
    let verb_list = || {
        let mut all: Vec<&str> = verbs.iter().map(String::as_str).collect();
        if !all.contains(&IDLE) {
            all.push(IDLE);
        }
        all.sort_unstable();
        all.join(", ")
    };
    let character = |id: &str, field: &str, name: &str| {
        char_index.get(name).copied().ok_or_else(|| {
            ev_err(
                id,
                field,
                format!(
                    "'{name}' is not one of the characters ({})",
                    file.characters.join(", ")
                ),
            )
        })
    };
    let mut events = Vec::with_capacity(file.events.len());
    let mut event_index = BTreeMap::new();
    for (id, e) in &file.events {
        if !known(&e.verb) {
            return Err(ev_err(
                id,
                "verb",
                format!("unknown verb '{}'; known verbs: {}", e.verb, verb_list()),
            ));
        }
        if e.active.len() != 1 {
            return Err(ev_err(
                id,
                "active",
                format!(
                    "expected exactly one active character, got {} (a second character is \
                     given as 'responsive')",
                    e.active.len()
                ),
            ));
        }
        let active = character(id, "active", &e.active[0])?;
        let responsive = match e.responsive.as_slice() {
            [] => None,
            [r] => Some(character(id, "responsive", r)?),
            more => {
                return Err(ev_err(
                    id,
                    "responsive",
                    format!(
                        "at most one responsive character, got {} (events involve one or two \
                         characters)",
                        more.len()
                    ),
                ));
            }
        };
        if responsive == Some(active) {
            return Err(ev_err(
                id,
                "responsive",
                format!("'{}' is also the active character", e.active[0]),
            ));
        }
        if let Some(resp) = &e.response {
            if responsive.is_none() {
                return Err(ev_err(
                    id,
                    "response",
                    "a response verb needs a responsive character".into(),
                ));
            }
            if !known(resp) {
                return Err(ev_err(
                    id,
                    "response",
                    format!("unknown verb '{resp}'; known verbs: {}", verb_list()),
                ));
            }
        }
        if e.verb == IDLE && responsive.is_some() {
            return Err(ev_err(
                id,
                "responsive",
                "an idle event has one character".into(),
            ));
        }
        if let Some(l) = e.labels.iter().find(|l| !labels.contains(*l)) {
            let all: Vec<&str> = labels.iter().map(String::as_str).collect();
            return Err(ev_err(
                id,
                "labels",
                format!(
                    "no clip carries the label '{l}'; labels in the database: {}",
                    all.join(", ")
                ),
            ));
        }
        event_index.insert(id.as_str(), events.len());
        events.push(EventNode {
            id: id.clone(),
            verb: e.verb.clone(),
            active,
            responsive,
            response: e.response.clone(),
            labels: e.labels.clone(),
        });
    }
    let mut sequences = vec![Vec::new(); file.characters.len()];
    for (name, seq) in &file.sequences {
        let Some(&c) = char_index.get(name.as_str()) else {
            return Err(graph_err(format!(
                "field 'sequences': '{name}' is not one of the characters ({})",
                file.characters.join(", ")
            )));
        };
        for id in seq {
            let Some(&e) = event_index.get(id.as_str()) else {
                return Err(graph_err(format!(
                    "field 'sequences.{name}': no event '{id}'"
                )));
            };
            if !events[e].participants().any(|p| p == c) {
                return Err(ev_err(
                    id,
                    "active",
                    format!("'{name}' has it in its sequence but does not take part"),
                ));
            }
            if sequences[c].contains(&e) {
                return Err(graph_err(format!(
                    "field 'sequences.{name}': event '{id}' appears twice"
                )));
            }
            sequences[c].push(e);
        }
    }
    for (e, node) in events.iter().enumerate() {
        for p in node.participants() {
            if !sequences[p].contains(&e) {
                let field = if p == node.active {
                    "active"
                } else {
                    "responsive"
                };
                return Err(ev_err(
                    &node.id,
                    field,
                    format!(
                        "'{}' takes part but the event is not in its sequence",
                        file.characters[p]
                    ),
                ));
            }
        }
    }
    let graph = EventGraph {
        name: file.name.clone(),
        characters: file.characters.clone(),
        events,
        sequences,
    };
    if let Some(cycle) = time_cycle(&graph) {
        let names: Vec<&str> = cycle.iter().map(|&e| graph.events[e].id.as_str()).collect();
        let mut why = Vec::new();
        for w in cycle.windows(2) {
            if let Some(edge) = graph
                .edges()
                .into_iter()
                .find(|x| x.from == w[0] && x.to == w[1])
            {
                why.push(format!(
                    "{} does {} before {}",
                    graph.characters[edge.character],
                    names_of(&graph, w[0]),
                    names_of(&graph, w[1])
                ));
            }
        }
        return Err(graph_err(format!(
            "impossible cycle {}: the events cannot be ordered in time ({})",
            names.join(" → "),
            why.join("; ")
        )));
    }
    Ok(graph)
}

fn names_of(graph: &EventGraph, e: usize) -> &str {
    graph.events.get(e).map_or("?", |n| n.id.as_str())
}

/// A directed cycle of the sequence edges (closed: first event repeated at the end).
pub fn time_cycle(graph: &EventGraph) -> Option<Vec<usize>> {
    let n = graph.events.len();
    let mut succ = vec![Vec::new(); n];
    for e in graph.edges() {
        succ[e.from].push(e.to);
    }
    // 0 unvisited, 1 on stack, 2 done.
    let mut state = vec![0u8; n];
    for s in 0..n {
        if state[s] != 0 {
            continue;
        }
        let mut stack = vec![(s, 0usize)];
        state[s] = 1;
        while let Some(&(v, i)) = stack.last() {
            if let Some(&w) = succ[v].get(i) {
                if let Some(top) = stack.last_mut() {
                    top.1 += 1;
                }
                match state[w] {
                    0 => {
                        state[w] = 1;
                        stack.push((w, 0));
                    }
                    1 => {
                        // The stack holds the path from `s` through `w` to `v`.
                        let pos = stack.iter().position(|&(x, _)| x == w).unwrap_or(0);
                        let mut cycle: Vec<usize> = stack[pos..].iter().map(|&(x, _)| x).collect();
                        cycle.push(w);
                        return Some(cycle);
                    }
                    _ => {}
                }
            } else {
                state[v] = 2;
                stack.pop();
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn verbs() -> BTreeSet<String> {
        ["punch", "kick", "get-hit", "block", "duck", "walk"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    fn labels() -> BTreeSet<String> {
        ["hard", "to-the-head"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    const ISSUE_EXAMPLE: &str = r#"{
      "name": "payback",
      "characters": ["Ann", "Bob", "Cid", "Dan"],
      "events": {
        "e1": { "verb": "idle", "active": ["Bob"] },
        "e2": { "verb": "punch", "active": ["Ann"], "responsive": ["Bob"], "response": "get-hit",
                "labels": ["hard"] },
        "e3": { "verb": "kick", "active": ["Cid"], "responsive": ["Ann"] }
      },
      "sequences": { "Ann": ["e2", "e3"], "Bob": ["e1", "e2"], "Cid": ["e3"], "Dan": [] }
    }"#;

    fn check(text: &str) -> Result<EventGraph, EventGraphError> {
        let p = Path::new("g.json");
        validate(&parse_event_graph(text, p)?, &verbs(), &labels(), p)
    }

    #[test]
    fn issue_example_parses() {
        let g = check(ISSUE_EXAMPLE).unwrap();
        assert_eq!(g.events.len(), 3);
        assert_eq!(g.sequences[0], vec![1, 2]);
        assert_eq!(g.events[1].responsive, Some(1));
        assert_eq!(g.edges().len(), 2);
        assert!(g.sequences[3].is_empty());
    }

    #[test]
    fn unknown_verb_lists_known_verbs() {
        let text = ISSUE_EXAMPLE.replace("\"kick\"", "\"slap\"");
        let msg = check(&text).unwrap_err().to_string();
        assert!(msg.contains("event 'e3', field 'verb'"), "{msg}");
        assert!(msg.contains("unknown verb 'slap'"), "{msg}");
        assert!(
            msg.contains("block, duck, get-hit, idle, kick, punch, walk"),
            "{msg}"
        );
    }

    #[test]
    fn json_errors_name_the_path() {
        let text = ISSUE_EXAMPLE.replace("\"labels\": [\"hard\"]", "\"labels\": \"hard\"");
        let msg = check(&text).unwrap_err().to_string();
        assert!(msg.contains("events.e2.labels"), "{msg}");
        let text = ISSUE_EXAMPLE.replace("\"response\"", "\"reaction\"");
        let msg = check(&text).unwrap_err().to_string();
        assert!(msg.contains("events.e2"), "{msg}");
    }

    #[test]
    fn participants_must_have_the_event() {
        let text = ISSUE_EXAMPLE.replace("\"Cid\": [\"e3\"]", "\"Cid\": []");
        let msg = check(&text).unwrap_err().to_string();
        assert!(msg.contains("event 'e3', field 'active'"), "{msg}");
        let text = ISSUE_EXAMPLE.replace("\"Dan\": []", "\"Dan\": [\"e1\"]");
        let msg = check(&text).unwrap_err().to_string();
        assert!(msg.contains("'Dan' has it in its sequence"), "{msg}");
    }

    #[test]
    fn impossible_time_cycle_is_rejected() {
        let text = r#"{"name": "x", "characters": ["A", "B"],
          "events": {
            "e1": {"verb": "punch", "active": ["A"], "responsive": ["B"]},
            "e2": {"verb": "kick", "active": ["B"], "responsive": ["A"]}},
          "sequences": {"A": ["e1", "e2"], "B": ["e2", "e1"]}}"#;
        let msg = check(text).unwrap_err().to_string();
        assert!(msg.contains("impossible cycle e1 → e2 → e1"), "{msg}");
        assert!(msg.contains("A does e1 before e2"), "{msg}");
        assert!(msg.contains("B does e2 before e1"), "{msg}");
    }
}
