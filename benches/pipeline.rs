//! Whole-tool benchmark: collision graph (exact and the paper's 3-sample reference) and
//! the planning stages after it, on the shared meshes and a generated quad sphere, each
//! run as its own `wireplan` process so wall time and peak memory are its own.
//!
//! `cargo bench --bench pipeline` (add `-- --quick` to skip the reference mode on the
//! largest mesh). Results are printed as a Markdown table; benches/README.md keeps the
//! figures measured on the project's machine.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

mod measure;
use measure::write_obj;

fn wireplan() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wireplan"))
}

fn collide(file: &Path, up: &str, method: &str, extra: &[&str]) -> Value {
    let out = wireplan()
        .args(["collide", "--json", "-q", "--height", "80", "--up", up, "--method", method])
        .args(extra)
        .arg(file)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn plan_timings(file: &Path, up: &str) -> Value {
    let tmp = std::env::temp_dir().join(format!("wireplan-bench-{}.json", std::process::id()));
    let out = wireplan().args(["plan", "-q", "--timings", "--height", "80", "--up", up, "-o"]).arg(&tmp).arg(file).output().unwrap();
    assert!(out.status.code().is_some_and(|c| c == 0 || c == 3), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&std::fs::read(&tmp).unwrap()).unwrap();
    let _ = std::fs::remove_file(&tmp);
    v
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes");
    let sphere = std::env::temp_dir().join("wireplan-bench-quad-sphere.obj");
    write_obj(&wireplan::generate::quad_sphere(20, 1.0), &sphere);
    let cases: Vec<(&str, PathBuf, &str)> = vec![
        ("bunny_quad_im60", data.join("bunny_quad_im60.obj"), "+y"),
        ("icosphere_642v", data.join("icosphere_642v.obj"), "+y"),
        ("quad sphere n=20", sphere.clone(), "+z"),
    ];
    println!("| mesh | edges | exact best of 5 (s) | exact median (s) | exact peak MiB | arcs | reference 3-sample (s) | speed-up (best) |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut sizes = Vec::new();
    for (name, file, up) in &cases {
        let mut times = Vec::new();
        let mut last = Value::Null;
        for _ in 0..5 {
            let v = collide(file, up, "exact", &[]);
            times.push(v["millis"].as_f64().unwrap() / 1000.0);
            last = v;
        }
        times.sort_by(f64::total_cmp);
        let (best, median) = (times[0], times[times.len() / 2]);
        let edges = last["nodes"].as_u64().unwrap();
        let peak = last["peak_memory_bytes"].as_f64().unwrap_or(0.0) / (1u64 << 20) as f64;
        let reference = if quick && edges > 2500 {
            None
        } else {
            Some(collide(file, up, "sampled", &["--samples", "3"])["millis"].as_f64().unwrap() / 1000.0)
        };
        let (rs, sp) = match reference {
            Some(r) => (format!("{r:.2}"), format!("{:.1}x", r / best)),
            None => ("skipped (--quick)".into(), "-".into()),
        };
        println!("| {name} | {edges} | {best:.3} | {median:.3} | {peak:.0} | {} | {rs} | {sp} |", last["arcs"]);
        sizes.push((edges as f64, median));
    }
    for w in sizes.windows(2) {
        let k = (w[1].1 / w[0].1).ln() / (w[1].0 / w[0].0).ln();
        println!("cost exponent (medians) {:.0} → {:.0} edges: {k:.2}", w[0].0, w[1].0);
    }
    println!();
    println!("| mesh | status | peel ms | prune ms | order ms | orient ms | plan after graph ms |");
    println!("|---|---|---|---|---|---|---|");
    for (name, file, up) in &cases {
        let s = plan_timings(file, up);
        let t = &s["stats"]["timings_ms"];
        let after = t["plan_total"].as_f64().unwrap_or(0.0);
        println!("| {name} | {} | {} | {} | {} | {} | {after:.0} |", s["status"].as_str().unwrap_or("?"), t["peel"], t["prune"], t["order"], t["orient"]);
    }
}
