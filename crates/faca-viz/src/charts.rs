//! Experiment bar charts with 95% confidence intervals.

use std::path::{Path, PathBuf};

use crate::draw::{GRID, INK, MUTED, agent_color};
use crate::scene::{Anchor, Rgba, Scene, text_width};
use crate::{VizError, write_file};

/// Mean and 95% confidence half-width of one metric over a cell's runs.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct MetricStat {
    /// Mean over the runs (None when no run gave a value, e.g. TTG with
    /// no arrival).
    pub mean: Option<f64>,
    /// Half-width of the 95% confidence interval (None or 0 for no bar).
    pub ci95: Option<f64>,
}

/// One experiment cell: a planner on a scenario, over several seeds.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CellStats {
    /// Group label on the x axis (e.g. `gap, 8 agents`); cells with the
    /// same label are drawn side by side. Empty: the scenario is used.
    pub label: String,
    /// Planner name: one bar colour per planner, in order of appearance.
    pub planner: String,
    /// Scenario name.
    pub scenario: String,
    /// Mean time to goal (s).
    pub ttg: MetricStat,
    /// Mean minimum distance (m).
    pub mmd: MetricStat,
    /// Flow rate (1/(m s)).
    pub fr: MetricStat,
}

/// Writes `ttg.png`, `mmd.png` and `fr.png` into `dir` (created if
/// missing): one group of bars per cell label, one bar per planner, with
/// 95% confidence interval whiskers. Returns the paths written.
pub fn bar_charts(cells: &[CellStats], dir: impl AsRef<Path>) -> Result<Vec<PathBuf>, VizError> {
    let dir = dir.as_ref();
    std::fs::create_dir_all(dir).map_err(|source| VizError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut out = Vec::new();
    type Get = fn(&CellStats) -> MetricStat;
    let metrics: [(&str, &str, Get); 3] = [
        ("ttg", "Mean time to goal, TTG (s)", |c| c.ttg),
        ("mmd", "Mean minimum distance, MMD (m)", |c| c.mmd),
        ("fr", "Flow rate, FR (1/(m·s))", |c| c.fr),
    ];
    for (name, title, get) in metrics {
        let sc = chart(cells, title, get);
        let path = dir.join(format!("{name}.png"));
        write_file(&path, &sc.png())?;
        out.push(path);
    }
    Ok(out)
}

fn uniq<'a>(it: impl Iterator<Item = &'a str>) -> Vec<&'a str> {
    let mut v: Vec<&str> = Vec::new();
    for s in it {
        if !v.contains(&s) {
            v.push(s);
        }
    }
    v
}

fn group_of(c: &CellStats) -> &str {
    if c.label.is_empty() {
        &c.scenario
    } else {
        &c.label
    }
}

fn chart(cells: &[CellStats], title: &str, get: fn(&CellStats) -> MetricStat) -> Scene {
    let groups = uniq(cells.iter().map(group_of));
    let planners = uniq(cells.iter().map(|c| c.planner.as_str()));
    let per = planners.len().max(1) as f32;
    let group_w = (per * 34.0 + 40.0).max(text_width("mmmmmmmmmmmm", 12.0));
    let left = 70.0;
    let w = (left + groups.len().max(1) as f32 * group_w + 30.0).max(520.0) as u32;
    let h = 460u32;
    let (top, bottom) = (70.0, 60.0);
    let ph = h as f32 - top - bottom;
    let mut sc = Scene::new(w, h);
    sc.text(16.0, 20.0, title, 16.0, INK, Anchor::Start);
    sc.text(
        16.0,
        42.0,
        "bars: mean over seeds; whiskers: 95% confidence interval",
        12.0,
        MUTED,
        Anchor::Start,
    );
    let hi = cells
        .iter()
        .filter_map(|c| {
            let s = get(c);
            s.mean.map(|m| m + s.ci95.unwrap_or(0.0).max(0.0))
        })
        .fold(0.0_f64, f64::max);
    let hi = if hi > 0.0 { hi * 1.1 } else { 1.0 };
    let step = {
        let raw = hi / 5.0;
        let mag = 10f64.powf(raw.log10().floor());
        [1.0, 2.0, 5.0, 10.0]
            .iter()
            .map(|m| m * mag)
            .find(|s| *s >= raw)
            .unwrap_or(10.0 * mag)
    };
    let y_of = |v: f64| top + ph - (v / hi) as f32 * ph;
    let x1 = w as f32 - 30.0;
    let mut g = 0.0;
    while g <= hi + 1e-12 {
        let y = y_of(g);
        sc.polyline(vec![(left, y), (x1, y)], GRID, 1.0);
        let r = (g / step).round() * step;
        sc.text(
            left - 6.0,
            y,
            format!("{}", (r * 1e6).round() / 1e6),
            11.0,
            MUTED,
            Anchor::End,
        );
        g += step;
    }
    sc.polyline(vec![(left, top + ph), (x1, top + ph)], INK, 1.0);
    for (gi, gname) in groups.iter().enumerate() {
        let gx = left + gi as f32 * group_w + 20.0;
        let bw = (group_w - 40.0) / per;
        for (pi, pname) in planners.iter().enumerate() {
            let Some(c) = cells
                .iter()
                .find(|c| group_of(c) == *gname && c.planner == *pname)
            else {
                continue;
            };
            let s = get(c);
            let x = gx + pi as f32 * bw;
            let col = agent_color(pi);
            match s.mean {
                Some(m) => {
                    let y = y_of(m.max(0.0));
                    sc.rect(x + 2.0, y, bw - 4.0, top + ph - y, Some(col), None);
                    if let Some(ci) = s.ci95.filter(|c| *c > 0.0) {
                        let (ya, yb) = (y_of((m - ci).max(0.0)), y_of(m + ci));
                        let cx = x + bw / 2.0;
                        sc.polyline(vec![(cx, ya), (cx, yb)], INK, 1.5);
                        sc.polyline(vec![(cx - 5.0, ya), (cx + 5.0, ya)], INK, 1.5);
                        sc.polyline(vec![(cx - 5.0, yb), (cx + 5.0, yb)], INK, 1.5);
                    }
                }
                None => {
                    sc.text(
                        x + bw / 2.0,
                        top + ph - 10.0,
                        "n/a",
                        10.0,
                        MUTED,
                        Anchor::Middle,
                    );
                }
            }
        }
        sc.text(
            gx + (group_w - 40.0) / 2.0,
            top + ph + 16.0,
            *gname,
            12.0,
            INK,
            Anchor::Middle,
        );
    }
    // Legend.
    let mut lx = left;
    let ly = h as f32 - 18.0;
    for (pi, pname) in planners.iter().enumerate() {
        sc.rect(lx, ly - 6.0, 12.0, 12.0, Some(agent_color(pi)), None);
        sc.text(lx + 17.0, ly, *pname, 12.0, INK, Anchor::Start);
        lx += 17.0 + text_width(pname, 12.0) + 22.0;
    }
    let _ = Rgba::WHITE;
    sc
}
