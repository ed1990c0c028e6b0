//! The paper's sampled collision graph side by side: `wireplan collide --method sampled
//! --samples 3`, the plain C sampler of `../shared/refsampler` (3 tips, OpenMP) when that
//! folder exists, and wireplan's exact graph. Three parts (`--parts`, all by default):
//! `meshes`, the bundled bunny, the icosphere and a generated quad sphere of 2,028 edges
//! at 80 mm; `edges`, quad spheres of 432 to 3,888 edges at 80 mm; `height`, the
//! 2,028-edge quad sphere at 40 to 320 mm. Runs are interleaved (exact, sampled, C, then
//! again) so load from other work falls on all three alike; the medians are printed as
//! Markdown tables with the ratios against the C sampler, and for `edges` and `height`
//! the cost exponents (log-log slopes) between sizes and fitted over all of them.
//!
//! `cargo bench --bench sampler [-- --runs N --parts meshes,edges,height]` (3 runs by
//! default). Both tools use 2 threads (`RAYON_NUM_THREADS`, `OMP_NUM_THREADS`). The C
//! sampler is built from a copy of `../shared/refsampler` and `../shared/contract` in a
//! temporary folder (its script compiles `kern.c` with gcc on first use); its script fixes
//! the height at 80 mm, so other heights call the same functions with `peel.place`'s
//! height. Without `../shared` its columns are skipped and the output says so.
//! benches/README.md keeps the figures measured on the project's machine.

use std::path::{Path, PathBuf};

mod measure;
use measure::{c_sampler, c_sampler_copy, median, wireplan_graph, write_welded_obj, Run, THREADS};

