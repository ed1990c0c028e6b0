//! WirePrint-style wireframe (Mueller et al. 2014, as the paper's Figure 12 compares): the
//! mesh surface sliced by horizontal planes every `layer_mm`, each slice polyline resampled
//! into segments of about `segment_mm`, and a zigzag between consecutive slices (up from
//! each lower point to the nearest upper point, down to the next lower point; a polyline
//! no zigzag reaches gets one bridge from the nearest lower point), printed
//! layer by layer with a vertical nozzle only. Builds a new vertex/edge set and its print
//! order; the schedule comes from the shared executor ([`super::execute`]) with a
//! vertical-only printer ([`vertical_printer`]), so a strand the vertical nozzle cannot
//! draw is left unprinted (WirePrint, too, leaves edges out to avoid collisions). Does not
//! read G-code (that is `io::gcode_read`) and builds no collision graph.
//!
//! Slicing is exact and watertight: a vertex counts as above a plane when z ≥ h, so every
//! triangle the plane crosses contributes one segment between points on two of its edges,
//! and the points are keyed by edge, which chains the segments into the slice polylines
//! without any distance tolerance. Polygons are fan-triangulated. The first slice is at
//! half the platform tolerance and is snapped to z = 0 (the model's footprint); the last is
//! just below the top when the top is more than a quarter layer above the last plane.

use std::collections::HashMap;

use glam::DVec3;

use crate::collide::CollisionGraph;
use crate::mesh::{MeshError, VertexId, WireMesh};
use crate::printer::{Orientations, Printer};
use crate::schedule::Schedule;

use super::{execute, Turn};

/// How the wireframe is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WireprintOptions {
    /// Distance between slicing planes, mm.
    pub layer_mm: f64,
    /// Target length of the segments a slice polyline is resampled into, mm.
    pub segment_mm: f64,
    /// Longest zigzag strand, as a multiple of `layer_mm`: a lower point with no upper
    /// point within reach gets no strand (the top of a closed region).
    pub reach_layers: f64,
    /// Longest strand that joins a slice polyline no zigzag reached (a new island, or a
    /// ring much wider than the one below, as above a sphere's bottom) to the nearest
    /// point of the slice below, mm; beyond it the polyline stays unsupported.
    pub bridge_mm: f64,
}

impl WireprintOptions {
    /// Layers of `layer_mm`, segments as long as a layer, reach of three layers, bridges
    /// up to 30 mm (the default profile's longest reliable strand).
    pub fn with_layer(layer_mm: f64) -> WireprintOptions {
        WireprintOptions { layer_mm, segment_mm: layer_mm, reach_layers: 3.0, bridge_mm: 30.0 }
    }
}

/// Why no wireframe was built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WireprintError {
    /// An option is not a positive number.
    #[error("wireprint option {name} = {value} is not a positive number")]
    BadOption {
        /// Which option.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// More layers or segments than the limit.
    #[error("the wireframe would have more than {limit} vertices; use thicker layers or longer segments")]
    TooLarge {
        /// The limit.
        limit: usize,
    },
    /// The mesh has no faces to slice.
    #[error("the mesh has no faces to slice")]
    NoFaces,
    /// Slicing gave no strand.
    #[error("slicing gave no wire: {0}")]
    Empty(MeshError),
}

/// Most vertices a wireframe may have.
pub const MAX_VERTICES: usize = 2_000_000;
/// Most slicing planes.
pub const MAX_LAYERS: usize = 100_000;

/// A sliced wireframe and its WirePrint print order.
#[derive(Debug, Clone)]
pub struct Wireframe {
    /// The wire structure (no faces), in the printing frame.
    pub mesh: WireMesh,
    /// Print order: each slice ring, then the zigzag up to the next ring, and so on.
    pub order: Vec<Turn>,
    /// Slicing planes used.
    pub layers: usize,
    /// The options used.
    pub options: WireprintOptions,
}

impl Wireframe {
    /// Total length of all strands, mm.
    pub fn wire_length_mm(&self) -> f64 {
        (0..self.mesh.edges().len())
            .map(|e| {
                let (p, q) = self.mesh.segment(e);
                p.distance(q)
            })
            .sum()
    }
}

