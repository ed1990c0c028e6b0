//! Base cut of a placed mesh: everything below a horizontal plane a given height above
//! the lowest point is removed, edges crossing the plane end on it, faces crossing it are
//! clipped (quads and n-gons stay polygons), and each clipped face is closed along the
//! plane, so the cut loops become platform edges. The model is then moved to rest on
//! z = 0 and centred again. Does not fill the cut with a surface and joins no free-edge
//! ends (a lattice's cut points are simply platform vertices).

use std::collections::{BTreeSet, HashMap};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{grounded_marks, rebuild, PrepError};
use crate::mesh::{EdgeId, VertexId, Warning, WireMesh};
use crate::tolerance;

/// What [`cut_base`] did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CutReport {
    /// Height of the cut above the lowest point, mm.
    pub height_mm: f64,
    /// Vertices below the plane, removed.
    pub vertices_removed: usize,
    /// Vertices within the snapping distance of the plane, put on it.
    pub vertices_snapped: usize,
    /// Edges removed entirely (below the plane, or touching it from below).
    pub edges_removed: usize,
    /// Edges crossing the plane, shortened to end on it.
    pub edges_cut: usize,
    /// Faces removed entirely.
    pub faces_removed: usize,
    /// Faces clipped at the plane.
    pub faces_clipped: usize,
    /// New edges along the plane that close the clipped faces.
    pub loop_edges_added: usize,
    /// Closed loops those edges form.
    pub loops: usize,
    /// Translation applied afterwards so the model rests on z = 0, centred, mm.
    pub shift_mm: [f64; 3],
    /// What re-validation dropped or welded.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<Warning>,
}

/// Cuts `mesh` at `height_mm` above its lowest point (see the module notes).
///
/// # Errors
/// A negative or non-finite height; a plane at or above the top of the model.
pub fn cut_base(mesh: &WireMesh, height_mm: f64) -> Result<(WireMesh, CutReport), PrepError> {
    if !(height_mm.is_finite() && height_mm >= 0.0) {
        return Err(PrepError::BadDistance { what: "cut height", mm: height_mm });
    }
    let (lo, hi) = mesh.bbox();
    let h = lo.z + height_mm;
    let snap = tolerance::PREP_SNAP_MM;
    let mut vertices: Vec<DVec3> = mesh.vertices().to_vec();
    let mut vertices_snapped = 0;
    for p in &mut vertices {
        if p.z != h && (p.z - h).abs() <= snap {
            p.z = h;
            vertices_snapped += 1;
        }
    }
    let nv = vertices.len();
    let kept: Vec<bool> = vertices.iter().map(|p| p.z >= h).collect();
    let above = |v: VertexId, vs: &[DVec3]| vs[v].z > h;

    // One new vertex on the plane per crossing edge.
    let mut cut_vertex: Vec<Option<VertexId>> = vec![None; mesh.edges().len()];
    let mut edges_cut = 0;
    let mut edges_removed = 0;
    for (e, &[a, b]) in mesh.edges().iter().enumerate() {
        let (pa, pb) = (vertices[a], vertices[b]);
        if kept[a] && kept[b] {
            continue;
        }
        if (above(a, &vertices) && !kept[b]) || (above(b, &vertices) && !kept[a]) {
            let t = (h - pa.z) / (pb.z - pa.z);
            let mut p = pa + (pb - pa) * t;
            p.z = h;
            cut_vertex[e] = Some(vertices.len());
            vertices.push(p);
            edges_cut += 1;
        } else {
            edges_removed += 1;
        }
    }

    // Free edges: kept, shortened or dropped.
    let mut lines = Vec::new();
    for e in mesh.free_edges() {
        let [a, b] = mesh.edges()[e];
        if kept[a] && kept[b] {
            lines.push([a, b]);
        } else if let Some(c) = cut_vertex[e] {
            lines.push([if kept[a] { a } else { b }, c]);
        }
    }

    // Faces: kept, clipped or dropped.
    let mut faces = Vec::new();
    let mut closing: Vec<[VertexId; 2]> = Vec::new();
    let (mut faces_removed, mut faces_clipped) = (0, 0);
    for f in mesh.faces() {
        if f.iter().all(|&v| kept[v]) {
            faces.push(f.clone());
            continue;
        }
        let pieces = clip_face(mesh, f, &kept, &vertices, h, &cut_vertex);
        if pieces.is_empty() {
            faces_removed += 1;
            continue;
        }
        faces_clipped += 1;
        for (poly, segments) in pieces {
            closing.extend(segments);
            faces.push(poly);
        }
    }
    if faces.is_empty() && lines.is_empty() {
        return Err(PrepError::CutRemovesAll { height_mm, model_mm: hi.z - lo.z });
    }

    // Closing segments that are not already edges of the mesh are the new loop edges.
    let mut loop_edges: BTreeSet<(VertexId, VertexId)> = BTreeSet::new();
    for [a, b] in closing {
        if a != b && !(a < nv && b < nv && mesh.edge_between(a, b).is_some()) {
            loop_edges.insert((a.min(b), a.max(b)));
        }
    }
    let loops = count_loops(&loop_edges);

    let vertices_removed = kept.iter().filter(|k| !**k).count();
    let mut grounded = grounded_marks(mesh);
    grounded.resize(vertices.len(), false);
    let (out, warnings) = rebuild(vertices, faces, lines, &grounded)?;
    // Rest on z = 0, centred on the platform axis.
    let (lo2, hi2) = out.bbox();
    let shift = DVec3::new(-0.5 * (lo2.x + hi2.x), -0.5 * (lo2.y + hi2.y), -lo2.z);
    let out = out.map_vertices(|p| {
        let mut q = p + shift;
        if q.z.abs() <= snap {
            q.z = 0.0;
        }
        q
    });
    let report = CutReport {
        height_mm,
        vertices_removed,
        vertices_snapped,
        edges_removed,
        edges_cut,
        faces_removed,
        faces_clipped,
        loop_edges_added: loop_edges.len(),
        loops,
        shift_mm: shift.to_array(),
        warnings,
    };
    Ok((out, report))
}

