//! Pictures of faca runs.
//!
//! - [`plot`]: the world and every agent's path, as PNG or SVG.
//! - [`compare`]: several runs side by side at the same scale (the paper's
//!   Fig. 2: FACA, classical APF, MPC).
//! - [`gif`]: an animated replay with trails, the time and the negotiation
//!   messages in flight.
//! - [`html`]: one self-contained HTML page replaying the run on a canvas.
//! - [`bar_charts`]: experiment bar charts with 95% confidence intervals.
//!
//! Every picture is drawn from a [`RunResult`] and a [`Trajectory`], the
//! positions recorded while the simulation ran:
//!
//! ```no_run
//! # fn demo<P: faca_core::planner::Planner>(mut sim: faca_core::sim::Simulation<P>) -> Result<(), faca_viz::VizError> {
//! let mut rec = faca_viz::Trajectory::recorder(1); // keep every step
//! rec.push(sim.time(), sim.agents());
//! while !sim.is_done() {
//!     sim.step();
//!     rec.push(sim.time(), sim.agents());
//! }
//! let traj = rec.finish();
//! let run = sim.finish();
//! faca_viz::plot(&run, &traj, "run.png", &faca_viz::PlotOptions::default())?;
//! # Ok(()) }
//! ```
//!
//! Text is drawn from the DejaVu Sans font bundled in `assets/fonts` with a
//! pure-Rust rasteriser: no system font or library is needed.

mod charts;
mod draw;
mod gif_out;
mod html_out;
mod scene;
mod trajectory;

use std::path::{Path, PathBuf};

pub use charts::{CellStats, MetricStat, bar_charts};
pub use faca_core::result::RunResult;
pub use gif_out::{GifOptions, gif, gif_frame_count, gif_frame_indices};
pub use html_out::html;
pub use trajectory::{Trajectory, TrajectoryRecorder};

/// Why a picture could not be written.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// Writing the output failed.
    #[error("cannot write {path}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The output path's extension names no format we write.
    #[error("cannot tell the format of {0}: use .png or .svg")]
    UnknownFormat(PathBuf),
    /// The inputs cannot be drawn (empty trajectory, mismatched agents...).
    #[error("{0}")]
    Input(String),
    /// Encoding failed.
    #[error("cannot encode {path}: {message}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Options of [`plot`] and [`compare`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlotOptions {
    /// Image width (px); for [`compare`], the width of one panel.
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Mark where each negotiation started (position of the robot that
    /// opened it, at the dialogue's start time).
    pub negotiations: bool,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions {
            width: 1000,
            height: 800,
            negotiations: true,
        }
    }
}

/// Output format of a still picture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Png,
    Svg,
}

fn format_of(path: &Path) -> Result<Format, VizError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("png") => Ok(Format::Png),
        Some("svg") => Ok(Format::Svg),
        _ => Err(VizError::UnknownFormat(path.to_path_buf())),
    }
}

pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), VizError> {
    std::fs::write(path, bytes).map_err(|source| VizError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn write_scene(scene: &scene::Scene, path: &Path) -> Result<(), VizError> {
    match format_of(path)? {
        Format::Png => write_file(path, &scene.png()),
        Format::Svg => write_file(path, scene.svg().as_bytes()),
    }
}

/// Draws one run: the world (arena, walls and gaps, obstacles), each
/// agent's path in its own colour, its start (filled disc) and goal
/// (square), a label with id, role and final priority, a diamond where
/// each negotiation started, and a title with planner, scenario, seed and
/// the headline metrics (success, TTG, MMD, FR).
///
/// The format follows `path`'s extension: `.png` (`opts.width` x
/// `opts.height` pixels) or `.svg` (same size in user units).
pub fn plot(
    run: &RunResult,
    traj: &Trajectory,
    path: impl AsRef<Path>,
    opts: &PlotOptions,
) -> Result<(), VizError> {
    let path = path.as_ref();
    format_of(path)?;
    let scene = draw::plot_scene(run, traj, opts)?;
    write_scene(&scene, path)
}

/// Draws several runs side by side, one panel per run, all at the same
/// scale and over the same extent, with one shared title and legend (the
/// paper's Fig. 2). Each panel is `opts.width` wide; the image is
/// `runs.len() * opts.width` x `opts.height`. PNG or SVG by extension.
pub fn compare(
    runs: &[(&RunResult, &Trajectory)],
    path: impl AsRef<Path>,
    opts: &PlotOptions,
) -> Result<(), VizError> {
    let path = path.as_ref();
    format_of(path)?;
    let scene = draw::compare_scene(runs, opts)?;
    write_scene(&scene, path)
}
