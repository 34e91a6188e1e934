//! Scenario files (TOML): the world, its agents, the priority schedule and
//! parameter overrides, validated on load with errors that name the file,
//! line, field and value.

use std::collections::{BTreeMap, HashSet};
use std::fmt;
use std::ops::Range;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::geometry::Vec2;
use crate::grid::Grid;
use crate::params::{ConflictParams, NegotiationParams, SimParams};
use crate::world::{Obstacle, Wall};

/// One robot as a scenario states it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentSpec {
    /// Unique id, used in dialogues and outputs.
    pub id: u32,
    /// Role, e.g. `medical`, `delivery`, `surveillance`, `logistics`, `rescue`.
    #[serde(default = "default_role")]
    pub role: String,
    /// Free-text mission, stated in negotiation.
    #[serde(default)]
    pub mission: String,
    /// Start position (m).
    pub start: Vec2,
    /// Goal position (m).
    pub goal: Vec2,
    /// Maximum speed `v_max` (m/s).
    #[serde(default = "default_max_speed")]
    pub max_speed: f64,
    /// Radius `r` (m); 0 is a point mass, as in the paper.
    #[serde(default)]
    pub radius: f64,
    /// Initial true priority `rho > 0`. When absent it is drawn from the
    /// schedule's distribution with the run's seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub priority: Option<f64>,
}

fn default_role() -> String {
    "robot".into()
}

fn default_max_speed() -> f64 {
    2.0
}

/// An explicit priority change: agent `agent` takes priority `priority` at
/// time `t`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorityChange {
    /// Simulated time of the change (s).
    pub t: f64,
    /// Id of the agent whose priority changes.
    pub agent: u32,
    /// Its new true priority (> 0).
    pub priority: f64,
}

/// How true priorities are drawn and changed (method.md section 8,
/// `[priorities]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PrioritySchedule {
    /// Mean of the normal distribution priorities are drawn from.
    pub mean: f64,
    /// Its standard deviation.
    pub std_dev: f64,
    /// Drawn priorities are clamped to at least this.
    pub min: f64,
    /// At this time every agent's priority is drawn anew (s); none if absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub redraw_at: Option<f64>,
    /// Explicit changes, applied after any redraw at the same time.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub changes: Vec<PriorityChange>,
}

impl Default for PrioritySchedule {
    fn default() -> Self {
        Self {
            mean: 3.0,
            std_dev: 1.0,
            min: 0.1,
            redraw_at: None,
            changes: Vec::new(),
        }
    }
}

/// A whole scenario: world, agents, schedule and parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, shown in outputs.
    pub name: String,
    /// What the scenario is for.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// Time stepping and accounting.
    #[serde(default)]
    pub sim: SimParams,
    /// Conflict detection.
    #[serde(default)]
    pub conflict: ConflictParams,
    /// Negotiation protocol.
    #[serde(default)]
    pub negotiation: NegotiationParams,
    /// Priority distribution and schedule.
    #[serde(default)]
    pub priorities: PrioritySchedule,
    /// Circular obstacles.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<Obstacle>,
    /// Walls with gaps.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub walls: Vec<Wall>,
    /// Per-planner parameter overrides, `[planner.<name>]`; each planner
    /// reads its own table with [`Scenario::planner_params`].
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub planner: BTreeMap<String, toml::Table>,
    /// The robots.
    pub agents: Vec<AgentSpec>,
    /// Where the scenario came from, for error messages.
    #[serde(skip)]
    pub origin: Origin,
}

/// Where a scenario came from.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Origin {
    /// Built in code.
    #[default]
    Code,
    /// A built-in preset.
    Preset(String),
    /// Another origin with `--set` overrides applied (no line numbers: the
    /// values no longer match the file's text).
    Overridden(String),
    /// A TOML file (path as given) with its text, kept to locate errors.
    File {
        /// Path as the user gave it.
        path: String,
        /// The file's text.
        source: String,
    },
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Origin::Code => write!(f, "scenario"),
            Origin::Preset(p) => write!(f, "preset `{p}`"),
            Origin::Overridden(o) => write!(f, "{o} with --set"),
            Origin::File { path, .. } => write!(f, "{path}"),
        }
    }
}

