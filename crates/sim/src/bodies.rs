//! The robots' bodies as discs, indexed by a grid rebuilt every step.

use crate::geometry::{Disc, Vec2, ray_circle};
use crate::grid::{Grid, GridShape};

/// Cell side of the body grid, m: about the IR reach from a robot's centre plus a body.
const BODY_CELL_M: f64 = 0.15;

/// The body at a slot of [`Bodies`] (a position in the grid's item order).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlotBody {
    /// The robot's index.
    pub index: u32,
    /// Its disc.
    pub disc: Disc,
}

/// The nearest body a ray hits ([`Bodies::ray_cast`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyHit {
    /// Distance along the ray, m.
    pub distance_m: f64,
    /// The robot's index.
    pub body: usize,
}

/// Robot discs at the start of a step, with a spatial index.
#[derive(Debug, Clone)]
pub struct Bodies {
    pos: Vec<Vec2>,
    radius: Vec<f64>,
    max_radius: f64,
    grid: Grid,
    /// Centre and radius of each body in the grid's item order, so that a query
    /// reads the discs of a row of cells from contiguous memory.
    by_cell: Vec<Disc>,
    /// Radius of the close-pair index (0 when not built since the last rebuild), m.
    close_m: f64,
    /// Per body (by index), the slots of the bodies whose centres lie within
    /// `close_m` of its centre.
    close: Vec<CloseList>,
}

/// Most close neighbours a body's list holds; a body with more is marked as
/// overflowing and users fall back to a full search.
const CLOSE_CAP: usize = 14;

/// A body's close neighbours, as slots (positions in the grid's item order).
#[derive(Debug, Clone, Copy, Default)]
struct CloseList {
    len: u8,
    overflow: bool,
    slots: [u32; CLOSE_CAP],
}

impl Bodies {
    /// An empty set.
    pub fn new() -> Self {
        Bodies {
            pos: Vec::new(),
            radius: Vec::new(),
            max_radius: 0.0,
            grid: Grid::new(GridShape::covering(Vec2::default(), Vec2::default(), BODY_CELL_M, 1)),
            by_cell: Vec::new(),
            close_m: 0.0,
            close: Vec::new(),
        }
    }

    /// Re-indexes the discs (centres m, radii m). Reuses buffers; the grid is
    /// reshaped only when the robots' bounding box outgrows it.
    pub fn rebuild(&mut self, centres: impl Iterator<Item = Vec2>, radii: &[f64]) {
        self.pos.clear();
        self.pos.extend(centres);
        self.radius.clear();
        self.radius.extend_from_slice(radii);
        self.max_radius = radii.iter().fold(0.0, |a: f64, &b| a.max(b));
        self.reindex();
    }

    /// [`Self::rebuild`] for the same bodies moved (the radii of the last rebuild),
    /// given for each body the cell [`Self::cell_for`] found for its new centre
    /// (`u32::MAX` where it found none), computed where the bodies were moved: the
    /// same index, without finding any body's cell here (this runs in the serial
    /// part of a step).
    pub fn rebuild_moved(
        &mut self,
        centres: impl Iterator<Item = Vec2>,
        cells: impl Iterator<Item = u32> + Clone,
    ) {
        self.pos.clear();
        self.pos.extend(centres);
        debug_assert_eq!(self.pos.len(), self.radius.len(), "the same bodies");
        // every centre inside the grid: the bounding box fits, so `reindex` would
        // keep the grid and sort the bodies into these cells
        if self.pos.is_empty() || !self.grid.rebuild_point_cells(cells) {
            self.reindex();
            return;
        }
        self.index_discs();
    }

    /// The body grid's cell holding a body centred at `p` if it lies inside the
    /// grid's cells (then re-indexing there keeps the grid as it is), else `None`.
    /// Valid until the next rebuild.
    #[inline]
    pub fn cell_for(&self, p: Vec2) -> Option<u32> {
        let s = self.grid.shape();
        // the comparisons of `reindex`'s bounding-box test, which skips a NaN
        let outside = p.x < s.origin.x
            || p.y < s.origin.y
            || p.x > s.origin.x + s.cell_m * s.nx as f64
            || p.y > s.origin.y + s.cell_m * s.ny as f64;
        (!outside).then(|| s.cell_of(p))
    }

