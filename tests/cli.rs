//! The command line, run as a user runs it.

use std::process::Command;

fn wireplan() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wireplan"))
}

fn data(name: &str) -> String {
    format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn info_json_reports_bunny_quad_counts() {
    let out = wireplan().args(["info", "--json"]).arg(data("meshes/bunny_quad_im60.obj")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["vertices"], 236);
    assert_eq!(v["edges"], 468);
    assert_eq!(v["faces_by_arity"]["quads"], 234);
    assert_eq!(v["faces_by_arity"]["triangles"], 0);
    assert_eq!(v["components"], 1);
    assert_eq!(v["boundary_edges"], 0);
}

// Issue 18: preparation summaries are notes, not warnings.
#[test]
fn prep_summaries_print_as_notes() {
    let out = wireplan().args(["info", "--quads"]).arg(data("meshes/bunny_tri_iso.obj")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("\n  note: quad recovery: "), "{text}");
    assert!(!text.contains("warning: quad recovery"), "{text}");
    let json = std::env::temp_dir().join(format!("wp-notes-{}.json", std::process::id()));
    let out = wireplan().args(["plan", "--quads", "--height", "80", "-o"]).arg(&json).arg(data("meshes/bunny_tri_200f.obj")).output().unwrap();
    let _ = std::fs::remove_file(&json);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("wireplan: note: ") && err.contains("quad recovery: "), "{err}");
    assert!(!err.contains("warning: quad recovery"), "{err}");
}

