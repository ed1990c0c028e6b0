//! Face recovery for edge-only inputs (frame JSON, 3MF beam lattices, OBJ `l` lines):
//! short cycles of the edge graph (3-cycles, chordless 4- and 5-cycles) that are planar
//! enough become faces, chosen greedily so that every edge lies on at most two faces and
//! every vertex keeps a manifold fan; the new faces are then oriented consistently where
//! the surface allows. Edges on no chosen cycle stay free (a lattice). Never moves a
//! vertex, adds or removes an edge, or changes a face the input already had.

use std::collections::{HashSet, VecDeque};
use std::f64::consts::{PI, TAU};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{angle_deg, grounded_marks, rebuild, PrepError};
use crate::mesh::{EdgeId, VertexId, Warning, WireMesh};
use crate::tolerance;

/// Parameters of [`recover_faces`].
#[derive(Debug, Clone, PartialEq)]
pub struct FaceOptions {
    /// Longest cycle considered, 3 to 5.
    pub max_len: usize,
    /// A 4- or 5-cycle is a candidate only if it folds by at most this many degrees
    /// (the largest angle between neighbouring triangles of any fan triangulation of
    /// it), which also rules out non-convex ones.
    pub max_fold_deg: f64,
    /// Most search steps for the cycle enumeration; beyond it the longer cycles are not
    /// looked for, and the report says so.
    pub search_budget: usize,
}

impl Default for FaceOptions {
    fn default() -> FaceOptions {
        FaceOptions { max_len: 5, max_fold_deg: 30.0, search_budget: 20_000_000 }
    }
}

/// What [`recover_faces`] did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaceReport {
    /// Edges on no face before.
    pub free_edges_before: usize,
    /// Cycles that were candidates (planar enough, not an existing face), by length 3, 4, 5.
    pub candidates_by_arity: [usize; 3],
    /// Faces added.
    pub faces_added: usize,
    /// Faces added, by length 3, 4, 5.
    pub added_by_arity: [usize; 3],
    /// Candidates refused because one of their edges already had two faces.
    pub refused_edge_full: usize,
    /// Candidates refused because a vertex would have had a non-manifold fan.
    pub refused_fan: usize,
    /// Edges on no face after.
    pub free_edges_after: usize,
    /// Edges on exactly one face after (holes and open borders).
    pub boundary_edges: usize,
    /// Edges on exactly two faces after.
    pub edges_in_two_faces: usize,
    /// Edges whose two faces run along them in the same direction after orienting (a
    /// non-orientable surface such as a Klein bottle has some).
    pub orientation_conflicts: usize,
    /// Whether the cycle search ran out of budget (longer cycles were not all found).
    pub truncated: bool,
    /// What re-validation dropped or welded.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<Warning>,
}

struct Candidate {
    cycle: Vec<VertexId>,
    blocked: usize,
    fold: f64,
}