/// A closed or open slice polyline.
struct Polyline {
    points: Vec<DVec3>,
    closed: bool,
}

/// Slices `surface` (placed, with faces) into a WirePrint-style wireframe.
///
/// # Errors
/// Non-positive options, a mesh without faces, a wireframe over [`MAX_VERTICES`], or
/// slices that give no strand.
pub fn wireframe(surface: &WireMesh, platform_tolerance_mm: f64, opts: &WireprintOptions) -> Result<Wireframe, WireprintError> {
    for (name, value) in [("layer_mm", opts.layer_mm), ("segment_mm", opts.segment_mm), ("reach_layers", opts.reach_layers), ("bridge_mm", opts.bridge_mm)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(WireprintError::BadOption { name, value });
        }
    }
    if surface.faces().is_empty() {
        return Err(WireprintError::NoFaces);
    }
    let (lo, hi) = surface.bbox();
    let top = hi.z;
    let tol = if platform_tolerance_mm.is_finite() && platform_tolerance_mm > 0.0 { platform_tolerance_mm } else { 0.1 };
    if (top / opts.layer_mm).is_nan() || top / opts.layer_mm >= MAX_LAYERS as f64 {
        return Err(WireprintError::TooLarge { limit: MAX_VERTICES });
    }
    let first = (0.5 * tol).min(0.25 * opts.layer_mm).max(lo.z + 1e-9);
    let mut heights = vec![first];
    let mut k = 1usize;
    while (k as f64 * opts.layer_mm) < top {
        heights.push(k as f64 * opts.layer_mm);
        k += 1;
    }
    let last = *heights.last().unwrap_or(&first);
    if top - last > 0.25 * opts.layer_mm {
        heights.push(top - (0.5 * tol).min(0.25 * opts.layer_mm));
    }
    // Estimated vertex count before doing the work: perimeter is bounded by the surface.
    let area: f64 = surface.faces().iter().map(|f| fan(f).map(|[a, b, c]| tri_area(surface, a, b, c)).sum::<f64>()).sum();
    let estimate = heights.len() as f64 + area / (opts.layer_mm * opts.segment_mm) * 4.0;
    if estimate.is_nan() || estimate >= MAX_VERTICES as f64 {
        return Err(WireprintError::TooLarge { limit: MAX_VERTICES });
    }

    // Rings: per layer, the resampled polylines.
    let mut rings: Vec<Vec<Polyline>> = Vec::with_capacity(heights.len());
    for (i, &h) in heights.iter().enumerate() {
        let mut loops = slice(surface, h);
        for l in &mut loops {
            resample(l, opts.segment_mm);
            if i == 0 {
                for p in &mut l.points {
                    p.z = 0.0;
                }
            }
        }
        rings.push(loops);
    }

    // Vertices and strands, in print order.
    let mut verts: Vec<DVec3> = Vec::new();
    let mut ids: Vec<Vec<Vec<usize>>> = Vec::with_capacity(rings.len());
    for layer in &rings {
        let mut li = Vec::with_capacity(layer.len());
        for l in layer {
            let start = verts.len();
            verts.extend(&l.points);
            li.push((start..verts.len()).collect());
        }
        ids.push(li);
    }
    if verts.len() > MAX_VERTICES {
        return Err(WireprintError::TooLarge { limit: MAX_VERTICES });
    }
    let mut strands: Vec<(usize, usize)> = Vec::new(); // (from, to) in print order
    let ring_edges = |layer: usize, connected: &[bool], strands: &mut Vec<(usize, usize)>| {
        for (l, poly) in ids[layer].iter().zip(&rings[layer]) {
            let n = l.len();
            if n < 2 {
                continue;
            }
            let segs = if poly.closed { n } else { n - 1 };
            // Start at a vertex that is already connected, so the ring is one strip.
            let start = if poly.closed { (0..n).find(|&i| connected[l[i]]).unwrap_or(0) } else { 0 };
            for s in 0..segs {
                let i = (start + s) % n;
                strands.push((l[i], l[(i + 1) % n]));
            }
        }
    };
    let mut connected = vec![false; verts.len()];
    ring_edges(0, &connected, &mut strands);
    let reach = opts.reach_layers * opts.layer_mm;
    for k in 0..rings.len().saturating_sub(1) {
        let upper: Vec<usize> = ids[k + 1].iter().flatten().copied().collect();
        if upper.is_empty() {
            continue;
        }
        let grid = PointGrid::new(&verts, &upper, reach.max(1e-6));
        for (l, poly) in ids[k].iter().zip(&rings[k]) {
            let n = l.len();
            let ups: Vec<Option<usize>> = l.iter().map(|&p| grid.nearest(&verts, verts[p], reach)).collect();
            for i in 0..n {
                let Some(u) = ups[i] else { continue };
                strands.push((l[i], u));
                connected[u] = true;
                if n >= 2 && (poly.closed || i + 1 < n) {
                    strands.push((u, l[(i + 1) % n]));
                }
            }
        }
        // Upper polylines that no zigzag reached: one bridge from the nearest lower point.
        let lower: Vec<usize> = ids[k].iter().flatten().copied().collect();
        for l in &ids[k + 1] {
            if l.iter().any(|&q| connected[q]) {
                continue;
            }
            let best = l
                .iter()
                .flat_map(|&q| lower.iter().map(move |&p| (p, q)))
                .map(|(p, q)| (verts[p].distance(verts[q]), p, q))
                .filter(|(d, _, _)| *d <= opts.bridge_mm)
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
            if let Some((_, p, q)) = best {
                strands.push((p, q));
                connected[q] = true;
            }
        }
        ring_edges(k + 1, &connected, &mut strands);
    }

    // Build the wire mesh without any welding by WireMesh (points that close are merged
    // here first), then map the strands to its edge ids by exact position.
    let (remap, unique) = crate::mesh::weld_points(&verts, 1e-3);
    let mut lines: Vec<[usize; 2]> = Vec::with_capacity(strands.len());
    for &(a, b) in &strands {
        let (a, b) = (remap[a], remap[b]);
        if a != b {
            lines.push([a, b]);
        }
    }
    let raw = crate::mesh::RawMesh { positions: unique.clone(), lines: lines.clone(), ..Default::default() };
    let (mesh, _) = WireMesh::try_new(raw).map_err(WireprintError::Empty)?;
    let index: HashMap<[u64; 3], VertexId> = mesh.vertices().iter().enumerate().map(|(i, p)| (bits(*p), i)).collect();
    let mut order = Vec::with_capacity(lines.len());
    for [a, b] in lines {
        let (Some(&ma), Some(&mb)) = (index.get(&bits(unique[a])), index.get(&bits(unique[b]))) else { continue };
        if let Some(e) = mesh.edge_between(ma, mb) {
            order.push(Turn { edge: e, from: Some(ma) });
        }
    }
    Ok(Wireframe { mesh, order, layers: heights.len(), options: *opts })
}

