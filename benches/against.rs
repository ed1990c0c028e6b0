//! This build's `wireplan plan` beside another binary's (issue 17 asks for the figures
//! "side by side with the previous commit's binary"): the two run alternately on each case
//! (old, new, old, new, …), so a busy host slows both alike, and the table gives medians of
//! wall and CPU time with their ratio, and whether the two plans are byte-identical.
//!
//! `cargo bench --bench against -- --old PATH [--runs N] [--sphere] [--sampler] [--cache]`
//!
//! Cases: the bundled bunny (`wireplan plan` with no input, its five outputs written), then
//! fandisk, bunny_tri_iso and the icosphere from `tests/data/meshes` at 80 mm; `--sphere`
//! adds the generated 6,348-edge quad sphere (`quad_sphere(23, 40 mm)`, +z up, 80 mm), the
//! size of the third target. 5 runs per binary by default (3 for the sphere).
//! `--sampler` puts the plain C sampler of `../shared/refsampler` in the same alternation
//! on the four meshes (not the sphere, where one of its runs takes about a minute): its
//! graph time beside this build's exact graph (`wireplan collide`), in a second table
//! (`WIREPLAN_PYTHON` names the Python that runs it; python3 by default).
//! `--cache` then times this build's re-plans with `--graph-cache` (a third table): the
//! first plan, which builds and writes the graph, and re-plans with the paper's strip rule,
//! which read it (the add-on's re-plan after an option change), each plan compared byte for
//! byte with the same rule's plan made without the cache.
//! Measures only; asserts nothing but that both binaries plan.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

mod measure;
use measure::{c_sampler, c_sampler_copy, children_cpu_seconds, median, wireplan_graph, write_obj, THREADS};

