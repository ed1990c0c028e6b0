//! Quad recovery for triangulated inputs (glTF, STL and 3MF carry only triangles): pairs
//! triangles that share an edge into quads, dropping the shared diagonal. Pairs are chosen
//! by a deterministic greedy maximum-weight matching over well-shaped quads, and, when most
//! triangles pair that way (the mesh was a quad mesh), the matching is completed to a
//! maximum matching over merely valid quads. Leaves other faces, free edges and vertex
//! positions as they are; never adds an edge.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::matching::{augment, NONE};
use super::{angle_deg, free_lines, grounded_marks, rebuild, PrepError};
use crate::mesh::{Warning, WireMesh};

/// Thresholds of [`recover_quads`]. Angles in degrees.
#[derive(Debug, Clone, PartialEq)]
pub struct QuadOptions {
    /// Well shaped: the two triangles' planes meet at most at this angle.
    pub max_dihedral_deg: f64,
    /// Well shaped: the corners opposite the shared edge (the quad's corners there) are at
    /// least this (a quad's diagonal is the longest edge of both its triangles).
    pub min_apex_deg: f64,
    /// Well shaped: every corner of the quad at least this.
    pub min_corner_deg: f64,
    /// Well shaped: every corner of the quad at most this (and the quad convex).
    pub max_corner_deg: f64,
    /// Complete the matching when at least this fraction of the triangles formed
    /// well-shaped pairs.
    pub completion_min_fraction: f64,
    /// Valid for completion: the two planes meet at most at this angle.
    pub completion_max_dihedral_deg: f64,
    /// Valid for completion: no corner bends backwards (reflex) by more than this.
    pub completion_max_reflex_deg: f64,
    /// Most vertices one augmenting-path search may visit.
    pub search_budget: usize,
}

impl Default for QuadOptions {
    /// Measured on the shared meshes (see tests/prep.rs): a triangulated quad remesh pairs
    /// 57–83 % of its triangles into well-shaped quads, a triangle mesh 0–15 %.
    fn default() -> QuadOptions {
        QuadOptions {
            max_dihedral_deg: 20.0,
            min_apex_deg: 75.0,
            min_corner_deg: 35.0,
            max_corner_deg: 145.0,
            completion_min_fraction: 0.35,
            completion_max_dihedral_deg: 135.0,
            completion_max_reflex_deg: 5.0,
            search_budget: 10_000,
        }
    }
}

/// What [`recover_quads`] did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QuadReport {
    /// Triangles in the input.
    pub triangles_in: usize,
    /// Pairs of triangles sharing an edge that form a quad of four distinct vertices.
    pub candidate_pairs: usize,
    /// Pairs taken by the greedy matching over well-shaped quads.
    pub well_shaped_pairs: usize,
    /// `2 * well_shaped_pairs / triangles_in`.
    pub well_shaped_fraction: f64,
    /// Whether the matching was completed (the fraction reached the option's threshold).
    pub completed: bool,
    /// Pairs added by the completion (greedy, then augmenting paths).
    pub completion_pairs: usize,
    /// Augmenting paths found during the completion.
    pub augmenting_paths: usize,
    /// Quads in the output.
    pub quads: usize,
    /// Triangles in the output.
    pub triangles_left: usize,
    /// Edges in the input minus edges in the output (the diagonals dropped).
    pub edges_removed: usize,
    /// What re-validation dropped or welded.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<Warning>,
}

/// A pair of triangles and the quad they make.
struct Candidate {
    /// Local triangle indices, `t[0] < t[1]`.
    t: [usize; 2],
    /// The quad `a b c d`, wound as triangle `t[0]`; `a c` is the shared edge.
    quad: [usize; 4],
    weight: f64,
    well_shaped: bool,
    valid: bool,
}

