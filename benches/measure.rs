//! What the process benchmarks share: the CPU time of the children waited for, the median,
//! a generated mesh written as OBJ, and the plain C sampler of `../shared/refsampler` run
//! as its `time_graph.py` runs it. Included by the benches that use it (`mod measure;`);
//! each uses what it needs.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

/// CPU seconds of the children waited for so far (user + system, all their threads),
/// from /proc/self/stat (cutime, cstime); 0 where there is none.
pub fn children_cpu_seconds() -> f64 {
    let Ok(text) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    let Some(after) = text.rfind(')').map(|i| &text[i + 2..]) else { return 0.0 };
    let f: Vec<&str> = after.split_whitespace().collect();
    // Fields 16 and 17 of stat(5), counted from the state field (3) here.
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(13) + ticks(14)) / 100.0
}

/// The middle value (the upper one of an even count).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Writes `raw` as OBJ, as it is (positions and faces, no welding).
pub fn write_obj(raw: &wireplan::RawMesh, path: &Path) {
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

/// Threads each tool runs with (`RAYON_NUM_THREADS`, `OMP_NUM_THREADS`): the machine's
/// 2 cores.
pub const THREADS: &str = "2";

/// Writes `raw` welded (the C sampler reads the OBJ's faces as they are, wireplan welds
/// them: both must see the same edges).
pub fn write_welded_obj(raw: wireplan::RawMesh, path: &Path) {
    let (mesh, _) = wireplan::WireMesh::try_new(raw).unwrap();
    write_obj(&wireplan::RawMesh { positions: mesh.vertices().to_vec(), faces: mesh.faces().to_vec(), ..wireplan::RawMesh::default() }, path);
}

/// One measurement: the tool's own graph time, the process's CPU time, edges and arcs.
#[derive(Clone, Copy)]
pub struct Run {
    pub graph_s: f64,
    pub cpu_s: f64,
    pub edges: u64,
    pub arcs: u64,
}

/// Runs `cmd`; its JSON output (the whole of it, or its last line) and its CPU seconds.
pub fn timed(mut cmd: Command) -> (Value, f64) {
    let cpu0 = children_cpu_seconds();
    let out = cmd.output().unwrap();
    let cpu = children_cpu_seconds() - cpu0;
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or("");
    let v = serde_json::from_str(&text).or_else(|_| serde_json::from_str(last)).unwrap_or_else(|e| panic!("no JSON in {text:?}: {e}"));
    (v, cpu)
}

/// This build's collision graph of `file` (`wireplan collide`, `method` exact or sampled
/// with 3 samples), the model `up` and `height` mm tall.
pub fn wireplan_graph(file: &Path, up: &str, height: f64, method: &str) -> Run {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_wireplan"));
    let height = format!("{height}");
    cmd.env("RAYON_NUM_THREADS", THREADS).args(["collide", "--json", "-q", "--height", &height, "--up", up, "--method", method]);
    if method == "sampled" {
        cmd.args(["--samples", "3"]);
    }
    cmd.arg(file);
    let (v, cpu_s) = timed(cmd);
    Run { graph_s: v["millis"].as_f64().unwrap() / 1000.0, cpu_s, edges: v["nodes"].as_u64().unwrap(), arcs: v["arcs"].as_u64().unwrap() }
}

/// The C sampler as its `time_graph.py` runs it, the model scaled to `height` mm: at 80 mm
/// the script itself; at other heights the same calls with `peel.place`'s height argument
/// (the script fixes 80 mm).
pub fn c_sampler(python: &str, script: &Path, file: &Path, up: &str, height: f64) -> Run {
    let mut cmd = Command::new(python);
    cmd.env("OMP_NUM_THREADS", THREADS);
    if height == 80.0 {
        cmd.arg(script).arg(file).args(["3", up]);
    } else {
        let dir = script.parent().unwrap().display().to_string();
        let code = format!(
            "import json, sys, time; sys.path.insert(0, {dir:?}); import peel\n\
             pf = peel.Profile(30.0, 15.0, 15.0, 150.0, 1.0, 'P0')\n\
             V0, E = peel.load_obj(sys.argv[1]); V = peel.place(V0, sys.argv[2], {height:?}); D = peel.orientations(305)\n\
             t0 = time.time(); G = peel.build_graph_c(V, E, D, pf, ntips=3); t1 = time.time()\n\
             print(json.dumps({{'edges': len(E), 'tips': 3, 'arcs': int(len(G['bits'])), 'seconds': round(t1 - t0, 3)}}))"
        );
        cmd.args(["-c", &code]).arg(file).arg(up);
    }
    let (v, cpu_s) = timed(cmd);
    Run { graph_s: v["seconds"].as_f64().unwrap(), cpu_s, edges: v["edges"].as_u64().unwrap(), arcs: v["arcs"].as_u64().unwrap() }
}

/// A writable copy of the C sampler (and the contract checker it imports) with its
/// library built, or why there is none.
pub fn c_sampler_copy(python: &str) -> Result<PathBuf, String> {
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
    write_welded_obj(wireplan::generate::quad_sphere(1, 10.0), &tiny);
    let out = Command::new(python).arg(&script).arg(&tiny).args(["3", "z"]).output().map_err(|e| format!("{python}: {e}"))?;
    if !out.status.success() {
        return Err(format!("the C sampler did not run: {}", String::from_utf8_lossy(&out.stderr)));
    }
    Ok(script)
}
