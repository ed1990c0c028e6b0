//! Shape-depiction measures of a wire structure against the surface it stands for: the
//! distance from dense, deterministic samples of the surface (uniform by area) to the
//! nearest wire segment, and from samples of the wires (uniform by length) to the nearest
//! surface triangle (mean, 95th percentile, max), the wire length and segment count, and
//! the estimated print time of a schedule from the profile's feeds and dwell. Nearest
//! queries go through a uniform grid, exact per primitive. Plans, checks and reads nothing.

use glam::DVec3;
use serde::Serialize;

use crate::printer::Gcode;
use crate::schedule::Schedule;

/// How many samples the measures take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DepictOptions {
    /// Samples on the surface.
    pub surface_samples: usize,
    /// Samples on the wires.
    pub wire_samples: usize,
}

impl Default for DepictOptions {
    fn default() -> DepictOptions {
        DepictOptions { surface_samples: 6000, wire_samples: 6000 }
    }
}

/// Summary of a set of distances, mm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Distances {
    /// Mean.
    pub mean_mm: f64,
    /// 95th percentile (nearest rank).
    pub p95_mm: f64,
    /// Maximum.
    pub max_mm: f64,
}

/// The depiction measures of one wire structure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Depiction {
    /// Surface samples to the nearest wire; `None` without faces or without wires.
    pub surface_to_wire: Option<Distances>,
    /// Wire samples to the nearest surface triangle; `None` without faces or without wires.
    pub wire_to_surface: Option<Distances>,
    /// Total length of the wire segments, mm.
    pub wire_length_mm: f64,
    /// Number of wire segments.
    pub segments: usize,
}

/// Measures `wires` against the surface `faces` over `vertices` (polygons are
/// fan-triangulated; out-of-range indices and degenerate polygons are skipped).
pub fn depict(vertices: &[DVec3], faces: &[Vec<usize>], wires: &[[DVec3; 2]], opts: &DepictOptions) -> Depiction {
    let wires: Vec<[DVec3; 2]> = wires.iter().copied().filter(|[a, b]| a.is_finite() && b.is_finite()).collect();
    let tris: Vec<[DVec3; 3]> = faces
        .iter()
        .filter(|f| f.len() >= 3 && f.iter().all(|&i| i < vertices.len()))
        .flat_map(|f| (1..f.len() - 1).map(move |i| [vertices[f[0]], vertices[f[i]], vertices[f[i + 1]]]))
        .filter(|t| t.iter().all(|p| p.is_finite()))
        .collect();
    let wire_length_mm = wires.iter().map(|[a, b]| a.distance(*b)).sum();
    let mut d = Depiction { surface_to_wire: None, wire_to_surface: None, wire_length_mm, segments: wires.len() };
    if wires.is_empty() || tris.is_empty() {
        return d;
    }
    let surface = sample_triangles(&tris, opts.surface_samples.max(1));
    let seg_grid = Grid::new(wires.iter().map(|[a, b]| (a.min(*b), a.max(*b))).collect());
    let mut marks = Marks::default();
    d.surface_to_wire = summarise(surface.iter().map(|p| seg_grid.nearest(*p, &mut marks, |i| point_segment(*p, wires[i][0], wires[i][1]))).collect());
    let along = sample_segments(&wires, opts.wire_samples.max(1));
    let tri_grid = Grid::new(tris.iter().map(|[a, b, c]| (a.min(*b).min(*c), a.max(*b).max(*c))).collect());
    let mut marks = Marks::default();
    d.wire_to_surface = summarise(along.iter().map(|p| tri_grid.nearest(*p, &mut marks, |i| point_triangle(*p, tris[i]))).collect());
    d
}

/// The strands a schedule prints, in print order (from → to).
pub fn schedule_wires(s: &Schedule) -> Vec<[DVec3; 2]> {
    s.steps
        .iter()
        .filter_map(|st| {
            let (p, q) = (s.vertices.get(st.from)?, s.vertices.get(st.to)?);
            Some([DVec3::from(*p), DVec3::from(*q)])
        })
        .collect()
}