/// Least-squares slope of ln y against ln x.
fn log_log_slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|(x, y)| (x.ln(), y.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

/// One mesh at one height: the three tools interleaved `runs` times, medians.
struct Row {
    edges: u64,
    /// (graph s, CPU s) medians of exact, sampled, C (NaN where skipped).
    exact: (f64, f64),
    sampled: (f64, f64),
    c: (f64, f64),
    arcs: (u64, u64, Option<u64>),
}

fn measure(runs: usize, python: &str, c: &Result<PathBuf, String>, file: &Path, up: &str, c_up: &str, height: f64) -> Row {
    let (mut exact, mut sampled, mut reference) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..runs {
        exact.push(wireplan_graph(file, up, height, "exact"));
        sampled.push(wireplan_graph(file, up, height, "sampled"));
        if let Ok(script) = c {
            reference.push(c_sampler(python, script, file, c_up, height));
        }
    }
    let med = |v: &[Run]| if v.is_empty() { (f64::NAN, f64::NAN) } else { (median(v.iter().map(|r| r.graph_s).collect()), median(v.iter().map(|r| r.cpu_s).collect())) };
    let edges = exact[0].edges;
    if let Some(r) = reference.first() {
        assert_eq!(r.edges, edges, "{}: the C sampler read another edge count", file.display());
    }
    Row { edges, exact: med(&exact), sampled: med(&sampled), c: med(&reference), arcs: (exact[0].arcs, sampled[0].arcs, reference.first().map(|r| r.arcs)) }
}

fn cell(x: f64, digits: usize) -> String {
    if x.is_nan() { "skipped".to_string() } else { format!("{x:.digits$}") }
}

fn ratio(num: f64, den: f64) -> String {
    if num.is_nan() || den.is_nan() { "-".to_string() } else { format!("{:.1}x", num / den) }
}

/// The exponents between consecutive rows and the fitted slope, per tool, of graph time
/// and of CPU time against `x`.
fn exponents(label: &str, xs: &[f64], rows: &[Row]) {
    println!();
    println!("| cost exponent vs {label} | exact graph | exact CPU | sampled graph | sampled CPU | C graph | C CPU |");
    println!("|---|---|---|---|---|---|---|");
    type Figures = fn(&Row) -> (f64, f64);
    let tools: [Figures; 3] = [|r| r.exact, |r| r.sampled, |r| r.c];
    let slope = |pts: Vec<(f64, f64)>| if pts.iter().any(|p| p.1.is_nan() || p.1 <= 0.0) { "-".to_string() } else { format!("{:.2}", log_log_slope(&pts)) };
    let line = |name: String, i: std::ops::Range<usize>| {
        let mut s = format!("| {name} |");
        for t in tools {
            for f in [|v: (f64, f64)| v.0, |v: (f64, f64)| v.1] {
                s.push_str(&format!(" {} |", slope(i.clone().map(|k| (xs[k], f(t(&rows[k])))).collect())));
            }
        }
        println!("{s}");
    };
    for k in 1..rows.len() {
        line(format!("{} to {}", xs[k - 1], xs[k]), k - 1..k + 1);
    }
    line(format!("fitted, {} to {}", xs[0], xs[rows.len() - 1]), 0..rows.len());
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).cloned();
    let runs = value("--runs").and_then(|s| s.parse().ok()).unwrap_or(3usize).max(1);
    let parts = value("--parts").unwrap_or_else(|| "meshes,edges,height".into());
    let python = std::env::var("WIREPLAN_PYTHON").unwrap_or_else(|_| "python3".into());
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes");
    let tmp = std::env::temp_dir();
    let sphere_file = |n: usize| {
        let f = tmp.join(format!("wireplan-bench-quad-sphere-{n}-{}.obj", std::process::id()));
        write_welded_obj(wireplan::generate::quad_sphere(n, 1.0), &f);
        f
    };
    let c = c_sampler_copy(&python);
    if let Err(why) = &c {
        println!("C sampler skipped: {why}");
    }
    println!("{runs} interleaved runs per tool (exact, sampled, C, then again), medians; graph time as each tool reports it, CPU = user + system of the whole process; {THREADS} threads each; --samples 3 / TIPS 3, 305 orientations.");
    let mut files = Vec::new();
    if parts.contains("meshes") {
        let sphere = sphere_file(13);
        // (name, file, wireplan's --up, the C sampler's UP)
        let cases: Vec<(&str, PathBuf, &str, &str)> = vec![
            ("bunny_quad_im60", data.join("bunny_quad_im60.obj"), "+y", "y"),
            ("icosphere_642v", data.join("icosphere_642v.obj"), "+y", "y"),
            ("quad sphere n=13", sphere.clone(), "+z", "z"),
        ];
        files.push(sphere);
        println!();
        println!("Shared meshes at 80 mm:");
        println!();
        println!("| mesh | edges | sampled graph (s) | C sampler graph (s) | exact graph (s) | C / sampled | C / exact | sampled CPU (s) | C CPU (s) | exact CPU (s) | C / sampled CPU | sampled arcs | C arcs | exact arcs |");
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for (name, file, up, c_up) in &cases {
            let r = measure(runs, &python, &c, file, up, c_up, 80.0);
            println!(
                "| {name} | {} | {:.3} | {} | {:.3} | {} | {} | {:.2} | {} | {:.2} | {} | {} | {} | {} |",
                r.edges,
                r.sampled.0,
                cell(r.c.0, 3),
                r.exact.0,
                ratio(r.c.0, r.sampled.0),
                ratio(r.c.0, r.exact.0),
                r.sampled.1,
                cell(r.c.1, 2),
                r.exact.1,
                ratio(r.c.1, r.sampled.1),
                r.arcs.1,
                r.arcs.2.map_or("skipped".into(), |a| a.to_string()),
                r.arcs.0,
            );
        }
    }
    let table = |rows: &[(String, Row)]| {
        println!("| model | edges | exact graph (s) | sampled graph (s) | C graph (s) | exact CPU (s) | sampled CPU (s) | C CPU (s) | C / sampled | exact arcs | sampled arcs | C arcs |");
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
        for (name, r) in rows {
            println!(
                "| {name} | {} | {:.3} | {:.3} | {} | {:.2} | {:.2} | {} | {} | {} | {} | {} |",
                r.edges,
                r.exact.0,
                r.sampled.0,
                cell(r.c.0, 3),
                r.exact.1,
                r.sampled.1,
                cell(r.c.1, 2),
                ratio(r.c.0, r.sampled.0),
                r.arcs.0,
                r.arcs.1,
                r.arcs.2.map_or("skipped".into(), |a| a.to_string()),
            );
        }
    };
    if parts.contains("edges") {
        // Quad spheres of 12 n² edges at 80 mm: every pair within the head's reach.
        let sizes = [6usize, 9, 13, 18];
        let mut rows = Vec::new();
        for n in sizes {
            let f = sphere_file(n);
            rows.push((format!("quad sphere n={n}, 80 mm"), measure(runs, &python, &c, &f, "+z", "z", 80.0)));
            files.push(f);
        }
        println!();
        println!("Cost against edges (generated quad spheres at 80 mm):");
        println!();
        table(&rows);
        let xs: Vec<f64> = rows.iter().map(|(_, r)| r.edges as f64).collect();
        let rows: Vec<Row> = rows.into_iter().map(|(_, r)| r).collect();
        exponents("edges", &xs, &rows);
    }
    if parts.contains("height") {
        // One quad sphere (n = 13, 2,028 edges) scaled to growing heights.
        let heights = [40.0, 80.0, 160.0, 320.0];
        let f = sphere_file(13);
        let mut rows = Vec::new();
        for h in heights {
            rows.push((format!("quad sphere n=13, {h} mm"), measure(runs, &python, &c, &f, "+z", "z", h)));
        }
        files.push(f);
        println!();
        println!("Cost against model height (quad sphere n=13, 2,028 edges):");
        println!();
        table(&rows);
        let rows: Vec<Row> = rows.into_iter().map(|(_, r)| r).collect();
        exponents("height", &heights, &rows);
    }
    for f in files {
        let _ = std::fs::remove_file(f);
    }
    if let Ok(script) = &c {
        if let Some(dir) = script.parent().and_then(Path::parent) {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}
