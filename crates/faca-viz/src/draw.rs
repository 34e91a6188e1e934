//! Drawing runs into scenes: the world, paths, labels, titles.

use faca_core::result::RunResult;

use crate::scene::{Anchor, Rgba, Scene, text_width};
use crate::{PlotOptions, Trajectory, VizError};

/// Agent colours: Tableau 10 without its grey, then darker variants.
const PALETTE: [Rgba; 9] = [
    Rgba::rgb(31, 119, 180),
    Rgba::rgb(255, 127, 14),
    Rgba::rgb(44, 160, 44),
    Rgba::rgb(214, 39, 40),
    Rgba::rgb(148, 103, 189),
    Rgba::rgb(140, 86, 75),
    Rgba::rgb(227, 119, 194),
    Rgba::rgb(188, 189, 34),
    Rgba::rgb(23, 190, 207),
];

pub(crate) const INK: Rgba = Rgba::rgb(40, 40, 40);
pub(crate) const MUTED: Rgba = Rgba::rgb(110, 110, 110);
pub(crate) const GRID: Rgba = Rgba::rgb(232, 232, 232);
pub(crate) const WALL: Rgba = Rgba::rgb(60, 60, 60);
pub(crate) const NEGOTIATION: Rgba = Rgba::rgb(20, 20, 20);

/// Colour of the agent at index `k` in scenario order.
pub(crate) fn agent_color(k: usize) -> Rgba {
    let base = PALETTE[k % PALETTE.len()];
    let round = (k / PALETTE.len()) as f32;
    if round == 0.0 {
        return base;
    }
    // Later rounds: darker shades of the same hues.
    let f = 0.75_f32.powf(round);
    Rgba::rgb(
        (base.0 as f32 * f) as u8,
        (base.1 as f32 * f) as u8,
        (base.2 as f32 * f) as u8,
    )
}

/// World extent in metres.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Bounds {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
}

impl Bounds {
    fn empty() -> Self {
        Bounds {
            x0: f64::INFINITY,
            x1: f64::NEG_INFINITY,
            y0: f64::INFINITY,
            y1: f64::NEG_INFINITY,
        }
    }
    fn add(&mut self, x: f64, y: f64) {
        if x.is_finite() && y.is_finite() {
            self.x0 = self.x0.min(x);
            self.x1 = self.x1.max(x);
            self.y0 = self.y0.min(y);
            self.y1 = self.y1.max(y);
        }
    }
    fn union(&mut self, o: &Bounds) {
        self.add(o.x0, o.y0);
        self.add(o.x1, o.y1);
    }
    fn padded(self, frac: f64) -> Self {
        let (mut b, w, h) = (self, self.x1 - self.x0, self.y1 - self.y0);
        let p = (w.max(h) * frac).max(1.0);
        b.x0 -= p;
        b.x1 += p;
        b.y0 -= p;
        b.y1 += p;
        b
    }
}

/// What the world extent of a run is: agents' starts, goals and paths,
/// obstacles and the arena circle (walls are clipped to it).
pub(crate) fn run_bounds(run: &RunResult, traj: &Trajectory) -> Bounds {
    let mut b = Bounds::empty();
    for a in &run.scenario.agents {
        b.add(a.start.x, a.start.y);
        b.add(a.goal.x, a.goal.y);
    }
    for f in &traj.positions {
        for p in f {
            b.add(p[0], p[1]);
        }
    }
    for o in &run.scenario.obstacles {
        b.add(o.center.x - o.radius, o.center.y - o.radius);
        b.add(o.center.x + o.radius, o.center.y + o.radius);
    }
    if let Some(r) = arena_radius(run) {
        b.add(-r, -r);
        b.add(r, r);
    }
    if !b.x0.is_finite() {
        b = Bounds {
            x0: -1.0,
            x1: 1.0,
            y0: -1.0,
            y1: 1.0,
        };
    }
    b.padded(0.05)
}

/// The arena circle round the origin, when every start and goal lies on
/// it (the presets' layouts).
pub(crate) fn arena_radius(run: &RunResult) -> Option<f64> {
    let r: Vec<f64> = run
        .scenario
        .agents
        .iter()
        .flat_map(|a| [a.start.length(), a.goal.length()])
        .collect();
    let lo = r.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = r.iter().copied().fold(0.0, f64::max);
    (r.len() >= 2 && lo > 1.0 && hi / lo < 1.02).then_some((lo + hi) / 2.0)
}

