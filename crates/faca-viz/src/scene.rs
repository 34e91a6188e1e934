//! A tiny retained drawing: primitives in pixel coordinates (y down) that
//! render either to an anti-aliased RGBA pixmap (tiny-skia for shapes,
//! ab_glyph with the bundled font for text) or to SVG text.

use std::fmt::Write as _;
use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use tiny_skia::{
    FillRule, LineCap, LineJoin, Paint, PathBuilder, Pixmap, Rect, Stroke, StrokeDash, Transform,
};

/// The bundled font (DejaVu Sans, Bitstream Vera licence, see
/// `assets/fonts/LICENSE-DejaVu.txt`).
pub(crate) const FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
/// Font family written into SVG; DejaVu Sans has the same metrics as what
/// we measured with, other sans-serif fonts are close.
const SVG_FONT: &str = "DejaVu Sans, Verdana, sans-serif";

pub(crate) fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).expect("the bundled font parses"))
}

/// An sRGB colour with straight alpha.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rgba(pub u8, pub u8, pub u8, pub f32);

impl Rgba {
    pub const WHITE: Rgba = Rgba(255, 255, 255, 1.0);

    pub const fn rgb(r: u8, g: u8, b: u8) -> Self {
        Rgba(r, g, b, 1.0)
    }
    pub fn alpha(self, a: f32) -> Self {
        Rgba(self.0, self.1, self.2, a)
    }
    pub fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
    fn paint(self) -> Paint<'static> {
        let mut p = Paint::default();
        p.set_color_rgba8(
            self.0,
            self.1,
            self.2,
            (self.3.clamp(0.0, 1.0) * 255.0).round() as u8,
        );
        p.anti_alias = true;
        p
    }
}

/// Horizontal text anchor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Anchor {
    Start,
    Middle,
    End,
}

/// One drawing primitive.
#[derive(Debug, Clone)]
pub(crate) enum Prim {
    Path {
        pts: Vec<(f32, f32)>,
        closed: bool,
        fill: Option<Rgba>,
        stroke: Option<(Rgba, f32)>,
        dash: Option<(f32, f32)>,
    },
    Circle {
        c: (f32, f32),
        r: f32,
        fill: Option<Rgba>,
        stroke: Option<(Rgba, f32)>,
    },
    Rect {
        x: f32,
        y: f32,
        w: f32,
        h: f32,
        fill: Option<Rgba>,
        stroke: Option<(Rgba, f32)>,
    },
    /// `y` is the vertical centre of the capitals.
    Text {
        x: f32,
        y: f32,
        text: String,
        size: f32,
        color: Rgba,
        anchor: Anchor,
    },
}

/// Width (px) of `text` at `size` px in the bundled font.
pub(crate) fn text_width(text: &str, size: f32) -> f32 {
    let f = font().as_scaled(PxScale::from(size));
    let mut w = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            w += f.kern(p, id);
        }
        w += f.h_advance(id);
        prev = Some(id);
    }
    w
}

/// Offset from the capitals' vertical centre down to the baseline.
fn baseline_offset(size: f32) -> f32 {
    0.36 * size
}

/// A list of primitives on a `w` x `h` pixel canvas.
#[derive(Debug, Clone)]
pub(crate) struct Scene {
    pub w: u32,
    pub h: u32,
    pub prims: Vec<Prim>,
}

impl Scene {
    pub fn new(w: u32, h: u32) -> Self {
        Scene {
            w,
            h,
            prims: Vec::new(),
        }
    }

    pub fn polyline(&mut self, pts: Vec<(f32, f32)>, color: Rgba, width: f32) {
        self.prims.push(Prim::Path {
            pts,
            closed: false,
            fill: None,
            stroke: Some((color, width)),
            dash: None,
        });
    }

    pub fn dashed(&mut self, pts: Vec<(f32, f32)>, color: Rgba, width: f32, dash: (f32, f32)) {
        self.prims.push(Prim::Path {
            pts,
            closed: false,
            fill: None,
            stroke: Some((color, width)),
            dash: Some(dash),
        });
    }

    pub fn polygon(
        &mut self,
        pts: Vec<(f32, f32)>,
        fill: Option<Rgba>,
        stroke: Option<(Rgba, f32)>,
    ) {
        self.prims.push(Prim::Path {
            pts,
            closed: true,
            fill,
            stroke,
            dash: None,
        });
    }

    pub fn circle(
        &mut self,
        c: (f32, f32),
        r: f32,
        fill: Option<Rgba>,
        stroke: Option<(Rgba, f32)>,
    ) {
        self.prims.push(Prim::Circle { c, r, fill, stroke });
    }