/// The printer with a vertical nozzle only: tilt 0 and one orientation, +z.
pub fn vertical_printer(printer: &Printer) -> Printer {
    Printer { name: format!("{}-vertical", printer.name), max_tilt_deg: 0.0, orientation_count: 1, ..printer.clone() }
}

/// The WirePrint schedule of `wf` for `printer` (normally [`vertical_printer`]), with its
/// collision graph `graph` over `dirs`.
pub fn schedule(wf: &Wireframe, printer: &Printer, dirs: &Orientations, graph: &CollisionGraph) -> Schedule {
    let mut s = execute(&wf.mesh, printer, dirs, graph, &wf.order, "wireprint");
    s.stats.layer_mm = Some(wf.options.layer_mm);
    s.stats.segment_mm = Some(wf.options.segment_mm);
    s.stats.layers = Some(wf.layers);
    s
}

/// Finds the layer height (segments as long as a layer) whose wireframe is closest to
/// `target_mm` of wire, by bisection on a log scale between `lo_mm` and `hi_mm` (16 steps
/// at most, stopping within 1 %); returns that wireframe. Heights too fine to build count
/// as too much wire.
///
/// # Errors
/// As [`wireframe`], for the last height tried.
pub fn matching_length(surface: &WireMesh, platform_tolerance_mm: f64, target_mm: f64, lo_mm: f64, hi_mm: f64, bridge_mm: f64) -> Result<Wireframe, WireprintError> {
    let with_layer = |mm: f64| WireprintOptions { bridge_mm, ..WireprintOptions::with_layer(mm) };
    let (mut lo, mut hi) = (lo_mm.ln(), hi_mm.ln());
    let mut best: Option<(f64, Wireframe)> = None;
    for _ in 0..16 {
        let mid = 0.5 * (lo + hi);
        let wf = match wireframe(surface, platform_tolerance_mm, &with_layer(mid.exp())) {
            Ok(wf) => wf,
            // Too fine to build: thicker layers.
            Err(WireprintError::TooLarge { .. }) => {
                lo = mid;
                continue;
            }
            Err(e) => return Err(e),
        };
        let len = wf.wire_length_mm();
        let err = (len / target_mm).ln().abs();
        // Longer wire than wanted: thicker layers.
        if len > target_mm {
            lo = mid;
        } else {
            hi = mid;
        }
        if best.as_ref().is_none_or(|(e, _)| err < *e) {
            best = Some((err, wf));
        }
        if err < 0.01 {
            break;
        }
    }
    match best {
        Some((_, wf)) => Ok(wf),
        None => wireframe(surface, platform_tolerance_mm, &with_layer(hi_mm)),
    }
}