/// A world-to-pixel mapping, equal scale on both axes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct View {
    pub b: Bounds,
    pub s: f64,
    pub ox: f64,
    pub oy: f64,
    /// The pixel rectangle of the plot area.
    pub px: (f32, f32, f32, f32),
}

impl View {
    /// Fits `b` into the pixel rectangle `(x, y, w, h)`, centred.
    pub fn fit(b: Bounds, x: f32, y: f32, w: f32, h: f32) -> View {
        let s = (w as f64 / (b.x1 - b.x0)).min(h as f64 / (b.y1 - b.y0));
        let ox = x as f64 + (w as f64 - (b.x1 - b.x0) * s) / 2.0;
        let oy = y as f64 + (h as f64 - (b.y1 - b.y0) * s) / 2.0;
        let pw = ((b.x1 - b.x0) * s) as f32;
        let ph = ((b.y1 - b.y0) * s) as f32;
        View {
            b,
            s,
            ox,
            oy,
            px: (ox as f32, oy as f32, pw, ph),
        }
    }
    pub fn p(&self, x: f64, y: f64) -> (f32, f32) {
        (
            (self.ox + (x - self.b.x0) * self.s) as f32,
            (self.oy + (self.b.y1 - y) * self.s) as f32,
        )
    }
}

/// Clips segment `a`-`b` to the bounds (Liang-Barsky).
fn clip(b: &Bounds, a: (f64, f64), c: (f64, f64)) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (c.0 - a.0, c.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a.0 - b.x0),
        (dx, b.x1 - a.0),
        (-dy, a.1 - b.y0),
        (dy, b.y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// A "nice" grid step for a span of `span` metres.
fn nice_step(span: f64, target_lines: f64) -> f64 {
    let raw = span / target_lines;
    let mag = 10f64.powf(raw.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if raw <= m * mag {
            return m * mag;
        }
    }
    10.0 * mag
}

/// Frame, grid and axis ticks of the plot area.
pub(crate) fn draw_axes(sc: &mut Scene, v: &View, ticks: bool) {
    let (x, y, w, h) = v.px;
    let b = v.b;
    let step = nice_step((b.x1 - b.x0).max(b.y1 - b.y0), 8.0);
    let mut gx = (b.x0 / step).ceil() * step;
    while gx <= b.x1 {
        let (px, _) = v.p(gx, 0.0);
        sc.polyline(vec![(px, y), (px, y + h)], GRID, 1.0);
        if ticks {
            sc.text(px, y + h + 11.0, fmt_tick(gx), 11.0, MUTED, Anchor::Middle);
        }
        gx += step;
    }
    let mut gy = (b.y0 / step).ceil() * step;
    while gy <= b.y1 {
        let (_, py) = v.p(0.0, gy);
        sc.polyline(vec![(x, py), (x + w, py)], GRID, 1.0);
        if ticks {
            sc.text(x - 5.0, py, fmt_tick(gy), 11.0, MUTED, Anchor::End);
        }
        gy += step;
    }
    sc.rect(x, y, w, h, None, Some((Rgba::rgb(170, 170, 170), 1.0)));
    if ticks {
        sc.text(x + w, y + h + 25.0, "x (m)", 11.0, MUTED, Anchor::End);
    }
}

fn fmt_tick(v: f64) -> String {
    let r = (v * 1000.0).round() / 1000.0;
    if r == 0.0 { "0".into() } else { format!("{r}") }
}

/// Arena circle, walls (gaps left open) and obstacles.
pub(crate) fn draw_world(sc: &mut Scene, v: &View, run: &RunResult) {
    if let Some(r) = arena_radius(run) {
        let pts = (0..=180)
            .map(|k| {
                let a = k as f64 / 180.0 * std::f64::consts::TAU;
                v.p(r * a.cos(), r * a.sin())
            })
            .collect();
        sc.dashed(pts, Rgba::rgb(185, 185, 185), 1.0, (5.0, 4.0));
    }
    for o in &run.scenario.obstacles {
        let c = v.p(o.center.x, o.center.y);
        sc.circle(
            c,
            (o.radius * v.s) as f32,
            Some(Rgba::rgb(205, 205, 205)),
            Some((Rgba::rgb(120, 120, 120), 1.2)),
        );
    }
    for w in &run.scenario.walls {
        for seg in w.solid_segments() {
            if let Some((a, b)) = clip(&v.b, (seg.a.x, seg.a.y), (seg.b.x, seg.b.y)) {
                sc.polyline(vec![v.p(a.0, a.1), v.p(b.0, b.1)], WALL, 3.5);
            }
        }
        // Gaps are often a few pixels wide: mark their ends with short
        // red ticks across the wall.
        let d = (w.to - w.from).normalize_or_zero();
        let nrm = (-d.y, d.x);
        for (lo, hi) in w.gap_intervals() {
            for at in [lo, hi] {
                let p = w.from + d * at;
                let (px, py) = v.p(p.x, p.y);
                let (dx, dy) = (nrm.0 as f32 * 7.0, -nrm.1 as f32 * 7.0);
                sc.polyline(
                    vec![(px - dx, py - dy), (px + dx, py + dy)],
                    Rgba::rgb(200, 30, 30),
                    2.0,
                );
            }
        }
    }
}

/// A diamond marker.
pub(crate) fn diamond(sc: &mut Scene, c: (f32, f32), r: f32, fill: Rgba, stroke: Rgba) {
    sc.polygon(
        vec![
            (c.0, c.1 - r),
            (c.0 + r, c.1),
            (c.0, c.1 + r),
            (c.0 - r, c.1),
        ],
        Some(fill),
        Some((stroke, 1.0)),
    );
}

/// Where each negotiation started: the opener's position at the start.
pub(crate) fn negotiation_points(run: &RunResult, traj: &Trajectory) -> Vec<[f64; 2]> {
    run.dialogues
        .iter()
        .filter_map(|d| traj.position_at(d.robots[0], d.started_at))
        .collect()
}

/// Axis-aligned pixel rectangles, for label placement.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Boxr {
    x0: f32,
    y0: f32,
    x1: f32,
    y1: f32,
}

