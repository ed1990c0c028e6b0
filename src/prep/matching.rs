//! Maximum-cardinality matching in a general graph: Edmonds' blossom algorithm grows a
//! given matching by augmenting paths, one breadth-first search per unmatched vertex.
//! Knows nothing of meshes or weights; the caller's matching is its starting point.

use std::collections::VecDeque;

/// No partner.
pub(crate) const NONE: usize = usize::MAX;

/// Grows `mate` (symmetric: `mate[mate[v]] == v`, [`NONE`] when unmatched) along
/// augmenting paths of the graph `adj` (undirected, both directions listed) until no
/// unmatched vertex has one, or a search visits more than `budget` vertices (that vertex
/// is then left as it is). Roots are tried in index order, so the result is
/// deterministic. Returns how many augmentations were made.
pub(crate) fn augment(adj: &[Vec<usize>], mate: &mut [usize], budget: usize) -> usize {
    let n = adj.len().min(mate.len());
    let mut s = Search::new(n);
    let mut count = 0;
    for root in 0..n {
        if mate[root] != NONE || adj[root].is_empty() {
            continue;
        }
        if let Some(end) = s.find_path(adj, mate, root, budget) {
            // Flip the path end → root.
            let mut v = end;
            let mut steps = 0;
            while v != NONE && steps <= n {
                let pv = s.parent(v);
                if pv == NONE {
                    break;
                }
                let next = mate[pv];
                mate[v] = pv;
                mate[pv] = v;
                v = next;
                steps += 1;
            }
            count += 1;
        }
    }
    count
}

/// The per-search arrays, reset lazily by a generation stamp so one search costs only
/// what it visits.
struct Search {
    generation: u32,
    stamp: Vec<u32>,
    used: Vec<bool>,
    parent: Vec<usize>,
    base: Vec<usize>,
    touched: Vec<usize>,
    mark_generation: u32,
    mark: Vec<u32>,
    blossom_generation: u32,
    blossom: Vec<u32>,
    queue: VecDeque<usize>,
}

impl Search {
    fn new(n: usize) -> Search {
        Search {
            generation: 0,
            stamp: vec![0; n],
            used: vec![false; n],
            parent: vec![NONE; n],
            base: (0..n).collect(),
            touched: Vec::new(),
            mark_generation: 0,
            mark: vec![0; n],
            blossom_generation: 0,
            blossom: vec![0; n],
            queue: VecDeque::new(),
        }
    }
    fn touch(&mut self, v: usize) {
        if self.stamp[v] != self.generation {
            self.stamp[v] = self.generation;
            self.used[v] = false;
            self.parent[v] = NONE;
            self.base[v] = v;
            self.touched.push(v);
        }
    }
    fn parent(&self, v: usize) -> usize {
        if self.stamp[v] == self.generation { self.parent[v] } else { NONE }
    }
    fn base_of(&self, v: usize) -> usize {
        if self.stamp[v] == self.generation { self.base[v] } else { v }
    }
    fn is_used(&self, v: usize) -> bool {
        self.stamp[v] == self.generation && self.used[v]
    }
    fn set_used(&mut self, v: usize) {
        self.touch(v);
        self.used[v] = true;
    }
    fn set_parent(&mut self, v: usize, p: usize) {
        self.touch(v);
        self.parent[v] = p;
    }

    /// The base of the blossom closed by the arc a–b: the lowest common ancestor of their
    /// bases in the alternating tree. `None` if the tree is inconsistent (never expected).
    fn lca(&mut self, mate: &[usize], mut a: usize, mut b: usize) -> Option<usize> {
        self.mark_generation = self.mark_generation.wrapping_add(1);
        if self.mark_generation == 0 {
            self.mark.iter_mut().for_each(|m| *m = 0);
            self.mark_generation = 1;
        }
        let limit = 2 * self.mark.len() + 2;
        for _ in 0..limit {
            a = self.base_of(a);
            self.mark[a] = self.mark_generation;
            if mate[a] == NONE {
                break;
            }
            a = self.parent(mate[a]);
            if a == NONE {
                return None;
            }
        }
        for _ in 0..limit {
            b = self.base_of(b);
            if self.mark[b] == self.mark_generation {
                return Some(b);
            }
            if mate[b] == NONE {
                return None;
            }
            b = self.parent(mate[b]);
            if b == NONE {
                return None;
            }
        }
        None
    }

    /// Marks the blossom path from `v` up to base `b`, pointing parents towards `child`.
    fn mark_path(&mut self, mate: &[usize], mut v: usize, b: usize, mut child: usize) -> bool {
        let limit = 2 * self.mark.len() + 2;
        for _ in 0..limit {
            if self.base_of(v) == b {
                return true;
            }
            let m = mate[v];
            if m == NONE {
                return false;
            }
            let bv = self.base_of(v);
            let bm = self.base_of(m);
            self.blossom[bv] = self.blossom_generation;
            self.blossom[bm] = self.blossom_generation;
            self.set_parent(v, child);
            child = m;
            v = self.parent(m);
            if v == NONE {
                return false;
            }
        }
        false
    }

