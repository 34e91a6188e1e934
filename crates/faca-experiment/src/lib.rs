//! # faca-experiment
//!
//! Experiment suites: the cells of an [`ExperimentSpec`] (scenario x robots
//! x planner x negotiator x overrides) times its seeds, run in parallel,
//! written as `runs.csv`, `summary.csv`, `summary.json` and `report.md`.
//! Results do not depend on the job count; a run that panics or fails is a
//! row with its status; finished runs are appended to `runs.jsonl` as they
//! end, so an interrupted experiment resumes where it stopped, and shards
//! run on different machines merge into the same files.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, IsTerminal, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use faca_core::metrics::Metrics;
use faca_core::negotiation::Negotiator;
use faca_core::presets::Preset;
use faca_core::scenario::Scenario;
use faca_planners::{PlannerKind, RunToEnd, with_simulation};

pub mod paper;
pub mod report;
pub mod spec;
pub mod stats;

pub use spec::{CellKey, ExperimentSpec, SpecError};
pub use stats::Stat;

/// The metrics of `runs.csv` and the summaries, in column order (the names
/// of `faca run --json`).
pub const METRICS: [&str; 19] = [
    "success",
    "arrived",
    "ttg_mean",
    "makespan",
    "mmd",
    "min_distance",
    "collisions",
    "obstacle_collisions",
    "wall_crossings",
    "flow_rate",
    "priority_order_match",
    "kendall_tau",
    "fairness_violations",
    "negotiations",
    "agreements",
    "messages",
    "invalid_commands",
    "planner_fallbacks",
    "agents_in_run",
];

/// One run of the experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Position in the experiment's fixed order.
    pub index: usize,
    /// The cell.
    pub key: CellKey,
    /// The seed.
    pub seed: u64,
}

/// The outcome of one run, as kept in `runs.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Position in the experiment's fixed order.
    pub index: usize,
    /// The cell.
    pub key: CellKey,
    /// The seed.
    pub seed: u64,
    /// `success`, `timeout` (not every robot arrived), `collision` (a robot
    /// hit another robot, an obstacle or a wall), `error` (the run could not
    /// be set up) or `panic`.
    pub status: String,
    /// The error or panic message.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    /// The metrics, when the run ended.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metrics: Option<Metrics>,
}

impl RunRecord {
    /// The value of metric `name` (booleans as 0/1), if defined.
    pub fn metric(&self, name: &str) -> Option<f64> {
        let m = self.metrics.as_ref()?;
        if name == "agents_in_run" {
            return Some(m.agents as f64);
        }
        match serde_json::to_value(m).ok()?.get(name)? {
            serde_json::Value::Bool(b) => Some(f64::from(u8::from(*b))),
            v => v.as_f64(),
        }
    }
}

/// How to run an experiment.
#[derive(Debug, Clone)]
pub struct Options {
    /// Worker threads (default: all cores). Results do not depend on it.
    pub jobs: Option<usize>,
    /// Seeds per cell, instead of the file's.
    pub seeds: Option<u64>,
    /// Run only the `k`-th (1-based) of `n` slices: runs with `index % n ==
    /// k - 1`.
    pub shard: Option<(usize, usize)>,
    /// Keep the runs already in `out/runs.jsonl` and run only the others.
    pub resume: bool,
    /// Output folder.
    pub out: PathBuf,
    /// Show progress (a bar on a terminal, plain lines otherwise).
    pub progress: bool,
}

/// Why an experiment could not run or write its outputs.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The experiment file is invalid.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// A file could not be read or written (the cause follows in the
    /// error chain).
    #[error("{path}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// Anything else (bad shard, incompatible merge, ...).
    #[error("{0}")]
    Other(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ExperimentError + '_ {
    move |source| ExperimentError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Every run of `spec` with `seeds` seeds per cell, in the fixed order.
pub fn runs(spec: &ExperimentSpec, seeds: u64) -> Vec<RunSpec> {
    let mut out = Vec::new();
    for key in spec.cells() {
        for seed in 0..seeds {
            out.push(RunSpec {
                index: out.len(),
                key: key.clone(),
                seed,
            });
        }
    }
    out
}

/// Runs one cell and seed; never panics (a panic becomes a record).
pub fn execute(run: &RunSpec, base_dir: &Path) -> RunRecord {
    let record = |status: &str, message: Option<String>, metrics: Option<Metrics>| RunRecord {
        index: run.index,
        key: run.key.clone(),
        seed: run.seed,
        status: status.into(),
        message,
        metrics,
    };
    let outcome = catch_unwind(AssertUnwindSafe(|| -> Result<Metrics, String> {
        let k = &run.key;
        let scenario = match k.scenario.parse::<Preset>() {
            Ok(p) => p.try_build(k.agents)?,
            Err(_) => Scenario::from_file(spec::scenario_path(base_dir, &k.scenario))
                .map_err(|e| e.to_string())?,
        };
        let overrides: Vec<String> = k
            .overrides
            .split(';')
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect();
        let scenario = scenario
            .with_overrides(&overrides)
            .map_err(|e| e.to_string())?;
        let planner: PlannerKind = k.planner.parse()?;
        let negotiator: Box<dyn Negotiator> = faca_negotiation::by_name(&k.negotiator)
            .ok_or_else(|| format!("unknown negotiator `{}`", k.negotiator))?;
        let result = with_simulation(planner, scenario, negotiator, run.seed, RunToEnd)
            .map_err(|e| e.to_string())?;
        Ok(result.metrics)
    }));
    match outcome {
        Ok(Ok(m)) => {
            let status = if m.collisions + m.obstacle_collisions + m.wall_crossings > 0 {
                "collision"
            } else if m.arrived < m.agents {
                "timeout"
            } else {
                "success"
            };
            record(status, None, Some(m))
        }
        Ok(Err(e)) => record("error", Some(e), None),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "panic without a message".into());
            record("panic", Some(msg), None)
        }
    }
}