impl Boxr {
    fn overlaps(&self, o: &Boxr) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
    fn inside(&self, x: f32, y: f32, w: f32, h: f32) -> bool {
        self.x0 >= x && self.y0 >= y && self.x1 <= x + w && self.y1 <= y + h
    }
}

/// Greedy label placement: tries positions round each anchor, nearest
/// first, and takes the first that overlaps no placed label or obstacle
/// box and stays inside the area.
pub(crate) struct Labeller {
    placed: Vec<Boxr>,
    area: (f32, f32, f32, f32),
}

impl Labeller {
    pub fn new(area: (f32, f32, f32, f32)) -> Self {
        Labeller {
            placed: Vec::new(),
            area,
        }
    }

    /// Reserves a box (a marker) that labels must not cover.
    pub fn block(&mut self, c: (f32, f32), r: f32) {
        self.placed.push(Boxr {
            x0: c.0 - r,
            y0: c.1 - r,
            x1: c.0 + r,
            y1: c.1 + r,
        });
    }

    /// Places a label of `w` x `h` px near `anchor`, preferring the
    /// direction `pref` (unit vector, pixels); returns its centre.
    pub fn place(&mut self, anchor: (f32, f32), w: f32, h: f32, pref: (f32, f32)) -> (f32, f32) {
        let base = pref.1.atan2(pref.0);
        let mut first = None;
        for dist in [10.0_f32, 18.0, 28.0, 40.0, 55.0, 75.0] {
            for k in 0..16 {
                // Alternate either side of the preferred direction.
                let off = ((k + 1) / 2) as f32 * std::f32::consts::PI / 8.0;
                let ang = if k % 2 == 0 { base + off } else { base - off };
                let (dx, dy) = (ang.cos(), ang.sin());
                // Distance from the anchor to the box edge along the ray.
                let cx = anchor.0 + dx * (dist + w / 2.0 * dx.abs());
                let cy = anchor.1 + dy * (dist + h / 2.0 * dy.abs());
                let b = Boxr {
                    x0: cx - w / 2.0,
                    y0: cy - h / 2.0,
                    x1: cx + w / 2.0,
                    y1: cy + h / 2.0,
                };
                let (ax, ay, aw, ah) = self.area;
                if !b.inside(ax, ay, aw, ah) {
                    continue;
                }
                if first.is_none() {
                    first = Some((b, (cx, cy)));
                }
                if self.placed.iter().all(|p| !p.overlaps(&b)) {
                    self.placed.push(b);
                    return (cx, cy);
                }
            }
        }
        let (b, c) = first.unwrap_or((
            Boxr {
                x0: anchor.0,
                y0: anchor.1,
                x1: anchor.0 + w,
                y1: anchor.1 + h,
            },
            (anchor.0 + w / 2.0, anchor.1),
        ));
        self.placed.push(b);
        c
    }
}