    /// Indexes the centres in `pos`: the grid, reshaped if the bodies' bounding
    /// box outgrew it, and the discs in its order.
    fn reindex(&mut self) {
        let (mut lo, mut hi) =
            (Vec2::new(f64::INFINITY, f64::INFINITY), Vec2::new(-f64::INFINITY, -f64::INFINITY));
        for p in &self.pos {
            lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
        }
        if self.pos.is_empty() {
            lo = Vec2::default();
            hi = Vec2::default();
        }
        let s = *self.grid.shape();
        let fits = lo.x >= s.origin.x
            && lo.y >= s.origin.y
            && hi.x <= s.origin.x + s.cell_m * s.nx as f64
            && hi.y <= s.origin.y + s.cell_m * s.ny as f64;
        if !fits {
            let m = Vec2::new(1.0, 1.0);
            let shape = GridShape::covering(lo - m, hi + m, BODY_CELL_M, 4 * self.pos.len().max(64));
            self.grid = Grid::new(shape);
        }
        // bodies are indexed by their centres (one cell each, no de-duplication
        // needed); queries widen their box by the largest radius instead
        self.grid.rebuild_points(self.pos.iter().copied());
        self.index_discs();
    }

    /// The discs in the grid's item order; invalidates the close-pair index.
    fn index_discs(&mut self) {
        self.by_cell.clear();
        let (pos, radius) = (&self.pos, &self.radius);
        self.by_cell.extend(
            self.grid.items().iter().map(|&j| Disc { centre: pos[j as usize], radius: radius[j as usize] }),
        );
        self.close_m = 0.0;
    }

    /// Builds, for every body, the list of other bodies whose centres lie within
    /// `within_m` of its centre (see [`Self::close_to`]). Valid until the next rebuild.
    pub fn index_close(&mut self, within_m: f64) {
        let n = self.pos.len();
        let mut close = std::mem::take(&mut self.close);
        close.clear();
        close.resize(n, CloseList::default());
        let h = Vec2::new(within_m, within_m);
        let w2 = within_m * within_m;
        let items = self.grid.items();
        for (i, list) in close.iter_mut().enumerate() {
            let p = self.pos[i];
            // centres only: the box is not widened by the radius
            self.grid.point_spans(p - h, p + h, |s, e| {
                for (slot, (&j, &Disc { centre: c, .. })) in
                    (s..e).zip(items[s..e].iter().zip(&self.by_cell[s..e]))
                {
                    if j as usize == i || (c - p).norm2() > w2 {
                        continue;
                    }
                    if (list.len as usize) < CLOSE_CAP {
                        list.slots[list.len as usize] = slot as u32;
                        list.len += 1;
                    } else {
                        list.overflow = true;
                    }
                }
            });
        }
        self.close = close;
        self.close_m = within_m;
    }

    /// The slots (see [`Self::slot`]) of every other body whose centre lies within
    /// the radius of the last [`Self::index_close`] of body `i`'s centre, in slot
    /// order; `None` if the index is not built for at least `within_m` or the body
    /// has too many close neighbours to list.
    #[inline]
    pub fn close_to(&self, i: usize, within_m: f64) -> Option<&[u32]> {
        if self.close_m < within_m {
            return None;
        }
        let l = &self.close[i];
        if l.overflow { None } else { Some(&l.slots[..l.len as usize]) }
    }

    /// The body at a slot (a position in the grid's item order, as
    /// [`Self::near_discs`] reports it).
    #[inline]
    pub fn slot(&self, slot: u32) -> SlotBody {
        SlotBody { index: self.grid.items()[slot as usize], disc: self.by_cell[slot as usize] }
    }

    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Centre of body `i`, m.
    #[inline]
    pub fn centre(&self, i: usize) -> Vec2 {
        self.pos[i]
    }

    /// Radius of body `i`, m.
    #[inline]
    pub fn radius(&self, i: usize) -> f64 {
        self.radius[i]
    }

    /// Largest radius, m.
    pub fn max_radius(&self) -> f64 {
        self.max_radius
    }

    /// Calls `f(i)` for each body whose disc's box may overlap `[lo, hi]` (a superset).
    #[inline]
    pub fn near(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(u32)) {
        let r = Vec2::new(self.max_radius, self.max_radius);
        let items = self.grid.items();
        self.grid.point_spans(lo - r, hi + r, |s, e| items[s..e].iter().for_each(|&j| f(j)));
    }