/// A scenario that could not be read or is not valid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}{}: {field}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct ScenarioError {
    /// The file or preset.
    pub origin: String,
    /// 1-based line in the file, when known.
    pub line: Option<usize>,
    /// The offending field, e.g. `agents[2].max_speed`.
    pub field: String,
    /// What is wrong, including the value.
    pub message: String,
}

/// One step of a field path.
#[derive(Debug, Clone, Copy)]
enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let shown = path.display().to_string();
        let source = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            origin: shown.clone(),
            line: None,
            field: "file".into(),
            message: format!("cannot read: {e}"),
        })?;
        Self::from_toml_str(&source, &shown)
    }

    /// Parses and validates scenario text; `path` names it in errors.
    pub fn from_toml_str(source: &str, path: &str) -> Result<Self, ScenarioError> {
        let mut s: Scenario = toml::from_str(source).map_err(|e| {
            let line = e.span().map(|r| line_of(source, r.start));
            let message = e.message().trim().replace('\n', " ");
            ScenarioError {
                origin: path.to_string(),
                line,
                field: field_of_parse_error(source, e.span()),
                message,
            }
        })?;
        s.origin = Origin::File {
            path: path.to_string(),
            source: source.to_string(),
        };
        s.validate()?;
        Ok(s)
    }

    /// A copy with `key=value` overrides applied, e.g.
    /// `conflict.distance=4` or `planner.faca.k_r=1.5`. Values are TOML
    /// (`true`, `2.5`, `[0, 1]`, `"text"`); a bare word is taken as a string.
    /// The result is validated like a file.
    pub fn with_overrides(&self, overrides: &[String]) -> Result<Scenario, ScenarioError> {
        if overrides.is_empty() {
            return Ok(self.clone());
        }
        let err = |field: &str, message: String| ScenarioError {
            origin: "--set".into(),
            line: None,
            field: field.to_string(),
            message,
        };
        let mut doc = toml::Table::try_from(self)
            .map_err(|e| err("scenario", format!("cannot serialise: {e}")))?;
        for o in overrides {
            let Some((key, raw)) = o.split_once('=') else {
                return Err(err(o, "expected KEY=VALUE".into()));
            };
            let key = key.trim();
            let value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
                .ok()
                .and_then(|mut t| t.remove("v"))
                .unwrap_or_else(|| toml::Value::String(raw.trim().to_string()));
            let parts: Vec<&str> = key.split('.').collect();
            if parts.iter().any(|p| p.is_empty()) {
                return Err(err(key, "empty key segment".into()));
            }
            let mut table = &mut doc;
            for part in &parts[..parts.len() - 1] {
                let entry = table
                    .entry(part.to_string())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                table = match entry {
                    toml::Value::Table(t) => t,
                    _ => return Err(err(key, format!("`{part}` is not a table"))),
                };
            }
            table.insert(parts[parts.len() - 1].to_string(), value);
        }
        let text = toml::to_string(&doc).map_err(|e| err("scenario", e.to_string()))?;
        let mut out: Scenario = toml::from_str(&text)
            .map_err(|e| err(&overrides.join(" "), e.message().trim().replace('\n', " ")))?;
        out.origin = Origin::Overridden(self.origin.to_string());
        out.validate()?;
        Ok(out)
    }

    /// The scenario as TOML text (what `faca scenario` prints).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise scenario: {e}\n"))
    }

    /// Deserialises the `[planner.<name>]` table into `T`, or `T::default()`
    /// when the scenario has none. Unknown fields and bad values are errors
    /// that name the field.
    pub fn planner_params<T: DeserializeOwned + Default>(
        &self,
        name: &str,
    ) -> Result<T, ScenarioError> {
        let Some(table) = self.planner.get(name) else {
            return Ok(T::default());
        };
        table.clone().try_into().map_err(|e: toml::de::Error| {
            let message = e.message().trim().replace('\n', " ");
            let key = message
                .split('`')
                .nth(1)
                .filter(|k| table.contains_key(*k))
                .map(str::to_string);
            let field = match &key {
                Some(k) => format!("planner.{name}.{k}"),
                None => format!("planner.{name}"),
            };
            let path = [Seg::Key("planner"), Seg::Key(name)];
            self.error_at(&path, key.as_deref(), field, message)
        })
    }

    /// An error about field `field` of `[planner.<name>]`, located in the
    /// file when the scenario came from one.
    pub fn planner_error(&self, name: &str, field: &str, message: String) -> ScenarioError {
        let path = [Seg::Key("planner"), Seg::Key(name)];
        self.error_at(
            &path,
            Some(field),
            format!("planner.{name}.{field}"),
            message,
        )
    }

    fn error_at(
        &self,
        path: &[Seg<'_>],
        key: Option<&str>,
        field: String,
        message: String,
    ) -> ScenarioError {
        let line = match &self.origin {
            Origin::File { source, .. } => locate(source, path, key),
            _ => None,
        };
        ScenarioError {
            origin: self.origin.to_string(),
            line,
            field,
            message,
        }
    }

    /// Checks every value a run depends on, returning the first problem.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let top = |section: &'static str, key: &'static str, msg: String| {
            self.error_at(
                &[Seg::Key(section)],
                Some(key),
                format!("{section}.{key}"),
                msg,
            )
        };
        let sim = &self.sim;
        positive(sim.dt).map_err(|m| top("sim", "dt", m))?;
        positive(sim.time_limit).map_err(|m| top("sim", "time_limit", m))?;
        if sim.time_limit / sim.dt > 1e8 {
            return Err(top(
                "sim",
                "time_limit",
                format!(
                    "time_limit / dt = {:.3e} steps is more than 1e8",
                    sim.time_limit / sim.dt
                ),
            ));
        }
        positive(sim.goal_tolerance).map_err(|m| top("sim", "goal_tolerance", m))?;
        non_negative(sim.collision_distance).map_err(|m| top("sim", "collision_distance", m))?;
        if sim.collision_distance <= 0.0 && self.agents.iter().any(|a| a.radius <= 0.0) {
            return Err(top(
                "sim",
                "collision_distance",
                format!(
                    "{}: point robots (radius 0) need a collision distance > 0",
                    sim.collision_distance
                ),
            ));
        }
        positive(sim.sensing_range).map_err(|m| top("sim", "sensing_range", m))?;
        positive(self.conflict.distance).map_err(|m| top("conflict", "distance", m))?;
        non_negative(self.conflict.horizon).map_err(|m| top("conflict", "horizon", m))?;
        let neg = &self.negotiation;
        non_negative(neg.message_latency).map_err(|m| top("negotiation", "message_latency", m))?;
        non_negative(neg.retry_after).map_err(|m| top("negotiation", "retry_after", m))?;
        if neg.max_turns < 2 {
            return Err(top(
                "negotiation",
                "max_turns",
                format!(
                    "{} is too few: a dialogue needs at least 2 turns",
                    neg.max_turns
                ),
            ));
        }
        let pr = &self.priorities;
        finite(pr.mean).map_err(|m| top("priorities", "mean", m))?;
        non_negative(pr.std_dev).map_err(|m| top("priorities", "std_dev", m))?;
        positive(pr.min).map_err(|m| top("priorities", "min", m))?;
        if let Some(t) = pr.redraw_at {
            non_negative(t).map_err(|m| top("priorities", "redraw_at", m))?;
        }

        self.validate_geometry()?;
        self.validate_agents()?;

        let ids: HashSet<u32> = self.agents.iter().map(|a| a.id).collect();
        for (k, c) in pr.changes.iter().enumerate() {
            let at = |key: &'static str, msg: String| {
                self.error_at(
                    &[Seg::Key("priorities")],
                    Some(key),
                    format!("priorities.changes[{k}].{key}"),
                    msg,
                )
            };
            non_negative(c.t).map_err(|m| at("t", m))?;
            positive(c.priority).map_err(|m| at("priority", m))?;
            if !ids.contains(&c.agent) {
                return Err(at(
                    "agent",
                    format!("{} is not the id of any agent", c.agent),
                ));
            }
        }
        Ok(())
    }

    fn validate_geometry(&self) -> Result<(), ScenarioError> {
        for (k, o) in self.obstacles.iter().enumerate() {
            let at = |key: &'static str, msg: String| {
                self.error_at(
                    &[Seg::Key("obstacles"), Seg::Index(k)],
                    Some(key),
                    format!("obstacles[{k}].{key}"),
                    msg,
                )
            };
            finite_point(o.center).map_err(|m| at("center", m))?;
            positive(o.radius).map_err(|m| at("radius", m))?;
        }
        for (k, w) in self.walls.iter().enumerate() {
            let at = |key: &'static str, msg: String| {
                self.error_at(
                    &[Seg::Key("walls"), Seg::Index(k)],
                    Some(key),
                    format!("walls[{k}].{key}"),
                    msg,
                )
            };
            finite_point(w.from).map_err(|m| at("from", m))?;
            finite_point(w.to).map_err(|m| at("to", m))?;
            let line = w.line();
            let len = line.length();
            if len <= 1e-9 {
                return Err(at(
                    "to",
                    format!("{} equals `from`: a wall needs length", fmt_point(w.to)),
                ));
            }
            for (g, gap) in w.gaps.iter().enumerate() {
                let gat = |key: &'static str, msg: String| {
                    self.error_at(
                        &[Seg::Key("walls"), Seg::Index(k)],
                        Some(key),
                        format!("walls[{k}].gaps[{g}].{key}"),
                        msg,
                    )
                };
                finite_point(gap.center).map_err(|m| gat("center", m))?;
                positive(gap.width).map_err(|m| gat("width", m))?;
                let off = line.side(gap.center).abs();
                if off > 1e-6 * len.max(1.0) {
                    return Err(gat(
                        "center",
                        format!("{} is {off:.3} m off the wall line", fmt_point(gap.center)),
                    ));
                }
                let along = (gap.center - w.from).dot(line.direction());
                if along - gap.width / 2.0 < -1e-9 || along + gap.width / 2.0 > len + 1e-9 {
                    return Err(gat(
                        "width",
                        format!("{}: the gap reaches past the end of the wall", gap.width),
                    ));
                }
            }
            let iv = w.gap_intervals();
            if iv.windows(2).any(|p| p[1].0 < p[0].1) {
                return Err(at("gaps", "two gaps overlap".into()));
            }
        }
        Ok(())
    }

    fn validate_agents(&self) -> Result<(), ScenarioError> {
        if self.agents.is_empty() {
            return Err(self.error_at(
                &[],
                Some("agents"),
                "agents".into(),
                "0 agents: a scenario needs at least one".into(),
            ));
        }
        let world = crate::world::StaticWorld::new(self.obstacles.clone(), self.walls.clone());
        let mut seen = HashSet::new();
        for (k, a) in self.agents.iter().enumerate() {
            let at = |key: &'static str, msg: String| {
                self.error_at(
                    &[Seg::Key("agents"), Seg::Index(k)],
                    Some(key),
                    format!("agents[{k}].{key}"),
                    msg,
                )
            };
            if !seen.insert(a.id) {
                return Err(at("id", format!("{} is used by another agent", a.id)));
            }
            finite_point(a.start).map_err(|m| at("start", m))?;
            finite_point(a.goal).map_err(|m| at("goal", m))?;
            positive(a.max_speed).map_err(|m| at("max_speed", m))?;
            non_negative(a.radius).map_err(|m| at("radius", m))?;
            if let Some(p) = a.priority {
                positive(p).map_err(|m| at("priority", m))?;
            }
            for (key, p) in [("start", a.start), ("goal", a.goal)] {
                for (oi, o) in self.obstacles.iter().enumerate() {
                    if (p - o.center).length() < o.radius + a.radius {
                        return Err(at(
                            key,
                            format!("{} lies inside obstacles[{oi}]", fmt_point(p)),
                        ));
                    }
                }
                if world
                    .solid_segments()
                    .iter()
                    .any(|s| s.distance(p) < a.radius.max(1e-9))
                {
                    return Err(at(key, format!("{} lies on a wall", fmt_point(p))));
                }
            }
        }
        self.check_overlaps(|a| a.start, "start", "start on the same spot")?;
        self.check_overlaps(|a| a.goal, "goal", "share a goal")?;
        Ok(())
    }

    /// Refuses two agents whose discs (or, for points, whose collision
    /// distance) overlap at the given position. Grid-based: no O(N^2) scan.
    fn check_overlaps(
        &self,
        pos: impl Fn(&AgentSpec) -> Vec2,
        key: &'static str,
        what: &str,
    ) -> Result<(), ScenarioError> {
        let ps: Vec<Vec2> = self.agents.iter().map(&pos).collect();
        let r_max = self.agents.iter().map(|a| a.radius).fold(0.0, f64::max);
        let reach = (2.0 * r_max).max(self.sim.collision_distance).max(1e-9);
        let mut grid = Grid::new();
        grid.rebuild(&ps, |_| true, reach);
        for (i, a) in self.agents.iter().enumerate() {
            let mut clash = None;
            grid.for_each_within(&ps, ps[i], reach, |j, d2| {
                let b = &self.agents[j];
                let thr = (a.radius + b.radius).max(self.sim.collision_distance);
                if j < i && clash.is_none() && d2 < thr * thr {
                    clash = Some(j);
                }
            });
            if let Some(j) = clash {
                let b = &self.agents[j];
                return Err(self.error_at(
                    &[Seg::Key("agents"), Seg::Index(i)],
                    Some(key),
                    format!("agents[{i}].{key}"),
                    format!(
                        "{}: agents {} and {} {what} (closer than their collision distance)",
                        fmt_point(ps[i]),
                        b.id,
                        a.id
                    ),
                ));
            }
        }
        Ok(())
    }
}

