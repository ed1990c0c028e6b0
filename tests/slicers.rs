//! The 3MF files wireplan writes, opened by PrusaSlicer: `xvfb-run -a prusa-slicer --info`
//! (Debian's `prusa-slicer` 2.5, headless under Xvfb) reads the annotated 3MF (model, beam
//! lattice, wireplan metadata) and the core 3MF of `--3mf-core` of a shared mesh's plan and
//! reports the model as placed: its facets, manifold, size and position. PrusaSlicer and
//! `xvfb-run` are required unless `WIREPLAN_SKIP_PRUSASLICER=1` (`WIREPLAN_PRUSASLICER`
//! names another binary). Cura 4.13's own 3MF reader is tested with the Cura script, in
//! plugins/cura/tests/test_threemf_reader.py.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("slicers");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The PrusaSlicer binary, or `None` when the test is skipped.
fn prusa_slicer() -> Option<String> {
    if crate::common::skip("WIREPLAN_SKIP_PRUSASLICER", "reading the 3MF files with PrusaSlicer") {
        return None;
    }
    let bin = std::env::var("WIREPLAN_PRUSASLICER").unwrap_or_else(|_| "prusa-slicer".into());
    let found = |c: &str, arg: &str| Command::new(c).arg(arg).output().is_ok();
    assert!(found("xvfb-run", "--help"), "xvfb-run not found (apt-get install xvfb, or WIREPLAN_SKIP_PRUSASLICER=1)");
    assert!(found(&bin, "--help"), "{bin} not found (apt-get install prusa-slicer, set WIREPLAN_PRUSASLICER, or WIREPLAN_SKIP_PRUSASLICER=1)");
    Some(bin)
}

/// `prusa-slicer --info FILE` under Xvfb: the `key = value` lines it prints for the file.
fn prusa_info(bin: &str, file: &std::path::Path) -> BTreeMap<String, String> {
    let out = Command::new("xvfb-run").args(["-a", bin, "--info"]).arg(file).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "prusa-slicer --info {} failed ({:?}):\n{stdout}\n{}", file.display(), out.status, String::from_utf8_lossy(&out.stderr));
    let header = format!("[{}]", file.file_name().unwrap().to_string_lossy());
    assert!(stdout.lines().any(|l| l.trim() == header), "no {header} section:\n{stdout}");
    stdout
        .lines()
        .filter_map(|l| l.split_once(" = "))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect()
}

fn num(info: &BTreeMap<String, String>, key: &str) -> f64 {
    let v = info.get(key).unwrap_or_else(|| panic!("prusa-slicer --info printed no {key}: {info:?}"));
    v.parse().unwrap_or_else(|_| panic!("{key} = {v} is not a number"))
}

#[test]
fn prusa_slicer_reads_both_3mf_files_of_spot() {
    let Some(bin) = prusa_slicer() else { return };
    let mesh = format!("{}/tests/data/meshes/spot_control_mesh.obj", env!("CARGO_MANIFEST_DIR"));
    let (plan, ann, core) = (tmp("spot.plan.json"), tmp("spot.3mf"), tmp("spot.core.3mf"));
    let out = Command::new(env!("CARGO_BIN_EXE_wireplan"))
        .args(["plan", &mesh, "--height", "80", "-q", "-o"])
        .arg(&plan)
        .arg("--3mf")
        .arg(&ann)
        .arg("--3mf-core")
        .arg(&core)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&plan).unwrap()).unwrap();
    assert_eq!(s["status"], "complete");
    let triangles: usize = s["faces"].as_array().unwrap().iter().map(|f| f.as_array().unwrap().len() - 2).sum();
    assert_eq!(triangles, 372, "spot's quads, triangulated");
    let verts: Vec<[f64; 3]> = s["vertices"].as_array().unwrap().iter().map(|v| std::array::from_fn(|i| v[i].as_f64().unwrap())).collect();
    let lo: [f64; 3] = std::array::from_fn(|i| verts.iter().map(|v| v[i]).fold(f64::INFINITY, f64::min));
    let hi: [f64; 3] = std::array::from_fn(|i| verts.iter().map(|v| v[i]).fold(f64::NEG_INFINITY, f64::max));
    assert!((hi[2] - 80.0).abs() < 1e-9 && lo[2].abs() < 1e-9, "placed at 80 mm on the platform: {lo:?} {hi:?}");
    for file in [&ann, &core] {
        let info = prusa_info(&bin, file);
        let name = file.display();
        assert_eq!(num(&info, "number_of_facets") as usize, triangles, "{name}: {info:?}");
        assert_eq!(info.get("manifold").map(String::as_str), Some("yes"), "{name}: {info:?}");
        assert_eq!(num(&info, "number_of_parts"), 1.0, "{name}: {info:?}");
        // The model where wireplan placed it (PrusaSlicer prints six decimals, of floats).
        for (i, axis) in ["x", "y", "z"].into_iter().enumerate() {
            let tol = 1e-3 * (1.0 + hi[i].abs().max(lo[i].abs()));
            assert!((num(&info, &format!("size_{axis}")) - (hi[i] - lo[i])).abs() < tol, "{name}: size_{axis} vs {}: {info:?}", hi[i] - lo[i]);
            assert!((num(&info, &format!("min_{axis}")) - lo[i]).abs() < tol, "{name}: min_{axis} vs {}: {info:?}", lo[i]);
            assert!((num(&info, &format!("max_{axis}")) - hi[i]).abs() < tol, "{name}: max_{axis} vs {}: {info:?}", hi[i]);
        }
        // A closed surface inside its bounding box, and more than a sliver of it.
        let volume = num(&info, "volume");
        let bbox = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
        assert!(volume > 0.1 * bbox && volume < bbox, "{name}: volume {volume} vs box {bbox}");
    }
}