    pub fn rect(
        &mut self,
        x: f32,
        y: f32,
        w: f32,
        h: f32,
        fill: Option<Rgba>,
        stroke: Option<(Rgba, f32)>,
    ) {
        self.prims.push(Prim::Rect {
            x,
            y,
            w,
            h,
            fill,
            stroke,
        });
    }

    pub fn text(
        &mut self,
        x: f32,
        y: f32,
        text: impl Into<String>,
        size: f32,
        color: Rgba,
        anchor: Anchor,
    ) {
        self.prims.push(Prim::Text {
            x,
            y,
            text: text.into(),
            size,
            color,
            anchor,
        });
    }

    /// Rasterises onto a fresh pixmap with a white background.
    pub fn raster(&self) -> Pixmap {
        let mut pm = Pixmap::new(self.w.max(1), self.h.max(1)).expect("non-zero pixmap");
        pm.fill(tiny_skia::Color::WHITE);
        self.raster_onto(&mut pm);
        pm
    }

    /// Rasterises onto `pm`.
    pub fn raster_onto(&self, pm: &mut Pixmap) {
        for p in &self.prims {
            match p {
                Prim::Path {
                    pts,
                    closed,
                    fill,
                    stroke,
                    dash,
                } => {
                    if pts.len() < 2 {
                        continue;
                    }
                    let mut pb = PathBuilder::new();
                    pb.move_to(pts[0].0, pts[0].1);
                    for q in &pts[1..] {
                        pb.line_to(q.0, q.1);
                    }
                    if *closed {
                        pb.close();
                    }
                    let Some(path) = pb.finish() else { continue };
                    if let Some(f) = fill {
                        pm.fill_path(
                            &path,
                            &f.paint(),
                            FillRule::Winding,
                            Transform::identity(),
                            None,
                        );
                    }
                    if let Some((c, w)) = stroke {
                        let mut s = Stroke {
                            width: *w,
                            line_cap: LineCap::Round,
                            line_join: LineJoin::Round,
                            ..Stroke::default()
                        };
                        if let Some((on, off)) = dash {
                            s.dash = StrokeDash::new(vec![*on, *off], 0.0);
                            s.line_cap = LineCap::Butt;
                        }
                        pm.stroke_path(&path, &c.paint(), &s, Transform::identity(), None);
                    }
                }
                Prim::Circle { c, r, fill, stroke } => {
                    let Some(path) = PathBuilder::from_circle(c.0, c.1, r.max(0.01)) else {
                        continue;
                    };
                    if let Some(f) = fill {
                        pm.fill_path(
                            &path,
                            &f.paint(),
                            FillRule::Winding,
                            Transform::identity(),
                            None,
                        );
                    }
                    if let Some((col, w)) = stroke {
                        let s = Stroke {
                            width: *w,
                            ..Stroke::default()
                        };
                        pm.stroke_path(&path, &col.paint(), &s, Transform::identity(), None);
                    }
                }
                Prim::Rect {
                    x,
                    y,
                    w,
                    h,
                    fill,
                    stroke,
                } => {
                    let Some(r) = Rect::from_xywh(*x, *y, w.max(0.01), h.max(0.01)) else {
                        continue;
                    };
                    if let Some(f) = fill {
                        pm.fill_rect(r, &f.paint(), Transform::identity(), None);
                    }
                    if let Some((col, sw)) = stroke {
                        let path = PathBuilder::from_rect(r);
                        let s = Stroke {
                            width: *sw,
                            ..Stroke::default()
                        };
                        pm.stroke_path(&path, &col.paint(), &s, Transform::identity(), None);
                    }
                }
                Prim::Text {
                    x,
                    y,
                    text,
                    size,
                    color,
                    anchor,
                } => draw_text(pm, *x, *y, text, *size, *color, *anchor),
            }
        }
    }

    /// PNG bytes.
    pub fn png(&self) -> Vec<u8> {
        self.raster()
            .encode_png()
            .expect("PNG encoding of a pixmap")
    }

