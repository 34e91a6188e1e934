//! The self-contained HTML viewer.

use std::path::Path;

use faca_core::negotiation::Outcome;
use faca_core::result::RunResult;
use serde_json::{Value, json};

use crate::draw::{agent_color, arena_radius, metrics_line, run_heading};
use crate::scene::xml_escape;
use crate::{Trajectory, VizError, write_file};

const TEMPLATE: &str = include_str!("viewer.html");

fn r3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// Writes ONE self-contained HTML file replaying the run on a canvas: no
/// network, no server; the script, the style and the run's data (as JSON)
/// are inline.
///
/// The page has play (`#play`), pause (`#pause`), speed (`#speed`), a time
/// slider (`#slider`, one step per trajectory frame), the time (`#time`),
/// trails of the last 6 s and the messages in flight (`#messages`); a
/// click on an agent in `#canvas` shows its role, mission, priority over
/// time and dialogues in `#info`. For tests it exposes
/// `window.facaViewer = { frame(), frames(), time(), playing(),
/// selected(), agentAt(x, y), drawnPositions(), worldToCanvas(x, y),
/// setFrame(i) }`, with canvas pixel coordinates.
pub fn html(run: &RunResult, traj: &Trajectory, path: impl AsRef<Path>) -> Result<(), VizError> {
    let path = path.as_ref();
    crate::draw::check(run, traj)?;
    let data = data_json(run, traj);
    // Inside <script>, "</" must not appear: escape every '<' (JSON allows
    // \u003c in strings, and '<' appears nowhere else).
    let data = serde_json::to_string(&data)
        .expect("JSON of plain values")
        .replace('<', "\\u003c");
    let page = TEMPLATE
        .replace("__FACA_TITLE__", &xml_escape(&run_heading(run)))
        .replace("__FACA_DATA__", &data);
    write_file(path, page.as_bytes())
}

fn data_json(run: &RunResult, traj: &Trajectory) -> Value {
    let mut walls = Vec::new();
    let mut gap_ends = Vec::new();
    for w in &run.scenario.walls {
        for s in w.solid_segments() {
            walls.push(json!([r3(s.a.x), r3(s.a.y), r3(s.b.x), r3(s.b.y)]));
        }
        let d = (w.to - w.from).normalize_or_zero();
        for (lo, hi) in w.gap_intervals() {
            for at in [lo, hi] {
                let p = w.from + d * at;
                gap_ends.push(json!([r3(p.x), r3(p.y), r3(d.x), r3(d.y)]));
            }
        }
    }
    let obstacles: Vec<Value> = run
        .scenario
        .obstacles
        .iter()
        .map(|o| json!([o.center.x, o.center.y, o.radius]))
        .collect();
    let agents: Vec<Value> = traj
        .ids
        .iter()
        .enumerate()
        .map(|(k, &id)| {
            let spec = run.scenario.agents.iter().find(|a| a.id == id);
            let res = run.agents.iter().find(|a| a.id == id);
            let changes: Vec<Value> = run
                .priority_changes
                .iter()
                .filter(|c| c.agent == id)
                .map(|c| json!([r3(c.t), c.to, c.cause]))
                .collect();
            json!({
                "id": id,
                "role": res.map(|a| a.role.clone()).unwrap_or_default(),
                "mission": res.map(|a| a.mission.clone()).unwrap_or_default(),
                "start": spec.map(|a| [a.start.x, a.start.y]).unwrap_or([0.0, 0.0]),
                "goal": spec.map(|a| [a.goal.x, a.goal.y]).unwrap_or([0.0, 0.0]),
                "p0": res.map(|a| a.initial_priority).unwrap_or(0.0),
                "p1": res.map(|a| a.final_priority).unwrap_or(0.0),
                "arrival": res.and_then(|a| a.arrival_time),
                "color": agent_color(k).hex(),
                "changes": changes,
            })
        })
        .collect();
    let index: serde_json::Map<String, Value> = traj
        .ids
        .iter()
        .enumerate()
        .map(|(k, id)| (id.to_string(), json!(k)))
        .collect();
    let pos: Vec<Vec<f64>> = traj
        .positions
        .iter()
        .map(|f| f.iter().flat_map(|p| [r3(p[0]), r3(p[1])]).collect())
        .collect();
    let dialogues: Vec<Value> = run
        .dialogues
        .iter()
        .map(|d| {
            let outcome = match &d.outcome {
                Outcome::Agreed { agreement } => {
                    format!("agreed: robot {} goes first", agreement.winner)
                }
                Outcome::NoAgreement => "no agreement".into(),
                Outcome::Unfinished => "unfinished".into(),
            };
            json!({
                "robots": d.robots,
                "reason": d.reason,
                "start": d.started_at,
                "end": d.ended_at,
                "outcome": outcome,
                "messages": d.messages.iter().map(|m| json!({
                    "sent": m.sent_at, "delivered": m.delivered_at,
                    "speaker": m.speaker, "listener": m.listener, "text": m.text,
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "title": run_heading(run),
        "metrics": metrics_line(run),
        "world": { "walls": walls, "gap_ends": gap_ends, "obstacles": obstacles, "arena": arena_radius(run) },
        "agents": agents,
        "index": index,
        "times": traj.times.iter().map(|&t| r3(t)).collect::<Vec<_>>(),
        "pos": pos,
        "dialogues": dialogues,
    })
}
