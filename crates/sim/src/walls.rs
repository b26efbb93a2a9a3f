//! The static arena: wall polylines split into segments, indexed by a grid, with
//! the queries the sensors and the contact solver need.

use crate::geometry::{Segment, Vec2};
use crate::grid::{Grid, GridShape};
use crate::spec::WallSpec;

/// The nearest wall segment a ray hits ([`Walls::ray_cast`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallHit {
    /// Distance along the ray, m.
    pub distance_m: f64,
    /// Index of the segment in [`Walls::segments`].
    pub segment: u32,
}

/// The segments adjoining a segment ([`Walls::neighbours`]), as indices in
/// [`Walls::segments`]: `None` at an open end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Adjoining {
    /// The segment that ends where this one starts (at its point `a`).
    pub at_a: Option<u32>,
    /// The segment that starts where this one ends (at its point `b`).
    pub at_b: Option<u32>,
}

/// Which wall and which of its segments a segment is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SegmentId {
    /// Index of the wall in the scenario's `arena.walls`.
    pub wall: u16,
    /// Index of the segment within the wall (segment k joins vertex k to k + 1).
    pub segment: u16,
}

/// The arena's walls as segments, with adjacency and a spatial index.
#[derive(Debug, Clone)]
pub struct Walls {
    segments: Vec<Segment>,
    ids: Vec<SegmentId>,
    /// Segment sharing this segment's start vertex (`a`), if any.
    prev: Vec<Option<u32>>,
    /// Segment sharing this segment's end vertex (`b`), if any.
    next: Vec<Option<u32>>,
    grid: Grid,
    /// Per grid cell, the chessboard distance (in cells, saturating) to the nearest
    /// cell holding a segment: no wall comes within `(k - 1) * cell` of the cell.
    free: Vec<u16>,
    lo: Vec2,
    hi: Vec2,
}

/// Cell side of the wall grid, m: a few sensor reaches.
const WALL_CELL_M: f64 = 0.2;

impl Walls {
    /// Builds the segments of the given walls. Zero-length segments are skipped.
    pub fn new(specs: &[WallSpec]) -> Self {
        let mut segments = Vec::new();
        let mut ids = Vec::new();
        let mut prev = Vec::new();
        let mut next = Vec::new();
        for (w, spec) in specs.iter().enumerate() {
            let n = spec.points.len();
            let count = if spec.closed && n >= 3 { n } else { n.saturating_sub(1) };
            let first = segments.len();
            for k in 0..count {
                let a = spec.points[k];
                let b = spec.points[(k + 1) % n];
                segments.push(Segment::new(a, b));
                ids.push(SegmentId { wall: w as u16, segment: k as u16 });
            }
            let last = segments.len();
            for i in first..last {
                let p = if i > first {
                    Some(i as u32 - 1)
                } else if spec.closed && last > first {
                    Some(last as u32 - 1)
                } else {
                    None
                };
                let q = if i + 1 < last {
                    Some(i as u32 + 1)
                } else if spec.closed && last > first {
                    Some(first as u32)
                } else {
                    None
                };
                prev.push(p);
                next.push(q);
            }
        }
        // zero-length segments stay in the lists: no ray or sweep ever hits them
        let (mut lo, mut hi) =
            (Vec2::new(f64::INFINITY, f64::INFINITY), Vec2::new(-f64::INFINITY, -f64::INFINITY));
        for s in &segments {
            lo = Vec2::new(lo.x.min(s.a.x).min(s.b.x), lo.y.min(s.a.y).min(s.b.y));
            hi = Vec2::new(hi.x.max(s.a.x).max(s.b.x), hi.y.max(s.a.y).max(s.b.y));
        }
        if segments.is_empty() {
            lo = Vec2::new(0.0, 0.0);
            hi = Vec2::new(0.0, 0.0);
        }
        let shape = GridShape::covering(lo, hi, WALL_CELL_M, 4_000_000);
        let mut grid = Grid::new(shape);
        grid.rebuild(segments.iter().map(|s| {
            (Vec2::new(s.a.x.min(s.b.x), s.a.y.min(s.b.y)), Vec2::new(s.a.x.max(s.b.x), s.a.y.max(s.b.y)))
        }));
        let free = chessboard_distances(&grid);
        Walls { segments, ids, prev, next, grid, free, lo, hi }
    }

    /// Whether no wall point lies within `r` of `p` (a sufficient test: `false` may
    /// still mean none). One cell lookup; lets the queries skip the walls for
    /// robots in the open. A point outside the grid is judged from the border cell
    /// it is clamped to: the projection onto the grid's box brings it no farther
    /// from any wall.
    #[inline]
    pub fn none_within(&self, p: Vec2, r: f64) -> bool {
        self.none_within_sq(p, r * r)
    }

    /// [`Self::none_within`] for a squared radius `r2` (m^2).
    #[inline]
    fn none_within_sq(&self, p: Vec2, r2: f64) -> bool {
        let k = self.free[self.grid.shape().cell_of(p) as usize];
        let free = f64::from(k.max(1) - 1) * self.grid.shape().cell_m;
        k > 1 && free * free > r2
    }