    /// SVG document.
    pub fn svg(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            r##"<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">
<rect x="0" y="0" width="{w}" height="{h}" fill="#ffffff"/>"##,
            w = self.w,
            h = self.h
        );
        for p in &self.prims {
            match p {
                Prim::Path {
                    pts,
                    closed,
                    fill,
                    stroke,
                    dash,
                } => {
                    if pts.len() < 2 {
                        continue;
                    }
                    let tag = if *closed { "polygon" } else { "polyline" };
                    let _ = write!(s, "<{tag} points=\"");
                    for (i, q) in pts.iter().enumerate() {
                        let sep = if i == 0 { "" } else { " " };
                        let _ = write!(s, "{sep}{:.1},{:.1}", q.0, q.1);
                    }
                    let _ = write!(s, "\"{}{}", fill_attr(*fill), stroke_attr(*stroke));
                    if let Some((on, off)) = dash {
                        let _ = write!(s, " stroke-dasharray=\"{on:.1} {off:.1}\"");
                    } else if stroke.is_some() {
                        s.push_str(" stroke-linecap=\"round\" stroke-linejoin=\"round\"");
                    }
                    s.push_str("/>\n");
                }
                Prim::Circle { c, r, fill, stroke } => {
                    let _ = writeln!(
                        s,
                        "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"{:.2}\"{}{}/>",
                        c.0,
                        c.1,
                        r,
                        fill_attr(*fill),
                        stroke_attr(*stroke)
                    );
                }
                Prim::Rect {
                    x,
                    y,
                    w,
                    h,
                    fill,
                    stroke,
                } => {
                    let _ = writeln!(
                        s,
                        "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{h:.1}\"{}{}/>",
                        fill_attr(*fill),
                        stroke_attr(*stroke)
                    );
                }
                Prim::Text {
                    x,
                    y,
                    text,
                    size,
                    color,
                    anchor,
                } => {
                    let a = match anchor {
                        Anchor::Start => "start",
                        Anchor::Middle => "middle",
                        Anchor::End => "end",
                    };
                    let _ = writeln!(
                        s,
                        "<text x=\"{x:.1}\" y=\"{:.1}\" font-family=\"{SVG_FONT}\" font-size=\"{size:.1}\" text-anchor=\"{a}\"{}>{}</text>",
                        y + baseline_offset(*size),
                        fill_attr(Some(*color)),
                        xml_escape(text)
                    );
                }
            }
        }
        s.push_str("</svg>\n");
        s
    }
}

fn fill_attr(fill: Option<Rgba>) -> String {
    match fill {
        None => " fill=\"none\"".into(),
        Some(c) if c.3 >= 1.0 => format!(" fill=\"{}\"", c.hex()),
        Some(c) => format!(" fill=\"{}\" fill-opacity=\"{:.3}\"", c.hex(), c.3),
    }
}

fn stroke_attr(stroke: Option<(Rgba, f32)>) -> String {
    match stroke {
        None => String::new(),
        Some((c, w)) if c.3 >= 1.0 => format!(" stroke=\"{}\" stroke-width=\"{w:.2}\"", c.hex()),
        Some((c, w)) => format!(
            " stroke=\"{}\" stroke-opacity=\"{:.3}\" stroke-width=\"{w:.2}\"",
            c.hex(),
            c.3
        ),
    }
}

/// Escapes text for XML content and attributes.
pub(crate) fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\n' && c != '\t' => {}
            c => o.push(c),
        }
    }
    o
}

/// Draws `text` with ab_glyph, blending coverage into the premultiplied
/// RGBA bytes of `pm`.
fn draw_text(pm: &mut Pixmap, x: f32, y: f32, text: &str, size: f32, color: Rgba, anchor: Anchor) {
    let f = font().as_scaled(PxScale::from(size));
    let width = text_width(text, size);
    let mut pen = match anchor {
        Anchor::Start => x,
        Anchor::Middle => x - width / 2.0,
        Anchor::End => x - width,
    };
    let base = y + baseline_offset(size);
    let (w, h) = (pm.width() as i32, pm.height() as i32);
    let data = pm.data_mut();
    let mut prev = None;
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            pen += f.kern(p, id);
        }
        prev = Some(id);
        let glyph = id.with_scale_and_position(PxScale::from(size), ab_glyph::point(pen, base));
        pen += f.h_advance(id);
        let Some(outline) = font().outline_glyph(glyph) else {
            continue;
        };
        let b = outline.px_bounds();
        outline.draw(|gx, gy, cov| {
            let px = b.min.x as i32 + gx as i32;
            let py = b.min.y as i32 + gy as i32;
            if px < 0 || py < 0 || px >= w || py >= h {
                return;
            }
            let a = (cov.clamp(0.0, 1.0) * color.3).clamp(0.0, 1.0);
            if a <= 0.0 {
                return;
            }
            let i = ((py * w + px) * 4) as usize;
            let src = [
                color.0 as f32 * a,
                color.1 as f32 * a,
                color.2 as f32 * a,
                255.0 * a,
            ];
            for k in 0..4 {
                let d = data[i + k] as f32;
                data[i + k] = (src[k] + d * (1.0 - a)).round().clamp(0.0, 255.0) as u8;
            }
        });
    }
}