/// Reads the finished runs of `runs.jsonl` (a torn last line, from an
/// interruption, is skipped).
pub fn read_records(path: &Path) -> Result<Vec<RunRecord>, ExperimentError> {
    let file = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(path)(e)),
    };
    let mut out = Vec::new();
    for line in BufReader::new(file).lines() {
        let line = line.map_err(io(path))?;
        if let Ok(r) = serde_json::from_str::<RunRecord>(&line) {
            out.push(r);
        }
    }
    Ok(out)
}

/// Runs the experiment (or its shard) and writes its outputs to `opts.out`.
/// Returns every record, in order.
pub fn run(
    spec: &ExperimentSpec,
    base_dir: &Path,
    opts: &Options,
) -> Result<Vec<RunRecord>, ExperimentError> {
    let seeds = opts.seeds.unwrap_or(spec.seeds);
    if seeds == 0 {
        return Err(ExperimentError::Other(
            "--seeds 0: need at least one seed".into(),
        ));
    }
    let mut spec = spec.clone();
    spec.seeds = seeds;
    let mut all = runs(&spec, seeds);
    if let Some((k, n)) = opts.shard {
        if n == 0 || k == 0 || k > n {
            return Err(ExperimentError::Other(format!(
                "--shard {k}/{n}: K must be in 1..=N"
            )));
        }
        all.retain(|r| r.index % n == k - 1);
    }
    std::fs::create_dir_all(&opts.out).map_err(io(&opts.out))?;
    // The paper's numbers travel with the outputs, so that `merge` of
    // shard folders (anywhere) can rebuild the report.
    if let Some(p) = spec.paper.clone() {
        let from = base_dir.join(&p);
        let name = Path::new(&p)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "paper-numbers.toml".into());
        copy_unless_same(&from, &opts.out.join(&name))?;
        spec.paper = Some(name);
    }
    let spec_path = opts.out.join("experiment.toml");
    let spec_text = toml::to_string(&spec).map_err(|e| ExperimentError::Other(e.to_string()))?;
    let partial = opts.out.join("runs.jsonl");
    let mut done: BTreeMap<usize, RunRecord> = BTreeMap::new();
    if opts.resume {
        if let Ok(old) = std::fs::read_to_string(&spec_path)
            && old != spec_text
        {
            return Err(ExperimentError::Other(format!(
                "{}: --resume of a different experiment (its experiment.toml differs)",
                opts.out.display()
            )));
        }
        let wanted: BTreeMap<usize, &RunSpec> = all.iter().map(|r| (r.index, r)).collect();
        for r in read_records(&partial)? {
            if wanted
                .get(&r.index)
                .is_some_and(|s| s.key == r.key && s.seed == r.seed)
            {
                done.insert(r.index, r);
            }
        }
    } else if partial.exists() {
        std::fs::remove_file(&partial).map_err(io(&partial))?;
    }
    std::fs::write(&spec_path, &spec_text).map_err(io(&spec_path))?;
    // Rewrite the kept records so that a torn line cannot linger.
    let mut file = OpenOptions::new()
        .create(true)
        .write(true)
        .truncate(true)
        .open(&partial)
        .map_err(io(&partial))?;
    for r in done.values() {
        writeln!(file, "{}", serde_json::to_string(r).unwrap_or_default()).map_err(io(&partial))?;
    }
    let pending: Vec<&RunSpec> = all
        .iter()
        .filter(|r| !done.contains_key(&r.index))
        .collect();
    let progress = Progress::new(opts.progress, all.len() as u64, done.len() as u64);
    let sink = Mutex::new((file, Vec::new()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.unwrap_or(0))
        .build()
        .map_err(|e| {
            ExperimentError::Other(format!("cannot start {:?} workers: {e}", opts.jobs))
        })?;
    pool.install(|| {
        pending.par_iter().for_each(|r| {
            let rec = execute(r, base_dir);
            let line = serde_json::to_string(&rec).unwrap_or_default();
            let mut guard = sink.lock().unwrap_or_else(|p| p.into_inner());
            // A failed append loses only this run's line; it is reported.
            let written = writeln!(guard.0, "{line}").and_then(|()| guard.0.flush());
            if let Err(e) = written {
                eprintln!("warning: cannot append to {}: {e}", partial.display());
            }
            progress.tick(&rec);
            guard.1.push(rec);
        });
    });
    progress.finish();
    let (_, new) = sink.into_inner().unwrap_or_else(|p| p.into_inner());
    for r in new {
        done.insert(r.index, r);
    }
    let records: Vec<RunRecord> = done.into_values().collect();
    write_outputs(&spec, &opts.out, &records, &opts.out)?;
    Ok(records)
}

