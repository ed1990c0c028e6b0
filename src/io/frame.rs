//! Reader for the spatial-extrusion frame JSON of Choreo and pb-construction: nodes
//! become vertices, elements become free edges, `is_grounded` marks plate vertices (kept as
//! read; a grounded node the placement leaves above the platform is only warned about). No
//! faces; the robot base frame, materials and layers are not read.

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;
use serde_json::Value;

use super::{ReadError, ReadErrorKind, ReadLimits};
use crate::mesh::RawMesh;

/// Millimetres per unit for the unit names the frame format and 3MF use.
pub(crate) fn unit_to_mm(unit: &str) -> Option<f64> {
    Some(match unit.trim().to_ascii_lowercase().as_str() {
        "micron" | "microns" | "micrometer" | "micrometers" | "micrometre" | "micrometres" | "um" => 0.001,
        "millimeter" | "millimeters" | "millimetre" | "millimetres" | "mm" => 1.0,
        "centimeter" | "centimeters" | "centimetre" | "centimetres" | "cm" => 10.0,
        "decimeter" | "decimeters" | "decimetre" | "decimetres" | "dm" => 100.0,
        "meter" | "meters" | "metre" | "metres" | "m" => 1000.0,
        "inch" | "inches" | "in" => 25.4,
        "foot" | "feet" | "ft" => 304.8,
        _ => return None,
    })
}

/// Reads a frame JSON document from memory.
///
/// `end_node_ids` refer to `node_id`s when every node has one (they need not equal the
/// node's position in `node_list`), else to positions in `node_list`.
///
/// # Errors
/// Invalid JSON (with line and column), missing or non-numeric coordinates, duplicate
/// node ids, elements naming a missing node, unknown units, an empty frame, and more
/// nodes than `limits.max_vertices`.
pub fn read_frame(bytes: &[u8], path: &Path, limits: &ReadLimits) -> Result<RawMesh, ReadError> {
    let syntax = |loc: String, msg: String| ReadError::at(path, loc, ReadErrorKind::Syntax(msg));
    let doc: Value = serde_json::from_slice(bytes)
        .map_err(|e| syntax(format!("line {} column {}", e.line(), e.column()), format!("invalid JSON: {}", strip_position(&e.to_string()))))?;
    let obj = doc.as_object().ok_or_else(|| ReadError::new(path, ReadErrorKind::Syntax("a frame JSON is an object".into())))?;
    let mut raw = RawMesh::default();
    if let Some(u) = obj.get("unit") {
        let name = u.as_str().ok_or_else(|| syntax("`unit`".into(), "is not a string".into()))?;
        raw.unit_mm = Some(unit_to_mm(name).ok_or_else(|| syntax("`unit`".into(), format!("unknown unit `{name}`")))?);
    }
    let nodes = obj
        .get("node_list")
        .and_then(Value::as_array)
        .ok_or_else(|| ReadError::new(path, ReadErrorKind::Syntax("no `node_list` array (not a frame JSON?)".into())))?;
    let elements = obj
        .get("element_list")
        .and_then(Value::as_array)
        .ok_or_else(|| ReadError::new(path, ReadErrorKind::Syntax("no `element_list` array".into())))?;

    if nodes.len() > limits.max_vertices || elements.len() > limits.max_elements() {
        return Err(ReadError::new(
            path,
            ReadErrorKind::TooLarge(format!("{} nodes and {} elements, over the limit of {} vertices (raise it with --max-vertices)", nodes.len(), elements.len(), limits.max_vertices)),
        ));
    }
    let mut ids: Vec<Option<u64>> = Vec::with_capacity(nodes.len());
    for (i, node) in nodes.iter().enumerate() {
        let loc = || format!("node_list[{i}]");
        let point = node.get("point").ok_or_else(|| syntax(loc(), "node has no `point`".into()))?;
        let mut c = [0.0f64; 3];
        for (slot, key) in c.iter_mut().zip(["X", "Y", "Z"]) {
            *slot = point
                .get(key)
                .and_then(Value::as_f64)
                .ok_or_else(|| syntax(loc(), format!("`point.{key}` is missing or not a number")))?;
        }
        raw.positions.push(DVec3::from(c));
        ids.push(match node.get("node_id") {
            None | Some(Value::Null) => None,
            Some(v) => Some(v.as_u64().ok_or_else(|| syntax(loc(), format!("`node_id` {v} is not a non-negative integer")))?),
        });
        let grounded = match node.get("is_grounded") {
            None | Some(Value::Null) => false,
            Some(Value::Bool(b)) => *b,
            Some(v) => match v.as_i64() {
                Some(0) => false,
                Some(1) => true,
                _ => return Err(syntax(loc(), format!("`is_grounded` {v} is not 0, 1, true or false"))),
            },
        };
        if grounded {
            raw.grounded.push(i);
        }
    }

    // Ids: used when every node has one; they must then be unique.
    let by_id: Option<HashMap<u64, usize>> = if !ids.is_empty() && ids.iter().all(Option::is_some) {
        let mut map = HashMap::with_capacity(ids.len());
        for (i, id) in ids.iter().enumerate() {
            let id = id.unwrap_or(i as u64);
            if let Some(first) = map.insert(id, i) {
                return Err(syntax(format!("node_list[{i}]"), format!("duplicate node_id {id} (also node_list[{first}])")));
            }
        }
        Some(map)
    } else {
        None
    };

    for (j, el) in elements.iter().enumerate() {
        let loc = || format!("element_list[{j}]");
        let ends = el
            .get("end_node_ids")
            .and_then(Value::as_array)
            .ok_or_else(|| syntax(loc(), "element has no `end_node_ids` array".into()))?;
        if ends.len() != 2 {
            return Err(syntax(loc(), format!("`end_node_ids` has {} entries, needs 2", ends.len())));
        }
        let mut pair = [0usize; 2];
        for (slot, v) in pair.iter_mut().zip(ends) {
            let id = v.as_u64().ok_or_else(|| syntax(loc(), format!("node id {v} is not a non-negative integer")))?;
            *slot = match &by_id {
                Some(map) => map.get(&id).copied(),
                None => usize::try_from(id).ok().filter(|&k| k < nodes.len()),
            }
            .ok_or_else(|| syntax(loc(), format!("refers to node {id}, which is not in node_list ({} nodes)", nodes.len())))?;
        }
        raw.lines.push(pair);
    }
    if raw.lines.is_empty() {
        return Err(ReadError::new(path, ReadErrorKind::Syntax("`element_list` is empty".into())));
    }
    Ok(raw)
}

