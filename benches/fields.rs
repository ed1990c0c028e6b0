//! The guiding fields of the contour ordering compared on the shared meshes at 80 mm:
//! status, strips (fewer is smoother printing), total rotation and contour iterations.
//!
//! `cargo bench --bench fields` prints a Markdown table; README.md keeps the figures.

use wireplan::collide::{collide, CollideOptions};
use wireplan::pipeline::{self, Input, LoadOptions};
use wireplan::plan::{plan, Field, PlanOptions};
use wireplan::Printer;

fn main() {
    let p = Printer::default();
    let dirs = p.orientations();
    let fields = [Field::Height, Field::Geodesic, Field::Direction([1.0, 0.0, 1.0])];
    println!("| mesh | field | status | strips | total rotation (deg) | contour iterations |");
    println!("|---|---|---|---|---|---|");
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/meshes/");
    for name in ["bunny_quad_im60", "blub_control_mesh", "bunny_tri_200f", "spot_control_mesh", "penguin_control_mesh", "fandisk_quad_im100", "bunny_tri_iso", "icosphere_642v"] {
        let path = format!("{data}{name}.obj");
        let mesh = pipeline::load(Input::File(std::path::Path::new(&path)), &LoadOptions { height_mm: Some(80.0), ..Default::default() }).unwrap().mesh;
        let g = collide(&mesh, &p, &dirs, &CollideOptions::default()).unwrap();
        for f in fields {
            let s = plan(&mesh, &p, &dirs, &g, &PlanOptions { field: f, ..PlanOptions::default() });
            assert!(wireplan::check::check_schedule(&s).valid || s.status != wireplan::Status::Complete);
            println!("| {name} | {} | {} | {} | {} | {} |", f.name(), s.status, s.stats.strips.unwrap_or(0), s.stats.total_rotation_deg.unwrap_or(0.0), s.stats.contour_iterations.unwrap_or(0));
        }
    }
}