/// Estimated print time of strands drawn in this order, seconds: each strand at the wire
/// feed plus the cooling dwell; between strands that do not join, a lift, a straight
/// travel and a lowering at the travel feed. Platform rotations are not timed.
pub fn estimate_time_s(strands: &[[DVec3; 2]], g: &Gcode) -> f64 {
    let wire = g.wire_feed_mm_min.max(1e-9) / 60.0;
    let travel = g.travel_feed_mm_min.max(1e-9) / 60.0;
    let mut t = 0.0;
    let mut at: Option<DVec3> = None;
    for [p, q] in strands {
        if let Some(a) = at {
            if a.distance(*p) > 1e-9 {
                t += (2.0 * g.lift_mm.max(0.0) + a.distance(*p)) / travel;
            }
        }
        t += p.distance(*q) / wire + g.dwell_ms.max(0.0) / 1000.0;
        at = Some(*q);
    }
    t
}

fn summarise(mut v: Vec<f64>) -> Option<Distances> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n as f64;
    let rank = ((0.95 * n as f64).ceil() as usize).clamp(1, n) - 1;
    Some(Distances { mean_mm: mean, p95_mm: v[rank], max_mm: v[n - 1] })
}

/// `n` points uniform by area: stratified over the cumulative area, placed inside each
/// triangle by the R2 low-discrepancy sequence. Deterministic.
fn sample_triangles(tris: &[[DVec3; 3]], n: usize) -> Vec<DVec3> {
    let mut cum = Vec::with_capacity(tris.len());
    let mut total = 0.0;
    for [a, b, c] in tris {
        total += 0.5 * (*b - *a).cross(*c - *a).length();
        cum.push(total);
    }
    if total.is_nan() || total <= 0.0 {
        return tris.iter().map(|[a, b, c]| (*a + *b + *c) / 3.0).collect();
    }
    const G: f64 = 1.324_717_957_244_746;
    let (a1, a2) = (1.0 / G, 1.0 / (G * G));
    (0..n)
        .map(|i| {
            let u = (i as f64 + 0.5) / n as f64 * total;
            let k = cum.partition_point(|&c| c < u).min(tris.len() - 1);
            let [a, b, c] = tris[k];
            let s = (0.5 + a1 * i as f64).fract();
            let t = (0.5 + a2 * i as f64).fract();
            let r = s.sqrt();
            a * (1.0 - r) + b * (r * (1.0 - t)) + c * (r * t)
        })
        .collect()
}

/// `n` points uniform by length along the segments (stratified). Deterministic.
fn sample_segments(segs: &[[DVec3; 2]], n: usize) -> Vec<DVec3> {
    let mut cum = Vec::with_capacity(segs.len());
    let mut total = 0.0;
    for [a, b] in segs {
        total += a.distance(*b);
        cum.push(total);
    }
    if total.is_nan() || total <= 0.0 {
        return segs.iter().map(|[a, _]| *a).collect();
    }
    (0..n)
        .map(|i| {
            let u = (i as f64 + 0.5) / n as f64 * total;
            let k = cum.partition_point(|&c| c < u).min(segs.len() - 1);
            let start = if k == 0 { 0.0 } else { cum[k - 1] };
            let len = cum[k] - start;
            let t = if len > 0.0 { ((u - start) / len).clamp(0.0, 1.0) } else { 0.0 };
            segs[k][0] + (segs[k][1] - segs[k][0]) * t
        })
        .collect()
}

fn point_segment(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let d = b - a;
    let l2 = d.length_squared();
    let t = if l2 > 0.0 { ((p - a).dot(d) / l2).clamp(0.0, 1.0) } else { 0.0 };
    p.distance(a + d * t)
}

/// Distance from `p` to a triangle (Ericson's closest-point regions).
fn point_triangle(p: DVec3, [a, b, c]: [DVec3; 3]) -> f64 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return p.distance(a);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return p.distance(b);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return p.distance(a + ab * v);
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return p.distance(c);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return p.distance(a + ac * w);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return p.distance(b + (c - b) * w);
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE {
        // Degenerate triangle: its three sides.
        return point_segment(p, a, b).min(point_segment(p, b, c)).min(point_segment(p, a, c));
    }
    let v = vb / denom;
    let w = vc / denom;
    p.distance(a + ab * v + ac * w)
}

/// A uniform grid of primitive bounding boxes; the nearest query searches shells of cells
/// outwards until no unvisited cell can hold anything nearer.
struct Grid {
    lo: DVec3,
    cell: f64,
    dims: [usize; 3],
    cells: Vec<Vec<u32>>,
    prims: usize,
}

