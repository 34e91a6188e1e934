//! Uniform-grid neighbour search, rebuilt each step in linear time by a
//! counting sort. Queries visit cells in a fixed order and agents within a
//! cell in index order, so results are deterministic.

use crate::geometry::Vec2;

/// A uniform grid over a set of points.
#[derive(Debug, Clone, Default)]
pub struct Grid {
    cell: f64,
    origin: Vec2,
    nx: usize,
    ny: usize,
    /// `starts[c]..starts[c + 1]` indexes `items` for cell `c`.
    starts: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
}

/// Above this many cells per point the grid coarsens its cells, so that a
/// sparse world never allocates a huge empty grid.
const MAX_CELLS_PER_POINT: usize = 4;

impl Grid {
    /// An empty grid.
    pub fn new() -> Self {
        Self::default()
    }

    /// Side of a cell (m).
    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    /// Re-indexes the points `positions[i]` for which `include(i)` holds,
    /// with cells of side at least `cell_size`. Reuses its buffers.
    pub fn rebuild(&mut self, positions: &[Vec2], include: impl Fn(usize) -> bool, cell_size: f64) {
        let n = positions.len();
        let mut lo = Vec2::splat(f64::INFINITY);
        let mut hi = Vec2::splat(f64::NEG_INFINITY);
        let mut count = 0usize;
        for (i, p) in positions.iter().enumerate() {
            if include(i) {
                lo = lo.min(*p);
                hi = hi.max(*p);
                count += 1;
            }
        }
        if count == 0 {
            lo = Vec2::ZERO;
            hi = Vec2::ZERO;
        }
        let extent = (hi - lo).max(Vec2::splat(1e-9));
        let mut cell = cell_size.max(1e-6);
        let budget = MAX_CELLS_PER_POINT * count.max(1) + 16;
        loop {
            let nx = (extent.x / cell).floor() as usize + 1;
            let ny = (extent.y / cell).floor() as usize + 1;
            if nx.saturating_mul(ny) <= budget {
                self.nx = nx;
                self.ny = ny;
                break;
            }
            cell *= 2.0;
        }
        self.cell = cell;
        self.origin = lo;
        let cells = self.nx * self.ny;
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        self.cell_of.clear();
        self.cell_of.resize(n, u32::MAX);
        for (i, p) in positions.iter().enumerate() {
            if include(i) {
                let c = self.cell_index(*p);
                self.cell_of[i] = c as u32;
                self.starts[c + 1] += 1;
            }
        }
        for c in 0..cells {
            self.starts[c + 1] += self.starts[c];
        }
        self.items.clear();
        self.items.resize(count, 0);
        let mut fill = self.starts.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            if c != u32::MAX {
                let slot = &mut fill[c as usize];
                self.items[*slot as usize] = i as u32;
                *slot += 1;
            }
        }
    }

    fn coords(&self, p: Vec2) -> (usize, usize) {
        let q = (p - self.origin) / self.cell;
        let cx = (q.x.max(0.0) as usize).min(self.nx - 1);
        let cy = (q.y.max(0.0) as usize).min(self.ny - 1);
        (cx, cy)
    }

    fn cell_index(&self, p: Vec2) -> usize {
        let (cx, cy) = self.coords(p);
        cy * self.nx + cx
    }

    fn cell_items(&self, cx: usize, cy: usize) -> &[u32] {
        let c = cy * self.nx + cx;
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }

    /// Calls `f(j, |p_j - p|^2)` for every indexed point within `radius` of
    /// `p` (inclusive), `p` itself included if indexed.
    pub fn for_each_within(
        &self,
        positions: &[Vec2],
        p: Vec2,
        radius: f64,
        mut f: impl FnMut(usize, f64),
    ) {
        if self.items.is_empty() {
            return;
        }
        let r2 = radius * radius;
        let (x0, y0) = self.coords(p - Vec2::splat(radius));
        let (x1, y1) = self.coords(p + Vec2::splat(radius));
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                for &j in self.cell_items(cx, cy) {
                    let d2 = (positions[j as usize] - p).length_squared();
                    if d2 <= r2 {
                        f(j as usize, d2);
                    }
                }
            }
        }
    }

    /// The indexed point nearest to `p` other than `exclude`, with its
    /// distance. Exact: searches rings of cells outward until no closer point
    /// can exist.
    pub fn nearest(&self, positions: &[Vec2], p: Vec2, exclude: usize) -> Option<(usize, f64)> {
        if self.items.is_empty() {
            return None;
        }
        let (cx, cy) = self.coords(p);
        let mut best: Option<(usize, f64)> = None;
        let max_ring = self.nx.max(self.ny);
        for k in 0..=max_ring {
            let x0 = cx.saturating_sub(k);
            let y0 = cy.saturating_sub(k);
            let x1 = (cx + k).min(self.nx - 1);
            let y1 = (cy + k).min(self.ny - 1);
            for y in y0..=y1 {
                let edge_row = y + k == cy || y == cy + k;
                for x in x0..=x1 {
                    // Only the ring's border cells are new at this k.
                    if !edge_row && x + k != cx && x != cx + k {
                        continue;
                    }
                    for &j in self.cell_items(x, y) {
                        let j = j as usize;
                        if j == exclude {
                            continue;
                        }
                        let d2 = (positions[j] - p).length_squared();
                        if best.is_none_or(|(bj, bd)| d2 < bd || (d2 == bd && j < bj)) {
                            best = Some((j, d2));
                        }
                    }
                }
            }
            // Every point outside rings 0..=k lies at least k cells away.
            if let Some((_, bd)) = best {
                let bound = k as f64 * self.cell;
                if bd <= bound * bound {
                    break;
                }
            }
        }
        best.map(|(j, d2)| (j, d2.sqrt()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn brute_within(ps: &[Vec2], p: Vec2, r: f64) -> Vec<usize> {
        (0..ps.len())
            .filter(|&j| (ps[j] - p).length_squared() <= r * r)
            .collect()
    }

    #[test]
    fn grid_queries_match_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let ps: Vec<Vec2> = (0..500)
            .map(|_| Vec2::new(rng.random_range(-50.0..50.0), rng.random_range(-20.0..80.0)))
            .collect();
        let mut g = Grid::new();
        g.rebuild(&ps, |_| true, 3.0);
        for (i, &p) in ps.iter().enumerate().step_by(7) {
            let mut got = Vec::new();
            g.for_each_within(&ps, p, 6.5, |j, _| got.push(j));
            got.sort_unstable();
            assert_eq!(got, brute_within(&ps, p, 6.5));
            let brute = (0..ps.len())
                .filter(|&j| j != i)
                .map(|j| (j, (ps[j] - p).length()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .expect("non-empty");
            let (j, d) = g.nearest(&ps, p, i).expect("non-empty");
            assert_eq!(d, brute.1);
            assert_eq!(j, brute.0);
        }
    }

    #[test]
    fn sparse_points_coarsen_the_grid() {
        let ps = vec![Vec2::new(-1e6, 0.0), Vec2::new(1e6, 1e6)];
        let mut g = Grid::new();
        g.rebuild(&ps, |_| true, 1.0);
        assert!(g.nx * g.ny <= MAX_CELLS_PER_POINT * 2 + 16);
        assert_eq!(g.nearest(&ps, ps[0], 0).map(|x| x.0), Some(1));
    }

    #[test]
    fn excluded_points_are_not_indexed() {
        let ps = vec![Vec2::ZERO, Vec2::new(1.0, 0.0), Vec2::new(5.0, 0.0)];
        let mut g = Grid::new();
        g.rebuild(&ps, |i| i != 1, 2.0);
        assert_eq!(g.nearest(&ps, ps[0], 0).map(|x| x.0), Some(2));
    }
}
