//! Recovery beyond the paper (its section 7): when the paper's plan is `stuck` or
//! `infeasible`, try alternative constraint choices (arc-removal orders, peeling
//! tie-breaks), split the edges of a cyclic set, and, when asked, other resting
//! orientations of the model; keep the first complete plan and report every attempt.
//! Reads no files; runs placement, the collision graph and the planner as stages.

use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::collide::{collide, CollideError, CollideOptions, CollisionGraph};
use crate::mesh::{EdgeId, MeshError, RawMesh, WireMesh};
use crate::place::{place, PlaceError, PlaceOptions, Placement};
use crate::plan::{plan, Constraints, PlanOptions};
use crate::printer::Printer;
use crate::schedule::{Schedule, Status};

/// What to try when the paper's method does not give a complete plan.
#[derive(Debug, Clone, PartialEq)]
pub struct RecoverOptions {
    /// Try alternative constraint choices and edge splitting (off: the paper's method).
    pub enabled: bool,
    /// Also try other resting orientations of the model (`--orient auto`).
    pub orient_auto: bool,
    /// How many seeded constraint choices to try after the fixed ones.
    pub seeds: u64,
    /// How many orientations `orient_auto` plans at most.
    pub max_orientations: usize,
}

impl Default for RecoverOptions {
    fn default() -> RecoverOptions {
        RecoverOptions { enabled: true, orient_auto: false, seeds: 4, max_orientations: 8 }
    }
}

/// One planning attempt, as reported in `stats.recovery` (fields in sorted order, as the
/// JSON has them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    /// Edges of the mesh planned.
    pub edges: usize,
    /// Which orientation of the model (`as placed` or a resting face).
    pub orientation: String,
    /// Edges printed.
    pub printed: usize,
    /// Outcome.
    pub status: Status,
    /// The constraint choice, or `split` with it.
    pub strategy: String,
}

/// The plan kept, with the mesh and placement it is for.
#[derive(Debug, Clone)]
pub struct Recovered {
    /// The schedule (complete when any attempt was).
    pub schedule: Schedule,
    /// The placed mesh the schedule is for (split edges included).
    pub mesh: WireMesh,
    /// The placement used, including any automatic rotation.
    pub placement: Placement,
    /// Every attempt, in order.
    pub attempts: Vec<Attempt>,
}

/// Why recovery could not run at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RecoverError {
    /// Placement failed.
    #[error(transparent)]
    Place(#[from] PlaceError),
    /// The collision graph was interrupted.
    #[error(transparent)]
    Collide(#[from] CollideError),
    /// A split mesh failed validation (a bug: splitting keeps meshes valid).
    #[error("split mesh: {0}")]
    Mesh(#[from] MeshError),
    /// No planning attempt ran (a bug: the mesh as placed is always planned).
    #[error("no planning attempt ran")]
    NoAttempt,
}

/// Places `mesh`, plans it, and recovers as `ropts` allows. The cancel flag of `copts`
/// is checked by the collision graph and before every planning attempt.
///
/// # Errors
/// Placement errors and interruption ([`CollideError::Interrupted`]).
pub fn plan_recovering(
    mesh: &WireMesh,
    place_opts: &PlaceOptions,
    printer: &Printer,
    popts: &PlanOptions,
    ropts: &RecoverOptions,
    copts: &CollideOptions<'_>,
) -> Result<Recovered, RecoverError> {
    let dirs = printer.orientations();
    let cancelled = || copts.cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed));
    let mut attempts = Vec::new();
    let mut best: Option<Recovered> = None;
    let rotations: Vec<(String, DMat3)> = if ropts.orient_auto {
        resting_orientations(mesh, place_opts).into_iter().take(ropts.max_orientations.max(1)).collect()
    } else {
        vec![("as placed".to_string(), DMat3::IDENTITY)]
    };
    let mut strategies = vec![Constraints::Paper];
    if ropts.enabled {
        strategies.extend([Constraints::TraversalFirst, Constraints::FineLevels]);
        strategies.extend((1..=ropts.seeds).map(Constraints::Seeded));
    }
    for (name, rot) in &rotations {
        let opts = PlaceOptions { extra_rotation: *rot * place_opts.extra_rotation, ..place_opts.clone() };
        let (placed, placement) = place(mesh, &opts)?;
        let graph = collide(&placed, printer, &dirs, copts)?;
        let try_mesh = |m: &WireMesh, g: &CollisionGraph, label: &str, attempts: &mut Vec<Attempt>, best: &mut Option<Recovered>| -> Result<Option<Schedule>, CollideError> {
            for c in &strategies {
                if cancelled() {
                    return Err(CollideError::Interrupted);
                }
                let s = plan(m, printer, &dirs, g, &PlanOptions { constraints: *c, ..popts.clone() });
                let strategy = if label.is_empty() { c.name() } else { format!("{label}+{}", c.name()) };
                attempts.push(Attempt { orientation: name.clone(), strategy, status: s.status, printed: s.steps.len(), edges: s.edges.len() });
                let better = best.as_ref().is_none_or(|b| s.steps.len() * b.schedule.edges.len().max(1) > b.schedule.steps.len() * s.edges.len().max(1));
                if s.status == Status::Complete {
                    return Ok(Some(s));
                }
                if better {
                    *best = Some(Recovered { schedule: s.clone(), mesh: m.clone(), placement: placement.clone(), attempts: Vec::new() });
                }
                // Infeasibility is a property of the graph: other constraint choices give
                // the same R, so only splitting can help.
                if s.status == Status::Infeasible {
                    break;
                }
            }
            Ok(None)
        };
        if let Some(s) = try_mesh(&placed, &graph, "", &mut attempts, &mut best)? {
            return Ok(finish(s, placed, placement, attempts));
        }
        // Split the cyclic core of R, as many rounds as it keeps shrinking.
        if ropts.enabled {
            let mut current = placed.clone();
            let mut current_graph = graph;
            let mut split_vertices: Vec<usize> = Vec::new();
            for round in 1..=3 {
                if cancelled() {
                    return Err(CollideError::Interrupted.into());
                }
                let s = plan(&current, printer, &dirs, &current_graph, popts);
                let core = core_of(&s);
                if s.status != Status::Infeasible || core.is_empty() {
                    break;
                }
                let (next, added) = split_edges(&current, &core)?;
                split_vertices.extend(added);
                current_graph = collide(&next, printer, &dirs, copts)?;
                current = next;
                if let Some(mut s) = try_mesh(&current, &current_graph, &format!("split-{round}"), &mut attempts, &mut best)? {
                    s.split_vertices = Some(split_vertices);
                    return Ok(finish(s, current, placement, attempts));
                }
            }
        }
    }
    // Every rotation plans at least once and keeps its first incomplete plan, so `best`
    // is set; were it not (a bug), that is an error rather than a panic.
    let b = best.ok_or(RecoverError::NoAttempt)?;
    Ok(finish(b.schedule, b.mesh, b.placement, attempts))
}

