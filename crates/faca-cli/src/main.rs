//! `faca`: fair and agile multi-robot collision avoidance, from the command line.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};

use faca_core::planner::Planner;
use faca_core::presets::Preset;
use faca_core::result::RunResult;
use faca_core::scenario::Scenario;
use faca_core::sim::Simulation;
use faca_planners::{PlannerKind, SimVisitor, with_simulation};

mod summary;

/// Fair and agile multi-robot collision avoidance with dynamic priorities:
/// the FACA planner, negotiation of right of way, a deterministic simulator
/// and the paper's metrics.
#[derive(Debug, Parser)]
#[command(name = "faca", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one scenario and print its metrics, arrivals and dialogues.
    ///
    /// With no arguments: preset `gap`, 8 agents, rule negotiation, seed 0.
    Run(RunArgs),
    /// Print a preset as a scenario file (TOML), to edit or to keep.
    Scenario(ScenarioArgs),
    /// Run several planners on the same scenario and draw them side by side.
    Compare(CompareArgs),
    /// Time the step loop (setup excluded): agent-steps per second, ns per
    /// agent-step and the share of each phase.
    Bench(BenchArgs),
    /// Run an experiment file (cells x seeds, in parallel) and write runs.csv,
    /// summary.csv, summary.json and report.md; or merge shard outputs.
    Experiment(ExperimentArgs),
}

#[derive(Debug, clap::Args)]
struct BenchArgs {
    /// Scenario file (TOML). Without it, a preset is run.
    #[arg(value_name = "SCENARIO.toml", conflicts_with = "preset")]
    scenario: Option<PathBuf>,
    /// Local planner.
    #[arg(long, value_enum, default_value = "faca")]
    planner: PlannerArg,
    /// Built-in scenario when no file is given [default: circle].
    #[arg(long, value_enum)]
    preset: Option<PresetArg>,
    /// Number of agents of the preset.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1000,
        conflicts_with = "scenario"
    )]
    agents: usize,
    /// Steps to time (fewer if the run ends first).
    #[arg(long, value_name = "S", default_value_t = 100)]
    steps: u64,
    /// Planning threads [default: all cores].
    #[arg(long, value_name = "T")]
    threads: Option<usize>,
    /// Negotiation backend.
    #[arg(long, value_enum, default_value = "none")]
    negotiator: NegotiatorArg,
    /// Override a scenario value (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// Print the figures as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, clap::Args)]
struct CompareArgs {
    /// Scenario file (TOML). Without it, a preset is run.
    #[arg(value_name = "SCENARIO.toml", conflicts_with = "preset")]
    scenario: Option<PathBuf>,
    /// Planners, comma-separated, one panel each.
    #[arg(long, value_delimiter = ',', default_value = "faca,apf,mpc")]
    planners: Vec<PlannerArg>,
    /// Built-in scenario when no file is given [default: gap].
    #[arg(long, value_enum)]
    preset: Option<PresetArg>,
    /// Number of agents of the preset [default: 8].
    #[arg(long, value_name = "N", conflicts_with = "scenario")]
    agents: Option<usize>,
    /// Seed.
    #[arg(long, value_name = "S", default_value_t = 0)]
    seed: u64,
    /// Negotiation backend.
    #[arg(long, value_enum, default_value = "rule")]
    negotiator: NegotiatorArg,
    /// Override a scenario value (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// Where to draw the panels (PNG or SVG).
    #[arg(long, value_name = "OUT.png")]
    plot: PathBuf,
}

