//! Edge ordering (sections 5 and 5.1, Algorithm 2): platform edges first, then the
//! advancing contour with the sets V0, V1, E0, E1, E2, printing only edges with no
//! collision-arc path from the unprinted rest; each step refined by the minimum-cut
//! contour of section 5.2 when the mesh has faces. Meshes without faces (lattices) use
//! the same layered traversal on the edge graph without the refinement.

use super::contour::min_cut_faces;
use super::Traverser;
use crate::mesh::{EdgeId, VertexId};

/// How a traversal ended.
pub(crate) enum Traversal {
    /// Every active edge printed.
    Done,
    /// No edge adjacent to the printed part can be printed: the cut edges.
    Stuck(Vec<EdgeId>),
}

impl Traverser<'_> {
    /// Unprinted active edges that have a G' path from some unprinted active edge
    /// outside `set` (`in_set[e]` marks the set).
    fn constrained(&self, in_set: &[bool]) -> Vec<bool> {
        let n = self.input.mesh.edges().len();
        let mut reached = vec![false; n];
        let mut stack: Vec<usize> = (0..n).filter(|&e| self.rules.active[e] && !self.progress.printed[e] && !in_set[e]).collect();
        let mut seen = vec![false; n];
        for &e in &stack {
            seen[e] = true;
        }
        while let Some(x) = stack.pop() {
            for &y in &self.rules.succ[x] {
                let y = y as usize;
                if !self.progress.printed[y] && self.rules.active[y] && !reached[y] {
                    reached[y] = true;
                    if !seen[y] {
                        seen[y] = true;
                        stack.push(y);
                    }
                }
            }
        }
        reached
    }

    /// Prints the edges of `set` that no unprinted edge outside it must precede.
    fn print_unconstrained(&mut self, set: &[EdgeId]) -> usize {
        if set.is_empty() {
            return 0;
        }
        let mut in_set = vec![false; self.input.mesh.edges().len()];
        for &e in set {
            in_set[e] = true;
        }
        let blocked = self.constrained(&in_set);
        let free: Vec<EdgeId> = set.iter().copied().filter(|&e| !blocked[e]).collect();
        self.print_strips(&free)
    }

    fn unprinted(&self, e: EdgeId) -> bool {
        self.rules.active[e] && !self.progress.printed[e]
    }

    /// Algorithm 2 with the refinement of 5.2 when `refine`.
    pub(crate) fn traverse(&mut self, refine: bool) -> Traversal {
        let n = self.input.mesh.edges().len();
        let platform_edges: Vec<EdgeId> = (0..n)
            .filter(|&e| {
                let [a, b] = self.input.mesh.edges()[e];
                self.rules.active[e] && self.input.platform[a] && self.input.platform[b]
            })
            .collect();
        self.print_unconstrained(&platform_edges);
        loop {
            if (0..n).all(|e| !self.unprinted(e)) {
                return Traversal::Done;
            }
            self.counts.iterations += 1;
            let nv = self.input.mesh.vertices().len();
            // V0: supported vertices with an unprinted edge; V1: one unprinted edge away.
            let mut v0 = vec![false; nv];
            for e in 0..n {
                if self.unprinted(e) {
                    for v in self.input.mesh.edges()[e] {
                        if self.progress.supported[v] {
                            v0[v] = true;
                        }
                    }
                }
            }
            let mut v1 = vec![false; nv];
            for e in 0..n {
                if self.unprinted(e) {
                    let [a, b] = self.input.mesh.edges()[e];
                    if v0[a] && !v0[b] {
                        v1[b] = true;
                    }
                    if v0[b] && !v0[a] {
                        v1[a] = true;
                    }
                }
            }
            let class = |e: EdgeId| -> Option<u8> {
                let [a, b] = self.input.mesh.edges()[e];
                if v0[a] && v0[b] {
                    Some(0)
                } else if (v0[a] && v1[b]) || (v1[a] && v0[b]) {
                    Some(1)
                } else if v1[a] && v1[b] {
                    Some(2)
                } else {
                    None
                }
            };
            let mut sets: [Vec<EdgeId>; 3] = [Vec::new(), Vec::new(), Vec::new()];
            for e in 0..n {
                if self.unprinted(e) {
                    if let Some(c) = class(e) {
                        sets[c as usize].push(e);
                    }
                }
            }
            let before = self.steps.len();
            self.print_unconstrained(&sets[0]);
            let refined = refine && !self.input.mesh.faces().is_empty() && self.refined_step(&v0, &v1, &sets[1], &sets[2]);
            if refined {
                self.counts.refined_steps += 1;
            } else {
                if refine && !self.input.mesh.faces().is_empty() {
                    self.counts.fallbacks += 1;
                }
                self.print_unconstrained(&sets[1]);
                let e2: Vec<EdgeId> = sets[2].iter().copied().filter(|&e| self.unprinted(e)).collect();
                self.print_unconstrained(&e2);
            }
            if self.steps.len() == before {
                let mut cut: Vec<EdgeId> = sets[0].iter().chain(&sets[1]).copied().filter(|&e| self.unprinted(e)).collect();
                cut.sort_unstable();
                return Traversal::Stuck(cut);
            }
        }
    }

    /// One step of section 5.2: print E1' and the new contour found by the minimum cut.
    /// Returns false when it printed nothing (the caller falls back to Algorithm 2).
    fn refined_step(&mut self, v0: &[bool], v1: &[bool], e1: &[EdgeId], e2: &[EdgeId]) -> bool {
        let in_v01 = |v: VertexId| v0[v] || v1[v];
        if e2.is_empty() {
            // No new contour (e.g. the top of a sphere): print E1 directly.
            return self.print_unconstrained(e1) > 0;
        }
        let nf = self.input.mesh.faces().len();
        let mut band = Vec::new();
        let mut anchored = vec![false; nf];
        for (f, anchor) in anchored.iter_mut().enumerate() {
            let edges = self.input.mesh.face_edges(f);
            if edges.iter().all(|&e| self.progress.printed[e]) || !edges.iter().all(|&e| self.rules.active[e]) {
                continue;
            }
            let verts = &self.input.mesh.faces()[f];
            if verts.iter().all(|&v| in_v01(v)) && verts.iter().any(|&v| v0[v]) {
                band.push(f);
                *anchor = edges.iter().any(|&e| self.progress.printed[e]);
            }
        }
        if band.is_empty() {
            return false;
        }
        let mut cuttable = vec![None; self.input.mesh.edges().len()];
        for &e in e1.iter().chain(e2) {
            let [a, b] = self.input.mesh.edges()[e];
            cuttable[e] = Some((self.input.vertex_field[a] - self.input.vertex_field[b]).abs());
        }
        let chosen = min_cut_faces(self.input.mesh, &band, &anchored, &|e| cuttable[e]);
        if chosen.is_empty() {
            return false;
        }
        let mut v1p = vec![false; self.input.mesh.vertices().len()];
        for &f in &chosen {
            for &v in &self.input.mesh.faces()[f] {
                if v1[v] {
                    v1p[v] = true;
                }
            }
        }
        let e1p: Vec<EdgeId> = e1.iter().copied().filter(|&e| self.input.mesh.edges()[e].iter().any(|&v| v1p[v])).collect();
        let cnew: Vec<EdgeId> = e2.iter().copied().filter(|&e| self.input.mesh.edges()[e].iter().all(|&v| v1p[v])).collect();
        let mut printed = self.print_unconstrained(&e1p);
        let cnew: Vec<EdgeId> = cnew.into_iter().filter(|&e| self.unprinted(e)).collect();
        printed += self.print_unconstrained(&cnew);
        printed > 0
    }
}
