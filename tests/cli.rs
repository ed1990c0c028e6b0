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
