//! What the process benchmarks share: the CPU time of the children waited for, the median,
//! and a generated mesh written as OBJ. Included by the benches that use it
//! (`mod measure;`); each uses what it needs.
#![allow(dead_code)]

use std::path::Path;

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