/// A chain of a clipped face: its vertices from where it enters the kept side to where it
/// leaves it, both ends on the plane.
struct Chain {
    verts: Vec<VertexId>,
}

/// The parts of face `f` on or above the plane z = `h`, each closed along the plane, with
/// the closing segments (from a chain's exit to the next chain's entry). Empty when
/// nothing of the face is above the plane.
fn clip_face(
    mesh: &WireMesh,
    f: &[VertexId],
    kept: &[bool],
    vertices: &[DVec3],
    h: f64,
    cut_vertex: &[Option<VertexId>],
) -> Vec<(Vec<VertexId>, Vec<[VertexId; 2]>)> {
    let k = f.len();
    let Some(start) = (0..k).find(|&i| !kept[f[i]] && kept[f[(i + 1) % k]]) else {
        return Vec::new();
    };
    let cut_of = |a: VertexId, b: VertexId| mesh.edge_between(a, b).and_then(|e: EdgeId| cut_vertex[e]);
    let mut chains: Vec<Chain> = Vec::new();
    let mut i = (start + 1) % k;
    let mut steps = 0;
    while steps < k {
        // f[i] is kept and f[i - 1] is not.
        let prev = f[(i + k - 1) % k];
        let mut verts = Vec::new();
        if vertices[f[i]].z > h {
            if let Some(c) = cut_of(prev, f[i]) {
                verts.push(c);
            }
        }
        let mut has_above = false;
        while kept[f[i]] && steps < k {
            has_above |= vertices[f[i]].z > h;
            verts.push(f[i]);
            i = (i + 1) % k;
            steps += 1;
        }
        let last = *verts.last().unwrap_or(&f[i]);
        if vertices[last].z > h {
            if let Some(c) = cut_of(last, f[i]) {
                verts.push(c);
            }
        }
        if has_above && verts.len() >= 3 {
            chains.push(Chain { verts });
        }
        // Skip the removed run.
        while !kept[f[i]] && steps < k {
            i = (i + 1) % k;
            steps += 1;
        }
    }
    if chains.is_empty() {
        return Vec::new();
    }
    if chains.len() == 1 {
        if let Some(c) = chains.pop() {
            let seg = [c.verts[c.verts.len() - 1], c.verts[0]];
            return vec![(c.verts, vec![seg])];
        }
    }
    // Several chains: along the line where the face's plane meets z = h, the inside
    // stretches run between consecutive chain ends; follow them to join the chains.
    let pos: Vec<DVec3> = f.iter().map(|&v| vertices[v]).collect();
    let normal = newell(&pos);
    let dir = normal.cross(DVec3::Z);
    let fallback = |chains: Vec<Chain>| -> Vec<(Vec<VertexId>, Vec<[VertexId; 2]>)> {
        chains
            .into_iter()
            .map(|c| {
                let seg = [c.verts[c.verts.len() - 1], c.verts[0]];
                (c.verts, vec![seg])
            })
            .collect()
    };
    let Some(dir) = dir.try_normalize() else { return fallback(chains) };
    // Ends: (position along the line, chain, is exit).
    let mut ends: Vec<(f64, usize, bool)> = Vec::new();
    for (ci, c) in chains.iter().enumerate() {
        ends.push((vertices[c.verts[0]].dot(dir), ci, false));
        ends.push((vertices[c.verts[c.verts.len() - 1]].dot(dir), ci, true));
    }
    ends.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut next = vec![usize::MAX; chains.len()];
    for pair in ends.chunks(2) {
        let [(_, c1, x1), (_, c2, x2)] = [pair[0], pair[1]];
        match (x1, x2) {
            (true, false) => next[c1] = c2,
            (false, true) => next[c2] = c1,
            _ => return fallback(chains),
        }
    }
    if next.contains(&usize::MAX) {
        return fallback(chains);
    }
    let mut done = vec![false; chains.len()];
    let mut out = Vec::new();
    for s in 0..chains.len() {
        if done[s] {
            continue;
        }
        let mut poly = Vec::new();
        let mut segs = Vec::new();
        let mut c = s;
        while !done[c] {
            done[c] = true;
            poly.extend(&chains[c].verts);
            let n = next[c];
            segs.push([chains[c].verts[chains[c].verts.len() - 1], chains[n].verts[0]]);
            c = n;
        }
        out.push((poly, segs));
    }
    out
}

