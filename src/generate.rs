//! Generated test meshes (the paper's figures and parametric shapes), as [`RawMesh`]es in
//! millimetres with +z up, and the named [`Example`]s `wireplan example` writes. Used by
//! tests and benchmarks; reads and writes no files.

use std::collections::BTreeSet;

use glam::DVec3;

use crate::mesh::RawMesh;

/// The examples `wireplan example` writes, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Example {
    /// `tetrahedron`: Figure 5, edge 30 mm.
    Tetrahedron,
    /// `cube-hole`: Figure 11, a cube with a blind hole.
    CubeHole,
    /// `woven-sticks`: Figure 7, sticks that block each other in a cycle.
    WovenSticks,
    /// `quad-sphere`: a quad sphere of radius 40 mm.
    QuadSphere,
}

impl Example {
    /// Every example, in the order the help lists them.
    pub const ALL: [Example; 4] = [Example::Tetrahedron, Example::CubeHole, Example::WovenSticks, Example::QuadSphere];
    /// Their names, in the same order.
    pub const NAMES: [&'static str; 4] = ["tetrahedron", "cube-hole", "woven-sticks", "quad-sphere"];

    /// The example's name.
    pub fn name(self) -> &'static str {
        Example::NAMES[Example::ALL.iter().position(|e| *e == self).unwrap_or(0)]
    }

    /// The example's mesh.
    pub fn mesh(self) -> RawMesh {
        match self {
            Example::Tetrahedron => tetrahedron(30.0),
            Example::CubeHole => cube_with_blind_hole(4, 1, 2, 10.0),
            Example::WovenSticks => woven_sticks(2.0),
            Example::QuadSphere => quad_sphere(8, 40.0),
        }
    }
}

/// Reads an example's name.
impl std::str::FromStr for Example {
    type Err = String;

    fn from_str(s: &str) -> Result<Example, String> {
        Example::NAMES.iter().position(|n| *n == s).map(|i| Example::ALL[i]).ok_or_else(|| format!("`{s}` is not an example ({})", Example::NAMES.join(", ")))
    }
}

/// A regular tetrahedron with edge `size` standing on one face (the paper's Figure 5).
pub fn tetrahedron(size: f64) -> RawMesh {
    let h = size * (2.0f64 / 3.0).sqrt();
    let r = size / 3f64.sqrt();
    let base: Vec<DVec3> = (0..3)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 3.0;
            DVec3::new(r * a.cos(), r * a.sin(), 0.0)
        })
        .collect();
    RawMesh {
        positions: vec![base[0], base[1], base[2], DVec3::new(0.0, 0.0, h)],
        faces: vec![vec![0, 2, 1], vec![0, 1, 3], vec![1, 2, 3], vec![2, 0, 3]],
        ..RawMesh::default()
    }
}

/// The boundary of a set of unit voxels (scaled by `cell` mm) as quads, welded later.
fn voxel_surface(solid: &BTreeSet<(i32, i32, i32)>, cell: f64) -> RawMesh {
    let mut raw = RawMesh::default();
    let dirs = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)];
    for &(x, y, z) in solid {
        for &(dx, dy, dz) in &dirs {
            if solid.contains(&(x + dx, y + dy, z + dz)) {
                continue;
            }
            // Face corners, counter-clockwise seen from outside.
            let c = DVec3::new(x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5);
            let n = DVec3::new(dx as f64, dy as f64, dz as f64);
            let (u, v) = if dx != 0 { (DVec3::Y, DVec3::Z) } else if dy != 0 { (DVec3::Z, DVec3::X) } else { (DVec3::X, DVec3::Y) };
            let (u, v) = if (u.cross(v)).dot(n) > 0.0 { (u, v) } else { (v, u) };
            let base = raw.positions.len();
            for (su, sv) in [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)] {
                raw.positions.push((c + n * 0.5 + u * su + v * sv) * cell);
            }
            raw.faces.push(vec![base, base + 1, base + 2, base + 3]);
        }
    }
    raw
}

/// A cube of `n`³ cells of `cell` mm with a blind square hole of `hole`² cells, `depth`
/// cells deep, in the middle of its top face (the paper's Figure 11), as a quad mesh.
pub fn cube_with_blind_hole(n: i32, hole: i32, depth: i32, cell: f64) -> RawMesh {
    let lo = (n - hole) / 2;
    let mut solid = BTreeSet::new();
    for x in 0..n {
        for y in 0..n {
            for z in 0..n {
                let in_hole = x >= lo && x < lo + hole && y >= lo && y < lo + hole && z >= n - depth;
                if !in_hole {
                    solid.insert((x, y, z));
                }
            }
        }
    }
    voxel_surface(&solid, cell)
}

