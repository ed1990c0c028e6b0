//! The wire mesh: welded vertices, unique undirected edges, polygon faces and their
//! adjacency, built once from what a reader produced and trusted by every later stage.
//! Knows no file formats and no printing frame (see `place` for that).

use std::collections::{HashMap, HashSet};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::tolerance;

/// Index of a vertex of a [`WireMesh`].
pub type VertexId = usize;
/// Index of an edge of a [`WireMesh`]; also the node id in the collision graph.
pub type EdgeId = usize;

/// What a reader produced: positions and connectivity exactly as in the file, not yet
/// welded or checked. Indices are 0-based into `positions`.
#[derive(Debug, Clone, Default)]
pub struct RawMesh {
    /// Vertex positions in the file's own frame and units.
    pub positions: Vec<DVec3>,
    /// Polygon faces (3 or more vertex indices, in order around the face).
    pub faces: Vec<Vec<usize>>,
    /// Free edges that belong to no face (OBJ `l`, glTF LINES, 3MF beams, frame elements).
    pub lines: Vec<[usize; 2]>,
    /// Vertices the source marks as resting on the build plate (frame JSON `is_grounded`).
    pub grounded: Vec<usize>,
    /// Millimetres per file unit, when the file says (3MF `unit`, frame `unit`, glTF metres).
    pub unit_mm: Option<f64>,
    /// Vertices of the triangles that came from triangulated polygons are not marked; the
    /// reader says here whether its format can only carry triangles (glTF, STL, 3MF).
    pub triangles_only: bool,
}

/// Something a stage dropped or changed in the input, reported to the user.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Warning {
    /// What kind, serialised as a short machine-readable name such as `degenerate-edge`.
    pub kind: WarningKind,
    /// What happened, for a person.
    pub message: String,
}

/// The kinds of [`Warning`]. The `prep-*` kinds are notes: summaries of what a
/// preparation step the user asked for did, not problems with the input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum WarningKind {
    /// Duplicate vertices were welded.
    WeldedVertices,
    /// A face with fewer than three distinct vertices or (near) zero area was dropped.
    DegenerateFace,
    /// A face listed twice was dropped.
    DuplicateFace,
    /// An edge with coincident endpoints was dropped.
    DegenerateEdge,
    /// Vertices used by no edge were dropped.
    UnusedVertices,
    /// A vertex lies on another edge without splitting it.
    TJunction,
    /// Grounded vertices were put onto the platform by placement.
    GroundedSnapped,
    /// Grounded vertices lie too far above the platform to be put onto it.
    GroundedAbovePlatform,
    /// Summary of quad recovery.
    PrepQuads,
    /// Summary of face recovery.
    PrepFaces,
    /// Summary of the base cut.
    PrepCutBase,
    /// Summary of base flattening.
    PrepFlattenBase,
    /// Steps touch printed wire more compliant than `--max-touch-compliance`.
    TouchCompliance,
}

impl WarningKind {
    /// The name written into JSON.
    pub fn name(self) -> &'static str {
        match self {
            WarningKind::WeldedVertices => "welded-vertices",
            WarningKind::DegenerateFace => "degenerate-face",
            WarningKind::DuplicateFace => "duplicate-face",
            WarningKind::DegenerateEdge => "degenerate-edge",
            WarningKind::UnusedVertices => "unused-vertices",
            WarningKind::TJunction => "t-junction",
            WarningKind::GroundedSnapped => "grounded-snapped",
            WarningKind::GroundedAbovePlatform => "grounded-above-platform",
            WarningKind::PrepQuads => "prep-quads",
            WarningKind::PrepFaces => "prep-faces",
            WarningKind::PrepCutBase => "prep-cut-base",
            WarningKind::PrepFlattenBase => "prep-flatten-base",
            WarningKind::TouchCompliance => "touch-compliance",
        }
    }

    /// Whether this is a note (a summary of what was asked for) rather than a warning.
    pub fn is_note(self) -> bool {
        matches!(self, WarningKind::PrepQuads | WarningKind::PrepFaces | WarningKind::PrepCutBase | WarningKind::PrepFlattenBase)
    }
}