/// Copies `from` to `to` unless they are the same file (a plain copy onto
/// itself would truncate it).
fn copy_unless_same(from: &Path, to: &Path) -> Result<(), ExperimentError> {
    if let (Ok(a), Ok(b)) = (from.canonicalize(), to.canonicalize())
        && a == b
    {
        return Ok(());
    }
    std::fs::copy(from, to).map_err(io(from))?;
    Ok(())
}

/// Merges shard folders into `out`: the same files one run would write.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Vec<RunRecord>, ExperimentError> {
    let Some(first) = dirs.first() else {
        return Err(ExperimentError::Other(
            "merge needs at least one folder".into(),
        ));
    };
    let spec_path = first.join("experiment.toml");
    let spec_text = std::fs::read_to_string(&spec_path).map_err(io(&spec_path))?;
    let spec = ExperimentSpec::from_toml_str(&spec_text, &spec_path.display().to_string())?;
    let expected = runs(&spec, spec.seeds);
    let mut by_index: BTreeMap<usize, RunRecord> = BTreeMap::new();
    for d in dirs {
        let p = d.join("experiment.toml");
        let t = std::fs::read_to_string(&p).map_err(io(&p))?;
        if t != spec_text {
            return Err(ExperimentError::Other(format!(
                "{}: not a shard of the same experiment as {}",
                d.display(),
                first.display()
            )));
        }
        for r in read_records(&d.join("runs.jsonl"))? {
            if expected
                .get(r.index)
                .is_none_or(|s| s.key != r.key || s.seed != r.seed)
            {
                return Err(ExperimentError::Other(format!(
                    "{}: run {} is not run {} of this experiment",
                    d.display(),
                    r.index,
                    r.index
                )));
            }
            if let Some(old) = by_index.get(&r.index)
                && old != &r
            {
                return Err(ExperimentError::Other(format!(
                    "run {} appears twice with different results ({})",
                    r.index,
                    d.display()
                )));
            }
            by_index.insert(r.index, r);
        }
    }
    std::fs::create_dir_all(out).map_err(io(out))?;
    let out_spec = out.join("experiment.toml");
    std::fs::write(&out_spec, &spec_text).map_err(io(&out_spec))?;
    let records: Vec<RunRecord> = by_index.into_values().collect();
    let jsonl = out.join("runs.jsonl");
    let mut f = File::create(&jsonl).map_err(io(&jsonl))?;
    for r in &records {
        writeln!(f, "{}", serde_json::to_string(r).unwrap_or_default()).map_err(io(&jsonl))?;
    }
    let missing = runs(&spec, spec.seeds).len().saturating_sub(records.len());
    if missing > 0 {
        eprintln!(
            "warning: {missing} runs are in none of the shards; the summary covers the others"
        );
    }
    if let Some(p) = &spec.paper {
        copy_unless_same(&first.join(p), &out.join(p))?;
    }
    write_outputs(&spec, out, &records, out)?;
    Ok(records)
}