/// Pairs triangles of `mesh` into quads (see the module notes). Faces that are not
/// triangles, free edges and vertices are kept; the output's faces keep the input's order
/// with each pair in the place of its first triangle.
///
/// # Errors
/// Only if re-validation fails, which valid input does not cause.
pub fn recover_quads(mesh: &WireMesh, opts: &QuadOptions) -> Result<(WireMesh, QuadReport), PrepError> {
    let faces = mesh.faces();
    let tris: Vec<usize> = (0..faces.len()).filter(|&f| faces[f].len() == 3).collect();
    let mut local = vec![NONE; faces.len()];
    for (i, &f) in tris.iter().enumerate() {
        local[f] = i;
    }

    let mut cands = Vec::new();
    for e in 0..mesh.edges().len() {
        let on: Vec<usize> = mesh.edge_faces(e).iter().copied().filter(|&f| local[f] != NONE).collect();
        for i in 0..on.len() {
            for j in i + 1..on.len() {
                let (f1, f2) = (on[i].min(on[j]), on[i].max(on[j]));
                if let Some(c) = candidate(mesh, e, f1, f2, &local, opts) {
                    cands.push(c);
                }
            }
        }
    }
    // Heaviest first; ties by triangle indices, so the order is total and deterministic.
    cands.sort_by(|x, y| y.weight.total_cmp(&x.weight).then(x.t.cmp(&y.t)));

    let nt = tris.len();
    let mut mate = vec![NONE; nt];
    let mut chosen = vec![NONE; nt]; // candidate index per matched triangle
    let take = |mate: &mut Vec<usize>, chosen: &mut Vec<usize>, filter: &dyn Fn(&Candidate) -> bool| {
        let mut n = 0;
        for (k, c) in cands.iter().enumerate() {
            if filter(c) && mate[c.t[0]] == NONE && mate[c.t[1]] == NONE {
                mate[c.t[0]] = c.t[1];
                mate[c.t[1]] = c.t[0];
                chosen[c.t[0]] = k;
                chosen[c.t[1]] = k;
                n += 1;
            }
        }
        n
    };
    let well_shaped_pairs = take(&mut mate, &mut chosen, &|c| c.well_shaped);
    let fraction = if nt == 0 { 0.0 } else { 2.0 * well_shaped_pairs as f64 / nt as f64 };
    let completed = nt > 0 && fraction >= opts.completion_min_fraction;
    let mut augmenting_paths = 0;
    if completed {
        take(&mut mate, &mut chosen, &|c| c.valid);
        let mut adj = vec![Vec::new(); nt];
        for c in cands.iter().filter(|c| c.valid) {
            adj[c.t[0]].push(c.t[1]);
            adj[c.t[1]].push(c.t[0]);
        }
        for a in &mut adj {
            a.sort_unstable();
            a.dedup();
        }
        augmenting_paths = augment(&adj, &mut mate, opts.search_budget);
        // Augmenting paths re-pair triangles: look the new pairs' candidates up.
        let mut by_pair = std::collections::HashMap::new();
        for (k, c) in cands.iter().enumerate() {
            if c.valid {
                by_pair.entry(c.t).or_insert(k);
            }
        }
        for t in 0..nt {
            if mate[t] != NONE {
                let key = [t.min(mate[t]), t.max(mate[t])];
                if let Some(&k) = by_pair.get(&key) {
                    chosen[t] = k;
                } else {
                    // Not expected: the path used only valid candidates. Keep the triangle.
                    mate[t] = NONE;
                    chosen[t] = NONE;
                }
            } else {
                chosen[t] = NONE;
            }
        }
        for t in 0..nt {
            if mate[t] != NONE && mate[mate[t]] != t {
                mate[t] = NONE;
                chosen[t] = NONE;
            }
        }
    }

    let mut out_faces = Vec::with_capacity(faces.len());
    let mut quads = 0usize;
    for (f, face) in faces.iter().enumerate() {
        let t = local[f];
        if t == NONE || chosen[t] == NONE {
            out_faces.push(face.clone());
            continue;
        }
        let c = &cands[chosen[t]];
        if c.t[0] == t {
            out_faces.push(c.quad.to_vec());
            quads += 1;
        }
    }
    let pairs_total = quads;
    let (out, warnings) = rebuild(mesh.vertices().to_vec(), out_faces, free_lines(mesh), &grounded_marks(mesh))?;
    let report = QuadReport {
        triangles_in: nt,
        candidate_pairs: cands.len(),
        well_shaped_pairs,
        well_shaped_fraction: (fraction * 1e4).round() / 1e4,
        completed,
        completion_pairs: pairs_total.saturating_sub(well_shaped_pairs),
        augmenting_paths,
        quads,
        triangles_left: out.faces().iter().filter(|f| f.len() == 3).count(),
        edges_removed: mesh.edges().len().saturating_sub(out.edges().len()),
        warnings,
    };
    Ok((out, report))
}