    /// All segments.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The wall/segment id of segment `i`.
    pub fn id(&self, i: u32) -> SegmentId {
        self.ids[i as usize]
    }

    /// The bounding box of all walls, m.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        (self.lo, self.hi)
    }

    /// Calls `f(index, segment)` for segments whose boxes overlap `[lo, hi]`: every
    /// segment that has a point in the box (others may come too), or none when the
    /// distance map shows no wall near the box ([`Self::none_within`]), as for a robot
    /// in the open.
    #[inline]
    pub fn near(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(u32, &Segment)) {
        if self.none_within_sq((lo + hi) * 0.5, ((hi - lo) * 0.5).norm2()) {
            return;
        }
        self.grid.query(lo, hi, |i| f(i, &self.segments[i as usize]));
    }

    /// Nearest hit of a ray from `o` along unit `dir` within `max_s`.
    pub fn ray_cast(&self, o: Vec2, dir: Vec2, max_s: f64) -> Option<WallHit> {
        let end = o + dir * max_s;
        let lo = Vec2::new(o.x.min(end.x), o.y.min(end.y));
        let hi = Vec2::new(o.x.max(end.x), o.y.max(end.y));
        let mut best: Option<WallHit> = None;
        self.near(lo, hi, |i, s| {
            if let Some(t) = s.ray_hit(o, dir, max_s)
                && best.is_none_or(|b| t < b.distance_m)
            {
                best = Some(WallHit { distance_m: t, segment: i });
            }
        });
        best
    }

    /// Whether the segment `p -> q` crosses any wall segment other than `skip_a`/`skip_b`.
    pub fn blocks(&self, p: Vec2, q: Vec2, skip_a: Option<u32>, skip_b: Option<u32>) -> bool {
        let lo = Vec2::new(p.x.min(q.x), p.y.min(q.y));
        let hi = Vec2::new(p.x.max(q.x), p.y.max(q.y));
        let mut hit = false;
        self.near(lo, hi, |i, s| {
            if !hit && Some(i) != skip_a && Some(i) != skip_b && s.intersects(p, q) {
                hit = true;
            }
        });
        hit
    }

    /// Distance from `p` to the nearest wall point within `max_d` (or `max_d`).
    pub fn clearance(&self, p: Vec2, max_d: f64) -> f64 {
        let r = Vec2::new(max_d, max_d);
        let mut best = max_d;
        self.near(p - r, p + r, |_, s| best = best.min(s.distance(p)));
        best
    }

    /// The points of the walls where a signal emitted at `p` returns to `p` by a
    /// specular reflection: the local minima of the distance from `p` along the wall
    /// contours within `max_d` — feet of perpendiculars on segments, and vertices
    /// that are nearest on both adjoining segments (convex corners, open wall ends).
    /// Calls `f(point, distance, segment)` with the segment the point lies on (for a
    /// vertex, the segment it starts or, at an open end, ends).
    pub fn returns(&self, p: Vec2, max_d: f64, mut f: impl FnMut(Vec2, f64, u32)) {
        let r = Vec2::new(max_d, max_d);
        self.near(p - r, p + r, |i, s| {
            let (c, t) = s.closest_point(p);
            let d = (c - p).norm();
            if d > max_d || s.length() == 0.0 {
                return;
            }
            let iu = i as usize;
            if t > 0.0 && t < 1.0 {
                f(c, d, i);
            } else if t <= 0.0 {
                // vertex a: a local minimum if the previous segment also ends nearest there
                let ok = match self.prev[iu] {
                    None => true,
                    Some(j) => self.segments[j as usize].closest_point(p).1 >= 1.0,
                };
                if ok {
                    f(c, d, i);
                }
            } else if self.next[iu].is_none() {
                // open end b
                f(c, d, i);
            }
        });
    }

    /// Segments adjoining segment `i` at its start and end.
    pub fn neighbours(&self, i: u32) -> Adjoining {
        Adjoining { at_a: self.prev[i as usize], at_b: self.next[i as usize] }
    }
}

