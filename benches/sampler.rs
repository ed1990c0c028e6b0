//! The paper's sampled collision graph side by side: `wireplan collide --method sampled
//! --samples 3`, the plain C sampler of `../shared/refsampler` (3 tips, OpenMP) when that
//! folder exists, and wireplan's exact graph, on the bundled bunny, the icosphere and a
//! generated quad sphere of 2,028 edges, at 80 mm. Runs are interleaved (exact, sampled,
//! C, then again) so load from other work falls on all three alike; the medians are
//! printed as a Markdown table with the ratios against the C sampler.
//!
//! `cargo bench --bench sampler [-- --runs N]` (3 runs by default). Both tools use 2
//! threads (`RAYON_NUM_THREADS`, `OMP_NUM_THREADS`). The C sampler is built from a copy
//! of `../shared/refsampler` and `../shared/contract` in a temporary folder (its script
//! compiles `kern.c` with gcc on first use); without `../shared` its columns are skipped
//! and the output says so. benches/README.md keeps the figures measured on the project's
//! machine.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

const THREADS: &str = "2";

fn write_obj(raw: &wireplan::RawMesh, path: &Path) {
    let mut s = String::new();
    for p in &raw.positions {
        s.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
    }
    for f in &raw.faces {
        s.push('f');
        for v in f {
            s.push_str(&format!(" {}", v + 1));
        }
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

/// CPU seconds of the children waited for so far (user + system, all their threads),
/// from /proc/self/stat (cutime, cstime); 0 where there is none.
fn children_cpu_seconds() -> f64 {
    let Ok(text) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    let Some(after) = text.rfind(')').map(|i| &text[i + 2..]) else { return 0.0 };
    let f: Vec<&str> = after.split_whitespace().collect();
    // Fields 16 and 17 of stat(5), counted from the state field (3) here.
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(13) + ticks(14)) / 100.0
}

/// One measurement: the tool's own graph time, the process's CPU time, edges and arcs.
#[derive(Clone, Copy)]
struct Run {
    graph_s: f64,
    cpu_s: f64,
    edges: u64,
    arcs: u64,
}

/// Runs `cmd`; its JSON output (the whole of it, or its last line) and its CPU seconds.
fn timed(mut cmd: Command) -> (Value, f64) {
    let cpu0 = children_cpu_seconds();
    let out = cmd.output().unwrap();
    let cpu = children_cpu_seconds() - cpu0;
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or("");
    let v = serde_json::from_str(&text).or_else(|_| serde_json::from_str(last)).unwrap_or_else(|e| panic!("no JSON in {text:?}: {e}"));
    (v, cpu)
}

fn wireplan(file: &Path, up: &str, method: &str) -> Run {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_wireplan"));
    cmd.env("RAYON_NUM_THREADS", THREADS).args(["collide", "--json", "-q", "--height", "80", "--up", up, "--method", method]);
    if method == "sampled" {
        cmd.args(["--samples", "3"]);
    }
    cmd.arg(file);
    let (v, cpu_s) = timed(cmd);
    Run { graph_s: v["millis"].as_f64().unwrap() / 1000.0, cpu_s, edges: v["nodes"].as_u64().unwrap(), arcs: v["arcs"].as_u64().unwrap() }
}

fn c_sampler(python: &str, script: &Path, file: &Path, up: &str) -> Run {
    let mut cmd = Command::new(python);
    cmd.env("OMP_NUM_THREADS", THREADS).arg(script).arg(file).args(["3", up]);
    let (v, cpu_s) = timed(cmd);
    Run { graph_s: v["seconds"].as_f64().unwrap(), cpu_s, edges: v["edges"].as_u64().unwrap(), arcs: v["arcs"].as_u64().unwrap() }
}

/// A writable copy of the C sampler (and the contract checker it imports) with its
/// library built, or why there is none.
fn c_sampler_copy(python: &str) -> Result<PathBuf, String> {
    let shared = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared");
    if !shared.join("refsampler/time_graph.py").exists() {
        return Err(format!("{} has no refsampler/time_graph.py", shared.display()));
    }
    let dir = std::env::temp_dir().join(format!("wireplan-bench-refsampler-{}", std::process::id()));
    for sub in ["refsampler", "contract"] {
        let to = dir.join(sub);
        std::fs::create_dir_all(&to).map_err(|e| format!("{}: {e}", to.display()))?;
        let from = shared.join(sub);
        for entry in std::fs::read_dir(&from).map_err(|e| format!("{}: {e}", from.display()))? {
            let entry = entry.map_err(|e| e.to_string())?;
            let name = entry.file_name();
            let (src, dst) = (entry.path(), to.join(&name));
            if src.is_file() && !name.to_string_lossy().ends_with(".so") {
                std::fs::copy(&src, &dst).map_err(|e| format!("{}: {e}", src.display()))?;
                let mut perm = std::fs::metadata(&dst).map_err(|e| e.to_string())?.permissions();
                #[allow(clippy::permissions_set_readonly_false)]
                perm.set_readonly(false);
                std::fs::set_permissions(&dst, perm).map_err(|e| e.to_string())?;
            }
        }
    }
    let script = dir.join("refsampler/time_graph.py");
    // The first run builds libkern.so (gcc -O3 -march=native -fopenmp); a tiny mesh.
    let tiny = dir.join("tiny.obj");
    write_obj(&wireplan::generate::quad_sphere(1, 10.0), &tiny);
    let out = Command::new(python).arg(&script).arg(&tiny).args(["3", "z"]).output().map_err(|e| format!("{python}: {e}"))?;
    if !out.status.success() {
        return Err(format!("the C sampler did not run: {}", String::from_utf8_lossy(&out.stderr)));
    }
    Ok(script)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let runs = args.iter().position(|a| a == "--runs").and_then(|i| args.get(i + 1)).and_then(|s| s.parse().ok()).unwrap_or(3usize).max(1);
    let python = std::env::var("WIREPLAN_PYTHON").unwrap_or_else(|_| "python3".into());
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes");
    let sphere = std::env::temp_dir().join(format!("wireplan-bench-quad-sphere-13-{}.obj", std::process::id()));
    write_obj(&wireplan::generate::quad_sphere(13, 1.0), &sphere);
    // (name, file, wireplan's --up, the C sampler's UP)
    let cases: Vec<(&str, PathBuf, &str, &str)> = vec![
        ("bunny_quad_im60", data.join("bunny_quad_im60.obj"), "+y", "y"),
        ("icosphere_642v", data.join("icosphere_642v.obj"), "+y", "y"),
        ("quad sphere n=13", sphere.clone(), "+z", "z"),
    ];
    let c = c_sampler_copy(&python);
    if let Err(why) = &c {
        println!("C sampler skipped: {why}");
    }
    println!("{runs} interleaved runs per tool, medians; graph time as each tool reports it, CPU = user + system of the whole process; {THREADS} threads each.");
    println!();
    println!("| mesh | edges | sampled graph (s) | C sampler graph (s) | exact graph (s) | C / sampled | C / exact | sampled CPU (s) | C CPU (s) | exact CPU (s) | sampled arcs | C arcs | exact arcs |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, file, up, c_up) in &cases {
        let (mut exact, mut sampled, mut reference) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..runs {
            exact.push(wireplan(file, up, "exact"));
            sampled.push(wireplan(file, up, "sampled"));
            if let Ok(script) = &c {
                reference.push(c_sampler(&python, script, file, c_up));
            }
        }
        let med = |v: &[Run], f: fn(&Run) -> f64| if v.is_empty() { f64::NAN } else { median(v.iter().map(f).collect()) };
        let graph = |r: &Run| r.graph_s;
        let cpu = |r: &Run| r.cpu_s;
        let (s, e, r) = (med(&sampled, graph), med(&exact, graph), med(&reference, graph));
        let edges = exact[0].edges;
        if let Some(r) = reference.first() {
            assert_eq!(r.edges, edges, "{name}: the C sampler read another edge count");
        }
        let c_cell = |x: f64, digits: usize| if x.is_nan() { "skipped".to_string() } else { format!("{x:.digits$}") };
        println!(
            "| {name} | {edges} | {s:.3} | {} | {e:.3} | {} | {} | {:.2} | {} | {:.2} | {} | {} | {} |",
            c_cell(r, 3),
            if r.is_nan() { "-".into() } else { format!("{:.1}x", r / s) },
            if r.is_nan() { "-".into() } else { format!("{:.1}x", r / e) },
            med(&sampled, cpu),
            c_cell(med(&reference, cpu), 2),
            med(&exact, cpu),
            sampled[0].arcs,
            reference.first().map_or("skipped".into(), |r| r.arcs.to_string()),
            exact[0].arcs,
        );
    }
    let _ = std::fs::remove_file(&sphere);
    if let Ok(script) = &c {
        if let Some(dir) = script.parent().and_then(Path::parent) {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}
