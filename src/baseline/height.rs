//! Ascending-height baseline (the paper's Figure 4, bottom row): edges sorted by the
//! height of their midpoint (then their lower end, then index), each drawn from whichever
//! supported end gives the best free orientation at its turn ([`super::execute`]). Does no
//! look-ahead and knows nothing of peeling.

use crate::collide::CollisionGraph;
use crate::mesh::WireMesh;
use crate::printer::{Orientations, Printer};
use crate::schedule::Schedule;

use super::{execute, Turn};

/// Edges by ascending midpoint height, then lower-end height, then index.
pub fn order(mesh: &WireMesh) -> Vec<Turn> {
    let key = |e: usize| {
        let (p, q) = mesh.segment(e);
        (0.5 * (p.z + q.z), p.z.min(q.z))
    };
    let mut edges: Vec<usize> = (0..mesh.edges().len()).collect();
    edges.sort_by(|&a, &b| {
        let (ka, kb) = (key(a), key(b));
        ka.0.total_cmp(&kb.0).then(ka.1.total_cmp(&kb.1)).then(a.cmp(&b))
    });
    edges.into_iter().map(Turn::any).collect()
}

/// The ascending-height baseline's schedule.
pub fn height(mesh: &WireMesh, printer: &Printer, dirs: &Orientations, graph: &CollisionGraph) -> Schedule {
    execute(mesh, printer, dirs, graph, &order(mesh), "height")
}
