//! A uniform grid over the plane, stored compactly (cell offsets + item list), used
//! to index wall segments once and robots every step, so that every query touches
//! only the few items near it and the cost per robot-step does not grow with the
//! number of robots.

use crate::geometry::Vec2;

/// A rectangle of grid cells, inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CellRange {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// Last column.
    pub x1: u32,
    /// Last row.
    pub y1: u32,
}

/// The geometry of a grid: origin, cell size and dimensions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridShape {
    /// Lower-left corner, m.
    pub origin: Vec2,
    /// Cell side, m.
    pub cell_m: f64,
    /// Columns.
    pub nx: u32,
    /// Rows.
    pub ny: u32,
    /// `1 / cell_m`, 1/m: cells are found by multiplying, not dividing.
    pub inv_cell: f64,
}

impl GridShape {
    /// A grid of cells of side `cell_m` covering the box `[lo, hi]`. The number of
    /// cells is capped (the cell grows) so that huge sparse boxes stay small.
    ///
    /// Any box gives a grid of 1 ..= `max_cells` cells (at most 2^32 - 1): a box
    /// too large for the cell count (up to the largest finite coordinates), or
    /// with a non-finite corner, gets one cell per side that fits (a single cell
    /// if a corner is not finite, holding everything, as clamping puts every point
    /// in it). Cell counts are computed in floating point, so no coordinate can
    /// overflow them.
    pub fn covering(lo: Vec2, hi: Vec2, cell_m: f64, max_cells: usize) -> Self {
        let max_cells = max_cells.clamp(1, u32::MAX as usize) as f64;
        let w = (hi.x - lo.x).max(0.0);
        let h = (hi.y - lo.y).max(0.0);
        let finite = lo.x.is_finite() && lo.y.is_finite() && w.is_finite() && h.is_finite();
        if !finite {
            let origin = Vec2::new(
                if lo.x.is_finite() { lo.x } else { 0.0 },
                if lo.y.is_finite() { lo.y } else { 0.0 },
            );
            return GridShape { origin, cell_m: f64::INFINITY, nx: 1, ny: 1, inv_cell: 0.0 };
        }
        let mut cell = if cell_m.is_finite() { cell_m.max(1e-6) } else { 1e-6 };
        // at most ~1,800 rounds: the cell grows by 1.5 from 1e-6 m until it exceeds
        // the box (< 1.8e308 m)
        loop {
            let nx = (w / cell).floor() + 1.0;
            let ny = (h / cell).floor() + 1.0;
            if nx * ny <= max_cells {
                return GridShape {
                    origin: lo,
                    cell_m: cell,
                    nx: nx as u32,
                    ny: ny as u32,
                    inv_cell: 1.0 / cell,
                };
            }
            if !(cell * 1.5).is_finite() {
                return GridShape { origin: lo, cell_m: f64::INFINITY, nx: 1, ny: 1, inv_cell: 0.0 };
            }
            cell *= 1.5;
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.nx as usize * self.ny as usize
    }

    /// Whether the grid has no cells (never: a grid has at least one).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    // `as` truncates toward zero, which is floor for the positive values kept here
    // (a libm floor call was 8% of a swarm step on baseline x86-64). Both are
    // monotone in the coordinate, so a point inside a box is in a cell of the box's
    // range whatever the rounding.
    #[inline]
    fn col(&self, x: f64) -> u32 {
        let c = (x - self.origin.x) * self.inv_cell;
        if c <= 0.0 { 0 } else { (c as u32).min(self.nx - 1) }
    }

    #[inline]
    fn row(&self, y: f64) -> u32 {
        let c = (y - self.origin.y) * self.inv_cell;
        if c <= 0.0 { 0 } else { (c as u32).min(self.ny - 1) }
    }

    /// The cell holding `p` (points outside are clamped to the border cells).
    #[inline]
    pub fn cell_of(&self, p: Vec2) -> u32 {
        self.row(p.y) * self.nx + self.col(p.x)
    }

    /// The cells overlapping the box `[lo, hi]` (clamped to the grid).
    #[inline]
    pub fn range(&self, lo: Vec2, hi: Vec2) -> CellRange {
        CellRange { x0: self.col(lo.x), y0: self.row(lo.y), x1: self.col(hi.x), y1: self.row(hi.y) }
    }
}

/// Items (by index) bucketed by the cells their boxes overlap. An item is listed in
/// every cell it overlaps; [`Grid::query`] reports each item once.
#[derive(Debug, Clone)]
pub struct Grid {
    shape: GridShape,
    starts: Vec<u32>,
    items: Vec<u32>,
    /// Each item's cell range, for de-duplication (empty if the items are points).
    ranges: Vec<CellRange>,
    /// Number of items if they are points (each in one cell, so without ranges), else 0.
    points: usize,
    /// Each point's cell, while [`Self::rebuild_points`] sorts them.
    cells: Vec<u32>,
    counts: Vec<u32>,
}

impl Grid {
    /// An empty grid of the given shape.
    pub fn new(shape: GridShape) -> Self {
        Grid {
            shape,
            starts: vec![0; shape.len() + 1],
            items: Vec::new(),
            ranges: Vec::new(),
            points: 0,
            cells: Vec::new(),
            counts: vec![0; shape.len()],
        }
    }