/// Label text of an agent: id, role and final priority.
fn agent_label(run: &RunResult, id: u32, long: bool) -> String {
    match run.agents.iter().find(|a| a.id == id) {
        Some(a) if long => format!("{} {} · p {:.2}", a.id, a.role, a.final_priority),
        Some(a) => format!("{} · p {:.2}", a.id, a.final_priority),
        None => format!("{id}"),
    }
}

/// Paths, starts, goals, negotiation markers and labels of one run.
fn draw_run(
    sc: &mut Scene,
    v: &View,
    run: &RunResult,
    traj: &Trajectory,
    opts: &PlotOptions,
    long: bool,
) {
    draw_world(sc, v, run);
    let n = traj.ids.len();
    // Paths first, so that markers and labels sit on top.
    for k in 0..n {
        let pts: Vec<(f32, f32)> = traj
            .positions
            .iter()
            .filter_map(|f| f.get(k))
            .map(|p| v.p(p[0], p[1]))
            .collect();
        sc.polyline(pts, agent_color(k), 2.0);
    }
    let negs = if opts.negotiations {
        negotiation_points(run, traj)
    } else {
        Vec::new()
    };
    for p in &negs {
        diamond(
            sc,
            v.p(p[0], p[1]),
            4.5,
            Rgba::rgb(255, 215, 0).alpha(0.85),
            NEGOTIATION,
        );
    }
    let mut lab = Labeller::new(v.px);
    let centre = v.p((v.b.x0 + v.b.x1) / 2.0, (v.b.y0 + v.b.y1) / 2.0);
    let specs: Vec<_> = traj
        .ids
        .iter()
        .map(|&id| run.scenario.agents.iter().find(|a| a.id == id))
        .collect();
    for (k, spec) in specs.iter().enumerate() {
        let Some(a) = spec else { continue };
        let c = agent_color(k);
        let s = v.p(a.start.x, a.start.y);
        let g = v.p(a.goal.x, a.goal.y);
        sc.circle(s, 5.5, Some(c), Some((Rgba::WHITE, 1.5)));
        sc.rect(
            g.0 - 5.0,
            g.1 - 5.0,
            10.0,
            10.0,
            Some(Rgba::WHITE),
            Some((c, 2.5)),
        );
        lab.block(s, 7.0);
        lab.block(g, 7.0);
    }
    for p in &negs {
        lab.block(v.p(p[0], p[1]), 4.0);
    }
    // Agents that never arrived: a cross where they ended.
    for (k, &id) in traj.ids.iter().enumerate() {
        let arrived = run.agents.iter().any(|a| a.id == id && a.arrived);
        if let (false, Some(last)) = (arrived, traj.positions.last()) {
            let (x, y) = v.p(last[k][0], last[k][1]);
            let c = agent_color(k);
            sc.polyline(vec![(x - 5.0, y - 5.0), (x + 5.0, y + 5.0)], c, 2.5);
            sc.polyline(vec![(x - 5.0, y + 5.0), (x + 5.0, y - 5.0)], c, 2.5);
        }
    }
    let size = 12.0;
    for (k, spec) in specs.iter().enumerate() {
        let Some(a) = spec else { continue };
        let c = agent_color(k);
        let s = v.p(a.start.x, a.start.y);
        let text = agent_label(run, a.id, long);
        let (w, h) = (text_width(&text, size) + 8.0, size + 6.0);
        let out = unit((s.0 - centre.0, s.1 - centre.1));
        let (cx, cy) = lab.place(s, w, h, out);
        sc.rect(
            cx - w / 2.0,
            cy - h / 2.0,
            w,
            h,
            Some(Rgba::WHITE.alpha(0.88)),
            Some((c, 1.2)),
        );
        sc.text(cx, cy, text, size, darker(c), Anchor::Middle);
        // Goal: the id only.
        let g = v.p(a.goal.x, a.goal.y);
        let text = format!("{}", a.id);
        let (w, h) = (text_width(&text, 11.0) + 6.0, 15.0);
        let out = unit((g.0 - centre.0, g.1 - centre.1));
        let (cx, cy) = lab.place(g, w, h, out);
        sc.rect(
            cx - w / 2.0,
            cy - h / 2.0,
            w,
            h,
            Some(Rgba::WHITE.alpha(0.88)),
            None,
        );
        sc.text(cx, cy, text, 11.0, darker(c), Anchor::Middle);
    }
}