impl Grid {
    fn new(boxes: Vec<(DVec3, DVec3)>) -> Grid {
        let n = boxes.len().max(1);
        let (lo, hi) = boxes.iter().fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(l, h), (a, b)| (l.min(*a), h.max(*b)));
        let size = (hi - lo).max(DVec3::splat(1e-9));
        let mean_extent = boxes.iter().map(|(a, b)| (*b - *a).max_element()).sum::<f64>() / n as f64;
        // About n cells in all, but no smaller than a typical primitive, and at most 128 per axis.
        let by_count = (size.x * size.y * size.z / n as f64).cbrt();
        let cell = by_count.max(mean_extent).max(size.max_element() / 128.0).max(1e-9);
        let dim = |s: f64| ((s / cell).floor() as usize + 1).clamp(1, 129);
        let dims = [dim(size.x), dim(size.y), dim(size.z)];
        let mut cells = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
        let g = Grid { lo, cell, dims, cells: Vec::new(), prims: boxes.len() };
        for (i, (a, b)) in boxes.iter().enumerate() {
            let (ca, cb) = (g.coord(*a), g.coord(*b));
            for z in ca[2]..=cb[2] {
                for y in ca[1]..=cb[1] {
                    for x in ca[0]..=cb[0] {
                        cells[g.index([x, y, z])].push(i as u32);
                    }
                }
            }
        }
        Grid { cells, ..g }
    }
    fn coord(&self, p: DVec3) -> [usize; 3] {
        let r = (p - self.lo) / self.cell;
        let c = |v: f64, d: usize| (v.floor().max(0.0) as usize).min(d - 1);
        [c(r.x, self.dims[0]), c(r.y, self.dims[1]), c(r.z, self.dims[2])]
    }
    fn index(&self, [x, y, z]: [usize; 3]) -> usize {
        (z * self.dims[1] + y) * self.dims[0] + x
    }
    /// The least `dist(i)` over all primitives (exact: every primitive that could be
    /// nearer is visited).
    fn nearest(&self, p: DVec3, marks: &mut Marks, dist: impl Fn(usize) -> f64) -> f64 {
        if self.prims == 0 {
            return f64::INFINITY;
        }
        if marks.seen.len() != self.prims {
            marks.seen = vec![0; self.prims];
            marks.tick = 0;
        }
        marks.tick = marks.tick.wrapping_add(1);
        if marks.tick == 0 {
            marks.seen.iter_mut().for_each(|m| *m = 0);
            marks.tick = 1;
        }
        let tick = marks.tick;
        let c = self.coord(p);
        let mut best = f64::INFINITY;
        for r in 0usize.. {
            let lo = c.map(|v| v.saturating_sub(r));
            let hi = [0, 1, 2].map(|k| (c[k] + r).min(self.dims[k] - 1));
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        let shell = x.abs_diff(c[0]).max(y.abs_diff(c[1])).max(z.abs_diff(c[2]));
                        if shell != r {
                            continue;
                        }
                        for &i in &self.cells[self.index([x, y, z])] {
                            let m = &mut marks.seen[i as usize];
                            if *m == tick {
                                continue;
                            }
                            *m = tick;
                            best = best.min(dist(i as usize));
                        }
                    }
                }
            }
            // Distance from p to the nearest face of the visited block that is not the
            // grid's edge: anything unvisited lies beyond it.
            let mut bound = f64::INFINITY;
            for k in 0..3 {
                let pk = p[k];
                if lo[k] > 0 {
                    bound = bound.min(pk - (self.lo[k] + lo[k] as f64 * self.cell));
                }
                if hi[k] + 1 < self.dims[k] {
                    bound = bound.min(self.lo[k] + (hi[k] + 1) as f64 * self.cell - pk);
                }
            }
            if bound == f64::INFINITY || best <= bound {
                return best;
            }
        }
        best
    }
}