    /// The grid's shape.
    pub fn shape(&self) -> &GridShape {
        &self.shape
    }

    /// Replaces the contents with items given by their boxes `(lo, hi)`, in index
    /// order. Reuses the grid's buffers: no allocation once they are large enough.
    pub fn rebuild(&mut self, boxes: impl Iterator<Item = (Vec2, Vec2)> + Clone) {
        let shape = self.shape;
        self.ranges.clear();
        self.ranges.extend(boxes.map(|(lo, hi)| shape.range(lo, hi)));
        self.points = 0;
        self.index_ranges();
    }

    /// [`Self::rebuild`] for items that are points (each in one cell), in index order.
    /// The same contents as [`Self::rebuild`] with `(p, p)` boxes, built by a
    /// counting sort on each point's one cell (the body grid is rebuilt every step,
    /// in the serial part of it: the general per-range cell loops were most of its
    /// cost).
    pub fn rebuild_points(&mut self, points: impl Iterator<Item = Vec2> + Clone) {
        let shape = self.shape;
        let mut cells = std::mem::take(&mut self.cells);
        cells.clear();
        cells.extend(points.map(|p| shape.cell_of(p)));
        let sorted = self.rebuild_point_cells(cells.iter().copied());
        debug_assert!(sorted, "every point has a cell");
        self.cells = cells;
    }

    /// [`Self::rebuild_points`] given each point's cell instead of the point:
    /// `cells[i] = shape().cell_of(p_i)` (computed by whoever moved the points, in
    /// parallel): a counting sort of items `0..` in `cells`' order, each in its one
    /// cell. Returns `false`, leaving the grid to be rebuilt (its contents
    /// undefined), at the first cell that is not one of the grid's (such as
    /// `u32::MAX`).
    pub fn rebuild_point_cells(&mut self, cells: impl Iterator<Item = u32> + Clone) -> bool {
        let len = self.shape.len();
        self.counts.fill(0);
        let mut items = 0;
        for c in cells.clone() {
            let Some(n) = self.counts.get_mut(c as usize) else { return false };
            *n += 1;
            items += 1;
        }
        let mut acc = 0u32;
        for (start, c) in self.starts.iter_mut().zip(self.counts.iter_mut()) {
            *start = acc;
            acc += *c;
            *c = *start; // now the cell's fill cursor
        }
        self.starts[len] = acc;
        self.items.resize(acc as usize, 0);
        for (idx, c) in cells.enumerate() {
            let cursor = &mut self.counts[c as usize];
            self.items[*cursor as usize] = idx as u32;
            *cursor += 1;
        }
        // the items are points: no ranges to de-duplicate them by
        self.ranges.clear();
        self.points = items;
        true
    }

