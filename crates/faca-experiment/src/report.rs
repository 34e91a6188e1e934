//! Per-cell summaries and the Markdown report.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::paper::{CellRef, Claim, ClaimKind, PaperNumbers};
use crate::spec::{CellKey, ExperimentSpec, row_cell};
use crate::{ExperimentError, METRICS, RunRecord, Stat};

/// One cell's summary over its seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellSummary {
    /// The cell.
    pub key: CellKey,
    /// Runs in the summary.
    pub runs: usize,
    /// Share of runs with status `success`.
    pub success_rate: f64,
    /// Runs per status.
    pub statuses: BTreeMap<String, usize>,
    /// Robot-robot collisions, summed over runs.
    pub collisions: usize,
    /// Each metric over the runs where it is defined.
    pub metrics: BTreeMap<String, Stat>,
}

/// Summarises `records` per cell, in the experiment's cell order.
pub fn summarise(spec: &ExperimentSpec, records: &[RunRecord]) -> Vec<CellSummary> {
    let mut by_cell: BTreeMap<&CellKey, Vec<&RunRecord>> = BTreeMap::new();
    for r in records {
        by_cell.entry(&r.key).or_default().push(r);
    }
    let mut out = Vec::new();
    for key in spec.cells() {
        let Some(rs) = by_cell.get(&key) else {
            continue;
        };
        let mut statuses = BTreeMap::new();
        for r in rs {
            *statuses.entry(r.status.clone()).or_insert(0) += 1;
        }
        let metrics = METRICS
            .iter()
            .filter_map(|m| {
                let v: Vec<f64> = rs.iter().filter_map(|r| r.metric(m)).collect();
                Stat::of(&v).map(|s| (m.to_string(), s))
            })
            .collect();
        out.push(CellSummary {
            runs: rs.len(),
            success_rate: statuses.get("success").copied().unwrap_or(0) as f64 / rs.len() as f64,
            collisions: rs
                .iter()
                .filter_map(|r| r.metrics.as_ref().map(|m| m.collisions))
                .sum(),
            statuses,
            metrics,
            key,
        });
    }
    out
}

/// Writes `summary.csv`: a row per cell, mean/std/ci95/n per metric.
pub fn write_summary_csv(cells: &[CellSummary], path: &Path) -> Result<(), ExperimentError> {
    let err = |e: csv::Error| ExperimentError::Other(format!("{}: {e}", path.display()));
    let mut w = csv::Writer::from_path(path).map_err(err)?;
    let mut header: Vec<String> = [
        "scenario",
        "agents",
        "planner",
        "negotiator",
        "overrides",
        "runs",
        "success_rate",
        "collisions",
    ]
    .map(String::from)
    .to_vec();
    for m in METRICS {
        for s in ["mean", "std", "ci95", "n"] {
            header.push(format!("{m}_{s}"));
        }
    }
    w.write_record(&header).map_err(err)?;
    for c in cells {
        let mut row = vec![
            c.key.scenario.clone(),
            c.key.agents.to_string(),
            c.key.planner.clone(),
            c.key.negotiator.clone(),
            c.key.overrides.clone(),
            c.runs.to_string(),
            format!("{}", c.success_rate),
            c.collisions.to_string(),
        ];
        for m in METRICS {
            match c.metrics.get(m) {
                Some(s) => row.extend([
                    format!("{}", s.mean),
                    format!("{}", s.std),
                    format!("{}", s.ci95),
                    s.n.to_string(),
                ]),
                None => row.extend([String::new(), String::new(), String::new(), "0".into()]),
            }
        }
        w.write_record(&row).map_err(err)?;
    }
    w.flush().map_err(|source| ExperimentError::Io {
        path: path.display().to_string(),
        source,
    })
}

fn cell_of<'a>(
    spec: &ExperimentSpec,
    cells: &'a [CellSummary],
    r: &CellRef,
) -> Option<&'a CellSummary> {
    let table = spec.table.iter().find(|t| t.id == r.table)?;
    let row = table.rows.iter().find(|x| x.label == r.row)?;
    let key = row_cell(row, r.agents);
    cells.iter().find(|c| c.key == key)
}

fn metric_label(m: &str) -> &str {
    match m {
        "ttg_mean" => "TTG (s)",
        "mmd" => "MMD (m)",
        "flow_rate" => "FR",
        "makespan" => "makespan (s)",
        "priority_order_match" => "priority order",
        other => other,
    }
}

fn fmt_stat(m: &str, s: Option<&Stat>) -> String {
    match s {
        None => "-".into(),
        Some(s) if m == "priority_order_match" || m == "success" => {
            format!("{:.0}%", 100.0 * s.mean)
        }
        Some(s) => format!("{:.2} ± {:.2}", s.mean, s.ci95),
    }
}