/// Per-query scratch for [`Grid::nearest`]: which primitives this query has seen.
#[derive(Default)]
struct Marks {
    seen: Vec<u32>,
    tick: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_nearest_equals_brute_force() {
        // Segments on a helix and points around them.
        let segs: Vec<[DVec3; 2]> = (0..300)
            .map(|i| {
                let f = |t: f64| DVec3::new(20.0 * (t * 0.3).cos(), 20.0 * (t * 0.3).sin(), t * 0.4);
                [f(i as f64), f(i as f64 + 1.3)]
            })
            .collect();
        let grid = Grid::new(segs.iter().map(|[a, b]| (a.min(*b), a.max(*b))).collect());
        let mut marks = Marks::default();
        for j in 0..400 {
            let t = j as f64 * 0.77;
            let p = DVec3::new(30.0 * (t * 1.7).sin(), 25.0 * (t * 0.9).cos(), (t * 13.0) % 140.0 - 10.0);
            let brute = segs.iter().map(|[a, b]| point_segment(p, *a, *b)).fold(f64::INFINITY, f64::min);
            let fast = grid.nearest(p, &mut marks, |i| point_segment(p, segs[i][0], segs[i][1]));
            assert_eq!(fast, brute, "{p}");
        }
    }

    #[test]
    fn point_triangle_matches_dense_sampling() {
        let tri = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(10.0, 0.0, 0.0), DVec3::new(3.0, 7.0, 2.0)];
        for j in 0..200 {
            let t = j as f64;
            let p = DVec3::new(15.0 * (t * 0.37).sin() + 4.0, 12.0 * (t * 0.71).cos() + 2.0, 6.0 * (t * 0.13).sin());
            let mut brute = f64::INFINITY;
            let m = 200;
            for a in 0..=m {
                for b in 0..=(m - a) {
                    let (u, v) = (a as f64 / m as f64, b as f64 / m as f64);
                    let q = tri[0] + (tri[1] - tri[0]) * u + (tri[2] - tri[0]) * v;
                    brute = brute.min(p.distance(q));
                }
            }
            let exact = point_triangle(p, tri);
            assert!(exact <= brute + 1e-9 && brute - exact < 0.06, "{p}: {exact} vs {brute}");
        }
    }

    #[test]
    fn a_square_and_its_edges() {
        // A unit square of side 10 depicted by its four edges: surface-to-wire mean is the
        // mean distance to the boundary of a square, 10/6; wire-to-surface is 0.
        let v = vec![DVec3::ZERO, DVec3::new(10.0, 0.0, 0.0), DVec3::new(10.0, 10.0, 0.0), DVec3::new(0.0, 10.0, 0.0)];
        let wires: Vec<[DVec3; 2]> = (0..4).map(|i| [v[i], v[(i + 1) % 4]]).collect();
        let d = depict(&v, &[vec![0, 1, 2, 3]], &wires, &DepictOptions { surface_samples: 20000, wire_samples: 1000 });
        let s = d.surface_to_wire.unwrap();
        assert!((s.mean_mm - 10.0 / 6.0).abs() < 0.02, "{s:?}");
        assert!(s.max_mm <= 5.0 + 1e-9 && s.max_mm > 4.8);
        assert!(d.wire_to_surface.unwrap().max_mm < 1e-12);
        assert_eq!(d.wire_length_mm, 40.0);
        assert_eq!(d.segments, 4);
        // Nothing to measure: no panic, no numbers.
        let none = depict(&v, &[], &wires, &DepictOptions::default());
        assert!(none.surface_to_wire.is_none());
        let bad = depict(&v, &[vec![0, 9, 2]], &[], &DepictOptions::default());
        assert!(bad.wire_to_surface.is_none() && bad.segments == 0);
    }

    #[test]
    fn time_counts_strands_dwell_and_travel() {
        let g = crate::Printer::default().gcode;
        let a = [DVec3::ZERO, DVec3::new(10.0, 0.0, 0.0)];
        let b = [DVec3::new(10.0, 0.0, 0.0), DVec3::new(10.0, 10.0, 0.0)];
        let c = [DVec3::new(30.0, 10.0, 0.0), DVec3::new(30.0, 20.0, 0.0)];
        let t = estimate_time_s(&[a, b, c], &g);
        let expect = 30.0 / (g.wire_feed_mm_min / 60.0) + 3.0 * g.dwell_ms / 1000.0 + (2.0 * g.lift_mm + 20.0) / (g.travel_feed_mm_min / 60.0);
        assert!((t - expect).abs() < 1e-9, "{t} vs {expect}");
    }
}