impl std::fmt::Display for WarningKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a [`RawMesh`] could not become a [`WireMesh`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
#[allow(missing_docs)] // variant fields are described by the messages
pub enum MeshError {
    /// The mesh has no vertices, or no edges after dropping degenerate ones.
    #[error("the mesh is empty: {0}")]
    Empty(&'static str),
    /// A coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFinite { vertex: usize },
    /// The coordinates are finite but so far apart that distances overflow.
    #[error("the mesh is too large to measure: its bounding-box diagonal overflows (coordinates beyond about 1e150)")]
    Extent,
    /// A face or line names a vertex that does not exist.
    #[error("{what} {index} refers to vertex {vertex}, but there are only {count} vertices")]
    IndexOutOfRange { what: &'static str, index: usize, vertex: usize, count: usize },
}

/// A validated wire mesh. Every edge has two distinct endpoints, no edge is listed twice,
/// every face has at least three distinct vertices and all its edges are in `edges`.
///
/// **Invariant:** edges are sorted by `(min, max)` vertex index, so edge ids depend only on
/// the welded vertices and faces, never on hash order.
#[derive(Debug, Clone)]
pub struct WireMesh {
    vertices: Vec<DVec3>,
    edges: Vec<[VertexId; 2]>,
    faces: Vec<Vec<VertexId>>,
    grounded: Vec<bool>,
    vertex_edges: Vec<Vec<EdgeId>>,
    edge_faces: Vec<Vec<usize>>,
    face_edges: Vec<Vec<EdgeId>>,
    edge_index: HashMap<(VertexId, VertexId), EdgeId>,
}

impl WireMesh {
    /// Welds, validates and indexes a raw mesh.
    ///
    /// Positions closer than [`tolerance::WELD_RELATIVE`] × the bounding-box diagonal are
    /// merged. Edges whose endpoints weld together and faces with fewer than three
    /// distinct vertices or (near) zero area are dropped with a [`Warning`]. Faces over
    /// the same vertices as an earlier face (a triangle listed twice, or back to back) and
    /// vertices lying inside an edge (T-junctions: the strands would overlap) are kept and
    /// reported with a warning.
    ///
    /// # Errors
    /// Non-finite coordinates, out-of-range indices, and meshes with no edge left.
    pub fn try_new(raw: RawMesh) -> Result<(WireMesh, Vec<Warning>), MeshError> {
        let n = raw.positions.len();
        if n == 0 {
            return Err(MeshError::Empty("no vertices"));
        }
        for (i, p) in raw.positions.iter().enumerate() {
            if !p.is_finite() {
                return Err(MeshError::NonFinite { vertex: i });
            }
        }
        for (fi, f) in raw.faces.iter().enumerate() {
            if let Some(&v) = f.iter().find(|&&v| v >= n) {
                return Err(MeshError::IndexOutOfRange { what: "face", index: fi, vertex: v, count: n });
            }
        }
        for (li, l) in raw.lines.iter().enumerate() {
            if let Some(&v) = l.iter().find(|&&v| v >= n) {
                return Err(MeshError::IndexOutOfRange { what: "line", index: li, vertex: v, count: n });
            }
        }
        if let Some(&v) = raw.grounded.iter().find(|&&v| v >= n) {
            return Err(MeshError::IndexOutOfRange { what: "grounded node", index: 0, vertex: v, count: n });
        }
        if !bbox_diagonal(&raw.positions).is_finite() {
            return Err(MeshError::Extent);
        }
        let mut warnings = Vec::new();
        let (remap, vertices) = weld(&raw.positions);
        let welded = n - vertices.len();
        if welded > 0 {
            warnings.push(Warning {
                kind: WarningKind::WeldedVertices,
                message: format!("{welded} duplicate vertices welded by position"),
            });
        }
        let diag = bbox_diagonal(&vertices);
        let area_eps = tolerance::DEGENERATE_AREA_RELATIVE * diag * diag;

        // Faces: remap, drop repeated consecutive vertices, drop degenerate.
        let mut faces: Vec<Vec<VertexId>> = Vec::with_capacity(raw.faces.len());
        let mut dropped_faces = 0usize;
        for f in &raw.faces {
            let mut g: Vec<VertexId> = Vec::with_capacity(f.len());
            for &v in f {
                let w = remap[v];
                if g.last() != Some(&w) {
                    g.push(w);
                }
            }
            while g.len() > 1 && g.first() == g.last() {
                g.pop();
            }
            let mut distinct = g.clone();
            distinct.sort_unstable();
            distinct.dedup();
            if distinct.len() < 3 || distinct.len() != g.len() || polygon_area(&vertices, &g) <= area_eps {
                dropped_faces += 1;
                continue;
            }
            faces.push(g);
        }
        if dropped_faces > 0 {
            warnings.push(Warning {
                kind: WarningKind::DegenerateFace,
                message: format!("{dropped_faces} degenerate faces dropped (repeated vertices or zero area)"),
            });
        }
        // Faces over the vertex set of an earlier face (listed twice, or back to back as
        // a folded quad pair triangulates): kept, as their edges are the same, and reported.
        let mut seen: HashSet<Vec<VertexId>> = HashSet::with_capacity(faces.len());
        let repeated = faces
            .iter()
            .filter(|f| {
                let mut key = f.to_vec();
                key.sort_unstable();
                !seen.insert(key)
            })
            .count();
        if repeated > 0 {
            warnings.push(Warning {
                kind: WarningKind::DuplicateFace,
                message: if repeated == 1 {
                    "1 face repeats the vertices of an earlier face (listed twice or back to back); their edges are printed once".to_string()
                } else {
                    format!("{repeated} faces repeat the vertices of an earlier face (listed twice or back to back); their edges are printed once")
                },
            });
        }

        // Edges: from faces and lines, unique, sorted.
        let mut keys: Vec<(VertexId, VertexId)> = Vec::new();
        for f in &faces {
            for i in 0..f.len() {
                let (a, b) = (f[i], f[(i + 1) % f.len()]);
                keys.push((a.min(b), a.max(b)));
            }
        }
        let mut dropped_lines = 0usize;
        for l in &raw.lines {
            let (a, b) = (remap[l[0]], remap[l[1]]);
            if a == b {
                dropped_lines += 1;
                continue;
            }
            keys.push((a.min(b), a.max(b)));
        }
        if dropped_lines > 0 {
            warnings.push(Warning {
                kind: WarningKind::DegenerateEdge,
                message: format!("{dropped_lines} zero-length edges dropped"),
            });
        }
        keys.sort_unstable();
        keys.dedup();
        if keys.is_empty() {
            return Err(MeshError::Empty("no edges"));
        }

        // Drop vertices that no edge uses, keeping order.
        let mut used = vec![false; vertices.len()];
        for &(a, b) in &keys {
            used[a] = true;
            used[b] = true;
        }
        let unused = used.iter().filter(|u| !**u).count();
        let mut compact = vec![usize::MAX; vertices.len()];
        let mut kept = Vec::with_capacity(vertices.len() - unused);
        for (i, p) in vertices.iter().enumerate() {
            if used[i] {
                compact[i] = kept.len();
                kept.push(*p);
            }
        }
        if unused > 0 {
            warnings.push(Warning {
                kind: WarningKind::UnusedVertices,
                message: format!("{unused} vertices belong to no edge and were dropped"),
            });
        }
        let edges: Vec<[VertexId; 2]> = keys.iter().map(|&(a, b)| [compact[a], compact[b]]).collect();
        for f in &mut faces {
            for v in f.iter_mut() {
                *v = compact[*v];
            }
        }
        let t = t_junctions(&kept, &edges);
        if t > 0 {
            warnings.push(Warning {
                kind: WarningKind::TJunction,
                message: if t == 1 {
                    "1 vertex lies inside an edge (a T-junction): the strands there overlap".to_string()
                } else {
                    format!("{t} vertices lie inside edges (T-junctions): the strands there overlap")
                },
            });
        }
        let mut grounded = vec![false; kept.len()];
        for &g in &raw.grounded {
            let w = remap[g];
            if compact[w] != usize::MAX {
                grounded[compact[w]] = true;
            }
        }
        Ok((WireMesh::index(kept, edges, faces, grounded), warnings))
    }

    /// Builds the adjacency of an already valid mesh (used by `try_new` and by stages
    /// that move vertices but keep the connectivity).
    fn index(vertices: Vec<DVec3>, edges: Vec<[VertexId; 2]>, faces: Vec<Vec<VertexId>>, grounded: Vec<bool>) -> WireMesh {
        let mut edge_index = HashMap::with_capacity(edges.len());
        let mut vertex_edges = vec![Vec::new(); vertices.len()];
        for (e, &[a, b]) in edges.iter().enumerate() {
            edge_index.insert((a, b), e);
            vertex_edges[a].push(e);
            vertex_edges[b].push(e);
        }
        let mut edge_faces = vec![Vec::new(); edges.len()];
        let mut face_edges = Vec::with_capacity(faces.len());
        for (fi, f) in faces.iter().enumerate() {
            let mut fe = Vec::with_capacity(f.len());
            for i in 0..f.len() {
                let (a, b) = (f[i], f[(i + 1) % f.len()]);
                let e = edge_index[&(a.min(b), a.max(b))];
                fe.push(e);
                edge_faces[e].push(fi);
            }
            face_edges.push(fe);
        }
        WireMesh { vertices, edges, faces, grounded, vertex_edges, edge_faces, face_edges, edge_index }
    }

    /// The same connectivity with every vertex moved by `f` (placement, scaling).
    pub fn map_vertices(&self, f: impl Fn(DVec3) -> DVec3) -> WireMesh {
        let mut m = self.clone();
        for v in &mut m.vertices {
            *v = f(*v);
        }
        m
    }

    /// The same connectivity with vertex `v` moved to `f(v, position)`.
    pub fn map_vertices_indexed(&self, f: impl Fn(VertexId, DVec3) -> DVec3) -> WireMesh {
        let mut m = self.clone();
        for (v, p) in m.vertices.iter_mut().enumerate() {
            *p = f(v, *p);
        }
        m
    }

    /// Vertex positions.
    pub fn vertices(&self) -> &[DVec3] {
        &self.vertices
    }
    /// Edges as vertex pairs, `[min, max]`.
    pub fn edges(&self) -> &[[VertexId; 2]] {
        &self.edges
    }
    /// Polygon faces.
    pub fn faces(&self) -> &[Vec<VertexId>] {
        &self.faces
    }
    /// Whether the source marked vertex `v` as grounded (resting on the build plate).
    pub fn is_grounded(&self, v: VertexId) -> bool {
        self.grounded[v]
    }
    /// Edges incident to vertex `v`, ascending.
    pub fn vertex_edges(&self, v: VertexId) -> &[EdgeId] {
        &self.vertex_edges[v]
    }
    /// Faces that contain edge `e`.
    pub fn edge_faces(&self, e: EdgeId) -> &[usize] {
        &self.edge_faces[e]
    }
    /// Edges of face `f`, in order around it.
    pub fn face_edges(&self, f: usize) -> &[EdgeId] {
        &self.face_edges[f]
    }
    /// The edge joining `a` and `b`, if any.
    pub fn edge_between(&self, a: VertexId, b: VertexId) -> Option<EdgeId> {
        self.edge_index.get(&(a.min(b), a.max(b))).copied()
    }
    /// Endpoint positions of edge `e`.
    pub fn segment(&self, e: EdgeId) -> (DVec3, DVec3) {
        let [a, b] = self.edges[e];
        (self.vertices[a], self.vertices[b])
    }
    /// The endpoint of `e` that is not `v`.
    pub fn other_end(&self, e: EdgeId, v: VertexId) -> VertexId {
        let [a, b] = self.edges[e];
        if a == v { b } else { a }
    }
    /// Axis-aligned bounding box `(min, max)`.
    pub fn bbox(&self) -> (DVec3, DVec3) {
        bbox(&self.vertices)
    }

    /// Connected components (by edges) as lists of vertex ids, ordered by smallest vertex.
    pub fn components(&self) -> Vec<Vec<VertexId>> {
        let n = self.vertices.len();
        let mut comp = vec![usize::MAX; n];
        let mut out = Vec::new();
        for s in 0..n {
            if comp[s] != usize::MAX {
                continue;
            }
            let id = out.len();
            let mut stack = vec![s];
            comp[s] = id;
            let mut members = Vec::new();
            while let Some(v) = stack.pop() {
                members.push(v);
                for &e in &self.vertex_edges[v] {
                    let w = self.other_end(e, v);
                    if comp[w] == usize::MAX {
                        comp[w] = id;
                        stack.push(w);
                    }
                }
            }
            members.sort_unstable();
            out.push(members);
        }
        out
    }

    /// Edges that belong to exactly one face.
    pub fn boundary_edges(&self) -> Vec<EdgeId> {
        (0..self.edges.len()).filter(|&e| self.edge_faces[e].len() == 1).collect()
    }
    /// Edges that belong to more than two faces.
    pub fn non_manifold_edges(&self) -> Vec<EdgeId> {
        (0..self.edges.len()).filter(|&e| self.edge_faces[e].len() > 2).collect()
    }
    /// Edges that belong to no face.
    pub fn free_edges(&self) -> Vec<EdgeId> {
        (0..self.edges.len()).filter(|&e| self.edge_faces[e].is_empty()).collect()
    }
    /// Count of faces by number of sides: `(triangles, quads, larger)`.
    pub fn face_arity(&self) -> (usize, usize, usize) {
        let mut c = (0, 0, 0);
        for f in &self.faces {
            match f.len() {
                3 => c.0 += 1,
                4 => c.1 += 1,
                _ => c.2 += 1,
            }
        }
        c
    }
}

/// Axis-aligned bounding box of points `(min, max)`; `(0, 0)` for none.
pub fn bbox(points: &[DVec3]) -> (DVec3, DVec3) {
    if points.is_empty() {
        return (DVec3::ZERO, DVec3::ZERO);
    }
    points.iter().fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
}

fn bbox_diagonal(points: &[DVec3]) -> f64 {
    let (lo, hi) = bbox(points);
    (hi - lo).length()
}

/// Area of a planar-ish polygon (norm of the vector area).
fn polygon_area(v: &[DVec3], f: &[VertexId]) -> f64 {
    let mut s = DVec3::ZERO;
    let o = v[f[0]];
    for i in 1..f.len() - 1 {
        s += (v[f[i]] - o).cross(v[f[i + 1]] - o);
    }
    0.5 * s.length()
}

/// How many vertices lie within [`tolerance::T_JUNCTION_RELATIVE`] × the diagonal of the
/// inside of an edge they are not an end of. A grid of cells the mean edge length wide
/// holds each vertex in every cell it is that close to; each edge visits the cells it
/// passes through.
fn t_junctions(vertices: &[DVec3], edges: &[[VertexId; 2]]) -> usize {
    if edges.is_empty() {
        return 0;
    }
    let eps = tolerance::T_JUNCTION_RELATIVE * bbox_diagonal(vertices);
    let mean = edges.iter().map(|&[a, b]| vertices[a].distance(vertices[b])).sum::<f64>() / edges.len() as f64;
    let cell = mean.max(4.0 * eps);
    if !(cell.is_finite() && cell > 0.0 && eps.is_finite()) {
        return 0;
    }
    let key = |p: DVec3| [(p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64];
    let mut grid: HashMap<[i64; 3], Vec<VertexId>> = HashMap::new();
    for (i, p) in vertices.iter().enumerate() {
        // The vertex's cell, and across each face of it that is within eps.
        let lo = key(*p - DVec3::splat(eps));
        let hi = key(*p + DVec3::splat(eps));
        for x in lo[0]..=hi[0].max(lo[0]).min(lo[0].saturating_add(1)) {
            for y in lo[1]..=hi[1].max(lo[1]).min(lo[1].saturating_add(1)) {
                for z in lo[2]..=hi[2].max(lo[2]).min(lo[2].saturating_add(1)) {
                    grid.entry([x, y, z]).or_default().push(i);
                }
            }
        }
    }
    let mut inside = vec![false; vertices.len()];
    let mut cells: Vec<[i64; 3]> = Vec::new();
    for &[a, b] in edges {
        let (p, q) = (vertices[a], vertices[b]);
        let d = q - p;
        let len2 = d.length_squared();
        if !(len2 > 0.0 && len2.is_finite()) {
            continue;
        }
        cells_on_segment(p, q, cell, &key, &mut cells);
        for c in &cells {
            for &v in grid.get(c).map(Vec::as_slice).unwrap_or(&[]) {
                if v == a || v == b || inside[v] {
                    continue;
                }
                let t = (vertices[v] - p).dot(d) / len2;
                if t > 0.0 && t < 1.0 && (p + d * t).distance(vertices[v]) <= eps {
                    inside[v] = true;
                }
            }
        }
    }
    inside.iter().filter(|x| **x).count()
}

/// The grid cells segment `p`-`q` passes through, in order (Amanatides and Woo), at most
/// a few thousand.
fn cells_on_segment(p: DVec3, q: DVec3, cell: f64, key: &impl Fn(DVec3) -> [i64; 3], out: &mut Vec<[i64; 3]>) {
    const MAX_CELLS: usize = 4096;
    out.clear();
    let mut c = key(p);
    let end = key(q);
    let d = (q - p).to_array();
    let p = p.to_array();
    let mut step = [0i64; 3];
    let mut t_max = [f64::INFINITY; 3];
    let mut t_delta = [f64::INFINITY; 3];
    for k in 0..3 {
        if d[k] > 0.0 {
            step[k] = 1;
            t_max[k] = ((c[k] as f64 + 1.0) * cell - p[k]) / d[k];
            t_delta[k] = cell / d[k];
        } else if d[k] < 0.0 {
            step[k] = -1;
            t_max[k] = (c[k] as f64 * cell - p[k]) / d[k];
            t_delta[k] = -cell / d[k];
        }
    }
    out.push(c);
    while c != end && out.len() < MAX_CELLS {
        let k = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
            0
        } else if t_max[1] <= t_max[2] {
            1
        } else {
            2
        };
        if t_max[k] > 1.0 || t_max[k].is_nan() {
            break;
        }
        c[k] = c[k].saturating_add(step[k]);
        t_max[k] += t_delta[k];
        out.push(c);
    }
    if *out.last().unwrap_or(&end) != end {
        out.push(end);
    }
}

/// Welds positions closer than the relative tolerance of the bounding box's diagonal
/// (see [`weld_points`]).
fn weld(points: &[DVec3]) -> (Vec<usize>, Vec<DVec3>) {
    let eps = (tolerance::WELD_RELATIVE * bbox_diagonal(points)).max(f64::MIN_POSITIVE);
    weld_points(points, eps)
}

/// Welds points within `eps` (> 0) of each other: in input order, each point joins the
/// earliest kept point within `eps`, or else is kept itself. Returns the old→new index map
/// and the kept points (the first point of each cluster, in first-seen order). The answer
/// does not depend on the grid that finds the candidates.
///
/// The grid's cells are 4·`eps` wide, with a margin for the rounding of the cell
/// coordinates, so a point within `eps` is always in one of the 27 cells around. Cells
/// are counted from the bounding box's low corner, so keys stay small however far the
/// points are from the origin; a coordinate past the `i64` range saturates, and a
/// neighbour key past it has no cell (it would hold no point), so nothing overflows.
pub(crate) fn weld_points(points: &[DVec3], eps: f64) -> (Vec<usize>, Vec<DVec3>) {
    let (origin, _) = bbox(points);
    let cell = 4.0 * eps;
    // `as` saturates at the i64 range (and maps NaN to 0).
    let key = |p: DVec3| -> [i64; 3] {
        let q = (p - origin) / cell;
        [q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64]
    };
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let mut remap = Vec::with_capacity(points.len());
    let mut kept: Vec<DVec3> = Vec::new();
    for p in points {
        let k = key(*p);
        let mut found: Option<usize> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let (Some(x), Some(y), Some(z)) = (k[0].checked_add(dx), k[1].checked_add(dy), k[2].checked_add(dz)) else { continue };
                    // Each cell's list ascends, so its first match is its earliest.
                    let near = grid.get(&[x, y, z]).and_then(|list| list.iter().copied().find(|&j| kept[j].distance(*p) <= eps));
                    if let Some(j) = near {
                        found = Some(found.map_or(j, |f| f.min(j)));
                    }
                }
            }
        }
        let j = found.unwrap_or_else(|| {
            kept.push(*p);
            grid.entry(k).or_default().push(kept.len() - 1);
            kept.len() - 1
        });
        remap.push(j);
    }
    (remap, kept)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad_pair() -> RawMesh {
        RawMesh {
            positions: vec![
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(1.0, 1.0, 0.0),
                DVec3::new(0.0, 1.0, 0.0),
                DVec3::new(2.0, 0.0, 0.0),
                DVec3::new(2.0, 1.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0), // duplicate of 1
            ],
            faces: vec![vec![0, 1, 2, 3], vec![6, 4, 5, 2]],
            ..RawMesh::default()
        }
    }

    #[test]
    fn welds_and_keeps_quads() {
        let (m, w) = WireMesh::try_new(quad_pair()).unwrap();
        assert_eq!(m.vertices().len(), 6);
        assert_eq!(m.edges().len(), 7);
        assert_eq!(m.face_arity(), (0, 2, 0));
        assert_eq!(m.boundary_edges().len(), 6);
        assert!(w.iter().any(|w| w.kind == WarningKind::WeldedVertices));
        let shared = m.edge_between(1, 2).unwrap();
        assert_eq!(m.edge_faces(shared).len(), 2);
    }

    #[test]
    fn drops_degenerate_and_rejects_bad() {
        let mut r = quad_pair();
        r.faces.push(vec![0, 0, 1]);
        r.lines.push([3, 3]);
        let (m, w) = WireMesh::try_new(r).unwrap();
        assert_eq!(m.faces().len(), 2);
        assert!(w.iter().any(|w| w.kind == WarningKind::DegenerateFace));
        assert!(w.iter().any(|w| w.kind == WarningKind::DegenerateEdge));

        let mut r = quad_pair();
        r.faces.push(vec![0, 1, 99]);
        assert!(matches!(WireMesh::try_new(r), Err(MeshError::IndexOutOfRange { vertex: 99, .. })));
        let mut r = quad_pair();
        r.positions[2].x = f64::NAN;
        assert!(matches!(WireMesh::try_new(r), Err(MeshError::NonFinite { vertex: 2 })));
        assert!(matches!(WireMesh::try_new(RawMesh::default()), Err(MeshError::Empty(_))));
    }

    /// The earliest kept point within eps, by comparing every pair: what the grid must
    /// find.
    fn weld_by_pairs(points: &[DVec3], eps: f64) -> (Vec<usize>, Vec<DVec3>) {
        let (mut remap, mut kept) = (Vec::new(), Vec::<DVec3>::new());
        for p in points {
            match kept.iter().position(|k| k.distance(*p) <= eps) {
                Some(j) => remap.push(j),
                None => {
                    remap.push(kept.len());
                    kept.push(*p);
                }
            }
        }
        (remap, kept)
    }

    /// Clusters of points closer together than eps, some within eps of two kept points:
    /// the grid welds exactly as the comparison of every pair does.
    #[test]
    fn weld_points_equals_welding_by_pairs() {
        let mut g = crate::testutil::Lcg::new(2024);
        let eps = 0.1;
        for offset in [DVec3::ZERO, DVec3::new(-3.0e6, 7.0e5, 1.0e6)] {
            let mut points = Vec::new();
            for _ in 0..400 {
                let c = DVec3::new(g.range(-2.0, 2.0), g.range(-2.0, 2.0), g.range(-2.0, 2.0));
                for _ in 0..3 {
                    points.push(offset + c + g.direction() * g.range(0.0, 1.5 * eps));
                }
            }
            let got = weld_points(&points, eps);
            assert_eq!(got, weld_by_pairs(&points, eps));
            assert!(got.1.len() < points.len() && got.1.len() > 400);
        }
    }

    /// Regression: the two grid welds disagreed on coordinates whose cell keys reach the
    /// ends of the i64 range (one saturated the neighbour keys, the other overflowed). Far
    /// from the origin and across the whole f64 range nothing overflows, and points weld
    /// exactly when they are within eps.
    #[test]
    fn weld_points_handles_huge_and_far_coordinates() {
        let eps = 1e-3;
        let far = DVec3::new(1e300, -1e300, 1e300);
        let points = [
            -far,
            far,
            far,
            DVec3::ZERO,
            DVec3::new(5e-4, 0.0, 0.0),
            DVec3::new(f64::MAX, f64::MIN, 0.0),
            DVec3::new(f64::MAX, f64::MIN, 0.0),
            DVec3::new(-f64::MAX, f64::MAX, 1.0),
        ];
        let (remap, kept) = weld_points(&points, eps);
        assert_eq!(remap, vec![0, 1, 1, 2, 2, 3, 3, 4]);
        assert_eq!(kept.len(), 5);
        assert_eq!((remap, kept), weld_by_pairs(&points, eps));

        // A model 10^12 mm from the origin welds as it does at the origin.
        let near: Vec<DVec3> = (0..200).map(|i| DVec3::new((i % 7) as f64 * 0.4, (i % 5) as f64 * 0.3 + (i / 35) as f64 * 1e-9, (i % 3) as f64)).collect();
        let moved: Vec<DVec3> = near.iter().map(|p| *p + DVec3::splat(1e12)).collect();
        let (r0, _) = weld_points(&near, 1e-6);
        let (r1, _) = weld_points(&moved, 1e-6);
        assert_eq!(r0, r1);
        assert_eq!(r0, weld_by_pairs(&near, 1e-6).0);
    }

    #[test]
    fn components_are_found() {
        let mut r = quad_pair();
        r.positions.push(DVec3::new(5.0, 5.0, 5.0));
        r.positions.push(DVec3::new(6.0, 5.0, 5.0));
        r.lines.push([7, 8]);
        let (m, _) = WireMesh::try_new(r).unwrap();
        assert_eq!(m.components().len(), 2);
        assert_eq!(m.free_edges().len(), 1);
    }
}