/// Adds faces to `mesh` from short cycles of its edges (see the module notes). Existing
/// faces are kept and count towards the two faces an edge may have.
///
/// # Errors
/// Only if re-validation fails, which valid input does not cause.
pub fn recover_faces(mesh: &WireMesh, opts: &FaceOptions) -> Result<(WireMesh, FaceReport), PrepError> {
    let pos = mesh.vertices();
    let nv = pos.len();
    let nbr: Vec<Vec<VertexId>> = (0..nv)
        .map(|v| {
            let mut n: Vec<VertexId> = mesh.vertex_edges(v).iter().map(|&e| mesh.other_end(e, v)).collect();
            n.sort_unstable();
            n
        })
        .collect();
    let normals: Vec<Option<DVec3>> = (0..nv).map(|v| vertex_normal(pos, v, &nbr[v])).collect();
    let (lo, hi) = mesh.bbox();
    let diag = (hi - lo).length();
    let area_eps = tolerance::DEGENERATE_AREA_RELATIVE * diag * diag;

    let existing: HashSet<Vec<VertexId>> = mesh
        .faces()
        .iter()
        .map(|f| {
            let mut s = f.clone();
            s.sort_unstable();
            s
        })
        .collect();
    let mut face_count: Vec<usize> = (0..mesh.edges().len()).map(|e| mesh.edge_faces(e).len()).collect();
    let free_edges_before = face_count.iter().filter(|c| **c == 0).count();

    // Candidates, in a deterministic order: unblocked corners first, then short, then flat.
    let mut budget = opts.search_budget;
    let mut truncated = false;
    let mut cands = Vec::new();
    let mut candidates_by_arity = [0usize; 3];
    for k in 3..=opts.max_len.clamp(3, 5) {
        let mut cycles = Vec::new();
        if !enumerate_cycles(&nbr, k, &mut budget, &mut cycles) {
            truncated = true;
        }
        for cycle in cycles {
            let mut key = cycle.clone();
            key.sort_unstable();
            if existing.contains(&key) {
                continue;
            }
            let pts: Vec<DVec3> = cycle.iter().map(|&v| pos[v]).collect();
            if polygon_area(&pts) <= area_eps {
                continue;
            }
            let Some(fold) = fold_deg(&pts, area_eps) else { continue };
            if fold > opts.max_fold_deg {
                continue;
            }
            // Skip cycles that cannot be added anyway.
            if cycle_edges(mesh, &cycle).iter().any(|&e| face_count[e] >= 2) {
                continue;
            }
            let blocked = blocked_corners(pos, &nbr, &normals, &cycle);
            candidates_by_arity[k - 3] += 1;
            cands.push(Candidate { cycle, blocked, fold });
        }
        if truncated {
            break;
        }
    }
    cands.sort_by(|a, b| {
        a.blocked.cmp(&b.blocked).then(a.cycle.len().cmp(&b.cycle.len())).then(a.fold.total_cmp(&b.fold)).then(a.cycle.cmp(&b.cycle))
    });

    // Greedy choice under the two-faces-per-edge and manifold-fan rules.
    let mut links: Vec<Vec<[EdgeId; 2]>> = vec![Vec::new(); nv];
    for f in mesh.faces() {
        add_links(mesh, f, &mut links);
    }
    let mut added: Vec<Vec<VertexId>> = Vec::new();
    let (mut refused_edge_full, mut refused_fan) = (0, 0);
    for c in &cands {
        let edges = cycle_edges(mesh, &c.cycle);
        if edges.len() != c.cycle.len() {
            continue;
        }
        if edges.iter().any(|&e| face_count[e] >= 2) {
            refused_edge_full += 1;
            continue;
        }
        let k = c.cycle.len();
        let fan_ok = (0..k).all(|i| {
            let v = c.cycle[i];
            let link = [edges[(i + k - 1) % k], edges[i]];
            fan_stays_manifold(&links[v], link)
        });
        if !fan_ok {
            refused_fan += 1;
            continue;
        }
        for &e in &edges {
            face_count[e] += 1;
        }
        add_links(mesh, &c.cycle, &mut links);
        added.push(c.cycle.clone());
    }

    let mut added_by_arity = [0usize; 3];
    for f in &added {
        added_by_arity[f.len() - 3] += 1;
    }
    let faces_added = added.len();
    let (faces, orientation_conflicts) = orient(mesh, added);
    let lines: Vec<[VertexId; 2]> = (0..mesh.edges().len()).filter(|&e| face_count[e] == 0).map(|e| mesh.edges()[e]).collect();
    let (out, warnings) = rebuild(pos.to_vec(), faces, lines, &grounded_marks(mesh))?;
    let report = FaceReport {
        free_edges_before,
        candidates_by_arity,
        faces_added,
        added_by_arity,
        refused_edge_full,
        refused_fan,
        free_edges_after: out.free_edges().len(),
        boundary_edges: out.boundary_edges().len(),
        edges_in_two_faces: (0..out.edges().len()).filter(|&e| out.edge_faces(e).len() == 2).count(),
        orientation_conflicts,
        truncated,
        warnings,
    };
    Ok((out, report))
}