/// The frame's `material_properties` as the stiffness analysis's material, units
/// converted to N and mm: E and G (`youngs_modulus`, `shear_modulus` with their `_unit`),
/// weight per volume (`density`, a weight per volume such as kN/m3), and the diameter of
/// the circular section of area `cross_sec_area`. `None` when the file has no
/// `material_properties`.
///
/// # Errors
/// Invalid JSON, a missing or non-numeric value, an unknown unit, naming the key.
pub fn read_frame_material(bytes: &[u8], path: &Path) -> Result<Option<crate::schedule::StiffnessMaterial>, ReadError> {
    let syntax = |loc: String, msg: String| ReadError::at(path, loc, ReadErrorKind::Syntax(msg));
    let doc: Value = serde_json::from_slice(bytes)
        .map_err(|e| syntax(format!("line {} column {}", e.line(), e.column()), format!("invalid JSON: {}", strip_position(&e.to_string()))))?;
    let Some(m) = doc.get("material_properties") else { return Ok(None) };
    let value = |key: &str, units: &dyn Fn(&str) -> Option<f64>| -> Result<f64, ReadError> {
        let loc = format!("material_properties.{key}");
        let v = m.get(key).and_then(Value::as_f64).ok_or_else(|| syntax(loc.clone(), "is missing or not a number".into()))?;
        let unit = m.get(format!("{key}_unit")).and_then(Value::as_str).ok_or_else(|| syntax(format!("{loc}_unit"), "is missing or not a string".into()))?;
        let f = units(unit).ok_or_else(|| syntax(format!("{loc}_unit"), format!("unknown unit `{unit}`")))?;
        Ok(v * f)
    };
    let e = value("youngs_modulus", &pressure_to_mpa)?;
    let g = value("shear_modulus", &pressure_to_mpa)?;
    let w = value("density", &weight_to_n_mm3)?;
    let area = value("cross_sec_area", &area_to_mm2)?;
    Ok(Some(crate::schedule::StiffnessMaterial {
        youngs_modulus_mpa: e,
        shear_modulus_mpa: g,
        weight_n_mm3: w,
        diameter_mm: (4.0 * area / std::f64::consts::PI).max(0.0).sqrt(),
    }))
}

/// MPa (N/mm²) per unit of pressure.
fn pressure_to_mpa(unit: &str) -> Option<f64> {
    Some(match unit.trim().to_ascii_lowercase().replace(['^', ' '], "").as_str() {
        "pa" | "n/m2" => 1e-6,
        "kpa" | "kn/m2" => 1e-3,
        "mpa" | "n/mm2" => 1.0,
        "gpa" | "kn/mm2" => 1e3,
        "kn/cm2" => 10.0,
        "n/cm2" => 0.01,
        _ => return None,
    })
}

/// N/mm³ per unit of weight per volume.
fn weight_to_n_mm3(unit: &str) -> Option<f64> {
    Some(match unit.trim().to_ascii_lowercase().replace(['^', ' '], "").as_str() {
        "n/m3" => 1e-9,
        "kn/m3" => 1e-6,
        "n/cm3" => 1e-3,
        "n/mm3" => 1.0,
        _ => return None,
    })
}