fn fmt_point(p: Vec2) -> String {
    format!("[{}, {}]", p.x, p.y)
}

fn finite(x: f64) -> Result<(), String> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(format!("{x} is not a finite number"))
    }
}

fn positive(x: f64) -> Result<(), String> {
    finite(x)?;
    if x > 0.0 {
        Ok(())
    } else {
        Err(format!("{x} must be greater than 0"))
    }
}

fn non_negative(x: f64) -> Result<(), String> {
    finite(x)?;
    if x >= 0.0 {
        Ok(())
    } else {
        Err(format!("{x} must not be negative"))
    }
}

fn finite_point(p: Vec2) -> Result<(), String> {
    if p.is_finite() {
        Ok(())
    } else {
        Err(format!("{} is not a finite point", fmt_point(p)))
    }
}

/// 1-based line of byte offset `at`.
fn line_of(source: &str, at: usize) -> usize {
    source[..at.min(source.len())].matches('\n').count() + 1
}

/// A best-effort field name for a parse error: the key on the error's line.
fn field_of_parse_error(source: &str, span: Option<Range<usize>>) -> String {
    let Some(span) = span else {
        return "file".into();
    };
    let start = source[..span.start.min(source.len())]
        .rfind('\n')
        .map_or(0, |i| i + 1);
    let line = source[start..].lines().next().unwrap_or("");
    let text = &source[span.start.min(source.len())..span.end.min(source.len())];
    if let Some((key, _)) = line.split_once('=') {
        let key = key.trim().trim_start_matches(['{', ',', ' ']);
        if !key.is_empty() && !key.starts_with('[') {
            return key
                .rsplit([',', '{'])
                .next()
                .unwrap_or(key)
                .trim()
                .to_string();
        }
    }
    let t = text.trim();
    if t.is_empty() {
        "file".into()
    } else {
        t.chars().take(40).collect()
    }
}