#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
struct ExperimentArgs {
    #[command(subcommand)]
    action: Option<ExperimentAction>,
    /// The experiment file (TOML), e.g. experiments/paper.toml.
    #[arg(value_name = "FILE")]
    file: Option<PathBuf>,
    /// Parallel runs [default: all cores]; the results do not depend on it.
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Output folder [default: results/<experiment name>].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Seeds per cell, instead of the file's.
    #[arg(long, value_name = "N")]
    seeds: Option<u64>,
    /// Run only the K-th of N deterministic slices (for several machines);
    /// merge the folders afterwards with `faca experiment merge`.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Keep the runs already finished in the output folder and run the rest.
    #[arg(long)]
    resume: bool,
    /// No progress output.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Debug, Subcommand)]
enum ExperimentAction {
    /// Merge shard output folders into one set of outputs.
    Merge {
        /// Shard output folders.
        #[arg(value_name = "DIR", required = true)]
        dirs: Vec<PathBuf>,
        /// Where to write the merged outputs.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum PresetArg {
    /// The paper's arc, no obstacle.
    Free,
    /// The arc with a circular obstacle (radius 5 m) at the centre.
    Obstacle,
    /// The arc with a wall at x = 0 and one 0.5 m gap.
    Gap,
    /// Agents evenly round a whole circle, swapping to the antipodes.
    Circle,
}

impl From<PresetArg> for Preset {
    fn from(p: PresetArg) -> Self {
        match p {
            PresetArg::Free => Preset::Free,
            PresetArg::Obstacle => Preset::Obstacle,
            PresetArg::Gap => Preset::Gap,
            PresetArg::Circle => Preset::Circle,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum PlannerArg {
    /// The paper's roundabout potential field.
    Faca,
    /// Classical artificial potential field (Khatib 1985).
    Apf,
    /// Model predictive control (receding horizon, convex solver).
    Mpc,
    /// Reactive inverse proportional navigation (George & Ghose 2009).
    Ripna,
    /// Optimal reciprocal collision avoidance (van den Berg et al. 2011).
    Orca,
}

impl From<PlannerArg> for PlannerKind {
    fn from(p: PlannerArg) -> Self {
        match p {
            PlannerArg::Faca => PlannerKind::Faca,
            PlannerArg::Apf => PlannerKind::Apf,
            PlannerArg::Mpc => PlannerKind::Mpc,
            PlannerArg::Ripna => PlannerKind::Ripna,
            PlannerArg::Orca => PlannerKind::Orca,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum NegotiatorArg {
    /// No negotiation: every robot believes all others have its priority.
    None,
    /// Offline, deterministic dialogue: higher priority wins, ties by
    /// distance to goal, then id.
    Rule,
}

#[derive(Debug, clap::Args)]
struct RunArgs {
    /// Scenario file (TOML). Without it, a preset is run.
    #[arg(value_name = "SCENARIO.toml", conflicts_with = "preset")]
    scenario: Option<PathBuf>,
    /// Built-in scenario to run when no file is given [default: gap].
    #[arg(long, value_enum)]
    preset: Option<PresetArg>,
    /// Number of agents of the preset [default: 8].
    #[arg(long, value_name = "N", conflicts_with = "scenario")]
    agents: Option<usize>,
    /// Seed of the priority draws; the same seed gives the same run.
    #[arg(long, value_name = "S", default_value_t = 0)]
    seed: u64,
    /// Local planner.
    #[arg(long, value_enum, default_value = "faca")]
    planner: PlannerArg,
    /// Negotiation backend.
    #[arg(long, value_enum, default_value = "rule")]
    negotiator: NegotiatorArg,
    /// Write the whole run (scenario, parameters, per-agent results,
    /// metrics, transcripts) as JSON.
    #[arg(long, value_name = "OUT.json")]
    json: Option<PathBuf>,
    /// Write every step as CSV: t,agent,x,y,vx,vy.
    #[arg(long, value_name = "OUT.csv")]
    trace: Option<PathBuf>,
    /// Draw the trajectories (PNG or SVG, by extension).
    #[arg(long, value_name = "OUT.png")]
    plot: Option<PathBuf>,
    /// Write an animated replay (GIF).
    #[arg(long, value_name = "OUT.gif")]
    gif: Option<PathBuf>,
    /// Write a self-contained interactive viewer (HTML, no network needed).
    #[arg(long, value_name = "OUT.html")]
    html: Option<PathBuf>,
    /// Worker threads for planning (results do not depend on it)
    /// [default: all cores].
    #[arg(long, value_name = "T")]
    threads: Option<usize>,
    /// Override a scenario value, e.g. `--set conflict.distance=4` or
    /// `--set planner.faca.k_r=1.5` (repeatable; TOML values).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// Print only the metrics table.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Debug, clap::Args)]
struct ScenarioArgs {
    /// The preset to print.
    #[arg(long, value_enum, default_value = "gap")]
    preset: PresetArg,
    /// Number of agents.
    #[arg(long, value_name = "N", default_value_t = 8)]
    agents: usize,
}

/// `println!` that ends the program quietly when stdout is closed early
/// (`faca ... | head`), instead of panicking.
macro_rules! say {
    ($($arg:tt)*) => {{
        let mut out = std::io::stdout().lock();
        if let Err(e) = writeln!(out, $($arg)*) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                std::process::exit(0);
            }
            return Err(anyhow::Error::new(e).context("cannot write to stdout"));
        }
    }};
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(args) => run(args),
        Command::Experiment(args) => experiment(args),
        Command::Compare(args) => compare(args),
        Command::Bench(args) => bench(args),
        Command::Scenario(args) => {
            let s = Preset::from(args.preset)
                .try_build(args.agents)
                .map_err(anyhow::Error::msg)?;
            say!("{}", s.to_toml().trim_end());
            Ok(())
        }
    }
}

fn load_scenario(args: &RunArgs) -> Result<Scenario> {
    scenario_from(&args.scenario, args.preset, args.agents, &args.overrides)
}

fn scenario_from(
    file: &Option<PathBuf>,
    preset: Option<PresetArg>,
    agents: Option<usize>,
    overrides: &[String],
) -> Result<Scenario> {
    let base = match file {
        Some(path) => Scenario::from_file(path)?,
        None => {
            let preset = Preset::from(preset.unwrap_or(PresetArg::Gap));
            let s = preset
                .try_build(agents.unwrap_or(8))
                .map_err(anyhow::Error::msg)?;
            s.validate()?;
            s
        }
    };
    Ok(base.with_overrides(overrides)?)
}

/// Sizes rayon's global pool (`--threads`); all cores when absent.
fn init_threads(threads: Option<usize>) -> Result<()> {
    if let Some(t) = threads {
        if t == 0 {
            bail!("--threads 0: need at least one thread");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .context("cannot start the thread pool")?;
    }
    Ok(())
}

fn run(args: RunArgs) -> Result<()> {
    init_threads(args.threads)?;
    let scenario = load_scenario(&args)?;
    let negotiator = negotiator_of(args.negotiator)?;
    let mut trace = match &args.trace {
        Some(p) => Some(BufWriter::new(
            File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
        )),
        None => None,
    };
    let pictures = args.plot.is_some() || args.gif.is_some() || args.html.is_some();
    let every = record_every(&scenario);
    let started = Instant::now();
    let (result, traj) = with_simulation(
        args.planner.into(),
        scenario,
        negotiator,
        args.seed,
        Drive {
            trace: trace.as_mut(),
            record: pictures.then(|| faca_viz::Trajectory::recorder(every)),
        },
    )??;
    let wall = started.elapsed().as_secs_f64();
    if let Some(mut t) = trace {
        t.flush().context("cannot write the trace")?;
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&result).context("cannot serialise the run")?;
        std::fs::write(path, text + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    // Pictures last: a picture that cannot be written loses no other output.
    if let Some(traj) = &traj {
        if let Some(p) = &args.plot {
            faca_viz::plot(&result, traj, p, &faca_viz::PlotOptions::default())?;
        }
        if let Some(p) = &args.gif {
            faca_viz::gif(&result, traj, p, &faca_viz::GifOptions::default())?;
        }
        if let Some(p) = &args.html {
            faca_viz::html(&result, traj, p)?;
        }
    }
    let mut out = std::io::stdout().lock();
    match summary::print(&mut out, &result, wall, args.quiet) {
        // `faca run | head` closing the pipe early is not an error.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.context("cannot write to stdout"),
    }
}

fn experiment(args: ExperimentArgs) -> Result<()> {
    let started = Instant::now();
    let (records, out) = match args.action {
        Some(ExperimentAction::Merge { dirs, out }) => (faca_experiment::merge(&dirs, &out)?, out),
        None => {
            let Some(file) = args.file else {
                bail!("give an experiment file (e.g. experiments/paper.toml) or `merge DIR...`");
            };
            let spec = faca_experiment::ExperimentSpec::from_file(&file)?;
            let shard = match &args.shard {
                None => None,
                Some(s) => {
                    let (k, n) = s
                        .split_once('/')
                        .and_then(|(k, n)| Some((k.trim().parse().ok()?, n.trim().parse().ok()?)))
                        .with_context(|| format!("--shard {s}: expected K/N, e.g. 2/8"))?;
                    Some((k, n))
                }
            };
            if args.jobs == Some(0) {
                bail!("--jobs 0: need at least one worker");
            }
            let out = args
                .out
                .unwrap_or_else(|| PathBuf::from("results").join(&spec.name));
            let base = file.parent().map(PathBuf::from).unwrap_or_default();
            let opts = faca_experiment::Options {
                jobs: args.jobs,
                seeds: args.seeds,
                shard,
                resume: args.resume,
                out: out.clone(),
                progress: !args.quiet,
            };
            (faca_experiment::run(&spec, &base, &opts)?, out)
        }
    };
    let wall = started.elapsed().as_secs_f64();
    let mut statuses = std::collections::BTreeMap::new();
    for r in &records {
        *statuses.entry(r.status.as_str()).or_insert(0) += 1;
    }
    say!(
        "{} runs in {wall:.1} s ({:.1} runs/s): {}",
        records.len(),
        records.len() as f64 / wall.max(1e-9),
        statuses
            .iter()
            .map(|(k, v)| format!("{v} {k}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    say!(
        "wrote {}/{{runs.csv, summary.csv, summary.json, report.md}}",
        out.display()
    );
    Ok(())
}

/// Steps the simulation to its end, streaming the trace and recording the
/// trajectory for pictures if asked.
struct Drive<'a> {
    trace: Option<&'a mut BufWriter<File>>,
    record: Option<faca_viz::TrajectoryRecorder>,
}

impl SimVisitor for Drive<'_> {
    type Output = Result<(RunResult, Option<faca_viz::Trajectory>)>;

    fn visit<P: Planner>(self, mut sim: Simulation<P>) -> Self::Output {
        let Drive {
            mut trace,
            mut record,
        } = self;
        let rows = |sim: &Simulation<P>, out: &mut BufWriter<File>| -> std::io::Result<()> {
            // Rounded to the nanosecond so that 3 * 0.05 prints as 0.15.
            let t = (sim.time() * 1e9).round() / 1e9;
            for a in sim.agents() {
                writeln!(
                    out,
                    "{t},{},{},{},{},{}",
                    a.id, a.pos.x, a.pos.y, a.vel.x, a.vel.y
                )?;
            }
            Ok(())
        };
        if let Some(out) = trace.as_deref_mut() {
            writeln!(out, "t,agent,x,y,vx,vy").context("cannot write the trace")?;
            rows(&sim, out).context("cannot write the trace")?;
        }
        if let Some(rec) = record.as_mut() {
            rec.push(sim.time(), sim.agents());
        }
        while !sim.is_done() {
            sim.step();
            if let Some(out) = trace.as_deref_mut() {
                rows(&sim, out).context("cannot write the trace")?;
            }
            if let Some(rec) = record.as_mut() {
                rec.push(sim.time(), sim.agents());
            }
        }
        Ok((
            sim.finish(),
            record.map(faca_viz::TrajectoryRecorder::finish),
        ))
    }
}

/// Keep every k-th step for pictures, so that a run has at most about
/// 3,000 frames whatever its length.
fn record_every(s: &Scenario) -> usize {
    ((s.sim.time_limit / s.sim.dt) / 3000.0).ceil().max(1.0) as usize
}

fn negotiator_of(n: NegotiatorArg) -> Result<Box<dyn faca_core::negotiation::Negotiator>> {
    match n {
        NegotiatorArg::None => faca_negotiation::by_name("none"),
        NegotiatorArg::Rule => faca_negotiation::by_name("rule"),
    }
    .context("negotiator not built in")
}

/// Steps a simulation `steps` times and times the loop only.
struct Bench {
    steps: u64,
}

/// What `faca bench` measures.
#[derive(Debug, serde::Serialize)]
struct BenchReport {
    planner: String,
    scenario: String,
    agents: usize,
    threads: usize,
    steps: u64,
    agent_steps: u64,
    wall_s: f64,
    agent_steps_per_s: f64,
    ns_per_agent_step: f64,
    phases_s: faca_core::sim::PhaseTiming,
}

impl SimVisitor for Bench {
    type Output = BenchReport;

    fn visit<P: Planner>(self, mut sim: Simulation<P>) -> BenchReport {
        let started = Instant::now();
        let mut steps = 0;
        while steps < self.steps && !sim.is_done() {
            sim.step();
            steps += 1;
        }
        let wall_s = started.elapsed().as_secs_f64();
        let phases_s = sim.timing();
        let agents = sim.agents().len();
        let scenario = sim.scenario().name.clone();
        let result = sim.finish();
        BenchReport {
            planner: result.planner,
            scenario,
            agents,
            threads: rayon::current_num_threads(),
            steps,
            agent_steps: result.agent_steps,
            wall_s,
            agent_steps_per_s: result.agent_steps as f64 / wall_s.max(1e-12),
            ns_per_agent_step: 1e9 * wall_s / (result.agent_steps.max(1) as f64),
            phases_s,
        }
    }
}

fn bench(args: BenchArgs) -> Result<()> {
    init_threads(args.threads)?;
    let preset = Some(args.preset.unwrap_or(PresetArg::Circle));
    let scenario = scenario_from(&args.scenario, preset, Some(args.agents), &args.overrides)?;
    let r = with_simulation(
        args.planner.into(),
        scenario,
        negotiator_of(args.negotiator)?,
        0,
        Bench { steps: args.steps },
    )?;
    if args.json {
        say!(
            "{}",
            serde_json::to_string_pretty(&r).context("cannot serialise")?
        );
        return Ok(());
    }
    say!(
        "{} on `{}`, {} agents, {} threads: {} steps, {} agent-steps in {:.3} s",
        r.planner,
        r.scenario,
        r.agents,
        r.threads,
        r.steps,
        r.agent_steps,
        r.wall_s
    );
    say!(
        "{:.0} agent-steps/s, {:.0} ns per agent-step",
        r.agent_steps_per_s,
        r.ns_per_agent_step
    );
    let p = r.phases_s;
    let total = p.total().max(1e-12);
    for (name, v) in [
        ("neighbour search", p.neighbours),
        ("negotiation", p.negotiation),
        ("planning", p.planning),
        ("integration", p.integration),
        ("metrics", p.metrics),
    ] {
        say!("  {name:<17} {:>6.1}%  ({v:.3} s)", 100.0 * v / total);
    }
    Ok(())
}

fn compare(args: CompareArgs) -> Result<()> {
    if args.planners.is_empty() {
        bail!("--planners: name at least one planner");
    }
    let scenario = scenario_from(&args.scenario, args.preset, args.agents, &args.overrides)?;
    let every = record_every(&scenario);
    let mut runs = Vec::new();
    for p in &args.planners {
        let (run, traj) = with_simulation(
            (*p).into(),
            scenario.clone(),
            negotiator_of(args.negotiator)?,
            args.seed,
            Drive {
                trace: None,
                record: Some(faca_viz::Trajectory::recorder(every)),
            },
        )??;
        let m = &run.metrics;
        say!(
            "{:<6} success {} ({}/{} arrived), ttg_mean {}, mmd {}",
            run.planner,
            m.success,
            m.arrived,
            m.agents,
            m.ttg_mean.map_or("-".into(), |v| format!("{v:.2} s")),
            m.mmd.map_or("-".into(), |v| format!("{v:.3} m"))
        );
        runs.push((run, traj.context("trajectory was recorded")?));
    }
    let panels: Vec<(&RunResult, &faca_viz::Trajectory)> =
        runs.iter().map(|(r, t)| (r, t)).collect();
    faca_viz::compare(&panels, &args.plot, &faca_viz::PlotOptions::default())?;
    say!("wrote {}", args.plot.display());
    Ok(())
}