/// Newell's normal of a polygon (not normalised).
fn newell(p: &[DVec3]) -> DVec3 {
    let mut n = DVec3::ZERO;
    for i in 0..p.len() {
        let (a, b) = (p[i], p[(i + 1) % p.len()]);
        n += DVec3::new((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
    }
    n
}

/// Closed loops among `edges`: connected components in which every vertex has two edges.
fn count_loops(edges: &BTreeSet<(VertexId, VertexId)>) -> usize {
    let mut adj: HashMap<VertexId, Vec<VertexId>> = HashMap::new();
    for &(a, b) in edges {
        adj.entry(a).or_default().push(b);
        adj.entry(b).or_default().push(a);
    }
    let mut keys: Vec<VertexId> = adj.keys().copied().collect();
    keys.sort_unstable();
    let mut seen: HashMap<VertexId, bool> = HashMap::new();
    let mut loops = 0;
    for &s in &keys {
        if seen.contains_key(&s) {
            continue;
        }
        let mut stack = vec![s];
        seen.insert(s, true);
        let mut all_two = true;
        while let Some(v) = stack.pop() {
            let n = &adj[&v];
            all_two &= n.len() == 2;
            for &w in n {
                if seen.insert(w, true).is_none() {
                    stack.push(w);
                }
            }
        }
        if all_two {
            loops += 1;
        }
    }
    loops
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::RawMesh;

    /// A closed box of quads, 10 × 10 × `h`, from z = 0.
    fn boxed(h: f64) -> WireMesh {
        let mut p = Vec::new();
        for z in [0.0, h] {
            for (x, y) in [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)] {
                p.push(DVec3::new(x, y, z));
            }
        }
        let faces = vec![vec![0, 3, 2, 1], vec![4, 5, 6, 7], vec![0, 1, 5, 4], vec![1, 2, 6, 5], vec![2, 3, 7, 6], vec![3, 0, 4, 7]];
        WireMesh::try_new(RawMesh { positions: p, faces, ..RawMesh::default() }).unwrap().0
    }

    #[test]
    fn box_cut_keeps_quads_and_closes_one_loop() {
        let (m, r) = cut_base(&boxed(20.0), 5.0).unwrap();
        assert_eq!((r.vertices_removed, r.edges_cut, r.edges_removed, r.faces_removed, r.faces_clipped), (4, 4, 4, 1, 4));
        assert_eq!((r.loop_edges_added, r.loops), (4, 1));
        assert_eq!(m.face_arity(), (0, 5, 0));
        assert_eq!(m.edges().len(), 12);
        let (lo, hi) = m.bbox();
        assert!(lo.z == 0.0 && (hi.z - 15.0).abs() < 1e-12);
        assert!((lo.x + hi.x).abs() < 1e-12 && (lo.y + hi.y).abs() < 1e-12);
        assert_eq!(r.shift_mm, [-5.0, -5.0, -5.0]);
        // The platform loop: four edges at z = 0, each on one side face (open box).
        let bottom: Vec<_> = (0..m.edges().len()).filter(|&e| {
            let (a, b) = m.segment(e);
            a.z == 0.0 && b.z == 0.0
        }).collect();
        assert_eq!(bottom.len(), 4);
        assert!(bottom.iter().all(|&e| m.edge_faces(e).len() == 1));
        assert_eq!(m.boundary_edges().len(), 4);
    }

    #[test]
    fn slanted_cut_of_a_lattice_ends_edges_on_the_plane() {
        let raw = RawMesh {
            positions: vec![DVec3::new(0.0, 0.0, 0.0), DVec3::new(4.0, 0.0, 8.0), DVec3::new(8.0, 0.0, 0.0), DVec3::new(0.0, 0.0, 1.0)],
            lines: vec![[0, 1], [1, 2], [0, 3]],
            ..RawMesh::default()
        };
        let (m, _) = WireMesh::try_new(raw).unwrap();
        let (c, r) = cut_base(&m, 2.0).unwrap();
        assert_eq!((r.edges_cut, r.edges_removed, r.loop_edges_added, r.vertices_removed), (2, 1, 0, 3));
        assert_eq!((c.vertices().len(), c.edges().len()), (3, 2));
        assert!((c.bbox().1.z - 6.0).abs() < 1e-12);
        let lengths: Vec<f64> = (0..2).map(|e| { let (a, b) = c.segment(e); a.distance(b) }).collect();
        for l in lengths {
            assert!((l - 6.0 * 5f64.sqrt() / 2.0).abs() < 1e-9, "{l}");
        }
    }

    #[test]
    fn concave_faces_are_clipped_into_polygons() {
        let face = |outline: &[(f64, f64)]| {
            let p: Vec<DVec3> = outline.iter().map(|&(x, z)| DVec3::new(x, 0.0, z)).collect();
            let n = p.len();
            WireMesh::try_new(RawMesh { positions: p, faces: vec![(0..n).collect()], ..RawMesh::default() }).unwrap().0
        };
        // An arch standing upright in the x z plane, legs down: cut through the legs, the
        // part above is one polygon joined over the notch, closed by two platform edges.
        let arch = face(&[(0.0, 0.0), (3.0, 0.0), (3.0, 6.0), (5.0, 6.0), (5.0, 0.0), (8.0, 0.0), (8.0, 10.0), (0.0, 10.0)]);
        let (c, r) = cut_base(&arch, 2.0).unwrap();
        assert_eq!((c.faces().len(), c.faces()[0].len()), (1, 8), "{:?}", c.faces());
        assert_eq!((r.faces_clipped, r.loop_edges_added, r.loops), (1, 2, 0));
        // Cut above the notch: a rectangle.
        let (c, _) = cut_base(&arch, 7.0).unwrap();
        assert_eq!((c.faces().len(), c.faces()[0].len()), (1, 4));
        // A U with its prongs up, cut through the prongs: two separate quads.
        let u = face(&[(0.0, 0.0), (8.0, 0.0), (8.0, 10.0), (5.0, 10.0), (5.0, 4.0), (3.0, 4.0), (3.0, 10.0), (0.0, 10.0)]);
        let (c, r) = cut_base(&u, 6.0).unwrap();
        assert_eq!(c.faces().len(), 2, "{:?}", c.faces());
        assert!(c.faces().iter().all(|f| f.len() == 4));
        assert_eq!((r.loop_edges_added, r.faces_clipped), (2, 1));
    }

    #[test]
    fn bad_heights_are_errors() {
        let m = boxed(20.0);
        assert!(matches!(cut_base(&m, -1.0), Err(PrepError::BadDistance { .. })));
        assert!(matches!(cut_base(&m, f64::INFINITY), Err(PrepError::BadDistance { .. })));
        assert!(matches!(cut_base(&m, 25.0), Err(PrepError::CutRemovesAll { .. })));
        let (same, r) = cut_base(&m, 0.0).unwrap();
        assert_eq!((same.edges().len(), r.edges_cut), (12, 0));
    }
}
