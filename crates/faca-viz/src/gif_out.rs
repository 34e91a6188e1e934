//! The animated GIF replay.

use std::path::Path;

use faca_core::result::RunResult;

use crate::draw::{
    INK, MUTED, NEGOTIATION, View, agent_color, darker, draw_axes, draw_world, run_bounds,
    run_heading,
};
use crate::scene::{Anchor, Rgba, Scene, text_width};
use crate::{Trajectory, VizError, write_file};

/// Options of [`gif`].
#[derive(Debug, Clone, PartialEq)]
pub struct GifOptions {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Draw one GIF frame every `frame_step` trajectory frames (0 is taken
    /// as 1). See [`gif_frame_count`].
    pub frame_step: usize,
    /// Delay between GIF frames, in hundredths of a second (at least 2:
    /// browsers slow down faster GIFs).
    pub delay_cs: u16,
    /// Length of the trails behind the agents (s of simulated time).
    pub trail_seconds: f64,
    /// A message stays on screen from its sending until this long after
    /// its delivery (s), so that it can be read.
    pub message_hold: f64,
}

impl Default for GifOptions {
    fn default() -> Self {
        GifOptions {
            width: 720,
            height: 640,
            frame_step: 5,
            delay_cs: 5,
            trail_seconds: 6.0,
            message_hold: 1.5,
        }
    }
}

/// The trajectory frames that [`gif`] draws: `0, k, 2k, ...` with
/// `k = frame_step`, plus the last frame if that sequence misses it.
pub fn gif_frame_indices(traj_len: usize, frame_step: usize) -> Vec<usize> {
    let k = frame_step.max(1);
    let mut v: Vec<usize> = (0..traj_len).step_by(k).collect();
    if traj_len > 0 && v.last() != Some(&(traj_len - 1)) {
        v.push(traj_len - 1);
    }
    v
}

/// Number of frames [`gif`] writes for a trajectory of `traj_len` frames:
/// `ceil(traj_len / k)`, plus one if `(traj_len - 1)` is not a multiple of
/// `k` (the last frame is always shown), with `k = frame_step.max(1)`.
pub fn gif_frame_count(traj_len: usize, frame_step: usize) -> usize {
    gif_frame_indices(traj_len, frame_step).len()
}

/// Writes an animated replay: the world, agents as discs with their ids,
/// trails of the last `opts.trail_seconds`, the simulated time, and the
/// negotiation messages in flight (text at the bottom, a dashed line
/// between the two robots talking). It has [`gif_frame_count`] frames and
/// loops forever.
pub fn gif(
    run: &RunResult,
    traj: &Trajectory,
    path: impl AsRef<Path>,
    opts: &GifOptions,
) -> Result<(), VizError> {
    let path = path.as_ref();
    crate::draw::check(run, traj)?;
    let (w, h) = (opts.width.max(240), opts.height.max(240));
    let msg_lines = 3usize;
    let line_h = 16.0;
    let top = 46.0;
    let bottom = 14.0 + msg_lines as f32 * line_h;
    let v = View::fit(
        run_bounds(run, traj),
        10.0,
        top,
        w as f32 - 20.0,
        h as f32 - top - bottom,
    );
    // Static background, rasterised once.
    let mut bg = Scene::new(w, h);
    bg.text(10.0, 14.0, run_heading(run), 13.0, INK, Anchor::Start);
    draw_axes(&mut bg, &v, false);
    draw_world(&mut bg, &v, run);
    for (k, a) in run.scenario.agents.iter().enumerate() {
        let g = v.p(a.goal.x, a.goal.y);
        let c = agent_color(k);
        bg.rect(
            g.0 - 4.0,
            g.1 - 4.0,
            8.0,
            8.0,
            Some(Rgba::WHITE),
            Some((c, 2.0)),
        );
    }
    let bg = bg.raster();

    let palette = Palette::new();
    let mut out = Vec::new();
    {
        let mut enc = gif::Encoder::new(&mut out, w as u16, h as u16, &palette.rgb)
            .map_err(|e| enc_err(path, e))?;
        enc.set_repeat(gif::Repeat::Infinite)
            .map_err(|e| enc_err(path, e))?;
        let trail_frames = if traj.dt_record > 0.0 {
            (opts.trail_seconds / traj.dt_record).ceil() as usize
        } else {
            50
        };
        let n = traj.ids.len();
        for fi in gif_frame_indices(traj.len(), opts.frame_step) {
            let t = traj.times[fi];
            let mut sc = Scene::new(w, h);
            let lo = fi.saturating_sub(trail_frames);
            for k in 0..n {
                let pts: Vec<(f32, f32)> = traj.positions[lo..=fi]
                    .iter()
                    .map(|f| v.p(f[k][0], f[k][1]))
                    .collect();
                sc.polyline(pts, agent_color(k).alpha(0.75), 2.5);
            }
            // Messages on screen now, newest last.
            let live: Vec<_> = run
                .dialogues
                .iter()
                .flat_map(|d| d.messages.iter().map(move |m| (d, m)))
                .filter(|(_, m)| m.sent_at <= t + 1e-9 && t <= m.delivered_at + opts.message_hold)
                .collect();
            for (d, _) in &live {
                if let (Some(a), Some(b)) = (traj.index_of(d.robots[0]), traj.index_of(d.robots[1]))
                {
                    let pa = traj.positions[fi][a];
                    let pb = traj.positions[fi][b];
                    sc.dashed(
                        vec![v.p(pa[0], pa[1]), v.p(pb[0], pb[1])],
                        NEGOTIATION.alpha(0.6),
                        1.2,
                        (4.0, 3.0),
                    );
                }
            }
            for k in 0..n {
                let p = traj.positions[fi][k];
                let c = v.p(p[0], p[1]);
                sc.circle(c, 7.5, Some(agent_color(k)), Some((Rgba::WHITE, 1.2)));
                sc.text(
                    c.0,
                    c.1,
                    traj.ids[k].to_string(),
                    9.5,
                    Rgba::WHITE,
                    Anchor::Middle,
                );
            }
            let arrived = run
                .agents
                .iter()
                .filter(|a| a.arrival_time.is_some_and(|at| at <= t + 1e-9))
                .count();
            sc.text(
                w as f32 - 10.0,
                14.0,
                format!("t = {t:6.2} s   arrived {arrived}/{}", run.agents.len()),
                13.0,
                INK,
                Anchor::End,
            );
            let y0 = h as f32 - bottom + 4.0;
            sc.rect(
                0.0,
                y0 - 6.0,
                w as f32,
                bottom + 6.0,
                Some(Rgba::rgb(246, 246, 246)),
                None,
            );
            if live.is_empty() {
                sc.text(
                    10.0,
                    y0 + line_h / 2.0,
                    "no negotiation in flight",
                    12.0,
                    MUTED,
                    Anchor::Start,
                );
            }
            let shown = &live[live.len().saturating_sub(msg_lines)..];
            for (row, (_, m)) in shown.iter().enumerate() {
                let k = traj.index_of(m.speaker).unwrap_or(0);
                let head = format!("[{:.2} s] {} → {}: ", m.sent_at, m.speaker, m.listener);
                let y = y0 + line_h * (row as f32 + 0.5);
                sc.text(10.0, y, &head, 12.0, darker(agent_color(k)), Anchor::Start);
                let x = 10.0 + text_width(&head, 12.0);
                let text = ellipsize(&m.text, w as f32 - x - 10.0, 12.0);
                sc.text(x, y, text, 12.0, INK, Anchor::Start);
            }
            let mut pm = bg.clone();
            sc.raster_onto(&mut pm);
            let idx = palette.index(pm.data());
            let frame = gif::Frame {
                width: w as u16,
                height: h as u16,
                delay: opts.delay_cs.max(2),
                buffer: std::borrow::Cow::Owned(idx),
                ..gif::Frame::default()
            };
            enc.write_frame(&frame).map_err(|e| enc_err(path, e))?;
        }
    }
    write_file(path, &out)
}

fn enc_err(path: &Path, e: impl std::fmt::Display) -> VizError {
    VizError::Encode {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Cuts `text` with an ellipsis to fit `max_w` px.
pub(crate) fn ellipsize(text: &str, max_w: f32, size: f32) -> String {
    if text_width(text, size) <= max_w {
        return text.to_string();
    }
    let chars: Vec<char> = text.chars().collect();
    let (mut lo, mut hi) = (0, chars.len());
    while lo < hi {
        let mid = (lo + hi).div_ceil(2);
        let s: String = chars[..mid].iter().collect::<String>() + "…";
        if text_width(&s, size) <= max_w {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    chars[..lo].iter().collect::<String>() + "…"
}

/// A fixed 256-colour palette (6x7x6 colour cube plus greys) with a
/// 15-bit lookup table: fast, and the same output for the same input.
struct Palette {
    rgb: Vec<u8>,
    lut: Vec<u8>,
}

impl Palette {
    fn new() -> Self {
        let mut cols: Vec<[u8; 3]> = Vec::with_capacity(256);
        for r in 0..6u32 {
            for g in 0..7u32 {
                for b in 0..6u32 {
                    cols.push([(r * 51) as u8, (g * 255 / 6) as u8, (b * 51) as u8]);
                }
            }
        }
        // 252 so far; four light greys for backgrounds and grids.
        for v in [232u8, 246, 220, 200] {
            cols.push([v, v, v]);
        }
        let mut lut = vec![0u8; 1 << 15];
        for (i, slot) in lut.iter_mut().enumerate() {
            let r = ((i >> 10) & 31) as i32 * 255 / 31;
            let g = ((i >> 5) & 31) as i32 * 255 / 31;
            let b = (i & 31) as i32 * 255 / 31;
            let mut best = (i32::MAX, 0usize);
            for (k, c) in cols.iter().enumerate() {
                let d = (r - c[0] as i32).pow(2) * 3
                    + (g - c[1] as i32).pow(2) * 4
                    + (b - c[2] as i32).pow(2) * 2;
                if d < best.0 {
                    best = (d, k);
                }
            }
            *slot = best.1 as u8;
        }
        Palette {
            rgb: cols.iter().flatten().copied().collect(),
            lut,
        }
    }

    /// Palette indices of premultiplied RGBA bytes on an opaque canvas.
    fn index(&self, rgba: &[u8]) -> Vec<u8> {
        rgba.chunks_exact(4)
            .map(|p| {
                let i = ((p[0] as usize >> 3) << 10)
                    | ((p[1] as usize >> 3) << 5)
                    | (p[2] as usize >> 3);
                self.lut[i]
            })
            .collect()
    }
}