    /// Buckets the items of `ranges` by cell (counting sort: counts, offsets, fill).
    fn index_ranges(&mut self) {
        let nx = self.shape.nx;
        // `f` for each cell of `r`; a point's range is one cell, the common case
        let for_cells = |r: &CellRange, f: &mut dyn FnMut(usize)| {
            if r.x0 == r.x1 && r.y0 == r.y1 {
                f((r.y0 * nx + r.x0) as usize);
                return;
            }
            for y in r.y0..=r.y1 {
                for x in r.x0..=r.x1 {
                    f((y * nx + x) as usize);
                }
            }
        };
        self.counts.iter_mut().for_each(|c| *c = 0);
        let counts = &mut self.counts;
        for r in &self.ranges {
            for_cells(r, &mut |cell| counts[cell] += 1);
        }
        let mut acc = 0u32;
        for (start, c) in self.starts.iter_mut().zip(self.counts.iter_mut()) {
            *start = acc;
            acc += *c;
            *c = *start; // now the cell's fill cursor
        }
        self.starts[self.shape.len()] = acc;
        self.items.resize(acc as usize, 0);
        let (items, counts) = (&mut self.items, &mut self.counts);
        for (idx, r) in self.ranges.iter().enumerate() {
            for_cells(r, &mut |cell| {
                items[counts[cell] as usize] = idx as u32;
                counts[cell] += 1;
            });
        }
    }

    /// Calls `f` once for every item whose cells overlap the box `[lo, hi]`, in a
    /// deterministic order.
    #[inline]
    pub fn query(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(u32)) {
        let q = self.shape.range(lo, hi);
        let nx = self.shape.nx;
        for y in q.y0..=q.y1 {
            let row = y * nx;
            for x in q.x0..=q.x1 {
                let cell = (row + x) as usize;
                let (s, e) = (self.starts[cell] as usize, self.starts[cell + 1] as usize);
                for &it in &self.items[s..e] {
                    // report an item only in the first query cell it overlaps (a
                    // point is in one cell)
                    let first = self.points > 0 || {
                        let r = self.ranges[it as usize];
                        x == r.x0.max(q.x0) && y == r.y0.max(q.y0)
                    };
                    if first {
                        f(it);
                    }
                }
            }
        }
    }

    /// For a grid whose items each lie in a single cell (points): calls `f(start,
    /// end)` once per row of cells the box `[lo, hi]` overlaps, with the span of
    /// [`Self::items`] those cells hold (the cells of a row are contiguous there).
    /// Each item of the box's cells is in exactly one span, in a deterministic order.
    #[inline]
    pub fn point_spans(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(usize, usize)) {
        let q = self.shape.range(lo, hi);
        let nx = self.shape.nx;
        for y in q.y0..=q.y1 {
            let row = y * nx;
            let (s, e) = (self.starts[(row + q.x0) as usize], self.starts[(row + q.x1) as usize + 1]);
            if e > s {
                f(s as usize, e as usize);
            }
        }
    }

    /// Number of items in cell `cell`.
    #[inline]
    pub fn cell_len(&self, cell: usize) -> usize {
        (self.starts[cell + 1] - self.starts[cell]) as usize
    }

    /// The items in cell order (each cell's items in index order).
    #[inline]
    pub fn items(&self) -> &[u32] {
        &self.items
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.ranges.len().max(self.points)
    }

    /// Whether the grid holds no items.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Huge, non-finite and inverted boxes give a small grid whose queries work
    /// (a coordinate of 1e19 once made a grid of 0 cells and an index panic).
    #[test]
    fn any_box_gives_a_small_usable_grid() {
        let boxes = [
            (Vec2::new(0.0, 0.0), Vec2::new(1.2, 1e19)),
            (Vec2::new(-1e308, -1e308), Vec2::new(1e308, 1e308)),
            (Vec2::new(0.0, 0.0), Vec2::new(f64::INFINITY, 1.0)),
            (Vec2::new(f64::NAN, 0.0), Vec2::new(1.0, 1.0)),
            (Vec2::new(f64::NEG_INFINITY, f64::NAN), Vec2::new(f64::NAN, f64::INFINITY)),
            (Vec2::new(5.0, 5.0), Vec2::new(-5.0, -5.0)),
        ];
        for (lo, hi) in boxes {
            for max_cells in [1, 64, 4_000_000] {
                let shape = GridShape::covering(lo, hi, 0.2, max_cells);
                assert!(!shape.is_empty() && shape.len() <= max_cells, "{lo:?} {hi:?}: {shape:?}");
                let mut g = Grid::new(shape);
                let pts = [Vec2::new(0.5, 0.5), Vec2::new(1e19, -1e19), Vec2::new(f64::NAN, f64::INFINITY)];
                g.rebuild(pts.iter().map(|&p| (p, p)));
                let mut seen = 0;
                g.query(Vec2::new(-1e300, -1e300), Vec2::new(1e300, 1e300), |_| seen += 1);
                assert_eq!(seen, pts.len(), "{lo:?} {hi:?}");
                g.rebuild_points(pts.iter().copied());
                g.point_spans(Vec2::new(f64::NAN, 0.0), Vec2::new(f64::INFINITY, 1.0), |_, _| {});
            }
        }
    }