/// The chessboard distance transform of the grid's occupied cells (two passes).
fn chessboard_distances(grid: &Grid) -> Vec<u16> {
    let shape = *grid.shape();
    let (nx, ny) = (shape.nx as usize, shape.ny as usize);
    let mut d: Vec<u16> = (0..nx * ny).map(|c| if grid.cell_len(c) > 0 { 0 } else { u16::MAX }).collect();
    let relax = |d: &mut Vec<u16>, c: usize, from: usize| {
        let v = d[from].saturating_add(1);
        if v < d[c] {
            d[c] = v;
        }
    };
    for y in 0..ny {
        for x in 0..nx {
            let c = y * nx + x;
            if x > 0 {
                relax(&mut d, c, c - 1);
            }
            if y > 0 {
                relax(&mut d, c, c - nx);
                if x > 0 {
                    relax(&mut d, c, c - nx - 1);
                }
                if x + 1 < nx {
                    relax(&mut d, c, c - nx + 1);
                }
            }
        }
    }
    for y in (0..ny).rev() {
        for x in (0..nx).rev() {
            let c = y * nx + x;
            if x + 1 < nx {
                relax(&mut d, c, c + 1);
            }
            if y + 1 < ny {
                relax(&mut d, c, c + nx);
                if x + 1 < nx {
                    relax(&mut d, c, c + nx + 1);
                }
                if x > 0 {
                    relax(&mut d, c, c + nx - 1);
                }
            }
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    fn room() -> Walls {
        Walls::new(&[WallSpec {
            points: vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)],
            closed: true,
        }])
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(1024))]
        /// The free-space test never claims a wall is far when one is within reach,
        /// inside the grid or outside it.
        #[test]
        fn none_within_is_never_wrong(
            walls in proptest::collection::vec((-3.0f64..3.0, -3.0f64..3.0, -3.0f64..3.0, -3.0f64..3.0), 1..4),
            p in (-4.0f64..4.0, -4.0f64..4.0),
            u in 0.8f64..1.2,
        ) {
            let specs: Vec<WallSpec> = walls
                .iter()
                .map(|&(a, b, c, d)| WallSpec { points: vec![Vec2::new(a, b), Vec2::new(c, d)], closed: false })
                .collect();
            let w = Walls::new(&specs);
            let p = Vec2::new(p.0, p.1);
            // around the true nearest distance, on both sides of it
            let r = w.segments().iter().map(|s| s.distance(p)).fold(f64::INFINITY, f64::min) * u;
            if w.none_within(p, r) {
                for s in w.segments() {
                    proptest::prop_assert!(s.distance(p) > r, "{:?} within {} of {:?}", s, r, p);
                }
            }
        }
    }

    #[test]
    fn none_within_sees_the_open_middle_of_a_room() {
        let specs = [WallSpec {
            points: vec![Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0), Vec2::new(4.0, 4.0), Vec2::new(0.0, 4.0)],
            closed: true,
        }];
        let w = Walls::new(&specs);
        assert!(w.none_within(Vec2::new(2.0, 2.0), 1.0));
        assert!(!w.none_within(Vec2::new(0.1, 2.0), 0.15));
    }

    #[test]
    fn returns_on_straight_wall_are_feet_of_perpendiculars() {
        let w = room();
        let mut got = Vec::new();
        w.returns(Vec2::new(0.5, 0.1), 0.3, |q, d, i| got.push((q, d, i)));
        assert_eq!(got.len(), 1);
        assert!((got[0].0 - Vec2::new(0.5, 0.0)).norm() < 1e-12 && (got[0].1 - 0.1).abs() < 1e-12);
        // concave corner: two feet, no vertex
        let mut got = Vec::new();
        w.returns(Vec2::new(0.9, 0.1), 0.3, |q, d, i| got.push((q, d, i)));
        assert_eq!(got.len(), 2);
    }

    #[test]
    fn convex_corner_returns_the_vertex_once() {
        // a pillar: the robot outside, diagonal from its corner
        let w = Walls::new(&[WallSpec {
            points: vec![Vec2::new(0.0, 0.0), Vec2::new(0.2, 0.0), Vec2::new(0.2, 0.2), Vec2::new(0.0, 0.2)],
            closed: true,
        }]);
        let mut got = Vec::new();
        w.returns(Vec2::new(0.3, -0.1), 0.5, |q, d, i| got.push((q, d, i)));
        let vertices: Vec<_> = got.iter().filter(|g| (g.0 - Vec2::new(0.2, 0.0)).norm() < 1e-12).collect();
        assert_eq!(vertices.len(), 1, "{got:?}");
    }

    #[test]
    fn thin_wall_ends_return() {
        let w =
            Walls::new(&[WallSpec { points: vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0)], closed: false }]);
        let mut got = Vec::new();
        w.returns(Vec2::new(1.1, 0.05), 0.5, |q, _, _| got.push(q));
        assert_eq!(got, vec![Vec2::new(1.0, 0.0)]);
        let mut got = Vec::new();
        w.returns(Vec2::new(-0.1, -0.05), 0.5, |q, _, _| got.push(q));
        assert_eq!(got, vec![Vec2::new(0.0, 0.0)]);
    }

    #[test]
    fn ray_cast_and_blocking() {
        let w = room();
        let d = w.ray_cast(Vec2::new(0.5, 0.5), Vec2::new(1.0, 0.0), 1.0).unwrap().distance_m;
        assert!((d - 0.5).abs() < 1e-12);
        assert!(w.ray_cast(Vec2::new(0.5, 0.5), Vec2::new(1.0, 0.0), 0.4).is_none());
        assert!(w.blocks(Vec2::new(0.5, 0.5), Vec2::new(1.5, 0.5), None, None));
        assert!(!w.blocks(Vec2::new(0.2, 0.5), Vec2::new(0.8, 0.5), None, None));
    }
}
