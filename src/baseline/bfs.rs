//! Breadth-first baseline (the paper's Figure 4, top row): edges in the order a
//! breadth-first search from the platform vertices discovers them, each drawn from the
//! vertex it was discovered from when that end is open, with the best free orientation at
//! its turn ([`super::execute`]). Does no look-ahead and knows nothing of peeling.

use std::collections::VecDeque;

use crate::collide::CollisionGraph;
use crate::mesh::WireMesh;
use crate::printer::{Orientations, Printer};
use crate::schedule::Schedule;

use super::{execute, Turn};

/// The breadth-first order: platform vertices ascending, then each vertex's edges
/// ascending as it is popped. Edges of components without a platform vertex come last.
pub fn order(mesh: &WireMesh, printer: &Printer) -> Vec<Turn> {
    let nv = mesh.vertices().len();
    let platform = crate::place::platform_vertices(mesh, printer.platform_tolerance_mm);
    let mut seen = vec![false; nv];
    let mut taken = vec![false; mesh.edges().len()];
    let mut queue: VecDeque<usize> = (0..nv).filter(|&v| platform[v]).collect();
    for &v in &queue {
        seen[v] = true;
    }
    let mut out = Vec::with_capacity(mesh.edges().len());
    while let Some(v) = queue.pop_front() {
        for &e in mesh.vertex_edges(v) {
            if taken[e] {
                continue;
            }
            taken[e] = true;
            out.push(Turn { edge: e, from: Some(v) });
            let w = mesh.other_end(e, v);
            if !seen[w] {
                seen[w] = true;
                queue.push_back(w);
            }
        }
    }
    out.extend((0..mesh.edges().len()).filter(|&e| !taken[e]).map(Turn::any));
    out
}

/// The breadth-first baseline's schedule.
pub fn bfs(mesh: &WireMesh, printer: &Printer, dirs: &Orientations, graph: &CollisionGraph) -> Schedule {
    execute(mesh, printer, dirs, graph, &order(mesh, printer), "bfs")
}