/// The edges of a cycle, edge i joining vertex i to vertex i + 1.
fn cycle_edges(mesh: &WireMesh, cycle: &[VertexId]) -> Vec<EdgeId> {
    let k = cycle.len();
    (0..k).filter_map(|i| mesh.edge_between(cycle[i], cycle[(i + 1) % k])).collect()
}

/// Records the fan link of face `f` at each of its vertices: the two face edges there.
fn add_links(mesh: &WireMesh, f: &[VertexId], links: &mut [Vec<[EdgeId; 2]>]) {
    let edges = cycle_edges(mesh, f);
    let k = f.len();
    if edges.len() != k {
        return;
    }
    for i in 0..k {
        links[f[i]].push([edges[(i + k - 1) % k], edges[i]]);
    }
}

/// Whether the faces around a vertex, given as links between its edges, stay a set of
/// open fans, or one closed fan and nothing else, when `new` is added.
fn fan_stays_manifold(links: &[[EdgeId; 2]], new: [EdgeId; 2]) -> bool {
    let mut nodes: Vec<EdgeId> = links.iter().flatten().copied().chain(new).collect();
    nodes.sort_unstable();
    nodes.dedup();
    let mut parent: Vec<usize> = (0..nodes.len()).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let idx = |e: EdgeId| nodes.binary_search(&e).unwrap_or(0);
    let mut cyclic = Vec::new();
    for l in links.iter().chain(std::iter::once(&new)) {
        let (a, b) = (find(&mut parent, idx(l[0])), find(&mut parent, idx(l[1])));
        if a == b {
            cyclic.push(a);
        } else {
            parent[a] = b;
        }
    }
    if cyclic.is_empty() {
        return true;
    }
    let mut roots: Vec<usize> = (0..nodes.len()).map(|i| find(&mut parent, i)).collect();
    roots.sort_unstable();
    roots.dedup();
    roots.len() == 1
}

/// All cycles of length `k` through vertices of `nbr` (sorted neighbour lists), each once:
/// starting at its smallest vertex, second vertex smaller than the last; 4- and 5-cycles
/// only when chordless. Returns false if `budget` ran out.
fn enumerate_cycles(nbr: &[Vec<VertexId>], k: usize, budget: &mut usize, out: &mut Vec<Vec<VertexId>>) -> bool {
    fn adjacent(nbr: &[Vec<VertexId>], a: VertexId, b: VertexId) -> bool {
        nbr[a].binary_search(&b).is_ok()
    }
    fn dfs(nbr: &[Vec<VertexId>], k: usize, path: &mut Vec<VertexId>, budget: &mut usize, out: &mut Vec<Vec<VertexId>>) -> bool {
        let s = path[0];
        let last = *path.last().unwrap_or(&s);
        for &w in &nbr[last] {
            if *budget == 0 {
                return false;
            }
            *budget -= 1;
            if w <= s || path.contains(&w) {
                continue;
            }
            let i = path.len(); // position of w
            // Chordless: w may touch only its predecessor, and the start if it is last.
            let inner = path.get(1..i.saturating_sub(1)).unwrap_or(&[]);
            let chord = inner.iter().any(|&x| adjacent(nbr, w, x)) || (i >= 2 && i < k - 1 && adjacent(nbr, w, s));
            if chord {
                continue;
            }
            if i == k - 1 {
                if adjacent(nbr, w, s) && path[1] < w {
                    let mut c = path.clone();
                    c.push(w);
                    out.push(c);
                }
                continue;
            }
            path.push(w);
            let ok = dfs(nbr, k, path, budget, out);
            path.pop();
            if !ok {
                return false;
            }
        }
        true
    }
    for s in 0..nbr.len() {
        let mut path = vec![s];
        if !dfs(nbr, k, &mut path, budget, out) {
            return false;
        }
    }
    true
}