fn finish(mut s: Schedule, mesh: WireMesh, placement: Placement, attempts: Vec<Attempt>) -> Recovered {
    s.stats.recovery = Some(attempts.clone());
    Recovered { schedule: s, mesh, placement, attempts }
}

fn core_of(s: &Schedule) -> Vec<EdgeId> {
    s.stats.cyclic_core.clone().unwrap_or_default()
}

/// Splits each edge in `edges` at its midpoint (faces keep the new vertex). Returns the
/// new mesh and the new vertices' ids in it.
pub fn split_edges(mesh: &WireMesh, edges: &[EdgeId]) -> Result<(WireMesh, Vec<usize>), MeshError> {
    let mut positions: Vec<DVec3> = mesh.vertices().to_vec();
    let mut mid = std::collections::HashMap::new();
    for &e in edges {
        let (p, q) = mesh.segment(e);
        mid.insert(e, positions.len());
        positions.push(0.5 * (p + q));
    }
    let mut faces = Vec::with_capacity(mesh.faces().len());
    for (f, verts) in mesh.faces().iter().enumerate() {
        let mut out = Vec::with_capacity(verts.len() + 2);
        for (i, &v) in verts.iter().enumerate() {
            out.push(v);
            if let Some(&m) = mid.get(&mesh.face_edges(f)[i]) {
                out.push(m);
            }
        }
        faces.push(out);
    }
    let mut lines = Vec::new();
    for e in mesh.free_edges() {
        let [a, b] = mesh.edges()[e];
        match mid.get(&e) {
            Some(&m) => lines.extend([[a, m], [m, b]]),
            None => lines.push([a, b]),
        }
    }
    let grounded: Vec<usize> = (0..mesh.vertices().len()).filter(|&v| mesh.is_grounded(v)).collect();
    let added: Vec<usize> = {
        let mut v: Vec<usize> = mid.values().copied().collect();
        v.sort_unstable();
        v
    };
    let (m, _) = WireMesh::try_new(RawMesh { positions: positions.clone(), faces, lines, grounded, ..RawMesh::default() })?;
    // Welding keeps first-seen order and no vertex is unused, so ids are unchanged.
    debug_assert_eq!(m.vertices().len(), positions.len());
    Ok((m, added))
}