/// A darker shade of `c`, for text on white.
pub(crate) fn darker(c: Rgba) -> Rgba {
    Rgba::rgb(
        (c.0 as f32 * 0.72) as u8,
        (c.1 as f32 * 0.72) as u8,
        (c.2 as f32 * 0.72) as u8,
    )
}

fn unit(d: (f32, f32)) -> (f32, f32) {
    let l = (d.0 * d.0 + d.1 * d.1).sqrt();
    if l < 1e-3 {
        (1.0, 0.0)
    } else {
        (d.0 / l, d.1 / l)
    }
}

fn opt(v: Option<f64>, digits: usize, unit: &str) -> String {
    match v {
        Some(x) => format!("{x:.digits$}{unit}"),
        None => "n/a".into(),
    }
}

/// "FACA · gap · 8 agents · seed 0".
pub(crate) fn run_heading(run: &RunResult) -> String {
    format!(
        "{} · scenario {} · {} agents · negotiator {} · seed {}",
        run.planner.to_uppercase(),
        run.scenario.name,
        run.agents.len(),
        run.negotiator,
        run.seed
    )
}

/// The headline metrics line.
pub(crate) fn metrics_line(run: &RunResult) -> String {
    let m = &run.metrics;
    format!(
        "success {} ({}/{} arrived) · TTG {} · MMD {} · FR {} · {} negotiations",
        if m.success { "yes" } else { "no" },
        m.arrived,
        m.agents,
        opt(m.ttg_mean, 2, " s"),
        opt(m.mmd, 3, " m"),
        opt(m.flow_rate, 3, " /(m·s)"),
        m.negotiations
    )
}

/// The legend along the bottom.
pub(crate) fn draw_legend(
    sc: &mut Scene,
    x: f32,
    y: f32,
    run: &RunResult,
    negotiations: bool,
    label: &str,
) {
    let mut cx = x;
    let size = 12.0;
    let gap = 22.0;
    let ink = INK;
    sc.circle((cx + 5.0, y), 5.5, Some(MUTED), Some((Rgba::WHITE, 1.5)));
    sc.text(cx + 15.0, y, "start", size, ink, Anchor::Start);
    cx += 15.0 + text_width("start", size) + gap;
    sc.rect(
        cx,
        y - 5.0,
        10.0,
        10.0,
        Some(Rgba::WHITE),
        Some((MUTED, 2.5)),
    );
    sc.text(cx + 16.0, y, "goal", size, ink, Anchor::Start);
    cx += 16.0 + text_width("goal", size) + gap;
    if negotiations {
        diamond(sc, (cx + 5.0, y), 5.0, Rgba::rgb(255, 215, 0), NEGOTIATION);
        let t = "negotiation started";
        sc.text(cx + 15.0, y, t, size, ink, Anchor::Start);
        cx += 15.0 + text_width(t, size) + gap;
    }
    if !run.scenario.walls.is_empty() {
        sc.polyline(vec![(cx, y), (cx + 18.0, y)], WALL, 3.5);
        let widths: Vec<String> = run
            .scenario
            .walls
            .iter()
            .flat_map(|w| w.gaps.iter().map(|g| format!("{} m", g.width)))
            .collect();
        let t = if widths.is_empty() {
            "wall".to_string()
        } else {
            format!("wall, gap {}", widths.join(", "))
        };
        sc.text(cx + 24.0, y, &t, size, ink, Anchor::Start);
        cx += 24.0 + text_width(&t, size) + gap;
    }
    if arena_radius(run).is_some() {
        sc.dashed(
            vec![(cx, y), (cx + 18.0, y)],
            Rgba::rgb(150, 150, 150),
            1.0,
            (5.0, 4.0),
        );
        sc.text(cx + 24.0, y, "arena", size, ink, Anchor::Start);
        cx += 24.0 + text_width("arena", size) + gap;
    }
    sc.text(cx, y, label, size, MUTED, Anchor::Start);
}