fn bits(p: DVec3) -> [u64; 3] {
    [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
}

fn fan(f: &[VertexId]) -> impl Iterator<Item = [VertexId; 3]> + '_ {
    (1..f.len().saturating_sub(1)).map(move |i| [f[0], f[i], f[i + 1]])
}

fn tri_area(m: &WireMesh, a: VertexId, b: VertexId, c: VertexId) -> f64 {
    let v = m.vertices();
    0.5 * (v[b] - v[a]).cross(v[c] - v[a]).length()
}

/// A crossing point's key: the two vertices of the edge it lies on, and the face for a
/// fan diagonal (not a mesh edge, so not shared with another face).
type Key = (VertexId, VertexId, usize);

/// The polylines where the plane z = h cuts the surface.
fn slice(m: &WireMesh, h: f64) -> Vec<Polyline> {
    let v = m.vertices();
    let mut segs: Vec<(Key, Key, DVec3, DVec3)> = Vec::new();
    for (fi, f) in m.faces().iter().enumerate() {
        let n = f.len();
        for [a, b, c] in fan(f) {
            let tri = [a, b, c];
            let key = |x: VertexId, y: VertexId| -> Key {
                let boundary = (0..n).any(|i| (f[i] == x && f[(i + 1) % n] == y) || (f[i] == y && f[(i + 1) % n] == x));
                (x.min(y), x.max(y), if boundary { usize::MAX } else { fi })
            };
            let above = tri.map(|i| v[i].z >= h);
            if above.iter().all(|x| *x) || above.iter().all(|x| !*x) {
                continue;
            }
            let mut pts: Vec<(Key, DVec3)> = Vec::with_capacity(2);
            for i in 0..3 {
                let (x, y) = (tri[i], tri[(i + 1) % 3]);
                if above[i] != above[(i + 1) % 3] {
                    let (lo, hi) = if above[i] { (y, x) } else { (x, y) };
                    let t = (h - v[lo].z) / (v[hi].z - v[lo].z);
                    pts.push((key(x, y), v[lo] + (v[hi] - v[lo]) * t.clamp(0.0, 1.0)));
                }
            }
            if let [(k0, p0), (k1, p1)] = pts[..] {
                if k0 != k1 {
                    segs.push((k0, k1, p0, p1));
                }
            }
        }
    }
    // Chain by keys.
    let mut at: HashMap<Key, Vec<usize>> = HashMap::new();
    for (i, s) in segs.iter().enumerate() {
        at.entry(s.0).or_default().push(i);
        at.entry(s.1).or_default().push(i);
    }
    let mut used = vec![false; segs.len()];
    let mut out = Vec::new();
    let next = |key: Key, used: &[bool]| -> Option<usize> { at.get(&key).and_then(|l| l.iter().copied().find(|&j| !used[j])) };
    for s0 in 0..segs.len() {
        if used[s0] {
            continue;
        }
        used[s0] = true;
        let (k0, k1, p0, p1) = segs[s0];
        let mut fwd = vec![p0, p1];
        let mut end = k1;
        let mut closed = false;
        while let Some(j) = next(end, &used) {
            used[j] = true;
            let (a, b, pa, pb) = segs[j];
            let (other, p) = if a == end { (b, pb) } else { (a, pa) };
            if other == k0 {
                closed = true;
                break;
            }
            fwd.push(p);
            end = other;
        }
        if !closed {
            // Extend backwards from the start.
            let mut back = Vec::new();
            let mut start = k0;
            while let Some(j) = next(start, &used) {
                used[j] = true;
                let (a, b, pa, pb) = segs[j];
                let (other, p) = if a == start { (b, pb) } else { (a, pa) };
                back.push(p);
                start = other;
            }
            back.reverse();
            back.extend(fwd);
            fwd = back;
        }
        out.push(Polyline { points: fwd, closed });
    }
    out
}