/// Top-level spans of the scenario's tables, to place validation errors.
#[derive(Deserialize)]
struct Probe {
    #[serde(default)]
    agents: Vec<toml::Spanned<toml::Table>>,
    #[serde(default)]
    obstacles: Vec<toml::Spanned<toml::Table>>,
    #[serde(default)]
    walls: Vec<toml::Spanned<toml::Table>>,
    #[serde(default)]
    sim: Option<toml::Spanned<toml::Table>>,
    #[serde(default)]
    conflict: Option<toml::Spanned<toml::Table>>,
    #[serde(default)]
    negotiation: Option<toml::Spanned<toml::Table>>,
    #[serde(default)]
    priorities: Option<toml::Spanned<toml::Table>>,
    #[serde(default)]
    planner: BTreeMap<String, toml::Spanned<toml::Table>>,
}

/// The line of `key` inside the table at `path`, or of the table itself.
fn locate(source: &str, path: &[Seg<'_>], key: Option<&str>) -> Option<usize> {
    let probe: Probe = toml::from_str(source).ok()?;
    let list = |name: &str| match name {
        "agents" => Some(&probe.agents),
        "obstacles" => Some(&probe.obstacles),
        "walls" => Some(&probe.walls),
        _ => None,
    };
    let span = match path {
        [Seg::Key(name), Seg::Index(i), ..] => list(name)?.get(*i)?.span(),
        [Seg::Key("planner"), Seg::Key(name), ..] => probe.planner.get(*name)?.span(),
        [Seg::Key(name), ..] => match *name {
            "sim" => probe.sim.as_ref()?.span(),
            "conflict" => probe.conflict.as_ref()?.span(),
            "negotiation" => probe.negotiation.as_ref()?.span(),
            "priorities" => probe.priorities.as_ref()?.span(),
            "agents" => probe.agents.first()?.span(),
            _ => return None,
        },
        [] => 0..source.len(),
        _ => return None,
    };
    // A `[header]` table's span is its header only: its body runs to the
    // next header.
    let mut end = span.end;
    if source[span.clone()].trim_start().starts_with('[') {
        let body = &source[span.end..];
        let mut at = 0;
        end = source.len();
        for line in body.split_inclusive('\n') {
            if at > 0 && line.trim_start().starts_with('[') {
                end = span.end + at;
                break;
            }
            at += line.len();
        }
    }
    let text = &source[span.start..end];
    if let Some(key) = key {
        let mut offset = span.start;
        for line in text.split_inclusive('\n') {
            if key_on_line(line, key) {
                return Some(line_of(source, offset));
            }
            offset += line.len();
        }
    }
    (!path.is_empty()).then(|| line_of(source, span.start))
}

fn key_on_line(line: &str, key: &str) -> bool {
    let bytes = line.as_bytes();
    line.match_indices(key).any(|(i, _)| {
        let before = line[..i].trim_end();
        let after = line[i + key.len()..].trim_start();
        let boundary = before.is_empty() || before.ends_with(['{', ',']);
        let word_end = bytes
            .get(i + key.len())
            .is_none_or(|c| !(c.is_ascii_alphanumeric() || *c == b'_'));
        boundary && word_end && after.starts_with('=')
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = r#"
name = "t"

[[agents]]
id = 0
start = [-5, 0]
goal = [5, 0]

[[agents]]
id = 1
start = [5, 0]
goal = [-5, 0]
max_speed = 1.5
"#;

    #[test]
    fn parses_a_minimal_file_with_defaults() {
        let s = Scenario::from_toml_str(OK, "t.toml").expect("valid");
        assert_eq!(s.agents.len(), 2);
        assert_eq!(s.agents[0].max_speed, 2.0);
        assert_eq!(s.sim, SimParams::default());
    }

    #[test]
    fn negative_speed_names_file_line_field_and_value() {
        let src = OK.replace("max_speed = 1.5", "max_speed = -1.5");
        let e = Scenario::from_toml_str(&src, "t.toml").expect_err("invalid");
        assert_eq!(e.line, Some(13));
        assert_eq!(e.field, "agents[1].max_speed");
        let shown = e.to_string();
        assert!(
            shown.starts_with("t.toml:13: agents[1].max_speed:"),
            "{shown}"
        );
        assert!(shown.contains("-1.5"), "{shown}");
    }

    #[test]
    fn unknown_field_is_refused_with_its_line() {
        let src = OK.replace("max_speed = 1.5", "max_sped = 1.5");
        let e = Scenario::from_toml_str(&src, "t.toml").expect_err("invalid");
        assert_eq!(e.line, Some(13));
        assert!(e.to_string().contains("max_sped"), "{e}");
    }

    #[test]
    fn overrides_set_nested_fields_and_are_validated() {
        let s = Scenario::from_toml_str(OK, "t.toml").expect("valid");
        let o = s
            .with_overrides(&["conflict.distance=4".into(), "planner.faca.k_r=1.5".into()])
            .expect("valid overrides");
        assert_eq!(o.conflict.distance, 4.0);
        assert_eq!(o.planner["faca"]["k_r"].as_float(), Some(1.5));
        let bad = s
            .with_overrides(&["sim.dt=-1".into()])
            .expect_err("negative dt");
        assert!(bad.to_string().contains("sim.dt"), "{bad}");
        assert!(s.with_overrides(&["sim.nope=1".into()]).is_err());
    }

    #[test]
    fn round_trips_through_toml() {
        let s = Scenario::from_toml_str(OK, "t.toml").expect("valid");
        let again = Scenario::from_toml_str(&s.to_toml(), "t.toml").expect("valid");
        assert_eq!(s.agents, again.agents);
        assert_eq!(s.sim, again.sim);
    }
}
