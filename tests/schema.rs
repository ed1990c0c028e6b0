//! The schedule JSON Schema (`schema/schedule.v1.json`): every JSON the tests write is
//! validated against it, and the schema itself refuses documents that break the contract.

use serde_json::Value;

fn validator() -> jsonschema::Validator {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/schema/schedule.v1.json")).unwrap();
    let schema: Value = serde_json::from_str(&text).unwrap();
    jsonschema::validator_for(&schema).unwrap()
}

/// Panics with every schema error when `json` is not a valid schedule document.
pub fn assert_valid(json: &str) {
    let v: Value = serde_json::from_str(json).unwrap();
    let val = validator();
    let errors: Vec<String> = val.iter_errors(&v).map(|e| format!("{} at {}", e, e.instance_path())).collect();
    assert!(errors.is_empty(), "schedule JSON breaks schema/schedule.v1.json: {errors:?}");
}

#[test]
fn bundled_plan_is_valid_and_broken_documents_are_not() {
    let out = std::env::temp_dir().join(format!("wp-schema-{}.json", std::process::id()));
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_wireplan")).args(["plan", "-q", "-o"]).arg(&out).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    // The bundled plan writes its other outputs beside the schedule.
    for f in crate::common::plan_outputs(&out) {
        let _ = std::fs::remove_file(f);
    }
    assert_valid(&text);
    let val = validator();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["status"] = Value::String("done".into());
    assert!(!val.is_valid(&v), "an unknown status must be refused");
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["steps"][0].as_object_mut().unwrap().remove("orientation");
    assert!(!val.is_valid(&v), "a step without orientation must be refused");
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["version"] = Value::from(2);
    assert!(!val.is_valid(&v));
}