/// A quad sphere of radius `radius`: a cube with `n × n` quads per face projected onto the
/// sphere (6n² quads, 12n² edges).
pub fn quad_sphere(n: usize, radius: f64) -> RawMesh {
    let mut raw = RawMesh::default();
    let n = n.max(1);
    let faces: [(DVec3, DVec3, DVec3); 6] = [
        (DVec3::X, DVec3::Y, DVec3::Z),
        (-DVec3::X, DVec3::Z, DVec3::Y),
        (DVec3::Y, DVec3::Z, DVec3::X),
        (-DVec3::Y, DVec3::X, DVec3::Z),
        (DVec3::Z, DVec3::X, DVec3::Y),
        (-DVec3::Z, DVec3::Y, DVec3::X),
    ];
    for (normal, u, v) in faces {
        let base = raw.positions.len();
        for j in 0..=n {
            for i in 0..=n {
                let a = (i as f64 / n as f64 * 2.0 - 1.0) * std::f64::consts::FRAC_PI_4;
                let b = (j as f64 / n as f64 * 2.0 - 1.0) * std::f64::consts::FRAC_PI_4;
                let p = normal + u * a.tan() + v * b.tan();
                raw.positions.push(p.normalize() * radius);
            }
        }
        for j in 0..n {
            for i in 0..n {
                let at = |i: usize, j: usize| base + j * (n + 1) + i;
                raw.faces.push(vec![at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
    }
    raw
}

/// Three sticks woven in a cycle, each passing `gap` mm over the next (the paper's
/// Figure 7), on vertical posts from the platform at their ends.
pub fn woven_sticks(gap: f64) -> RawMesh {
    let mut raw = RawMesh::default();
    let h = 4.0;
    let r = 8.0;
    let corner = |k: usize| {
        let a = std::f64::consts::TAU * k as f64 / 3.0;
        DVec3::new(r * a.cos(), r * a.sin(), 0.0)
    };
    for k in 0..3 {
        // Stick k runs along the triangle side from corner k-1 to corner k, extended by
        // its own length each way; over stick k+1 at corner k, under stick k-1 at k-1.
        let (a, b) = (corner((k + 2) % 3), corner(k));
        let d = b - a;
        let at = |t: f64| {
            let p = a + d * t;
            // Height: h - gap/2 at corner k-1 (t = 0), h + gap/2 at corner k (t = 1).
            DVec3::new(p.x, p.y, h - gap / 2.0 + gap * t)
        };
        let p0 = at(-0.6);
        let p1 = at(1.6);
        let base = raw.positions.len();
        raw.positions.extend([p0, p1, DVec3::new(p0.x, p0.y, 0.0), DVec3::new(p1.x, p1.y, 0.0)]);
        raw.lines.extend([[base, base + 1], [base + 2, base], [base + 3, base + 1]]);
    }
    raw
}

/// A quad mesh of a parametric surface `f(u, v)` over `[0, 1]²` with `nu × nv` cells;
/// `wrap_u` / `wrap_v` join the last row to the first (the seam is welded later).
pub fn parametric(nu: usize, nv: usize, wrap_u: bool, wrap_v: bool, f: impl Fn(f64, f64) -> DVec3) -> RawMesh {
    let (nu, nv) = (nu.max(1), nv.max(1));
    let cu = if wrap_u { nu } else { nu + 1 };
    let cv = if wrap_v { nv } else { nv + 1 };
    let mut raw = RawMesh::default();
    for j in 0..cv {
        for i in 0..cu {
            raw.positions.push(f(i as f64 / nu as f64, j as f64 / nv as f64));
        }
    }
    for j in 0..nv {
        for i in 0..nu {
            let at = |i: usize, j: usize| (j % cv) * cu + (i % cu);
            raw.faces.push(vec![at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    raw
}

/// A torus with major radius `r_major` and tube radius `r_minor`, axis `+z` (lying flat),
/// or standing on its rim when `standing`.
pub fn torus(r_major: f64, r_minor: f64, nu: usize, nv: usize, standing: bool) -> RawMesh {
    let tau = std::f64::consts::TAU;
    parametric(nu, nv, true, true, |u, v| {
        let (a, b) = (tau * u, tau * v);
        let p = DVec3::new((r_major + r_minor * b.cos()) * a.cos(), (r_major + r_minor * b.cos()) * a.sin(), r_minor * b.sin());
        if standing { DVec3::new(p.x, p.z, p.y) } else { p }
    })
}

/// An open tube (a cylinder without caps), `+z` up.
pub fn tube(radius: f64, height: f64, nu: usize, nv: usize) -> RawMesh {
    let tau = std::f64::consts::TAU;
    parametric(nu, nv, true, false, |u, v| DVec3::new(radius * (tau * u).cos(), radius * (tau * u).sin(), height * v))
}

/// A closed cylinder of `n`-gon section with `rings` bands and a square hole through its
/// side (the band cells `hole` around u = 0 removed on the middle rings), caps as n-gons.
pub fn cylinder_with_hole(radius: f64, height: f64, n: usize, rings: usize, hole: usize) -> RawMesh {
    let mut raw = tube(radius, height, n, rings);
    let mid = rings / 2;
    let (nu, cu) = (n, n);
    let _ = nu;
    raw.faces.retain(|f| {
        let j = f[0] / cu;
        let i = f[0] % cu;
        !(hole > 0 && (j + 1 == mid || j == mid) && i < hole)
    });
    raw.faces.push((0..n).rev().collect());
    raw.faces.push((0..n).map(|i| rings * cu + i).collect());
    raw
}

/// A Klein bottle (the "figure-8" immersion), `nu × nv` quads, standing on +z.
pub fn klein_bottle(scale: f64, nu: usize, nv: usize) -> RawMesh {
    let tau = std::f64::consts::TAU;
    parametric(nu, nv, true, true, |u, v| {
        let (a, b) = (tau * u, tau * v);
        let r = 2.0;
        let x = (r + (a / 2.0).cos() * b.sin() - (a / 2.0).sin() * (2.0 * b).sin()) * a.cos();
        let y = (r + (a / 2.0).cos() * b.sin() - (a / 2.0).sin() * (2.0 * b).sin()) * a.sin();
        let z = (a / 2.0).sin() * b.sin() + (a / 2.0).cos() * (2.0 * b).sin();
        DVec3::new(x, z, y) * scale
    })
}

/// A tube of radius `r` around a trefoil knot, `nu` segments along the knot and `nv`
/// around the tube.
pub fn trefoil(scale: f64, r: f64, nu: usize, nv: usize) -> RawMesh {
    let tau = std::f64::consts::TAU;
    let curve = |t: f64| DVec3::new(t.sin() + 2.0 * (2.0 * t).sin(), t.cos() - 2.0 * (2.0 * t).cos(), -(3.0 * t).sin()) * scale;
    parametric(nu, nv, true, true, move |u, v| {
        let t = tau * u;
        let p = curve(t);
        let tangent = (curve(t + 1e-4) - curve(t - 1e-4)).normalize();
        let side = tangent.cross(DVec3::Z).normalize_or(DVec3::X);
        let normal = side.cross(tangent);
        let a = tau * v;
        p + (side * a.cos() + normal * a.sin()) * r
    })
}

/// A height-field grid `nx × ny` of `cell` mm over z = `base` + `amp`·sin·cos, with the
/// borders pulled down to the platform so it stands on its rim.
pub fn wavy_grid(nx: usize, ny: usize, cell: f64, amp: f64) -> RawMesh {
    let (w, h) = (nx as f64 * cell, ny as f64 * cell);
    parametric(nx, ny, false, false, |u, v| {
        let dome = (std::f64::consts::PI * u).sin() * (std::f64::consts::PI * v).sin();
        DVec3::new(u * w, v * h, amp * dome * (1.0 + 0.3 * (6.0 * u).sin()))
    })
}

/// A quad grid with every interior vertex moved by up to `jitter` of a cell, seeded and
/// deterministic; `tri` splits a seeded share of the quads into triangles.
pub fn random_polygon_mesh(seed: u64, n: usize, cell: f64, jitter: f64, tri: f64) -> RawMesh {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut raw = wavy_grid(n, n, cell, 0.6 * n as f64 * cell);
    let cu = n + 1;
    for (k, p) in raw.positions.iter_mut().enumerate() {
        let (i, j) = (k % cu, k / cu);
        if i > 0 && j > 0 && i < n && j < n {
            p.x += (rnd() - 0.5) * jitter * cell;
            p.y += (rnd() - 0.5) * jitter * cell;
            p.z += (rnd() - 0.5) * jitter * cell;
        }
    }
    let mut faces = Vec::new();
    for f in raw.faces.drain(..) {
        if rnd() < tri {
            faces.push(vec![f[0], f[1], f[2]]);
            faces.push(vec![f[0], f[2], f[3]]);
        } else {
            faces.push(f);
        }
    }
    raw.faces = faces;
    raw
}

/// A random lattice: `n` points in a box `size` mm, each joined to its `k` nearest
/// neighbours, seeded; the lowest points rest on the platform.
pub fn random_lattice(seed: u64, n: usize, size: f64, k: usize) -> RawMesh {
    let mut s = seed.wrapping_mul(0xD1B5_4A32_D192_ED03) | 1;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let pts: Vec<DVec3> = (0..n).map(|_| DVec3::new(rnd() * size, rnd() * size, rnd() * size)).collect();
    let mut lines = Vec::new();
    for (i, p) in pts.iter().enumerate() {
        let mut by: Vec<(f64, usize)> = pts.iter().enumerate().filter(|(j, _)| *j != i).map(|(j, q)| (p.distance(*q), j)).collect();
        by.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(_, j) in by.iter().take(k) {
            lines.push([i.min(j), i.max(j)]);
        }
    }
    RawMesh { positions: pts, lines, ..RawMesh::default() }
}
