//! The paper's own numbers and claims, kept as data
//! (`experiments/paper-numbers.toml`) and set beside ours in the report.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::ExperimentError;

/// The paper's numbers and claims.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperNumbers {
    /// Where the numbers come from.
    #[serde(default)]
    pub source: String,
    /// Values, by table, row, metric and robot count.
    #[serde(default)]
    pub value: Vec<PaperValue>,
    /// Claims made in the text.
    #[serde(default)]
    pub claim: Vec<Claim>,
}

/// One number of one of the paper's tables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperValue {
    /// Table id, as in the experiment file.
    pub table: String,
    /// Row label, as in the experiment file.
    pub row: String,
    /// Metric, by its run name.
    pub metric: String,
    /// Robot count.
    pub agents: usize,
    /// The paper's value.
    pub value: f64,
}

/// A cell of a table, by table id, row label and robot count.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellRef {
    /// Table id.
    pub table: String,
    /// Row label.
    pub row: String,
    /// Robot count.
    pub agents: usize,
}

/// How a claim is checked against our means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClaimKind {
    /// `mean(a) / mean(b) >= value`.
    RatioAtLeast,
    /// `100 (mean(a) - mean(b)) / mean(a) >= value`: `b` is that much lower.
    PercentLowerAtLeast,
    /// `100 (mean(b) - mean(a)) / mean(a) >= value`: `b` is that much higher.
    PercentHigherAtLeast,
    /// `mean(a) >= value` (a rate: a boolean metric's mean).
    RateAtLeast,
    /// `mean(a) <= value`.
    RateAtMost,
}

/// A claim of the paper's text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Claim {
    /// The claim, in the paper's words.
    pub text: String,
    /// Where the paper makes it.
    pub source: String,
    /// How it is checked.
    pub kind: ClaimKind,
    /// The metric compared.
    pub metric: String,
    /// First cell.
    pub a: CellRef,
    /// Second cell, for comparisons.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b: Option<CellRef>,
    /// The threshold.
    pub value: f64,
    /// How the paper's setting was mapped to ours, when it had to be.
    #[serde(default)]
    pub note: String,
}

impl PaperNumbers {
    /// Reads the numbers file.
    pub fn from_file(path: &Path) -> Result<Self, ExperimentError> {
        let text = std::fs::read_to_string(path).map_err(|source| ExperimentError::Io {
            path: path.display().to_string(),
            source,
        })?;
        toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            ExperimentError::Spec(crate::SpecError {
                file: path.display().to_string(),
                line,
                message: e.message().trim().replace('\n', " "),
            })
        })
    }

    /// The paper's value for a table cell and metric, if it has one.
    pub fn lookup(&self, table: &str, row: &str, metric: &str, agents: usize) -> Option<f64> {
        self.value
            .iter()
            .find(|v| v.table == table && v.row == row && v.metric == metric && v.agents == agents)
            .map(|v| v.value)
    }
}