// Issue 18: `plan --gcode` printed the long-strand warning twice (the plan's and the
// G-code writer's).
#[test]
fn plan_with_gcode_warns_about_long_strands_once() {
    let dir = std::env::temp_dir().join(format!("wp-long-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let profile = wireplan().args(["printer", "--default"]).output().unwrap();
    assert!(profile.status.success());
    let text = String::from_utf8_lossy(&profile.stdout).replace("max_strand_mm = 30.0", "max_strand_mm = 5.0");
    assert!(text.contains("max_strand_mm = 5.0"), "{text}");
    std::fs::write(dir.join("short.toml"), text).unwrap();
    let out = wireplan()
        .args(["plan", "--height", "80", "--printer"])
        .arg(dir.join("short.toml"))
        .arg("-o")
        .arg(dir.join("p.json"))
        .arg("--gcode")
        .arg(dir.join("p.gcode"))
        .arg(data("meshes/bunny_tri_200f.obj"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert_eq!(err.matches("longer than").count(), 1, "{err}");
    // `gcode` alone still says it.
    let out = wireplan().arg("gcode").arg(dir.join("p.json")).arg("-o").arg(dir.join("q.gcode")).output().unwrap();
    assert_eq!(String::from_utf8_lossy(&out.stderr).matches("longer than").count(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}

// Issue 18: `printer --default` was ignored (the bare command printed the default too);
// now the choice between `--default` and `--check FILE` is required.
#[test]
fn printer_needs_default_or_check() {
    let out = wireplan().args(["printer", "--default"]).output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("max_strand_mm"));
    let bare = wireplan().arg("printer").output().unwrap();
    assert_eq!(bare.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bare.stderr).contains("--default"));
}

// Issue 18: an I/O error keeps its source, and the CLI does not print the same cause twice.
#[test]
fn a_missing_file_names_its_cause_once() {
    let out = wireplan().args(["info", "/nonexistent-wireplan/missing.obj"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("missing.obj: cannot read: "), "{err}");
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
}

// Issue 17: `--progress json` gives programs that run wireplan (the Blender add-on) the
// progress as one JSON line per update on stderr, even when stderr is a pipe and with
// --quiet; without it a pipe gets no progress at all.
#[test]
fn progress_json_reports_the_collision_graph_on_stderr() {
    let json = std::env::temp_dir().join(format!("wp-progress-{}.json", std::process::id()));
    let out = wireplan().args(["plan", "--quiet", "--progress", "json", "--height", "80", "-o"]).arg(&json).arg(data("meshes/bunny_quad_im60.obj")).output().unwrap();
    let _ = std::fs::remove_file(&json);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<serde_json::Value> = err.lines().map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON: {l:?}: {e}"))).collect();
    assert!(lines.len() >= 2, "{err}");
    let mut last = (0, 0);
    for v in &lines {
        assert_eq!(v["stage"], "collision graph", "{v}");
        let (done, total) = (v["done"].as_u64().unwrap(), v["total"].as_u64().unwrap());
        assert!(done <= total && total > 0, "{v}");
        if total == last.1 {
            assert!(done > last.0, "done went from {} to {done} of {total}", last.0);
        }
        last = (done, total);
    }
    assert_eq!(last.0, last.1, "the last line is the whole graph: {err}");

    // The default: a bar on a terminal only, so a pipe has no progress lines.
    let out = wireplan().args(["collide", "--height", "80"]).arg(data("meshes/bunny_quad_im60.obj")).output().unwrap();
    assert!(out.status.success());
    assert!(!String::from_utf8_lossy(&out.stderr).contains("\"stage\""));
    let out = wireplan().args(["collide", "--progress", "xml"]).arg(data("meshes/bunny_quad_im60.obj")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("xml"));
}

// Issue 17: a re-plan with other planning options reads the collision graph it cached,
// and the plan is byte for byte the one made without the cache.
#[test]
fn a_cached_graph_gives_the_same_plan_and_a_damaged_one_is_rebuilt() {
    let dir = std::env::temp_dir().join(format!("wp-graph-cache-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cache = dir.join("graphs");
    let mesh = data("meshes/fandisk_quad_im100.obj");
    let plan = |name: &str, extra: &[&str], cached: bool| {
        let out_json = dir.join(name);
        let mut cmd = wireplan();
        cmd.args(["plan", "--height", "60"]).args(extra).arg("-o").arg(&out_json).arg(&mesh);
        if cached {
            cmd.arg("--graph-cache").arg(&cache);
        }
        let out = cmd.output().unwrap();
        assert!(matches!(out.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&out.stderr));
        (std::fs::read(&out_json).unwrap(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    std::fs::create_dir_all(&dir).unwrap();
    let (plain, _) = plan("plain.json", &[], false);
    let (paper, _) = plan("paper.json", &["--strips", "paper"], false);
    let (first, err) = plan("first.json", &[], true);
    assert!(err.contains("collision graph cached in"), "{err}");
    assert_eq!(first, plain);
    // Another strip rule: the graph is read, the plan is that rule's.
    let (second, err) = plan("second.json", &["--strips", "paper"], true);
    assert!(err.contains("collision graph read from"), "{err}");
    assert_eq!(second, paper);
    // `collide` reads it too, and says so in its figures.
    let out = wireplan().args(["collide", "--json", "--height", "60", "--graph-cache"]).arg(&cache).arg(&mesh).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["from_cache"], true, "{v}");
    let out = wireplan().args(["collide", "--height", "60", "--graph-cache"]).arg(&cache).arg(&mesh).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains(" ms (read from the graph cache)"), "{text}");
    let files: Vec<_> = std::fs::read_dir(&cache).unwrap().flatten().map(|e| e.path()).collect();
    assert_eq!(files.len(), 1, "{files:?}");
    // `compare` reads the plan's graph (and keeps the WirePrint-style wireframe's), and
    // compares the same.
    let compare = |cached: bool| {
        let mut cmd = wireplan();
        cmd.args(["compare", "--json", "--samples", "500", "--height", "60"]).arg(&mesh);
        if cached {
            cmd.arg("--graph-cache").arg(&cache);
        }
        let out = cmd.output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        (out.stdout, String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let (plain_cmp, _) = compare(false);
    let (cached_cmp, err) = compare(true);
    assert!(err.contains("collision graph read from") && err.contains("collision graph cached in"), "{err}");
    assert_eq!(cached_cmp, plain_cmp);
    assert_eq!(std::fs::read_dir(&cache).unwrap().count(), 2);
    // Damage the plan's graph: noted, rebuilt, the same plan.
    let mut bytes = std::fs::read(&files[0]).unwrap();
    let at = bytes.len() / 2;
    bytes[at] ^= 0x40;
    std::fs::write(&files[0], &bytes).unwrap();
    let (third, err) = plan("third.json", &[], true);
    assert!(err.contains("is unusable (checksum does not match); building it again"), "{err}");
    assert!(err.contains("collision graph cached in"), "{err}");
    assert_eq!(third, plain);
    // A cache folder that cannot be made costs only the speed.
    std::fs::write(dir.join("a-file"), b"").unwrap();
    let out = wireplan().args(["plan", "--height", "60", "--graph-cache"]).arg(dir.join("a-file/graphs")).arg("-o").arg(dir.join("fourth.json")).arg(&mesh).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("collision graph not cached in"), "{err}");
    assert_eq!(std::fs::read(dir.join("fourth.json")).unwrap(), plain);
    let _ = std::fs::remove_dir_all(&dir);
}
