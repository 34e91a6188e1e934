//! Plane geometry on [`Vec2`] (glam's `DVec2`, f64).

pub use glam::DVec2 as Vec2;

/// Lengths below this are treated as zero when normalising.
pub const EPS: f64 = 1e-12;

/// The paper's rotation operator `xi = [[0, 1], [-1, 0]]`: a quarter turn
/// clockwise. Applying the same `xi` in every agent makes every pair
/// circulate the same way round (the "roundabout").
#[inline]
pub fn xi(u: Vec2) -> Vec2 {
    Vec2::new(u.y, -u.x)
}

/// `v / |v|`, or `None` when `|v|` is (numerically) zero.
#[inline]
pub fn unit(v: Vec2) -> Option<Vec2> {
    let n = v.length();
    (n > EPS).then(|| v / n)
}

/// A line segment from `a` to `b`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Segment {
    /// First end point (m).
    pub a: Vec2,
    /// Second end point (m).
    pub b: Vec2,
}

impl Segment {
    /// Segment from `a` to `b`.
    pub fn new(a: Vec2, b: Vec2) -> Self {
        Self { a, b }
    }

    /// Length (m).
    pub fn length(&self) -> f64 {
        (self.b - self.a).length()
    }

    /// Unit direction from `a` to `b` (`+x` for a degenerate segment).
    pub fn direction(&self) -> Vec2 {
        unit(self.b - self.a).unwrap_or(Vec2::X)
    }

    /// The point of the segment nearest to `p`.
    pub fn nearest_point(&self, p: Vec2) -> Vec2 {
        let ab = self.b - self.a;
        let len2 = ab.length_squared();
        if len2 <= EPS * EPS {
            return self.a;
        }
        let t = ((p - self.a).dot(ab) / len2).clamp(0.0, 1.0);
        self.a + ab * t
    }

    /// Distance from `p` to the segment (m).
    pub fn distance(&self, p: Vec2) -> f64 {
        (p - self.nearest_point(p)).length()
    }

    /// Signed distance of `p` from the segment's infinite line, positive on
    /// the left of `a -> b`.
    pub fn side(&self, p: Vec2) -> f64 {
        self.direction().perp_dot(p - self.a)
    }

    /// Where the segment `p -> q` properly crosses this segment: the
    /// parameter `s` in `[0, 1]` along `self` (from `a`) and `t` in `[0, 1]`
    /// along `p -> q`. Touching or parallel segments do not cross.
    pub fn crossing(&self, p: Vec2, q: Vec2) -> Option<(f64, f64)> {
        let r = self.b - self.a;
        let d = q - p;
        let denom = r.perp_dot(d);
        if denom.abs() <= EPS {
            return None;
        }
        let ap = p - self.a;
        let s = ap.perp_dot(d) / denom;
        let t = ap.perp_dot(r) / denom;
        ((0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t)).then_some((s, t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xi_turns_clockwise() {
        assert_eq!(xi(Vec2::X), Vec2::new(0.0, -1.0));
        assert_eq!(xi(Vec2::Y), Vec2::new(1.0, 0.0));
    }

    #[test]
    fn segment_crossing_and_nearest_point() {
        let wall = Segment::new(Vec2::new(0.0, -1.0), Vec2::new(0.0, 1.0));
        let (s, t) = wall
            .crossing(Vec2::new(-1.0, 0.5), Vec2::new(1.0, 0.5))
            .expect("crosses");
        assert!((s - 0.75).abs() < 1e-12 && (t - 0.5).abs() < 1e-12);
        assert!(
            wall.crossing(Vec2::new(-1.0, 2.0), Vec2::new(1.0, 2.0))
                .is_none()
        );
        assert_eq!(wall.nearest_point(Vec2::new(3.0, 5.0)), Vec2::new(0.0, 1.0));
        assert!((wall.distance(Vec2::new(-2.0, 0.0)) - 2.0).abs() < 1e-12);
        assert!(wall.side(Vec2::new(-1.0, 0.0)) > 0.0);
    }

    #[test]
    fn unit_of_zero_is_none() {
        assert!(unit(Vec2::ZERO).is_none());
        assert_eq!(unit(Vec2::new(0.0, 2.0)), Some(Vec2::Y));
    }
}
