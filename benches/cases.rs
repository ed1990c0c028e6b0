//! The meshes of the success benchmark, shared by `benches/success.rs` and
//! `benches/strips.rs`: generated meshes and the shared meshes, each with its up axis and
//! height. Plans nothing.

use wireplan::generate as g;
use wireplan::{RawMesh, UpAxis};

/// (name, mesh, up axis, height mm or the mesh's own units).
pub fn cases() -> Vec<(String, RawMesh, UpAxis, Option<f64>)> {
    let mut v: Vec<(String, RawMesh, UpAxis, Option<f64>)> = Vec::new();
    let mut add = |name: &str, raw: RawMesh, h: Option<f64>| v.push((name.to_string(), raw, UpAxis::PosZ, h));
    add("tetrahedron", g::tetrahedron(30.0), Some(80.0));
    add("cube with blind hole", g::cube_with_blind_hole(4, 1, 2, 10.0), None);
    add("woven sticks", g::woven_sticks(2.0), None);
    for n in [3, 4, 6, 8] {
        add(&format!("quad sphere n={n}"), g::quad_sphere(n, 40.0), Some(80.0));
    }
    for (r, t, nu, nv) in [(20.0, 8.0, 16, 8), (20.0, 6.0, 24, 8)] {
        add(&format!("torus flat {nu}x{nv}"), g::torus(r, t, nu, nv, false), Some(30.0));
    }
    for (r, t, nu, nv) in [(20.0, 8.0, 16, 8), (25.0, 6.0, 24, 10)] {
        add(&format!("torus standing {nu}x{nv}"), g::torus(r, t, nu, nv, true), Some(80.0));
    }
    for (r, h, nu, nv) in [(15.0, 40.0, 12, 6), (20.0, 30.0, 16, 5), (10.0, 50.0, 8, 8)] {
        add(&format!("tube {nu}x{nv}"), g::tube(r, h, nu, nv), None);
    }
    for (r, h, n, rings, hole) in [(15.0, 40.0, 12, 6, 2), (20.0, 40.0, 16, 8, 3)] {
        add(&format!("cylinder with hole {n}x{rings}"), g::cylinder_with_hole(r, h, n, rings, hole), None);
    }
    for (nu, nv) in [(24, 12), (32, 16)] {
        add(&format!("klein bottle {nu}x{nv}"), g::klein_bottle(8.0, nu, nv), Some(80.0));
    }
    for (nu, nv) in [(48, 6), (60, 8)] {
        add(&format!("trefoil {nu}x{nv}"), g::trefoil(8.0, 3.0, nu, nv), Some(60.0));
    }
    for (nx, ny, cell, amp) in [(8, 8, 8.0, 20.0), (10, 10, 6.0, 25.0), (12, 6, 7.0, 15.0)] {
        add(&format!("wavy grid {nx}x{ny}"), g::wavy_grid(nx, ny, cell, amp), None);
    }
    for seed in 1..=5 {
        add(&format!("random polygon mesh #{seed}"), g::random_polygon_mesh(seed, 8, 8.0, 0.4, 0.3), None);
    }
    for seed in 1..=4 {
        add(&format!("random lattice #{seed}"), g::random_lattice(seed, 40, 50.0, 3), None);
    }
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/meshes/");
    for name in ["bunny_quad_im60", "blub_control_mesh", "bunny_tri_200f", "spot_control_mesh", "penguin_control_mesh", "fandisk_quad_im100", "bunny_tri_iso", "icosphere_642v"] {
        let path = format!("{data}{name}.obj");
        let (raw, _) = wireplan::io::read_mesh(std::path::Path::new(&path), &Default::default()).unwrap();
        v.push((name.to_string(), raw, UpAxis::PosY, Some(80.0)));
    }
    v
}
