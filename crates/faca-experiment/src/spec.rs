//! Experiment files (TOML): named grids and tables of cells.
//!
//! ```toml
//! name = "small"
//! seeds = 3
//!
//! [[grid]]                       # the cartesian product of its lists
//! scenarios = ["free", "gap"]    # preset names, or scenario files (relative to this file)
//! agents = [4]                   # robots, for presets
//! planners = ["faca", "orca"]
//! negotiators = ["rule"]
//! set = [[], ["planner.faca.k_r=1.0"]]   # override sets (each a list of KEY=VALUE)
//!
//! [[table]]                      # rows of cells, for the report
//! id = "I"
//! title = "FACA under constraints"
//! agents = [4, 8]
//! metrics = ["ttg_mean", "mmd", "flow_rate"]
//! rows = [
//!   { label = "With LLM, Small Gap only", scenario = "gap", planner = "faca", negotiator = "rule" },
//! ]
//! ```

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use faca_core::presets::Preset;
use faca_planners::PlannerKind;

/// An experiment file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSpec {
    /// Name, shown in the report.
    pub name: String,
    /// What it is for.
    #[serde(default)]
    pub description: String,
    /// Seeds per cell: `0..seeds`.
    pub seeds: u64,
    /// The paper's own numbers and claims (a file relative to this one),
    /// shown beside ours in the report.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper: Option<String>,
    /// Grids of cells.
    #[serde(default)]
    pub grid: Vec<Grid>,
    /// Tables of cells, rebuilt in the report.
    #[serde(default)]
    pub table: Vec<Table>,
}

/// A cartesian product of cells.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// Presets or scenario files.
    pub scenarios: Vec<String>,
    /// Robot counts (presets only; ignored for files).
    #[serde(default = "default_agents")]
    pub agents: Vec<usize>,
    /// Planner names.
    pub planners: Vec<String>,
    /// Negotiator names.
    #[serde(default = "default_negotiators")]
    pub negotiators: Vec<String>,
    /// Override sets: each is a list of `KEY=VALUE` as for `faca run --set`.
    #[serde(default = "default_sets")]
    pub set: Vec<Vec<String>>,
}

fn default_agents() -> Vec<usize> {
    vec![8]
}

fn default_negotiators() -> Vec<String> {
    vec!["rule".into()]
}

fn default_sets() -> Vec<Vec<String>> {
    vec![Vec::new()]
}

/// A table of the report: rows of cells at several robot counts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table {
    /// Short id, e.g. `I`; paper values refer to it.
    pub id: String,
    /// Title.
    pub title: String,
    /// Robot counts, the table's column groups.
    pub agents: Vec<usize>,
    /// Metrics shown, by their run names (`ttg_mean`, `mmd`, `flow_rate`, ...).
    pub metrics: Vec<String>,
    /// Rows.
    pub rows: Vec<Row>,
}

/// One row of a table: a cell at each of the table's robot counts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Row {
    /// Row label; paper values refer to it.
    pub label: String,
    /// Preset or scenario file.
    pub scenario: String,
    /// Planner name.
    pub planner: String,
    /// Negotiator name.
    pub negotiator: String,
    /// Overrides.
    #[serde(default)]
    pub set: Vec<String>,
    /// True for rows the paper does not have (e.g. ORCA).
    #[serde(default)]
    pub extra: bool,
}

/// What one cell runs (without the seed).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct CellKey {
    /// Preset name or scenario file, as written.
    pub scenario: String,
    /// Robots (0 for scenario files, whose count is their own).
    pub agents: usize,
    /// Planner.
    pub planner: String,
    /// Negotiator.
    pub negotiator: String,
    /// Overrides, `;`-joined.
    pub overrides: String,
}

/// A problem with an experiment file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct SpecError {
    /// The file.
    pub file: String,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl ExperimentSpec {
    /// Reads and checks an experiment file.
    pub fn from_file(path: &Path) -> Result<Self, SpecError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SpecError {
            file: file.clone(),
            line: None,
            message: format!("cannot read: {e}"),
        })?;
        Self::from_toml_str(&text, &file)
    }

    /// Parses and checks experiment text; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, SpecError> {
        let spec: ExperimentSpec = toml::from_str(text).map_err(|e| SpecError {
            file: file.into(),
            line: e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1),
            message: e.message().trim().replace('\n', " "),
        })?;
        spec.check().map_err(|message| SpecError {
            file: file.into(),
            line: None,
            message,
        })?;
        Ok(spec)
    }

    fn check(&self) -> Result<(), String> {
        if self.seeds == 0 {
            return Err("seeds = 0: an experiment needs at least one seed".into());
        }
        if self.grid.is_empty() && self.table.is_empty() {
            return Err("no [[grid]] and no [[table]]: nothing to run".into());
        }
        for key in self.cells() {
            if let Ok(p) = key.scenario.parse::<Preset>() {
                if key.agents == 0 || key.agents > p.max_agents() {
                    return Err(format!(
                        "scenario `{}` with {} agents: the preset holds 1 to {}",
                        key.scenario,
                        key.agents,
                        p.max_agents()
                    ));
                }
            } else if !key.scenario.ends_with(".toml") {
                return Err(format!(
                    "scenario `{}` is neither a preset (free, obstacle, gap, circle) nor a .toml file",
                    key.scenario
                ));
            }
            key.planner.parse::<PlannerKind>()?;
            if !["none", "rule"].contains(&key.negotiator.as_str()) {
                return Err(format!(
                    "negotiator `{}` (expected none or rule)",
                    key.negotiator
                ));
            }
        }
        let mut ids = BTreeSet::new();
        for t in &self.table {
            if !ids.insert(&t.id) {
                return Err(format!("two tables have id `{}`", t.id));
            }
            for m in &t.metrics {
                if !crate::METRICS.contains(&m.as_str()) {
                    return Err(format!("table {}: unknown metric `{m}`", t.id));
                }
            }
        }
        Ok(())
    }

    /// Every distinct cell, in a fixed order (grids first, then tables).
    pub fn cells(&self) -> Vec<CellKey> {
        let mut seen = BTreeSet::new();
        let mut out = Vec::new();
        let mut push = |k: CellKey| {
            if seen.insert(k.clone()) {
                out.push(k);
            }
        };
        for g in &self.grid {
            for scenario in &g.scenarios {
                let is_file = scenario.parse::<Preset>().is_err();
                let counts: Vec<usize> = if is_file { vec![0] } else { g.agents.clone() };
                for &agents in &counts {
                    for planner in &g.planners {
                        for negotiator in &g.negotiators {
                            for set in &g.set {
                                push(CellKey {
                                    scenario: scenario.clone(),
                                    agents,
                                    planner: planner.clone(),
                                    negotiator: negotiator.clone(),
                                    overrides: set.join(";"),
                                });
                            }
                        }
                    }
                }
            }
        }
        for t in &self.table {
            for r in &t.rows {
                for &agents in &t.agents {
                    push(row_cell(r, agents));
                }
            }
        }
        out
    }
}

/// The cell of `row` at `agents` robots.
pub fn row_cell(row: &Row, agents: usize) -> CellKey {
    let is_file = row.scenario.parse::<Preset>().is_err();
    CellKey {
        scenario: row.scenario.clone(),
        agents: if is_file { 0 } else { agents },
        planner: row.planner.clone(),
        negotiator: row.negotiator.clone(),
        overrides: row.set.join(";"),
    }
}

/// Where a scenario file named in an experiment lives.
pub fn scenario_path(experiment_dir: &Path, scenario: &str) -> PathBuf {
    experiment_dir.join(scenario)
}