    /// [`Self::near`], also passing each body's centre and radius (m) at the last
    /// rebuild and its slot: `f(i, centre, radius, slot)`. Slots increase along a
    /// query, so any two queries report common bodies in the same order.
    #[inline]
    pub fn near_discs(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(u32, Vec2, f64, u32)) {
        let r = Vec2::new(self.max_radius, self.max_radius);
        let items = self.grid.items();
        self.grid.point_spans(lo - r, hi + r, |s, e| {
            for (k, (&j, &Disc { centre: c, radius: rad })) in
                items[s..e].iter().zip(&self.by_cell[s..e]).enumerate()
            {
                f(j, c, rad, (s + k) as u32);
            }
        });
    }

    /// Nearest body hit by the ray `o + s dir` (|dir| = 1), `s <= max_s`, skipping `skip`.
    pub fn ray_cast(&self, o: Vec2, dir: Vec2, max_s: f64, skip: usize) -> Option<BodyHit> {
        let end = o + dir * max_s;
        let lo = Vec2::new(o.x.min(end.x), o.y.min(end.y));
        let hi = Vec2::new(o.x.max(end.x), o.y.max(end.y));
        let mut best: Option<BodyHit> = None;
        self.near(lo, hi, |j| {
            let j = j as usize;
            if j != skip
                && let Some(s) = ray_circle(o, dir, self.pos[j], self.radius[j], max_s)
                && best.is_none_or(|b| s < b.distance_m)
            {
                best = Some(BodyHit { distance_m: s, body: j });
            }
        });
        best
    }

    /// Whether a body other than those in `skip` cuts the segment `p -> q`.
    pub fn blocks(&self, p: Vec2, q: Vec2, skip: [usize; 3]) -> bool {
        let lo = Vec2::new(p.x.min(q.x), p.y.min(q.y));
        let hi = Vec2::new(p.x.max(q.x), p.y.max(q.y));
        let d = q - p;
        let l2 = d.norm2();
        let mut hit = false;
        self.near(lo, hi, |j| {
            let j = j as usize;
            if hit || skip.contains(&j) {
                return;
            }
            let c = self.pos[j];
            let t = if l2 > 0.0 { ((c - p).dot(d) / l2).clamp(0.0, 1.0) } else { 0.0 };
            let rad = self.radius[j];
            if (p + d * t - c).norm2() < rad * rad {
                hit = true;
            }
        });
        hit
    }
}

impl Default for Bodies {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Everything a query can see of the bodies: each slot's body and disc.
    fn slots(b: &Bodies) -> Vec<(u32, f64, f64, f64, u32)> {
        let mut out = Vec::new();
        let big = Vec2::new(1e300, 1e300);
        b.near_discs(-big, big, |j, c, r, s| out.push((j, c.x, c.y, r, s)));
        out
    }

    /// Re-indexing moved bodies in the cells found for them gives the index a
    /// rebuild gives, also when a body leaves the grid (it is then reshaped) or a
    /// centre is not a number.
    #[test]
    fn rebuild_moved_is_rebuild() {
        let start: Vec<Vec2> =
            (0..60).map(|i| Vec2::new((i % 8) as f64 * 0.3, (i / 8) as f64 * 0.3)).collect();
        let radii = vec![0.035; start.len()];
        let moves: [&dyn Fn(usize, Vec2) -> Vec2; 4] = [
            &|i, p| p + Vec2::new(0.004 * (i % 3) as f64, -0.002),
            &|i, p| if i == 17 { Vec2::new(40.0, -3.0) } else { p },
            &|i, p| if i == 5 { Vec2::new(f64::NAN, p.y) } else { p },
            &|_, p| p - Vec2::new(0.5, 0.5),
        ];
        for mv in moves {
            let moved: Vec<Vec2> = start.iter().enumerate().map(|(i, &p)| mv(i, p)).collect();
            let mut a = Bodies::new();
            a.rebuild(start.iter().copied(), &radii);
            let mut b = a.clone();
            a.rebuild(moved.iter().copied(), &radii);
            let cells: Vec<u32> = moved.iter().map(|&p| b.cell_for(p).unwrap_or(u32::MAX)).collect();
            b.rebuild_moved(moved.iter().copied(), cells.iter().copied());
            assert_eq!(a.grid.shape(), b.grid.shape());
            let (sa, sb) = (slots(&a), slots(&b));
            assert_eq!(format!("{sa:?}"), format!("{sb:?}"));
        }
    }
}
