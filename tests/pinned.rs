//! Pins the plan JSON of every shared mesh (tests/data/meshes, default options,
//! `--height 80`) and of two frames (tests/data/frames) by FNV-1a 64 hashes recorded with
//! the code before the issue-18 restructuring, so that moving code keeps the plans
//! byte-identical. Also pins `info --json` and `info` text, which moved into the library.
//! `UPDATE_PINS=1` prints the current hashes instead of comparing (to re-record after a
//! deliberate change, such as the platform angles). Re-recorded once, on 2026-12-17, after
//! the deliberate changes of that day and no others: `steps[].platform` is the pose the
//! G-code drives, the profile gained `z_max_mm`, `rotary_feed_deg_min` and
//! `hotend_temperature_c`, the default profile is named `default-5dof`, and `compare`
//! times the safe moves between strands (the restructuring itself was checked against the
//! hashes of before). Re-recorded again for issue 15: the long strips became the default
//! (`--strips paper` still gives the hashes of before, `tests/strips.rs`) and `compare`
//! gained the `paper-strips` row. And for issue 15 once more: the guarded ways of long
//! strips joined the ones the planner tries (bunny_quad_im60 and others now keep a
//! guarded way; the icosphere keeps the plan of before). And for issue 15 a third time:
//! the long rule joins the kept plan's runs where a move saves starts (`plan::join`), and
//! `compare`'s times include the turn back to level after the last strand.

use std::process::Command;

/// FNV-1a, 64 bits: small, dependency-free and stable across platforms.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Runs `wireplan` from the crate root so that the file names written into the JSON
/// (`source`) are the relative paths below, the same on every machine.
fn run(args: &[&str]) -> Vec<u8> {
    let out = Command::new(env!("CARGO_BIN_EXE_wireplan")).current_dir(env!("CARGO_MANIFEST_DIR")).args(args).output().unwrap();
    assert!(out.status.code().is_some_and(|c| c == 0 || c == 3), "wireplan {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    out.stdout
}

/// Plans with `args` (after `plan -q -o FILE`) in `dir` and returns the JSON written.
pub fn plan_in(dir: &std::path::Path, args: &[&str]) -> Vec<u8> {
    let path = std::env::temp_dir().join(format!("wp-pin-{}-{}.plan.json", std::process::id(), args.join("_").replace(['/', ' ', '.'], "_")));
    let p = path.to_string_lossy().into_owned();
    let out = Command::new(env!("CARGO_BIN_EXE_wireplan")).current_dir(dir).args(["plan", "-q", "-o", &p]).args(args).output().unwrap();
    assert!(out.status.code().is_some_and(|c| c == 0 || c == 3), "wireplan plan {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&path).unwrap();
    for f in crate::common::plan_outputs(&path) {
        let _ = std::fs::remove_file(f);
    }
    bytes
}

fn plan_json(file: &str) -> Vec<u8> {
    plan_in(std::path::Path::new(env!("CARGO_MANIFEST_DIR")), &[file, "--height", "80"])
}

/// Compares (or with `UPDATE_PINS=1` prints) `(name, hash)` pairs.
fn check(pins: &[(&str, u64)], hash_of: impl Fn(&str) -> Vec<u8>) {
    let update = std::env::var_os("UPDATE_PINS").is_some();
    let mut wrong = Vec::new();
    for &(name, want) in pins {
        let got = fnv1a64(&hash_of(name));
        if update {
            println!("    (\"{name}\", 0x{got:016x}),");
        } else if got != want {
            wrong.push(format!("{name}: 0x{got:016x}, pinned 0x{want:016x}"));
        }
    }
    assert!(wrong.is_empty(), "output changed:\n{}", wrong.join("\n"));
}

#[test]
fn plan_json_of_shared_meshes_and_frames_is_pinned() {
    check(
        &[
            ("tests/data/meshes/blub_control_mesh.obj", 0xed6108a1c3e5a62c),
            ("tests/data/meshes/bunny_quad_im60.obj", 0x1b25aff860b1e1fe),
            ("tests/data/meshes/bunny_tri_200f.obj", 0x293e91cde52193f5),
            ("tests/data/meshes/bunny_tri_iso.obj", 0x2c77872e8d0fbb02),
            ("tests/data/meshes/fandisk_quad_im100.obj", 0x4fc39dc310295235),
            ("tests/data/meshes/icosphere_642v.obj", 0x06d9ddc9f05b46bc),
            ("tests/data/meshes/penguin_control_mesh.obj", 0x3a470dbbefe99c01),
            ("tests/data/meshes/spot_control_mesh.obj", 0x663ece6e7e1c6ed3),
            ("tests/data/frames/simple_frame.json", 0xda19f9e0261d92d3),
            ("tests/data/frames/four-frame.json", 0x218dc30fb397856b),
        ],
        plan_json,
    );
}

#[test]
fn info_of_shared_meshes_is_pinned() {
    check(
        &[
            ("tests/data/meshes/bunny_quad_im60.obj", 0xde8ef122b5728b66),
            ("tests/data/meshes/bunny_tri_iso.obj", 0xf5a63298a9c622fb),
            ("tests/data/meshes/fandisk_quad_im100.obj", 0xf3adab19ee261cad),
            ("tests/data/frames/simple_frame.json", 0xa36d106bccf54e91),
        ],
        |f| {
            let mut out = run(&["info", f, "--height", "80", "--json"]);
            out.extend(run(&["info", f, "--height", "80"]));
            out
        },
    );
}

#[test]
fn plan_json_with_prep_recovery_and_the_bundled_mesh_is_pinned() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    // The woven sticks plan only after splitting (`split_vertices`); written by `example`
    // into a folder of its own and named relatively, so `source` is the same everywhere.
    let dir = std::env::temp_dir().join(format!("wp-pin-woven-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ok = Command::new(env!("CARGO_BIN_EXE_wireplan")).current_dir(&dir).args(["example", "woven-sticks", "-o", "woven.obj"]).status().unwrap();
    assert!(ok.success());
    check(
        &[
            ("bundled", 0x2e9ca2f723098151),
            ("woven", 0x26d50a1f64745ecf),
            ("tests/data/meshes/bunny_tri_iso.obj --height 80 --quads", 0xcad508bbacdc71c1),
            ("tests/data/meshes/fandisk_quad_im100.obj --up +z --height 80 --cut-base 0.5 --flatten-base 2", 0x7a857bfcba191269),
            ("tests/data/frames/simple_frame.json --faces-from-edges", 0xa8eae5dd9daac442),
        ],
        |case| match case {
            "bundled" => plan_in(root, &[]),
            "woven" => plan_in(&dir, &["woven.obj", "--up", "+z"]),
            _ => plan_in(root, &case.split(' ').collect::<Vec<_>>()),
        },
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compare_json_is_pinned() {
    check(&[("tests/data/meshes/bunny_tri_200f.obj", 0xe4cd424a4289dde0)], |f| run(&["compare", f, "--height", "80", "--json", "--samples", "500"]));
}