pub(crate) fn check(run: &RunResult, traj: &Trajectory) -> Result<(), VizError> {
    if traj.is_empty() {
        return Err(VizError::Input("the trajectory has no frame".into()));
    }
    if traj.positions.iter().any(|f| f.len() != traj.ids.len()) {
        return Err(VizError::Input(
            "every trajectory frame must hold one position per agent".into(),
        ));
    }
    if run.scenario.agents.len() != traj.ids.len() {
        return Err(VizError::Input(format!(
            "the run has {} agents but the trajectory {}",
            run.scenario.agents.len(),
            traj.ids.len()
        )));
    }
    Ok(())
}

/// The scene of [`crate::plot`].
pub(crate) fn plot_scene(
    run: &RunResult,
    traj: &Trajectory,
    opts: &PlotOptions,
) -> Result<Scene, VizError> {
    check(run, traj)?;
    let (w, h) = (opts.width.max(200), opts.height.max(200));
    let mut sc = Scene::new(w, h);
    sc.text(16.0, 18.0, run_heading(run), 16.0, INK, Anchor::Start);
    sc.text(16.0, 40.0, metrics_line(run), 13.0, MUTED, Anchor::Start);
    let top = 58.0;
    let bottom = 56.0;
    let left = 44.0;
    let right = 16.0;
    let v = View::fit(
        run_bounds(run, traj),
        left,
        top,
        w as f32 - left - right,
        h as f32 - top - bottom,
    );
    draw_axes(&mut sc, &v, true);
    draw_run(&mut sc, &v, run, traj, opts, true);
    draw_legend(
        &mut sc,
        left,
        h as f32 - 14.0,
        run,
        opts.negotiations,
        "label: id role · final priority",
    );
    Ok(sc)
}

/// The scene of [`crate::compare`].
pub(crate) fn compare_scene(
    runs: &[(&RunResult, &Trajectory)],
    opts: &PlotOptions,
) -> Result<Scene, VizError> {
    let Some(first) = runs.first() else {
        return Err(VizError::Input("compare needs at least one run".into()));
    };
    let mut b = run_bounds(first.0, first.1);
    for (r, t) in runs {
        check(r, t)?;
        b.union(&run_bounds(r, t));
    }
    let pw = opts.width.max(200);
    let h = opts.height.max(200);
    let mut sc = Scene::new(pw * runs.len() as u32, h);
    let r0 = first.0;
    sc.text(
        16.0,
        18.0,
        format!(
            "scenario {} · {} agents · negotiator {} · seed {}",
            r0.scenario.name,
            r0.agents.len(),
            r0.negotiator,
            r0.seed
        ),
        16.0,
        INK,
        Anchor::Start,
    );
    let top = 80.0;
    let bottom = 56.0;
    // One view size for all panels: same scale.
    let inner_w = pw as f32 - 44.0 - 12.0;
    let inner_h = h as f32 - top - bottom;
    for (k, (run, traj)) in runs.iter().enumerate() {
        let x = k as f32 * pw as f32;
        let v = View::fit(b, x + 44.0, top, inner_w, inner_h);
        sc.text(
            x + 44.0,
            46.0,
            run.planner.to_uppercase(),
            15.0,
            INK,
            Anchor::Start,
        );
        let m = &run.metrics;
        let line = format!(
            "{}/{} arrived · TTG {} · MMD {} · FR {}",
            m.arrived,
            m.agents,
            opt(m.ttg_mean, 1, " s"),
            opt(m.mmd, 2, " m"),
            opt(m.flow_rate, 3, "")
        );
        sc.text(x + 44.0, 66.0, line, 12.0, MUTED, Anchor::Start);
        draw_axes(&mut sc, &v, true);
        draw_run(&mut sc, &v, run, traj, opts, false);
    }
    draw_legend(
        &mut sc,
        44.0,
        h as f32 - 14.0,
        r0,
        opts.negotiations,
        "label: id · final priority",
    );
    Ok(sc)
}