/// Resamples a polyline at equal arc length into segments of about `seg` mm (closed:
/// at least 3 points unless it is shorter than half a segment, then one point).
fn resample(l: &mut Polyline, seg: f64) {
    let pts = &l.points;
    let m = pts.len();
    if m == 0 {
        return;
    }
    let mut cum = vec![0.0];
    let count = if l.closed { m } else { m - 1 };
    for i in 0..count {
        let d = pts[i].distance(pts[(i + 1) % m]);
        cum.push(cum[i] + d);
    }
    let total = *cum.last().unwrap_or(&0.0);
    if total < 0.5 * seg || count == 0 {
        let c = pts.iter().fold(DVec3::ZERO, |s, p| s + *p) / m as f64;
        // Keep the point on the polyline: the vertex nearest the centroid.
        let p = pts.iter().copied().min_by(|a, b| a.distance(c).total_cmp(&b.distance(c))).unwrap_or(c);
        l.points = vec![p];
        l.closed = false;
        return;
    }
    let n = ((total / seg).round() as usize).max(if l.closed { 3 } else { 1 });
    let samples = if l.closed { n } else { n + 1 };
    let mut out = Vec::with_capacity(samples);
    let mut j = 0;
    for s in 0..samples {
        let target = total * s as f64 / n as f64;
        while j + 1 < cum.len() - 1 && cum[j + 1] < target {
            j += 1;
        }
        let (a, b) = (pts[j], pts[(j + 1) % m]);
        let len = cum[j + 1] - cum[j];
        let t = if len > 0.0 { ((target - cum[j]) / len).clamp(0.0, 1.0) } else { 0.0 };
        out.push(a + (b - a) * t);
    }
    l.points = out;
}

/// A uniform grid over a subset of points for nearest-point queries within a radius.
struct PointGrid {
    cell: f64,
    map: HashMap<(i64, i64, i64), Vec<usize>>,
}