/// Candidate orientations for `--orient auto`, best first: the resting positions on
/// which the model stands stably (its centroid above the contact patch), by contact area,
/// then the other axis directions. Each is the rotation applied after the up axis.
pub fn resting_orientations(mesh: &WireMesh, place_opts: &PlaceOptions) -> Vec<(String, DMat3)> {
    let up = place_opts.extra_rotation * place_opts.up.rotation();
    let pts: Vec<DVec3> = mesh.vertices().iter().map(|p| up * *p).collect();
    let centroid = pts.iter().copied().sum::<DVec3>() / pts.len().max(1) as f64;
    let (lo, hi) = crate::mesh::bbox(&pts);
    let diag = (hi - lo).length().max(1e-12);
    let tol = 1e-3 * diag;
    let mut dirs: Vec<DVec3> = vec![DVec3::Z, DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, -DVec3::Z];
    let n = 200;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    for i in 0..n {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        dirs.push(DVec3::new(r * (golden * i as f64).cos(), r * (golden * i as f64).sin(), z));
    }
    struct Cand {
        name: String,
        rot: DMat3,
        stable: bool,
        area: f64,
        order: usize,
        key: Vec<usize>,
    }
    let mut cands: Vec<Cand> = Vec::new();
    for (order, u) in dirs.iter().enumerate() {
        // `u` is the new up: the model rests on its vertices lowest along u.
        let low = pts.iter().map(|p| p.dot(*u)).fold(f64::INFINITY, f64::min);
        let contact: Vec<usize> = (0..pts.len()).filter(|&i| pts[i].dot(*u) <= low + tol).collect();
        let rot = rotation_to_z(*u);
        let flat: Vec<DVec2> = contact.iter().map(|&i| (rot * pts[i]).truncate()).collect();
        let hull = convex_hull(&flat);
        let area = polygon_area(&hull) / (diag * diag);
        let c = (rot * centroid).truncate();
        let stable = hull.len() >= 3 && inside(&hull, c);
        if cands.iter().any(|k| k.key == contact) {
            continue;
        }
        let name = if order == 0 { "as placed".to_string() } else { format!("up {:.3} {:.3} {:.3}", u.x, u.y, u.z) };
        cands.push(Cand { name, rot, stable, area, order, key: contact });
    }
    // As placed first (the user's choice), then stable rests by contact area.
    cands.sort_by(|a, b| (a.order != 0).cmp(&(b.order != 0)).then(b.stable.cmp(&a.stable)).then(b.area.total_cmp(&a.area)).then(a.order.cmp(&b.order)));
    // Unstable sampled directions are not worth planning; keep the axes among them.
    cands.retain(|c| c.stable || c.order < 6);
    cands.into_iter().map(|c| (c.name, c.rot)).collect()
}

/// The proper rotation taking unit `u` to +z (about their common perpendicular).
fn rotation_to_z(u: DVec3) -> DMat3 {
    let u = u.normalize();
    let c = u.z;
    if c > 1.0 - 1e-12 {
        return DMat3::IDENTITY;
    }
    if c < -1.0 + 1e-12 {
        return DMat3::from_rotation_x(std::f64::consts::PI);
    }
    let axis = u.cross(DVec3::Z).normalize();
    DMat3::from_axis_angle(axis, c.clamp(-1.0, 1.0).acos())
}

fn convex_hull(points: &[DVec2]) -> Vec<DVec2> {
    let mut p: Vec<DVec2> = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<DVec2> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec2>> = if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

fn polygon_area(h: &[DVec2]) -> f64 {
    (0..h.len()).map(|i| h[i].perp_dot(h[(i + 1) % h.len()])).sum::<f64>().abs() * 0.5
}

fn inside(h: &[DVec2], c: DVec2) -> bool {
    (0..h.len()).all(|i| (h[(i + 1) % h.len()] - h[i]).perp_dot(c - h[i]) >= 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::place::UpAxis;

    #[test]
    fn rotation_to_z_is_proper() {
        for u in [DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Z, DVec3::new(0.3, -0.4, 0.5).normalize()] {
            let r = rotation_to_z(u);
            assert!((r * u - DVec3::Z).length() < 1e-9);
            assert!((r.determinant() - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn a_cube_rests_on_its_six_faces() {
        let (m, _) = WireMesh::try_new(crate::generate::cube_with_blind_hole(4, 1, 2, 10.0)).unwrap();
        let opts = PlaceOptions { up: UpAxis::PosZ, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: None };
        let c = resting_orientations(&m, &opts);
        assert_eq!(c.len(), 6, "{:?}", c.iter().map(|x| &x.0).collect::<Vec<_>>());
        // As placed first; the face with the hole has the smallest contact area: last.
        assert_eq!(c[0].0, "as placed");
        let (_, last) = &c[5];
        assert!((*last * DVec3::new(0.0, 0.0, 1.0)).z < -0.99);
    }

    #[test]
    fn splitting_keeps_faces_and_adds_midpoints() {
        let (m, _) = WireMesh::try_new(crate::generate::tetrahedron(20.0)).unwrap();
        let (s, added) = split_edges(&m, &[0, 3]).unwrap();
        assert_eq!(added.len(), 2);
        assert_eq!(s.edges().len(), m.edges().len() + 2);
        assert_eq!(s.faces().len(), 4);
        for &v in &added {
            assert_eq!(s.vertex_edges(v).len(), 2);
        }
    }
}
