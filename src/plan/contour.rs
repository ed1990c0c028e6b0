//! Smooth contours (section 5.2): the minimum-cost new contour as a minimum cut on the
//! dual graph of the faces between the old contour and the rest, with petgraph's
//! max-flow (Dinic) and a residual search for the cut. Prints nothing itself.

use petgraph::algo::dinics;
use petgraph::graph::DiGraph;
use petgraph::visit::EdgeRef;

use crate::mesh::EdgeId;
use crate::mesh::WireMesh;

/// Capacity standing for "never cut".
const INF: u64 = 1 << 50;

/// Chooses the faces to complete this iteration. `band`: incomplete faces whose vertices
/// are all within one edge of the printed part; `anchored[f]`: f has a printed edge (on
/// the old contour: tied to the source); `cuttable[e]`: e may lie on the new contour (E1
/// or E2), with cost `cost[e] ≥ 0`. Returns the source side of the minimum cut.
pub(crate) fn min_cut_faces(mesh: &WireMesh, band: &[usize], anchored: &[bool], cuttable: &dyn Fn(EdgeId) -> Option<f64>) -> Vec<usize> {
    let mut g: DiGraph<(), u64> = DiGraph::new();
    let s = g.add_node(());
    let t = g.add_node(());
    let mut node_of = std::collections::HashMap::with_capacity(band.len());
    for &f in band {
        node_of.insert(f, g.add_node(()));
    }
    let cap = |c: f64| (c * 1000.0).round().max(0.0) as u64 + 1;
    for &f in band {
        let nf = node_of[&f];
        if anchored[f] {
            g.add_edge(s, nf, INF);
        }
        for &e in mesh.face_edges(f) {
            let Some(c) = cuttable(e) else { continue };
            for &h in mesh.edge_faces(e) {
                if h == f {
                    continue;
                }
                match node_of.get(&h) {
                    // Each band-band pair is seen from both faces: one arc each way.
                    Some(&nh) => {
                        g.add_edge(nf, nh, cap(c));
                    }
                    None => {
                        g.add_edge(nf, t, cap(c));
                    }
                }
            }
        }
    }
    let (_, flows) = dinics(&g, s, t);
    // Residual search from the source.
    let mut seen = vec![false; g.node_count()];
    let mut stack = vec![s];
    seen[s.index()] = true;
    while let Some(u) = stack.pop() {
        for e in g.edges(u) {
            let v = e.target();
            if !seen[v.index()] && flows[e.id().index()] < *e.weight() {
                seen[v.index()] = true;
                stack.push(v);
            }
        }
        for e in g.edges_directed(u, petgraph::Direction::Incoming) {
            let v = e.source();
            if !seen[v.index()] && flows[e.id().index()] > 0 {
                seen[v.index()] = true;
                stack.push(v);
            }
        }
    }
    let mut out: Vec<usize> = band.iter().copied().filter(|f| seen[node_of[f].index()]).collect();
    out.sort_unstable();
    out
}
