//! The wall contours a robot goes round, for its laps: the faces of the
//! arrangement of all wall segments (docs/model.md#metrics, *Laps*).
//!
//! Walls may touch and cross: a free-standing wall may start on the outer wall (a
//! T-junction, a fin into the room), two walls may cross, polylines may share
//! vertices. A wall follower then goes round the boundary of the region it is in,
//! which runs along parts of several walls. So every wall segment is split where any
//! other wall meets it, the pieces form a planar graph, and each side of each piece
//! is a half-edge; following, at every vertex, the next piece clockwise from the one
//! it came along keeps the region on the left and walks one face boundary: a closed
//! loop of half-edges, a [`Contour`]. A separate pillar is a loop of its own, a room
//! wall another, a fin or an open wall is walked along one side and back along the
//! other.
//!
//! The arrangement is topological: two walls closer together than the robot is wide
//! but not touching stay two contours, though the robot goes round both as one.

use wallfollow_sim::{Vec2, WallSpec};

/// Points closer than this are the same vertex, m.
const SNAP_M: f64 = 1e-9;

/// One face boundary of the arrangement: a closed loop of half-edges with the face on
/// their left, and an arc-length parameter along it.
#[derive(Debug, Clone)]
pub struct Contour {
    /// Vertices in order; half-edge `k` runs from `points[k]` to `points[k + 1]`
    /// (cyclically).
    points: Vec<Vec2>,
    /// Cumulative length at each vertex (`points.len() + 1` entries, the last one the
    /// loop length), m.
    cum: Vec<f64>,
}

impl Contour {
    /// Length of the loop, m (both sides of an open wall or a fin).
    pub fn loop_len(&self) -> f64 {
        self.cum.last().copied().unwrap_or(0.0)
    }

    /// Distance from `p` to the loop and the loop parameter of its nearest point, m,
    /// counting only the parts of the loop that face `p`: a half-edge if `p` lies on
    /// its left (the face's side), a vertex if `p` lies in the angle the face makes
    /// there. `None` if no part faces `p`.
    pub fn project(&self, p: Vec2) -> Option<(f64, f64)> {
        let n = self.points.len();
        let mut best: Option<(f64, f64)> = None;
        let mut offer = |d: f64, s: f64| {
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, s));
            }
        };
        for k in 0..n {
            let (a, b) = (self.points[k], self.points[(k + 1) % n]);
            let prev = self.points[(k + n - 1) % n];
            // the vertex `a`, between the half-edge coming from `prev` and the one to `b`
            if in_angle(a, b - a, prev - a, p) {
                offer((p - a).norm(), self.cum[k]);
            }
            // the inside of half-edge k, from its left side only
            let r = b - a;
            let t = (p - a).dot(r) / r.norm2();
            if t > 0.0 && t < 1.0 && r.cross(p - a) >= 0.0 {
                offer((a + r * t - p).norm(), self.cum[k] + t * (self.cum[k + 1] - self.cum[k]));
            }
        }
        best
    }

    /// Difference of two loop parameters, wrapped to half a loop, m.
    pub fn delta(&self, from: f64, to: f64) -> f64 {
        let l = self.loop_len();
        if l <= 0.0 {
            return 0.0;
        }
        let mut d = (to - from) % l;
        if d > 0.5 * l {
            d -= l;
        } else if d < -0.5 * l {
            d += l;
        }
        d
    }
}

/// Whether `p` lies in the angle at `v` swept counter-clockwise from direction `out`
/// to direction `back` (a full turn when they coincide, as at the tip of a fin).
fn in_angle(v: Vec2, out: Vec2, back: Vec2, p: Vec2) -> bool {
    use std::f64::consts::TAU;
    let a = out.angle();
    let mut sweep = (back.angle() - a).rem_euclid(TAU);
    if sweep <= 1e-12 {
        sweep = TAU;
    }
    ((p - v).angle() - a).rem_euclid(TAU) <= sweep + 1e-12
}