/// The quad of triangles `f1` and `f2` across edge `e`, with its shape measures.
fn candidate(mesh: &WireMesh, e: usize, f1: usize, f2: usize, local: &[usize], opts: &QuadOptions) -> Option<Candidate> {
    let [u, v] = mesh.edges()[e];
    let t1 = &mesh.faces()[f1];
    let t2 = &mesh.faces()[f2];
    let k = t1.iter().position(|&x| x != u && x != v)?;
    let b = t1[k];
    let a = t1[(k + 2) % 3];
    let c = t1[(k + 1) % 3];
    let d = *t2.iter().find(|&&x| x != u && x != v)?;
    if d == b {
        return None; // the same triangle twice
    }
    let pos = mesh.vertices();
    let p = [pos[a], pos[b], pos[c], pos[d]];
    let n1 = (p[1] - p[0]).cross(p[2] - p[0]).try_normalize()?;
    let n2 = (p[2] - p[0]).cross(p[3] - p[0]).try_normalize()?;
    let dihedral = angle_deg(n1, n2);
    let n = (n1 + n2).try_normalize()?;
    let mut corners = [0.0; 4];
    let mut turn_sin = [0.0; 4];
    for i in 0..4 {
        let prev = p[(i + 3) % 4] - p[i];
        let next = p[(i + 1) % 4] - p[i];
        corners[i] = angle_deg(prev, next);
        let inn = p[i] - p[(i + 3) % 4];
        let denom = inn.length() * next.length();
        if denom <= 0.0 {
            return None;
        }
        turn_sin[i] = inn.cross(next).dot(n) / denom;
    }
    let convex = turn_sin.iter().all(|&s| s > 0.0);
    let reflex_limit = -opts.completion_max_reflex_deg.to_radians().sin();
    let not_reflex = turn_sin.iter().all(|&s| s >= reflex_limit);
    let apex = corners[1].min(corners[3]);
    let (cmin, cmax) = corners.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
    let well_shaped = convex
        && dihedral <= opts.max_dihedral_deg
        && apex >= opts.min_apex_deg
        && cmin >= opts.min_corner_deg
        && cmax <= opts.max_corner_deg;
    let valid = not_reflex && dihedral <= opts.completion_max_dihedral_deg;
    // Squareness (1 for right corners), flatness, and the diagonal being the longest edge
    // of each triangle.
    let squareness = 1.0 - corners.iter().map(|x| (x - 90.0).abs()).fold(0.0, f64::max) / 90.0;
    let diag = p[0].distance_squared(p[2]);
    let longest = |x: DVec3, y: DVec3, z: DVec3| (diag >= x.distance_squared(y).max(y.distance_squared(z))) as u8 as f64;
    let weight = squareness - dihedral / 180.0 + 0.25 * (longest(p[0], p[1], p[2]) + longest(p[2], p[3], p[0]));
    Some(Candidate { t: [local[f1], local[f2]], quad: [a, b, c, d], weight, well_shaped, valid })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::RawMesh;

    /// An n × n grid of unit squares in the plane z = 0, each split along one diagonal;
    /// every other vertex of the top two vertex rows is lifted by `lift`, which folds the
    /// quads there across their diagonals.
    fn grid(n: usize, lift: f64) -> RawMesh {
        let mut positions = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let z = if (i + j) % 2 == 1 && j + 1 >= n { lift } else { 0.0 };
                positions.push(DVec3::new(i as f64, j as f64, z));
            }
        }
        let id = |i: usize, j: usize| j * (n + 1) + i;
        let mut faces = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let q = [id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)];
                if (i + j) % 2 == 0 {
                    faces.push(vec![q[0], q[1], q[2]]);
                    faces.push(vec![q[0], q[2], q[3]]);
                } else {
                    faces.push(vec![q[1], q[2], q[3]]);
                    faces.push(vec![q[1], q[3], q[0]]);
                }
            }
        }
        RawMesh { positions, faces, ..RawMesh::default() }
    }

    #[test]
    fn split_grid_becomes_quads_again() {
        let (m, _) = WireMesh::try_new(grid(4, 0.0)).unwrap();
        assert_eq!(m.edges().len(), 40 + 16);
        let (q, r) = recover_quads(&m, &QuadOptions::default()).unwrap();
        assert_eq!(q.face_arity(), (0, 16, 0));
        assert_eq!(q.edges().len(), 40);
        assert_eq!(r.quads, 16);
        assert_eq!(r.edges_removed, 16);
        assert_eq!(r.well_shaped_pairs, 16);
        assert_eq!(q.boundary_edges().len(), 16);
        // Every quad is one of the grid's unit squares.
        for f in q.faces() {
            let (lo, hi) = crate::mesh::bbox(&f.iter().map(|&v| q.vertices()[v]).collect::<Vec<_>>());
            assert!(((hi - lo).x - 1.0).abs() < 1e-12 && ((hi - lo).y - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn equilateral_triangles_stay_triangles() {
        // A flat strip of equilateral triangles: every pair is a 60°/120° rhombus.
        let h = 3f64.sqrt() / 2.0;
        let mut positions = Vec::new();
        for i in 0..6 {
            positions.push(DVec3::new(i as f64, 0.0, 0.0));
            positions.push(DVec3::new(i as f64 + 0.5, h, 0.0));
        }
        let mut faces = Vec::new();
        for i in 0..5 {
            faces.push(vec![2 * i, 2 * i + 2, 2 * i + 1]);
            faces.push(vec![2 * i + 1, 2 * i + 2, 2 * i + 3]);
        }
        let (m, _) = WireMesh::try_new(RawMesh { positions, faces, ..RawMesh::default() }).unwrap();
        let (q, r) = recover_quads(&m, &QuadOptions::default()).unwrap();
        assert_eq!(r.quads, 0, "{r:?}");
        assert!(!r.completed);
        assert_eq!(q.faces(), m.faces());
    }

    #[test]
    fn folded_pairs_are_completed_only_in_a_quad_mesh() {
        // The lifted quads fold across their diagonal and are not well shaped, but the rest
        // of the grid shows it is a quad mesh.
        let (m, _) = WireMesh::try_new(grid(4, 0.6)).unwrap();
        let strict = QuadOptions { completion_min_fraction: 2.0, ..QuadOptions::default() };
        let (_, r) = recover_quads(&m, &strict).unwrap();
        assert!(r.quads < 16 && !r.completed, "{r:?}");
        let (q, r) = recover_quads(&m, &QuadOptions::default()).unwrap();
        assert!(r.completed, "{r:?}");
        assert_eq!((r.quads, q.edges().len()), (16, 40), "{r:?}");
    }

    #[test]
    fn other_faces_and_free_edges_are_kept() {
        let mut raw = grid(1, 0.0);
        raw.faces.push(vec![0, 1, 3, 2]); // a second quad on the same vertices (non-manifold)
        raw.positions.push(DVec3::new(5.0, 5.0, 5.0));
        raw.lines.push([3, 4]);
        let (m, _) = WireMesh::try_new(raw).unwrap();
        let (q, r) = recover_quads(&m, &QuadOptions::default()).unwrap();
        assert_eq!(r.quads, 1);
        assert_eq!(q.face_arity(), (0, 2, 0));
        assert_eq!(q.free_edges().len(), 1);
        assert_eq!(q.edges().len(), 5);
    }
}