impl PointGrid {
    fn new(verts: &[DVec3], subset: &[usize], cell: f64) -> PointGrid {
        let mut map: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
        for &i in subset {
            map.entry(Self::key(verts[i], cell)).or_default().push(i);
        }
        PointGrid { cell, map }
    }
    fn key(p: DVec3, cell: f64) -> (i64, i64, i64) {
        ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64)
    }
    /// The nearest point within `radius` (≤ the cell size), ties to the lower index.
    fn nearest(&self, verts: &[DVec3], p: DVec3, radius: f64) -> Option<usize> {
        let k = Self::key(p, self.cell);
        let mut best: Option<(f64, usize)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    // Keys saturate at the i64 range; a neighbour past it holds no point.
                    let (Some(x), Some(y), Some(z)) = (k.0.checked_add(dx), k.1.checked_add(dy), k.2.checked_add(dz)) else { continue };
                    for &i in self.map.get(&(x, y, z)).into_iter().flatten() {
                        let d = verts[i].distance(p);
                        if d <= radius && best.is_none_or(|(bd, bi)| d < bd || (d == bd && i < bi)) {
                            best = Some((d, i));
                        }
                    }
                }
            }
        }
        best.map(|b| b.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::{collide, CollideOptions};
    use crate::generate;

    fn cube() -> WireMesh {
        crate::testutil::placed(generate::cube_with_blind_hole(2, 0, 0, 10.0))
    }

    #[test]
    fn slicing_a_cube_gives_square_rings_and_a_valid_vertical_schedule() {
        let m = cube();
        let wf = wireframe(&m, 0.1, &WireprintOptions::with_layer(5.0)).unwrap();
        // Planes at 0.05 (snapped to 0), 5, 10, 15 and just below 20.
        assert_eq!(wf.layers, 5);
        // Every ring vertex lies on the cube's side walls (|x| or |y| = 10).
        for p in wf.mesh.vertices() {
            let on_wall = (p.x.abs() - 10.0).abs() < 1e-9 || (p.y.abs() - 10.0).abs() < 1e-9;
            assert!(on_wall, "{p}");
            assert!(p.z >= 0.0 && p.z <= 20.0);
        }
        let zs: Vec<f64> = wf.mesh.vertices().iter().map(|p| p.z).collect();
        assert!(zs.contains(&0.0));
        // Perimeter 80 mm in segments of 5 mm: 16 points per ring.
        let ring0 = zs.iter().filter(|z| **z == 0.0).count();
        assert_eq!(ring0, 16);
        let p = vertical_printer(&Printer::default());
        let d = p.orientations();
        assert_eq!(d.len(), 1);
        let g = collide(&wf.mesh, &p, &d, &CollideOptions::default()).unwrap();
        let s = schedule(&wf, &p, &d, &g);
        let r = crate::check::check_schedule(&s);
        assert!(r.valid, "{:?}", r.violations.first());
        assert!(s.steps.iter().all(|st| st.orientation == [0.0, 0.0, 1.0]));
        assert!(s.steps.len() * 10 >= wf.mesh.edges().len() * 9, "{} of {}", s.steps.len(), wf.mesh.edges().len());
    }

    #[test]
    fn a_sphere_on_its_pole_is_bridged_from_the_footprint() {
        // The slice just above the pole is a point; the ring above it is far wider than a
        // zigzag reaches, so only a bridge lets the rest be supported.
        let m = crate::testutil::placed(generate::quad_sphere(6, 20.0));
        let wf = wireframe(&m, 0.1, &WireprintOptions::with_layer(2.5)).unwrap();
        let p = vertical_printer(&Printer::default());
        let d = p.orientations();
        let g = collide(&wf.mesh, &p, &d, &CollideOptions::default()).unwrap();
        let s = schedule(&wf, &p, &d, &g);
        assert!(crate::check::check_schedule(&s).valid);
        assert!(s.steps.len() * 10 >= wf.mesh.edges().len() * 9, "{} of {}", s.steps.len(), wf.mesh.edges().len());
        let no_bridge = wireframe(&m, 0.1, &WireprintOptions { bridge_mm: 1.0, ..WireprintOptions::with_layer(2.5) }).unwrap();
        let g = collide(&no_bridge.mesh, &p, &d, &CollideOptions::default()).unwrap();
        assert!(schedule(&no_bridge, &p, &d, &g).steps.len() * 10 < no_bridge.mesh.edges().len());
    }

    #[test]
    fn matching_length_lands_near_the_target_and_bad_options_are_refused() {
        let m = cube();
        let wf = matching_length(&m, 0.1, 600.0, 0.5, 40.0, 30.0).unwrap();
        let len = wf.wire_length_mm();
        assert!((len / 600.0 - 1.0).abs() < 0.3, "{len}");
        assert!(matches!(wireframe(&m, 0.1, &WireprintOptions::with_layer(0.0)), Err(WireprintError::BadOption { .. })));
        assert!(matches!(wireframe(&m, 0.1, &WireprintOptions::with_layer(f64::NAN)), Err(WireprintError::BadOption { .. })));
        assert!(matches!(wireframe(&m, 0.1, &WireprintOptions::with_layer(1e-6)), Err(WireprintError::TooLarge { .. })));
    }
}