/// Parameters along segment `a`-`b` (0..1) where segment `c`-`d` meets it: a
/// crossing, a touching end of either, or the ends of a collinear overlap.
fn meeting_params(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> Vec<f64> {
    let r = b - a;
    let q = d - c;
    let rl2 = r.norm2();
    let mut out = Vec::new();
    // ends of c-d lying on a-b (T-junctions, shared vertices, collinear overlaps)
    for e in [c, d] {
        let t = (e - a).dot(r) / rl2;
        if (-1e-12..=1.0 + 1e-12).contains(&t) && (a + r * t - e).norm() <= SNAP_M {
            out.push(t.clamp(0.0, 1.0));
        }
    }
    let denom = r.cross(q);
    if denom.abs() > 1e-12 * rl2.sqrt() * q.norm() {
        let t = (c - a).cross(q) / denom;
        let u = (c - a).cross(r) / denom;
        let tol = 1e-12;
        if (-tol..=1.0 + tol).contains(&t) && (-tol..=1.0 + tol).contains(&u) {
            out.push(t.clamp(0.0, 1.0));
        }
    }
    out
}

/// The contours of a set of walls: every face boundary of their arrangement (a
/// closed room gives two, its inside and its outside).
pub fn contours(walls: &[WallSpec]) -> Vec<Contour> {
    // the wall segments
    let mut segs: Vec<(Vec2, Vec2)> = Vec::new();
    for w in walls {
        let n = w.points.len();
        let m = if w.closed && n > 2 { n } else { n.saturating_sub(1) };
        for k in 0..m {
            let (a, b) = (w.points[k], w.points[(k + 1) % n]);
            if (b - a).norm() > SNAP_M {
                segs.push((a, b));
            }
        }
    }
    // split them where they meet, snapping points to shared vertices
    let mut vertices: Vec<Vec2> = Vec::new();
    let mut vertex = |p: Vec2| -> usize {
        if let Some(i) = vertices.iter().position(|v| (*v - p).norm() <= SNAP_M) {
            i
        } else {
            vertices.push(p);
            vertices.len() - 1
        }
    };
    let mut edges: Vec<(usize, usize)> = Vec::new();
    for (i, &(a, b)) in segs.iter().enumerate() {
        let mut ts = vec![0.0, 1.0];
        for (j, &(c, d)) in segs.iter().enumerate() {
            if i != j {
                ts.extend(meeting_params(a, b, c, d));
            }
        }
        ts.sort_by(f64::total_cmp);
        let ids: Vec<usize> = ts.iter().map(|&t| vertex(a + (b - a) * t)).collect();
        for w in ids.windows(2) {
            let e = (w[0].min(w[1]), w[0].max(w[1]));
            if w[0] != w[1] && !edges.contains(&e) {
                edges.push(e);
            }
        }
    }
    // half-edge 2e runs from edges[e].0 to edges[e].1, 2e + 1 back
    let ends = |h: usize| {
        let (u, v) = edges[h / 2];
        if h.is_multiple_of(2) { (u, v) } else { (v, u) }
    };
    let mut outgoing: Vec<Vec<usize>> = vec![Vec::new(); vertices.len()];
    for h in 0..2 * edges.len() {
        outgoing[ends(h).0].push(h);
    }
    let dir = |h: usize| {
        let (u, v) = ends(h);
        (vertices[v] - vertices[u]).angle()
    };
    for out in &mut outgoing {
        out.sort_by(|&x, &y| dir(x).total_cmp(&dir(y)));
    }
    // next half-edge round the face on the left: at the head, the outgoing half-edge
    // just clockwise of the way back
    let next = |h: usize| {
        let back = h ^ 1;
        let out = &outgoing[ends(h).1];
        let k = out.iter().position(|&x| x == back).unwrap_or(0);
        out[(k + out.len() - 1) % out.len()]
    };
    let mut seen = vec![false; 2 * edges.len()];
    let mut loops = Vec::new();
    for start in 0..2 * edges.len() {
        if seen[start] {
            continue;
        }
        let mut points = Vec::new();
        let mut h = start;
        while !seen[h] {
            seen[h] = true;
            points.push(vertices[ends(h).0]);
            h = next(h);
        }
        let mut cum = vec![0.0];
        for k in 0..points.len() {
            let l = (points[(k + 1) % points.len()] - points[k]).norm();
            cum.push(cum[k] + l);
        }
        loops.push(Contour { points, cum });
    }
    loops
}

/// The contour a robot at `p` goes round: the nearest one that faces it.
pub fn nearest(contours: &[Contour], p: Vec2) -> Option<&Contour> {
    contours
        .iter()
        .filter_map(|c| c.project(p).map(|(d, _)| (d, c)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall(points: &[(f64, f64)], closed: bool) -> WallSpec {
        WallSpec { points: points.iter().map(|&(x, y)| Vec2::new(x, y)).collect(), closed }
    }

    fn room() -> WallSpec {
        wall(&[(0.0, 0.0), (1.2, 0.0), (1.2, 0.9), (0.0, 0.9)], true)
    }

    /// Laps of a point driven along `path` (closed, sampled every `step` m) on the
    /// contour nearest its start.
    fn laps_along(walls: &[WallSpec], path: &[(f64, f64)], step: f64, turns: usize) -> f64 {
        let cs = contours(walls);
        let pts: Vec<Vec2> = path.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
        let c = nearest(&cs, pts[0]).expect("a contour faces the start");
        let mut last = c.project(pts[0]).unwrap().1;
        let mut progress = 0.0;
        for _ in 0..turns {
            for k in 0..pts.len() {
                let (a, b) = (pts[k], pts[(k + 1) % pts.len()]);
                let n = ((b - a).norm() / step).ceil().max(1.0) as usize;
                for j in 1..=n {
                    let p = a + (b - a) * (j as f64 / n as f64);
                    let s = c.project(p).expect("the path faces its contour").1;
                    progress += c.delta(last, s);
                    last = s;
                }
            }
        }
        progress.abs() / c.loop_len()
    }

    #[test]
    fn a_room_has_an_inside_and_an_outside() {
        let cs = contours(&[room()]);
        assert_eq!(cs.len(), 2);
        for c in &cs {
            assert!((c.loop_len() - 4.2).abs() < 1e-12);
        }
        let inside = nearest(&cs, Vec2::new(0.5, 0.1)).unwrap();
        let (d, _) = inside.project(Vec2::new(0.5, 0.1)).unwrap();
        assert!((d - 0.1).abs() < 1e-12);
        let s0 = inside.project(Vec2::new(0.5, 0.1)).unwrap().1;
        let s1 = inside.project(Vec2::new(0.6, 0.1)).unwrap().1;
        assert!((inside.delta(s0, s1).abs() - 0.1).abs() < 1e-12);
        // a point outside goes round the other loop: the inside one faces it only
        // from the far wall's inner side
        let out = Vec2::new(0.5, -0.1);
        assert!((inside.project(out).unwrap().0 - 1.0).abs() < 1e-12);
        let outside = nearest(&cs, out).unwrap();
        assert!((outside.project(out).unwrap().0 - 0.1).abs() < 1e-12);
    }

    #[test]
    fn an_open_wall_is_one_loop_round_both_sides() {
        let walls = [wall(&[(0.0, 0.0), (1.0, 0.0)], false)];
        let cs = contours(&walls);
        assert_eq!(cs.len(), 1);
        assert_eq!(cs[0].loop_len(), 2.0);
        // the same point of the wall seen from its two sides: half a loop apart
        let (_, above) = cs[0].project(Vec2::new(0.25, 0.1)).unwrap();
        let (_, below) = cs[0].project(Vec2::new(0.25, -0.1)).unwrap();
        // (0.25 along one side, 0.75 back along the other; where the loop starts is
        // the arrangement's choice)
        let apart = (above - below).abs();
        assert!((apart - 1.5).abs() < 1e-12 || (apart - 0.5).abs() < 1e-12, "{above} {below}");
        let round = [(-0.1, -0.1), (1.1, -0.1), (1.1, 0.1), (-0.1, 0.1)];
        assert!((laps_along(&walls, &round, 0.005, 3) - 3.0).abs() < 1e-9);
    }

    /// The path round the inside of the room at 8.5 cm with a fin from (0.6, 0) to
    /// (0.6, 0.45): along the bottom, up the fin's left side, round its tip, down its
    /// right side, round the room.
    fn round_room_and_fin() -> Vec<(f64, f64)> {
        vec![
            (0.3, 0.085),
            (0.515, 0.085),
            (0.515, 0.535),
            (0.685, 0.535),
            (0.685, 0.085),
            (1.115, 0.085),
            (1.115, 0.815),
            (0.085, 0.815),
            (0.085, 0.085),
        ]
    }

    #[test]
    fn a_fin_from_the_outer_wall_is_part_of_the_room_contour() {
        let walls = [room(), wall(&[(0.6, 0.0), (0.6, 0.45)], false)];
        let cs = contours(&walls);
        let c = nearest(&cs, Vec2::new(0.3, 0.085)).unwrap();
        assert!((c.loop_len() - (4.2 + 0.9)).abs() < 1e-12, "{}", c.loop_len());
        let laps = laps_along(&walls, &round_room_and_fin(), 0.002, 5);
        assert!((laps - 5.0).abs() < 1e-9, "{laps}");
        // the fin drawn from its tip to the wall, or the room as an open polyline with
        // the fin as its own: the same contour
        let flipped = [room(), wall(&[(0.6, 0.45), (0.6, 0.0)], false)];
        assert!((laps_along(&flipped, &round_room_and_fin(), 0.002, 5) - 5.0).abs() < 1e-9);
    }

    #[test]
    fn joined_polylines_make_one_room() {
        // the room as two open polylines meeting at two vertices
        let walls = [
            wall(&[(0.0, 0.0), (1.2, 0.0), (1.2, 0.9)], false),
            wall(&[(1.2, 0.9), (0.0, 0.9), (0.0, 0.0)], false),
        ];
        let cs = contours(&walls);
        assert_eq!(cs.len(), 2);
        let path = [(0.1, 0.1), (1.1, 0.1), (1.1, 0.8), (0.1, 0.8)];
        assert!((laps_along(&walls, &path, 0.002, 4) - 4.0).abs() < 1e-9);
    }

    #[test]
    fn crossing_walls_split_the_room() {
        // a free-standing cross in the room: round its four arms and their ends
        let walls =
            [room(), wall(&[(0.3, 0.45), (0.9, 0.45)], false), wall(&[(0.6, 0.15), (0.6, 0.75)], false)];
        let cs = contours(&walls);
        let start = Vec2::new(0.4, 0.45 - 0.085);
        let c = nearest(&cs, start).unwrap();
        assert!((c.loop_len() - 4.0 * 0.6).abs() < 1e-12, "{}", c.loop_len());
        let d = 0.085;
        let path = [
            (0.4, 0.45 - d),
            (0.6 - d, 0.45 - d),
            (0.6 - d, 0.15 - d),
            (0.6 + d, 0.15 - d),
            (0.6 + d, 0.45 - d),
            (0.9 + d, 0.45 - d),
            (0.9 + d, 0.45 + d),
            (0.6 + d, 0.45 + d),
            (0.6 + d, 0.75 + d),
            (0.6 - d, 0.75 + d),
            (0.6 - d, 0.45 + d),
            (0.3 - d, 0.45 + d),
            (0.3 - d, 0.45 - d),
        ];
        assert!((laps_along(&walls, &path, 0.002, 3) - 3.0).abs() < 1e-9);
        // the room's inside is still one contour of its own (the cross touches nothing)
        let room_loop = nearest(&cs, Vec2::new(0.1, 0.1)).unwrap();
        assert!((room_loop.loop_len() - 4.2).abs() < 1e-12);
    }

    #[test]
    fn a_wall_crossing_the_room_makes_two_rooms() {
        // a wall from outside the room to outside it: two rooms of 0.6 x 0.9
        let walls = [room(), wall(&[(0.6, -0.1), (0.6, 1.0)], false)];
        let cs = contours(&walls);
        let c = nearest(&cs, Vec2::new(0.3, 0.1)).unwrap();
        assert!((c.loop_len() - 3.0).abs() < 1e-12, "{}", c.loop_len());
        let path = [(0.1, 0.1), (0.5, 0.1), (0.5, 0.8), (0.1, 0.8)];
        assert!((laps_along(&walls, &path, 0.002, 2) - 2.0).abs() < 1e-9);
    }

    #[test]
    fn separate_pillars_are_loops_of_their_own() {
        let pillar = wall(&[(0.4, 0.3), (0.6, 0.3), (0.6, 0.5), (0.4, 0.5)], true);
        let walls = [room(), pillar];
        let cs = contours(&walls);
        assert_eq!(cs.len(), 4);
        let round_pillar = [(0.35, 0.25), (0.65, 0.25), (0.65, 0.55), (0.35, 0.55)];
        let c = nearest(&cs, Vec2::new(0.35, 0.25)).unwrap();
        assert!((c.loop_len() - 0.8).abs() < 1e-12);
        assert!((laps_along(&walls, &round_pillar, 0.002, 3) - 3.0).abs() < 1e-9);
        let round_room = [(0.1, 0.1), (1.1, 0.1), (1.1, 0.8), (0.1, 0.8)];
        assert!((laps_along(&walls, &round_room, 0.002, 2) - 2.0).abs() < 1e-9);
    }
}