/// Norm of the vector area of a closed polygon.
fn polygon_area(pts: &[DVec3]) -> f64 {
    let o = pts[0];
    let mut s = DVec3::ZERO;
    for i in 1..pts.len() - 1 {
        s += (pts[i] - o).cross(pts[i + 1] - o);
    }
    0.5 * s.length()
}

/// How far a polygon is from flat and convex: the largest angle, in degrees, between
/// neighbouring triangles of a fan triangulation, over every fan. `None` if no fan has two
/// non-degenerate triangles.
fn fold_deg(pts: &[DVec3], area_eps: f64) -> Option<f64> {
    let k = pts.len();
    if k == 3 {
        return Some(0.0);
    }
    let mut worst: Option<f64> = None;
    for s in 0..k {
        let mut prev: Option<DVec3> = None;
        for j in 1..k - 1 {
            let n = (pts[(s + j) % k] - pts[s]).cross(pts[(s + j + 1) % k] - pts[s]);
            if 0.5 * n.length() <= area_eps {
                continue;
            }
            if let Some(p) = prev {
                let a = angle_deg(p, n);
                worst = Some(worst.map_or(a, |w: f64| w.max(a)));
            }
            prev = Some(n);
        }
    }
    worst
}

/// An estimate of the surface normal at `v`: the direction least spanned by its edges
/// (smallest principal axis of the unit edge directions). `None` with fewer than three
/// edges. At a lattice node whose edges spread every way it means little, which only
/// weakens the corner test there.
fn vertex_normal(pos: &[DVec3], v: VertexId, nbr: &[VertexId]) -> Option<DVec3> {
    if nbr.len() < 3 {
        return None;
    }
    let mut m = [[0.0f64; 3]; 3];
    for &w in nbr {
        let d = (pos[w] - pos[v]).try_normalize()?;
        let d = d.to_array();
        for r in 0..3 {
            for c in 0..3 {
                m[r][c] += d[r] * d[c];
            }
        }
    }
    let (vals, vecs) = symmetric_eigen(m);
    let k = (0..3).min_by(|&a, &b| vals[a].total_cmp(&vals[b])).unwrap_or(0);
    DVec3::new(vecs[0][k], vecs[1][k], vecs[2][k]).try_normalize()
}

