//! Generated test meshes (the paper's figures and parametric shapes), as [`RawMesh`]es in
//! millimetres with +z up. Used by tests and benchmarks; reads and writes no files.

use std::collections::BTreeSet;

use glam::DVec3;

use crate::mesh::RawMesh;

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