    proptest! {
        #[test]
        fn query_reports_each_overlapping_item_once(
            boxes in prop::collection::vec((0.0..10.0f64, 0.0..10.0f64, 0.0..3.0f64, 0.0..3.0f64), 1..40),
            q in (0.0..10.0f64, 0.0..10.0f64, 0.0..4.0f64, 0.0..4.0f64),
        ) {
            let shape = GridShape::covering(Vec2::new(0.0, 0.0), Vec2::new(13.0, 13.0), 0.7, 10_000);
            let mut g = Grid::new(shape);
            let bx: Vec<(Vec2, Vec2)> = boxes.iter()
                .map(|&(x, y, w, h)| (Vec2::new(x, y), Vec2::new(x + w, y + h))).collect();
            g.rebuild(bx.iter().copied());
            let (lo, hi) = (Vec2::new(q.0, q.1), Vec2::new(q.0 + q.2, q.1 + q.3));
            let mut seen = vec![0; bx.len()];
            g.query(lo, hi, |i| seen[i as usize] += 1);
            for (i, (a, b)) in bx.iter().enumerate() {
                let overlaps = a.x <= hi.x && b.x >= lo.x && a.y <= hi.y && b.y >= lo.y;
                prop_assert!(seen[i] <= 1);
                if overlaps { prop_assert_eq!(seen[i], 1); }
            }
        }

        #[test]
        fn point_spans_hold_exactly_the_points_of_the_query_cells(
            points in prop::collection::vec((0.0..10.0f64, 0.0..10.0f64), 1..60),
            q in (0.0..10.0f64, 0.0..10.0f64, 0.0..4.0f64, 0.0..4.0f64),
        ) {
            let shape = GridShape::covering(Vec2::new(0.0, 0.0), Vec2::new(13.0, 13.0), 0.7, 10_000);
            let mut g = Grid::new(shape);
            let pts: Vec<Vec2> = points.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
            g.rebuild(pts.iter().map(|&p| (p, p)));
            let (lo, hi) = (Vec2::new(q.0, q.1), Vec2::new(q.0 + q.2, q.1 + q.3));
            let mut via_spans = Vec::new();
            g.point_spans(lo, hi, |s, e| via_spans.extend_from_slice(&g.items()[s..e]));
            let mut via_query = Vec::new();
            g.query(lo, hi, |i| via_query.push(i));
            prop_assert_eq!(&via_spans, &via_query);
            let mut gp = Grid::new(shape);
            gp.rebuild_points(pts.iter().copied());
            prop_assert_eq!(gp.items(), g.items());
            let mut via_points = Vec::new();
            gp.point_spans(lo, hi, |s, e| via_points.extend_from_slice(&gp.items()[s..e]));
            prop_assert_eq!(&via_points, &via_query);
            // the same grid from the points' cells
            let mut gc = Grid::new(shape);
            prop_assert!(gc.rebuild_point_cells(pts.iter().map(|&p| shape.cell_of(p))));
            prop_assert_eq!(gc.items(), gp.items());
            prop_assert_eq!(gc.len(), pts.len());
            let mut via_cells = Vec::new();
            gc.query(lo, hi, |i| via_cells.push(i));
            prop_assert_eq!(via_cells, via_query);
            prop_assert!(!gc.rebuild_point_cells(pts.iter().map(|_| u32::MAX)));
        }
    }
}