/// Eigenvalues and eigenvectors (columns) of a symmetric 3 × 3 matrix, by Jacobi rotations.
fn symmetric_eigen(mut a: [[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let scale = a[0][0].abs() + a[1][1].abs() + a[2][2].abs() + f64::MIN_POSITIVE;
    for _ in 0..50 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off <= f64::EPSILON * scale {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() <= f64::MIN_POSITIVE {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for row in &mut a {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            let (rp, rq) = (a[p], a[q]);
            a[p] = std::array::from_fn(|k| c * rp[k] - s * rq[k]);
            a[q] = std::array::from_fn(|k| s * rp[k] + c * rq[k]);
            for row in &mut v {
                let (vkp, vkq) = (row[p], row[q]);
                row[p] = c * vkp - s * vkq;
                row[q] = s * vkp + c * vkq;
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2]], v)
}

/// Corners of `cycle` at which another edge of the vertex lies inside the polygon's
/// corner, seen in the vertex's tangent plane: a face has none, a cycle around a vertex
/// (the three neighbours of a valence-3 vertex) has them at every corner.
fn blocked_corners(pos: &[DVec3], nbr: &[Vec<VertexId>], normals: &[Option<DVec3>], cycle: &[VertexId]) -> usize {
    let k = cycle.len();
    let centroid = cycle.iter().map(|&v| pos[v]).sum::<DVec3>() / k as f64;
    let eps = tolerance::PREP_ANGLE_EPS_RAD;
    let mut blocked = 0;
    for i in 0..k {
        let a = cycle[i];
        let (p, q) = (cycle[(i + k - 1) % k], cycle[(i + 1) % k]);
        let Some(n) = normals[a] else { continue };
        let proj = |x: DVec3| {
            let d = x - pos[a];
            d - n * d.dot(n)
        };
        let Some(u) = proj(pos[p]).try_normalize() else { continue };
        let w = n.cross(u);
        let angle = |d: DVec3| {
            let t = d.dot(w).atan2(d.dot(u));
            if t < 0.0 { t + TAU } else { t }
        };
        let dq = proj(pos[q]);
        if dq.try_normalize().is_none() {
            continue;
        }
        let tq = angle(dq);
        if tq < eps || tq > TAU - eps {
            continue;
        }
        let dc = proj(centroid);
        let lower = match dc.try_normalize() {
            Some(_) => angle(dc) < tq,
            None => tq < PI,
        };
        let inside = nbr[a].iter().any(|&x| {
            if x == p || x == q {
                return false;
            }
            let d = proj(pos[x]);
            if d.try_normalize().is_none() {
                return false;
            }
            let t = angle(d);
            if lower { t > eps && t < tq - eps } else { t > tq + eps && t < TAU - eps }
        });
        if inside {
            blocked += 1;
        }
    }
    blocked
}

/// The input's faces followed by `added`, the added ones flipped so that faces sharing an
/// edge run along it in opposite directions where possible, and closed orientable
/// components of added faces turned outwards. Returns the faces and the number of edges
/// whose two faces still agree in direction.
fn orient(mesh: &WireMesh, added: Vec<Vec<VertexId>>) -> (Vec<Vec<VertexId>>, usize) {
    let fixed = mesh.faces().len();
    let mut faces: Vec<Vec<VertexId>> = mesh.faces().to_vec();
    faces.extend(added);
    let nf = faces.len();
    let ne = mesh.edges().len();
    // Per edge: (face, +1 if the face runs from the edge's first vertex to its second).
    let mut on_edge: Vec<Vec<(usize, i8)>> = vec![Vec::new(); ne];
    for (f, face) in faces.iter().enumerate() {
        let k = face.len();
        for i in 0..k {
            let (a, b) = (face[i], face[(i + 1) % k]);
            if let Some(e) = mesh.edge_between(a, b) {
                on_edge[e].push((f, if a < b { 1 } else { -1 }));
            }
        }
    }
    let mut face_edges: Vec<Vec<EdgeId>> = vec![Vec::new(); nf];
    for (e, list) in on_edge.iter().enumerate() {
        for &(f, _) in list {
            face_edges[f].push(e);
        }
    }
    let mut flip = vec![false; nf];
    let mut seen = vec![false; nf];
    let dir = |f: usize, d: i8, flip: &[bool]| if flip[f] { -d } else { d };
    let mut comps: Vec<Vec<usize>> = Vec::new();
    for seed in 0..nf {
        if seen[seed] {
            continue;
        }
        seen[seed] = true;
        let mut comp = vec![seed];
        let mut queue = VecDeque::from([seed]);
        while let Some(f) = queue.pop_front() {
            for &e in &face_edges[f] {
                if on_edge[e].len() != 2 {
                    continue;
                }
                let (mine, other) = if on_edge[e][0].0 == f { (on_edge[e][0], on_edge[e][1]) } else { (on_edge[e][1], on_edge[e][0]) };
                let g = other.0;
                if g == f || seen[g] {
                    continue;
                }
                seen[g] = true;
                if g >= fixed && dir(f, mine.1, &flip) == other.1 {
                    flip[g] = true;
                }
                comp.push(g);
                queue.push_back(g);
            }
        }
        comps.push(comp);
    }
    let conflicts = |flip: &[bool]| on_edge.iter().filter(|l| l.len() == 2 && dir(l[0].0, l[0].1, flip) == dir(l[1].0, l[1].1, flip)).count();
    // Closed, consistently oriented components of new faces: outwards (positive volume).
    let pos = mesh.vertices();
    for comp in &comps {
        if comp.iter().any(|&f| f < fixed) {
            continue;
        }
        let closed = comp.iter().all(|&f| face_edges[f].iter().all(|&e| on_edge[e].len() == 2));
        let consistent = closed && comp.iter().all(|&f| face_edges[f].iter().all(|&e| dir(on_edge[e][0].0, on_edge[e][0].1, &flip) != dir(on_edge[e][1].0, on_edge[e][1].1, &flip)));
        if !consistent {
            continue;
        }
        let mut volume = 0.0;
        for &f in comp {
            let face = &faces[f];
            let o = pos[face[0]];
            for i in 1..face.len() - 1 {
                let t = o.dot(pos[face[i]].cross(pos[face[i + 1]]));
                volume += if flip[f] { -t } else { t };
            }
        }
        if volume < 0.0 {
            for &f in comp {
                flip[f] = !flip[f];
            }
        }
    }
    let n_conflicts = conflicts(&flip);
    for (f, face) in faces.iter_mut().enumerate() {
        if flip[f] {
            face.reverse();
        }
    }
    (faces, n_conflicts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::RawMesh;

    fn lattice(positions: Vec<DVec3>, lines: Vec<[usize; 2]>) -> WireMesh {
        WireMesh::try_new(RawMesh { positions, lines, ..RawMesh::default() }).unwrap().0
    }

    /// The edges of a closed triangle mesh.
    fn octahedron() -> WireMesh {
        let p = vec![DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z];
        let mut lines = Vec::new();
        for a in 0..6 {
            for b in a + 1..6 {
                if a / 2 != b / 2 {
                    lines.push([a, b]);
                }
            }
        }
        lattice(p, lines)
    }

    #[test]
    fn octahedron_edges_close_into_eight_outward_triangles() {
        let m = octahedron();
        let (f, r) = recover_faces(&m, &FaceOptions::default()).unwrap();
        assert_eq!(r.added_by_arity, [8, 0, 0], "{r:?}");
        assert_eq!((r.free_edges_after, r.boundary_edges, r.edges_in_two_faces, r.orientation_conflicts), (0, 0, 12, 0));
        // The chordless 4-cycles (equators) are flat but their edges are full.
        assert_eq!(r.candidates_by_arity[1], 3);
        for face in f.faces() {
            let [a, b, c] = [0, 1, 2].map(|i| f.vertices()[face[i]]);
            let centre = (a + b + c) / 3.0;
            assert!((b - a).cross(c - a).dot(centre) > 0.0, "face {face:?} points inwards");
        }
    }

    #[test]
    fn valence_three_vertex_keeps_its_fan() {
        // A nearly flat patch: vertex 3 (valence 3) slightly raised inside triangle 0 1 2,
        // and one triangle beyond each side of it. The 3-cycle 0 1 2 runs around vertex 3
        // and is not a face; taken first (it is the smallest cycle by index) it would
        // leave vertex 3's edges free and the outer triangles out.
        let p = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(4.0, 0.0, 0.0),
            DVec3::new(2.0, 3.5, 0.0),
            DVec3::new(2.0, 1.2, 0.3),
            DVec3::new(2.0, -3.0, 0.1),
            DVec3::new(5.0, 3.0, 0.1),
            DVec3::new(-1.0, 3.0, 0.1),
        ];
        let lines = vec![[0, 1], [1, 2], [2, 0], [0, 3], [1, 3], [2, 3], [0, 4], [1, 4], [1, 5], [2, 5], [2, 6], [0, 6]];
        let (f, r) = recover_faces(&lattice(p, lines), &FaceOptions::default()).unwrap();
        assert_eq!(r.faces_added, 6, "{r:?}");
        let sets: Vec<Vec<usize>> = f
            .faces()
            .iter()
            .map(|x| {
                let mut s = x.clone();
                s.sort_unstable();
                s
            })
            .collect();
        assert!(!sets.contains(&vec![0, 1, 2]), "{sets:?}");
        assert_eq!((r.edges_in_two_faces, r.boundary_edges, r.orientation_conflicts), (6, 6, 0));
    }

    #[test]
    fn grid_lattice_recovers_its_quads_and_keeps_a_tail() {
        let n = 5;
        let mut p = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                p.push(DVec3::new(i as f64, j as f64, 0.03 * ((i * j) as f64).sin()));
            }
        }
        let id = |i: usize, j: usize| j * (n + 1) + i;
        let mut lines = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                if i < n {
                    lines.push([id(i, j), id(i + 1, j)]);
                }
                if j < n {
                    lines.push([id(i, j), id(i, j + 1)]);
                }
            }
        }
        p.push(DVec3::new(-1.0, -1.0, -1.0));
        lines.push([0, p.len() - 1]);
        let (f, r) = recover_faces(&lattice(p, lines), &FaceOptions::default()).unwrap();
        assert_eq!(f.face_arity(), (0, 25, 0));
        assert_eq!((r.free_edges_after, r.boundary_edges, r.orientation_conflicts), (1, 20, 0));
        // Consistent orientation: all normals on the same side.
        let up = f.faces().iter().filter(|face| {
            let [a, b, c] = [0, 1, 2].map(|i| f.vertices()[face[i]]);
            (b - a).cross(c - a).z > 0.0
        });
        assert!(up.count() == 25 || f.faces().iter().all(|face| {
            let [a, b, c] = [0, 1, 2].map(|i| f.vertices()[face[i]]);
            (b - a).cross(c - a).z < 0.0
        }));
    }

    #[test]
    fn skew_and_long_cycles_are_not_faces() {
        // A square bent 90° along its middle (a skew hexagon) and a flat hexagon: no faces.
        let p = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        let (_, r) = recover_faces(&lattice(p, vec![[0, 1], [1, 2], [2, 3], [3, 0]]), &FaceOptions::default()).unwrap();
        assert_eq!(r.faces_added, 0, "{r:?}");
        let hex: Vec<DVec3> = (0..6).map(|i| DVec3::new((i as f64).cos(), (i as f64).sin(), 0.0)).collect();
        let (_, r) = recover_faces(&lattice(hex, (0..6).map(|i| [i, (i + 1) % 6]).collect()), &FaceOptions::default()).unwrap();
        assert_eq!(r.faces_added, 0);
        assert_eq!(r.free_edges_after, 6);
    }

    #[test]
    fn existing_faces_are_kept_and_count() {
        let m = octahedron();
        let mut raw = RawMesh { positions: m.vertices().to_vec(), lines: m.edges().to_vec(), ..RawMesh::default() };
        raw.faces.push(vec![0, 2, 4]);
        let (m, _) = WireMesh::try_new(raw).unwrap();
        let (f, r) = recover_faces(&m, &FaceOptions::default()).unwrap();
        assert_eq!(r.faces_added, 7);
        assert_eq!(f.faces()[0], vec![0, 2, 4]);
        assert_eq!(r.orientation_conflicts, 0);
    }

    #[test]
    fn search_budget_truncates_without_failing() {
        let (_, r) = recover_faces(&octahedron(), &FaceOptions { search_budget: 10, ..FaceOptions::default() }).unwrap();
        assert!(r.truncated);
    }

    #[test]
    fn jacobi_reconstructs() {
        let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 1.0]];
        let (l, v) = symmetric_eigen(m);
        for r in 0..3 {
            for c in 0..3 {
                let x: f64 = (0..3).map(|k| v[r][k] * l[k] * v[c][k]).sum();
                assert!((x - m[r][c]).abs() < 1e-12);
            }
        }
    }
}