    /// Breadth-first search for an augmenting path from `root`; returns its other end.
    fn find_path(&mut self, adj: &[Vec<usize>], mate: &[usize], root: usize, budget: usize) -> Option<usize> {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.iter_mut().for_each(|s| *s = 0);
            self.generation = 1;
        }
        self.touched.clear();
        self.queue.clear();
        self.set_used(root);
        self.queue.push_back(root);
        let mut visited = 0usize;
        while let Some(v) = self.queue.pop_front() {
            visited += 1;
            if visited > budget {
                return None;
            }
            for &to in &adj[v] {
                if to >= self.stamp.len() {
                    continue;
                }
                if self.base_of(v) == self.base_of(to) || mate[v] == to {
                    continue;
                }
                let to_outer = to == root || (mate[to] != NONE && self.parent(mate[to]) != NONE);
                if to_outer {
                    let cur = self.lca(mate, v, to)?;
                    self.blossom_generation = self.blossom_generation.wrapping_add(1);
                    if self.blossom_generation == 0 {
                        self.blossom.iter_mut().for_each(|b| *b = 0);
                        self.blossom_generation = 1;
                    }
                    if !self.mark_path(mate, v, cur, to) || !self.mark_path(mate, to, cur, v) {
                        return None;
                    }
                    for k in 0..self.touched.len() {
                        let i = self.touched[k];
                        if self.blossom[self.base_of(i)] == self.blossom_generation {
                            self.base[i] = cur;
                            if !self.is_used(i) {
                                self.used[i] = true;
                                self.queue.push_back(i);
                            }
                        }
                    }
                } else if self.parent(to) == NONE {
                    self.set_parent(to, v);
                    if mate[to] == NONE {
                        return Some(to);
                    }
                    let m = mate[to];
                    self.set_used(m);
                    self.queue.push_back(m);
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_max(n: usize, edges: &[(usize, usize)]) -> usize {
        fn go(i: usize, edges: &[(usize, usize)], used: &mut Vec<bool>) -> usize {
            if i == edges.len() {
                return 0;
            }
            let mut best = go(i + 1, edges, used);
            let (a, b) = edges[i];
            if !used[a] && !used[b] {
                used[a] = true;
                used[b] = true;
                best = best.max(1 + go(i + 1, edges, used));
                used[a] = false;
                used[b] = false;
            }
            best
        }
        go(0, edges, &mut vec![false; n])
    }

    fn check(n: usize, edges: &[(usize, usize)], start: &[(usize, usize)]) {
        let mut adj = vec![Vec::new(); n];
        for &(a, b) in edges {
            adj[a].push(b);
            adj[b].push(a);
        }
        let mut mate = vec![NONE; n];
        for &(a, b) in start {
            mate[a] = b;
            mate[b] = a;
        }
        augment(&adj, &mut mate, usize::MAX);
        for v in 0..n {
            if mate[v] != NONE {
                assert_eq!(mate[mate[v]], v);
                assert!(adj[v].contains(&mate[v]), "matched along a non-edge");
            }
        }
        let size = mate.iter().filter(|m| **m != NONE).count() / 2;
        assert_eq!(size, brute_max(n, edges), "{edges:?} from {start:?}");
    }

    #[test]
    fn odd_cycles_need_blossoms() {
        // A triangle with a tail on each corner: perfect matching through the blossom.
        let e = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 4), (2, 5)];
        check(6, &e, &[(0, 1)]);
        // Two pentagons joined by an edge, started from a bad matching.
        let e = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 0), (5, 6), (6, 7), (7, 8), (8, 9), (9, 5), (4, 5)];
        check(10, &e, &[(0, 1), (2, 3), (6, 7), (8, 9)]);
    }

    #[test]
    fn matches_brute_force_on_random_graphs() {
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        for _ in 0..300 {
            let n = 2 + (next() % 9) as usize;
            let mut edges = Vec::new();
            for a in 0..n {
                for b in a + 1..n {
                    if next() % 100 < 35 {
                        edges.push((a, b));
                    }
                }
            }
            // A greedy start in a random order.
            let mut start = Vec::new();
            let mut used = vec![false; n];
            for &(a, b) in edges.iter().rev() {
                if !used[a] && !used[b] && next() % 2 == 0 {
                    used[a] = true;
                    used[b] = true;
                    start.push((a, b));
                }
            }
            check(n, &edges, &start);
            check(n, &edges, &[]);
        }
    }

    #[test]
    fn budget_stops_a_search_without_changing_the_matching() {
        let e: Vec<(usize, usize)> = (0..9).map(|i| (i, i + 1)).collect();
        let mut adj = vec![Vec::new(); 10];
        for &(a, b) in &e {
            adj[a].push(b);
            adj[b].push(a);
        }
        let mut mate = vec![NONE; 10];
        for i in (1..9).step_by(2) {
            mate[i] = i + 1;
            mate[i + 1] = i;
        }
        let before = mate.clone();
        assert_eq!(augment(&adj, &mut mate, 2), 0);
        assert_eq!(mate, before);
        assert_eq!(augment(&adj, &mut mate, usize::MAX), 1);
    }
}