/// One case: its name and the arguments of `plan` after the binary (the output path is
/// appended), and the mesh file with its up axis for the C sampler (`None`: not run).
struct Case {
    name: String,
    args: Vec<String>,
    runs: usize,
    graph: Option<(PathBuf, &'static str)>,
}

/// Runs `bin plan args -o out`; wall and CPU seconds.
fn run(bin: &Path, args: &[String], out: &Path) -> (f64, f64) {
    let cpu0 = children_cpu_seconds();
    let t = Instant::now();
    let o = Command::new(bin).arg("plan").args(args).arg("-q").arg("-o").arg(out).output().unwrap_or_else(|e| panic!("{}: {e}", bin.display()));
    let wall = t.elapsed().as_secs_f64();
    assert!(o.status.success(), "{} plan {args:?}: {}", bin.display(), String::from_utf8_lossy(&o.stderr));
    (wall, children_cpu_seconds() - cpu0)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).cloned();
    let Some(old) = value("--old").map(PathBuf::from) else {
        println!("against: give the other binary with --old PATH (for instance a build of the previous commit); nothing measured");
        return;
    };
    let runs: Option<usize> = value("--runs").and_then(|r| r.parse().ok());
    let new = PathBuf::from(env!("CARGO_BIN_EXE_wireplan"));
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes");
    let tmp = std::env::temp_dir().join(format!("wireplan-against-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();

    let mut cases = vec![Case { name: "bundled bunny_quad_im60 (468 edges, outputs written)".into(), args: Vec::new(), runs: runs.unwrap_or(5), graph: Some((data.join("bunny_quad_im60.obj"), "y")) }];
    for m in ["fandisk_quad_im100", "bunny_tri_iso", "icosphere_642v"] {
        let file = data.join(format!("{m}.obj"));
        cases.push(Case { name: m.into(), args: vec![file.display().to_string(), "--height".into(), "80".into()], runs: runs.unwrap_or(5), graph: Some((file, "y")) });
    }
    let sampler = if args.iter().any(|a| a == "--sampler") {
        let python = std::env::var("WIREPLAN_PYTHON").unwrap_or_else(|_| "python3".into());
        match c_sampler_copy(&python) {
            Ok(script) => Some((python, script)),
            Err(why) => {
                println!("C sampler skipped: {why}");
                None
            }
        }
    } else {
        None
    };
    if args.iter().any(|a| a == "--sphere") {
        let file = tmp.join("quad-sphere-23.obj");
        write_obj(&wireplan::generate::quad_sphere(23, 40.0), &file);
        let args = vec![file.display().to_string(), "--up".into(), "+z".into(), "--height".into(), "80".into()];
        cases.push(Case { name: "quad sphere n=23 (6,348 edges)".into(), args, runs: runs.unwrap_or(3), graph: None });
    }

    println!("`{}` (old) beside `{}` (new), alternately, medians:", old.display(), new.display());
    println!();
    println!("| case | old wall (s) | new wall (s) | old / new | old CPU (s) | new CPU (s) | plans byte-identical |");
    println!("|---|---|---|---|---|---|---|");
    // Per case with the C sampler: its graph time and the exact graph's, medians.
    let mut graphs: Vec<(&str, f64, f64)> = Vec::new();
    // Per case: this build's wall time and plan, for the cache's table.
    let mut cold: Vec<(f64, Vec<u8>)> = Vec::new();
    for case in &cases {
        let (mut walls, mut cpus) = ([Vec::new(), Vec::new()], [Vec::new(), Vec::new()]);
        let (mut c_graph, mut exact) = (Vec::new(), Vec::new());
        let outs = [tmp.join("old.plan.json"), tmp.join("new.plan.json")];
        for _ in 0..case.runs {
            for (i, bin) in [&old, &new].into_iter().enumerate() {
                let (w, c) = run(bin, &case.args, &outs[i]);
                walls[i].push(w);
                cpus[i].push(c);
            }
            if let (Some((python, script)), Some((file, up))) = (&sampler, &case.graph) {
                c_graph.push(c_sampler(python, script, file, up, 80.0).graph_s);
                exact.push(wireplan_graph(file, "+y", 80.0, "exact").graph_s);
            }
        }
        let new_plan = std::fs::read(&outs[1]).unwrap();
        let same = std::fs::read(&outs[0]).unwrap() == new_plan;
        let [wo, wn] = walls.map(median);
        let [co, cn] = cpus.map(median);
        println!("| {} | {wo:.2} | {wn:.2} | {:.2}x | {co:.2} | {cn:.2} | {} |", case.name, wo / wn, if same { "yes" } else { "**no**" });
        cold.push((wn, new_plan));
        if !exact.is_empty() {
            graphs.push((&case.name, median(c_graph), median(exact)));
        }
    }
    if !graphs.is_empty() {
        println!();
        println!("The C sampler's collision graph and this build's exact graph, in the same alternation ({THREADS} threads each; graph time as each tool reports it):");
        println!();
        println!("| case | C sampler graph (s) | exact graph (s) | C / exact |");
        println!("|---|---|---|---|");
        for (name, c, x) in graphs {
            println!("| {name} | {c:.3} | {x:.3} | {:.1}x |", c / x);
        }
    }
    if args.iter().any(|a| a == "--cache") {
        println!();
        println!("This build with `--graph-cache`: the first plan (builds and writes the graph), then re-plans with `--strips paper` (read it), medians:");
        println!();
        println!("| case | plan without the cache (s, above) | first plan, graph written (s) | re-plan, graph read (s) | plans as without the cache |");
        println!("|---|---|---|---|---|");
        for (case, (cold, long)) in cases.iter().zip(cold) {
            let plain = tmp.join("plain.plan.json");
            let with = |extra: &[&str]| -> Vec<String> { case.args.iter().cloned().chain(extra.iter().map(|s| s.to_string())).collect() };
            run(&new, &with(&["--strips", "paper"]), &plain);
            let paper = std::fs::read(&plain).unwrap();
            let (mut first, mut again) = (Vec::new(), Vec::new());
            let mut same = true;
            let out = tmp.join("cached.plan.json");
            for r in 0..case.runs {
                let cache = tmp.join(format!("graphs-{r}"));
                let cache = cache.display().to_string();
                first.push(run(&new, &with(&["--graph-cache", &cache]), &out).0);
                same &= std::fs::read(&out).unwrap() == long;
                again.push(run(&new, &with(&["--graph-cache", &cache, "--strips", "paper"]), &out).0);
                same &= std::fs::read(&out).unwrap() == paper;
                let _ = std::fs::remove_dir_all(&cache);
            }
            println!("| {} | {cold:.2} | {:.2} | {:.2} | {} |", case.name, median(first), median(again), if same { "yes" } else { "**no**" });
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