/// Writes runs.csv, summary.csv, summary.json, report.md and the bar charts
/// (charts/ttg.png, mmd.png, fr.png). The paper's numbers, if any, are read
/// from `paper_dir`.
pub fn write_outputs(
    spec: &ExperimentSpec,
    paper_dir: &Path,
    records: &[RunRecord],
    out: &Path,
) -> Result<(), ExperimentError> {
    let runs_csv = out.join("runs.csv");
    write_runs_csv(records, &runs_csv)?;
    let cells = report::summarise(spec, records);
    let summary_csv = out.join("summary.csv");
    report::write_summary_csv(&cells, &summary_csv)?;
    let summary_json = out.join("summary.json");
    let text =
        serde_json::to_string_pretty(&cells).map_err(|e| ExperimentError::Other(e.to_string()))?;
    std::fs::write(&summary_json, text + "\n").map_err(io(&summary_json))?;
    let paper = match &spec.paper {
        Some(p) => Some(paper::PaperNumbers::from_file(&paper_dir.join(p))?),
        None => None,
    };
    let charts = report::charts(&cells, &out.join("charts"))?;
    let mut md = report::markdown(spec, &cells, records, paper.as_ref());
    if !charts.is_empty() {
        md.push_str(
            "## Charts\n\nMeans with 95% confidence intervals, per planner and scenario.\n\n",
        );
        for c in &charts {
            let name = c
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default();
            md.push_str(&format!("![{name}](charts/{name})\n"));
        }
    }
    let report_md = out.join("report.md");
    std::fs::write(&report_md, md).map_err(io(&report_md))?;
    Ok(())
}

fn write_runs_csv(records: &[RunRecord], path: &Path) -> Result<(), ExperimentError> {
    let mut w = csv::Writer::from_path(path)
        .map_err(|e| ExperimentError::Other(format!("{}: {e}", path.display())))?;
    // One column per overridden key (`set:KEY`), besides the joined string.
    let parse = |o: &str| -> Vec<(String, String)> {
        o.split(';')
            .filter_map(|kv| kv.split_once('='))
            .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
            .collect()
    };
    let keys: std::collections::BTreeSet<String> = records
        .iter()
        .flat_map(|r| parse(&r.key.overrides).into_iter().map(|(k, _)| k))
        .collect();
    let set_cols: Vec<String> = keys.iter().map(|k| format!("set:{k}")).collect();
    let mut header = vec!["scenario", "agents", "planner", "negotiator", "overrides"];
    header.extend(set_cols.iter().map(String::as_str));
    header.extend(["seed", "status"]);
    header.extend(METRICS.iter().copied().filter(|m| *m != "agents_in_run"));
    header.push("message");
    let csv_err = |e: csv::Error| ExperimentError::Other(format!("{}: {e}", path.display()));
    w.write_record(&header).map_err(csv_err)?;
    for r in records {
        let mut row = vec![
            r.key.scenario.clone(),
            r.key.agents.to_string(),
            r.key.planner.clone(),
            r.key.negotiator.clone(),
            r.key.overrides.clone(),
        ];
        let mine = parse(&r.key.overrides);
        for k in &keys {
            row.push(
                mine.iter()
                    .find(|(mk, _)| mk == k)
                    .map(|(_, v)| v.clone())
                    .unwrap_or_default(),
            );
        }
        row.extend([r.seed.to_string(), r.status.clone()]);
        for m in METRICS.iter().filter(|m| **m != "agents_in_run") {
            row.push(match (r.metric(m), *m) {
                (None, _) => String::new(),
                (Some(v), "success" | "priority_order_match") => (v != 0.0).to_string(),
                (Some(v), _) => format!("{v}"),
            });
        }
        row.push(r.message.clone().unwrap_or_default());
        w.write_record(&row).map_err(csv_err)?;
    }
    w.flush().map_err(io(path))?;
    Ok(())
}

/// Progress reporting: a bar on a terminal, a line per 5% otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: u64,
    count: Mutex<u64>,
    enabled: bool,
}

impl Progress {
    fn new(enabled: bool, total: u64, done: u64) -> Self {
        let bar = (enabled && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:40}] {pos}/{len} runs ({per_sec}, eta {eta}) {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_position(done);
            b
        });
        if enabled && bar.is_none() && done > 0 {
            eprintln!("resuming: {done} of {total} runs already done");
        }
        Self {
            bar,
            total,
            count: Mutex::new(done),
            enabled,
        }
    }

    fn tick(&self, rec: &RunRecord) {
        if !self.enabled {
            return;
        }
        let mut c = self.count.lock().unwrap_or_else(|p| p.into_inner());
        *c += 1;
        if rec.status == "panic" || rec.status == "error" {
            let msg = format!(
                "run {} ({} {} {} {} seed {}): {}: {}",
                rec.index,
                rec.key.scenario,
                rec.key.agents,
                rec.key.planner,
                rec.key.negotiator,
                rec.seed,
                rec.status,
                rec.message.as_deref().unwrap_or("")
            );
            match &self.bar {
                Some(b) => b.println(msg),
                None => eprintln!("{msg}"),
            }
        }
        match &self.bar {
            Some(b) => b.set_position(*c),
            None => {
                let step = (self.total / 20).max(1);
                if (*c).is_multiple_of(step) || *c == self.total {
                    eprintln!("{} / {} runs", *c, self.total);
                }
            }
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}