/// The report: the tables with the paper's values beside ours, the
/// claims, and what failed.
pub fn markdown(
    spec: &ExperimentSpec,
    cells: &[CellSummary],
    records: &[RunRecord],
    paper: Option<&PaperNumbers>,
) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# {}\n", spec.name);
    if !spec.description.is_empty() {
        let _ = writeln!(md, "{}\n", spec.description);
    }
    let mut statuses: BTreeMap<&str, usize> = BTreeMap::new();
    for r in records {
        *statuses.entry(r.status.as_str()).or_insert(0) += 1;
    }
    let _ = writeln!(
        md,
        "{} runs ({} seeds per cell, {} cells): {}.\n",
        records.len(),
        spec.seeds,
        cells.len(),
        statuses
            .iter()
            .map(|(k, v)| format!("{v} {k}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        md,
        "Each cell shows our mean ± the half-width of its 95% confidence interval over the runs where the metric is defined, then the paper's value in parentheses. TTG and FR are defined only for runs in which every robot arrived; `[k/N]` gives the successful runs when not all were. A cell with a confidence interval of 0 does not depend on the seed (the seed only draws priorities, which move nothing without negotiation): its runs are one run repeated. Claims are checked with a 5% slack on ratios and percentages. The paper's absolute times imply speeds of tens of m/s, faca's robots go 2 m/s: compare ratios between rows, not absolute values.\n"
    );
    if let Some(p) = paper
        && !p.source.is_empty()
    {
        let _ = writeln!(md, "Paper values: {}.\n", p.source);
    }
    for t in &spec.table {
        let _ = writeln!(md, "## Table {}: {}\n", t.id, t.title);
        let mut head = String::from("| row |");
        let mut rule = String::from("| --- |");
        for m in &t.metrics {
            for n in &t.agents {
                let _ = write!(head, " {} n={n} |", metric_label(m));
                rule.push_str(" --- |");
            }
        }
        let _ = writeln!(md, "{head}\n{rule}");
        for row in &t.rows {
            let mut line = format!(
                "| {}{} |",
                row.label,
                if row.extra { " (not in the paper)" } else { "" }
            );
            for m in &t.metrics {
                for &n in &t.agents {
                    let key = row_cell(row, n);
                    let cell = cells.iter().find(|c| c.key == key);
                    let ours = fmt_stat(m, cell.and_then(|c| c.metrics.get(m)));
                    let ok = cell
                        .filter(|c| c.success_rate < 1.0)
                        .map(|c| {
                            format!(
                                " [{}/{}]",
                                c.statuses.get("success").copied().unwrap_or(0),
                                c.runs
                            )
                        })
                        .unwrap_or_default();
                    let theirs = paper
                        .and_then(|p| p.lookup(&t.id, &row.label, m, n))
                        .map(|v| format!(" ({v})"))
                        .unwrap_or_default();
                    let _ = write!(line, " {ours}{ok}{theirs} |");
                }
            }
            let _ = writeln!(md, "{line}");
        }
        md.push('\n');
    }
    if let Some(p) = paper
        && !p.claim.is_empty()
    {
        let _ = writeln!(md, "## The paper's claims against our numbers\n");
        for c in &p.claim {
            let _ = writeln!(
                md,
                "- **{}** ({}): {}",
                c.text,
                c.source,
                verdict(spec, cells, c)
            );
        }
        md.push('\n');
    }
    let failures: Vec<&RunRecord> = records
        .iter()
        .filter(|r| r.status == "panic" || r.status == "error")
        .collect();
    if !failures.is_empty() {
        let _ = writeln!(md, "## Runs that did not complete\n");
        for r in failures {
            let _ = writeln!(
                md,
                "- {} {} robots, {} / {} {}, seed {}: {}: {}",
                r.key.scenario,
                r.key.agents,
                r.key.planner,
                r.key.negotiator,
                r.key.overrides,
                r.seed,
                r.status,
                r.message.as_deref().unwrap_or("")
            );
        }
    }
    md
}

/// Ratios and percentages are allowed this relative slack (5%), the same
/// for every claim, since the paper rounds ("approximately 4x"); its own
/// tables give 3.36 for its "3.4x" and 2.59 for its "2.6x".
const TOLERANCE: f64 = 0.05;

/// Whether our numbers support `claim`, with the numbers.
fn verdict(spec: &ExperimentSpec, cells: &[CellSummary], claim: &Claim) -> String {
    let describe = |r: &CellRef| format!("Table {} \"{}\", n={}", r.table, r.row, r.agents);
    // (mean, runs where defined, successful runs, runs)
    let get = |r: &CellRef| -> Result<(Option<f64>, usize, usize, usize), String> {
        let cell = cell_of(spec, cells, r).ok_or_else(|| format!("{} was not run", describe(r)))?;
        let s = cell.metrics.get(&claim.metric);
        Ok((
            s.map(|s| s.mean),
            s.map_or(0, |s| s.n),
            cell.statuses.get("success").copied().unwrap_or(0),
            cell.runs,
        ))
    };
    let (a, na, oka, runs_a) = match get(&claim.a) {
        Ok(v) => v,
        Err(e) => return format!("cannot be checked: {e}"),
    };
    let b = match claim.b.as_ref().map(get) {
        Some(Ok(v)) => Some(v),
        Some(Err(e)) => return format!("cannot be checked: {e}"),
        None => None,
    };
    let cells_text = format!(
        "{}{}",
        describe(&claim.a),
        claim
            .b
            .as_ref()
            .map(|b| format!(" vs {}", describe(b)))
            .unwrap_or_default()
    );
    let note = if claim.note.is_empty() {
        String::new()
    } else {
        format!(". {}", claim.note)
    };
    // A time or flow rate that is undefined because a cell never finished.
    let (a, b) = match (a, b) {
        (Some(a), Some((Some(b), nb, okb, runs_b))) => {
            let mixed = if na != nb {
                format!("; means over {na} and {nb} runs")
            } else {
                String::new()
            };
            let _ = (okb, runs_b);
            (a, Some((b, mixed)))
        }
        (Some(a), None) => (a, None),
        (None, Some((Some(_), _, _, _)))
            if claim.kind == ClaimKind::RatioAtLeast && claim.metric == "ttg_mean" =>
        {
            return format!(
                "supported only in the limit: the slower cell never got every robot home ({oka} of {runs_a} runs), so no ratio exists ({cells_text}){note}"
            );
        }
        (_, Some((None, _, okb, runs_b))) => {
            return format!(
                "cannot be checked: {} has no value of {} ({okb} of {runs_b} runs succeeded) ({cells_text}){note}",
                claim.b.as_ref().map(describe).unwrap_or_default(),
                claim.metric
            );
        }
        (None, _) => {
            return format!(
                "cannot be checked: {} has no value of {} ({oka} of {runs_a} runs succeeded){note}",
                describe(&claim.a),
                claim.metric
            );
        }
    };
    let (ok, what) = match (claim.kind, b) {
        (ClaimKind::RatioAtLeast, Some((b, mixed))) => (
            a / b >= claim.value * (1.0 - TOLERANCE),
            format!("ratio {:.2}{mixed}", a / b),
        ),
        (ClaimKind::PercentLowerAtLeast, Some((b, mixed))) => {
            let p = 100.0 * (a - b) / a;
            (
                p >= claim.value * (1.0 - TOLERANCE),
                format!("{p:.1}% lower{mixed}"),
            )
        }
        (ClaimKind::PercentHigherAtLeast, Some((b, mixed))) => {
            let p = 100.0 * (b - a) / a;
            (
                p >= claim.value * (1.0 - TOLERANCE),
                format!("{p:.1}% higher{mixed}"),
            )
        }
        (ClaimKind::RateAtLeast, _) => (a >= claim.value, format!("{:.0}%", 100.0 * a)),
        (ClaimKind::RateAtMost, _) => (a <= claim.value, format!("{:.0}%", 100.0 * a)),
        _ => return "cannot be checked: the claim needs a second cell".into(),
    };
    format!(
        "{} (ours: {what}; {cells_text}){note}",
        if ok { "supported" } else { "not supported" }
    )
}

/// Bar charts of TTG, MMD and FR per planner and scenario, with 95%
/// confidence intervals, into `dir`; the files written.
pub fn charts(
    cells: &[CellSummary],
    dir: &Path,
) -> Result<Vec<std::path::PathBuf>, ExperimentError> {
    let stat = |c: &CellSummary, m: &str| {
        let s = c.metrics.get(m);
        faca_viz::MetricStat {
            mean: s.map(|s| s.mean),
            ci95: s.map(|s| s.ci95),
        }
    };
    let stats: Vec<faca_viz::CellStats> = cells
        .iter()
        .map(|c| {
            let negotiation = if c.key.negotiator == "none" {
                " w/o neg."
            } else {
                ""
            };
            let overrides = if c.key.overrides.is_empty() {
                String::new()
            } else {
                format!(" [{}]", c.key.overrides)
            };
            faca_viz::CellStats {
                label: format!("{}, {} agents", c.key.scenario, c.key.agents),
                planner: format!("{}{negotiation}{overrides}", c.key.planner),
                scenario: c.key.scenario.clone(),
                ttg: stat(c, "ttg_mean"),
                mmd: stat(c, "mmd"),
                fr: stat(c, "flow_rate"),
            }
        })
        .collect();
    faca_viz::bar_charts(&stats, dir).map_err(|e| ExperimentError::Other(e.to_string()))
}