/// mm² per unit of area.
fn area_to_mm2(unit: &str) -> Option<f64> {
    let u = unit.trim().to_ascii_lowercase().replace(['^', ' '], "");
    let base = u.strip_suffix('2')?;
    unit_to_mm(base).map(|f| f * f)
}

/// serde_json appends " at line L column C"; the location already says it.
fn strip_position(msg: &str) -> &str {
    msg.rfind(" at line ").map_or(msg, |k| &msg[..k])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc(nodes: &str, elements: &str) -> String {
        format!(r#"{{"unit": "meter", "node_list": [{nodes}], "element_list": [{elements}]}}"#)
    }

    #[test]
    fn reads_nodes_elements_and_grounding() {
        let d = doc(
            r#"{"point": {"X": 0, "Y": 0, "Z": 0}, "node_id": 0, "is_grounded": 1},
               {"point": {"X": 1, "Y": 0, "Z": 0}, "node_id": 1, "is_grounded": false},
               {"point": {"X": 0, "Y": 0, "Z": 1.5}, "node_id": 2}"#,
            r#"{"end_node_ids": [0, 2]}, {"end_node_ids": [1, 2]}"#,
        );
        let raw = read_frame(d.as_bytes(), Path::new("f.json"), &ReadLimits::default()).unwrap();
        assert_eq!(raw.positions.len(), 3);
        assert_eq!(raw.lines, vec![[0, 2], [1, 2]]);
        assert_eq!(raw.grounded, vec![0]);
        assert_eq!(raw.unit_mm, Some(1000.0));
        assert!(raw.faces.is_empty());
    }

    #[test]
    fn material_units_are_converted() {
        let text = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/frames/four-frame.json")).unwrap();
        let m = read_frame_material(&text, Path::new("f.json")).unwrap().unwrap();
        assert!((m.youngs_modulus_mpa - 3500.0).abs() < 1e-9, "{m:?}");
        assert!((m.shear_modulus_mpa - 2400.0).abs() < 1e-9, "{m:?}");
        assert!((m.weight_n_mm3 - 1.22582e-5).abs() < 1e-15, "{m:?}");
        assert!((m.diameter_mm - 3.0).abs() < 1e-9, "{m:?}");
        let bad = br#"{"material_properties": {"youngs_modulus": 1, "youngs_modulus_unit": "psi"}}"#;
        let e = read_frame_material(bad, Path::new("f.json")).unwrap_err().to_string();
        assert!(e.contains("material_properties.youngs_modulus_unit") && e.contains("psi"), "{e}");
        assert_eq!(read_frame_material(b"{}", Path::new("f.json")).unwrap(), None);
    }

    #[test]
    fn ids_that_are_not_positions_are_mapped() {
        let d = doc(
            r#"{"point": {"X": 0, "Y": 0, "Z": 0}, "node_id": 10},
               {"point": {"X": 1, "Y": 0, "Z": 0}, "node_id": 7}"#,
            r#"{"end_node_ids": [7, 10]}"#,
        );
        let raw = read_frame(d.as_bytes(), Path::new("f.json"), &ReadLimits::default()).unwrap();
        assert_eq!(raw.lines, vec![[1, 0]]);
    }

    #[test]
    fn errors_name_the_element_or_node() {
        let nodes = r#"{"point": {"X": 0, "Y": 0, "Z": 0}, "node_id": 0}, {"point": {"X": 1, "Y": 0, "Z": 0}, "node_id": 1}"#;
        let e = read_frame(doc(nodes, r#"{"end_node_ids": [0, 1]}, {"end_node_ids": [1, 5]}"#).as_bytes(), Path::new("f.json"), &ReadLimits::default()).unwrap_err().to_string();
        assert!(e.contains("f.json, element_list[1]") && e.contains("node 5"), "{e}");
        let e = read_frame(doc(r#"{"point": {"X": 0, "Y": "a", "Z": 0}}"#, "").as_bytes(), Path::new("f.json"), &ReadLimits::default()).unwrap_err().to_string();
        assert!(e.contains("node_list[0]") && e.contains("point.Y"), "{e}");
        let dup = r#"{"point": {"X": 0, "Y": 0, "Z": 0}, "node_id": 3}, {"point": {"X": 1, "Y": 0, "Z": 0}, "node_id": 3}"#;
        let e = read_frame(doc(dup, r#"{"end_node_ids": [3, 3]}"#).as_bytes(), Path::new("f.json"), &ReadLimits::default()).unwrap_err().to_string();
        assert!(e.contains("duplicate node_id 3"), "{e}");
        let e = read_frame(b"{\"node_list\": [\n,]}", Path::new("f.json"), &ReadLimits::default()).unwrap_err().to_string();
        assert!(e.contains("line 2 column"), "{e}");
        let e = read_frame(br#"{"unit": "furlong", "node_list": [], "element_list": []}"#, Path::new("f.json"), &ReadLimits::default()).unwrap_err().to_string();
        assert!(e.contains("unknown unit `furlong`"), "{e}");
    }
}
