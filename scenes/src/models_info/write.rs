//! Writing `models_info.json` in bop_toolkit's layout, byte for byte.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::python_float::PythonFormatter;
use crate::error::{Error, Result};
use crate::model::ModelInfo;
use crate::symmetry::pose_to_bop_4x4;

/// One object as bop_toolkit writes it: fields in sorted key order (`json.dumps(...,
/// sort_keys=True)`), empty symmetry lists left out.
#[derive(Serialize)]
struct InfoOut<'a> {
    diameter: f64,
    min_x: f64,
    min_y: f64,
    min_z: f64,
    size_x: f64,
    size_y: f64,
    size_z: f64,
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    symmetries_continuous: &'a [ContinuousOut],
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    symmetries_discrete: &'a [[f64; 16]],
}

#[derive(Serialize)]
struct ContinuousOut {
    axis: [f64; 3],
    offset: [f64; 3],
}

/// The text of a `models_info.json` for `infos`, in bop_toolkit's layout. Non-finite values
/// are an error naming the object and field (JSON cannot hold them).
pub fn models_info_to_string(infos: &BTreeMap<u32, ModelInfo>) -> Result<String> {
    let mut out = String::from("{\n");
    for (n, (id, info)) in infos.iter().enumerate() {
        check_finite(*id, info)?;
        let continuous: Vec<ContinuousOut> = info
            .symmetries_continuous
            .iter()
            .map(|s| ContinuousOut {
                axis: s.axis,
                offset: s.offset_mm,
            })
            .collect();
        let discrete: Vec<[f64; 16]> = info
            .symmetries_discrete
            .iter()
            .map(pose_to_bop_4x4)
            .collect();
        let one = InfoOut {
            diameter: info.diameter_mm,
            min_x: info.min_mm[0],
            min_y: info.min_mm[1],
            min_z: info.min_mm[2],
            size_x: info.size_mm[0],
            size_y: info.size_mm[1],
            size_z: info.size_mm[2],
            symmetries_continuous: &continuous,
            symmetries_discrete: &discrete,
        };
        let mut buf = Vec::new();
        let mut ser = serde_json::Serializer::with_formatter(&mut buf, PythonFormatter);
        one.serialize(&mut ser)
            .map_err(|e| Error::Invalid(format!("models_info object {id}: {e}")))?;
        out.push_str(&format!("  \"{id}\": "));
        out.push_str(&String::from_utf8_lossy(&buf));
        if n + 1 != infos.len() {
            out.push(',');
        }
        out.push('\n');
    }
    out.push('}');
    Ok(out)
}

/// Writes `infos` to `path` atomically, in bop_toolkit's layout.
pub fn write_models_info(path: &Path, infos: &BTreeMap<u32, ModelInfo>) -> Result<()> {
    let text = models_info_to_string(infos)?;
    crate::io::write_atomic(path, text.as_bytes())
}

fn check_finite(id: u32, info: &ModelInfo) -> Result<()> {
    let bad = |field: &str| {
        Err(Error::Invalid(format!(
            "models_info object {id}, field {field:?}: not finite; JSON needs finite numbers"
        )))
    };
    if !info.diameter_mm.is_finite() {
        return bad("diameter");
    }
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        if !info.min_mm[k].is_finite() {
            return bad(&format!("min_{axis}"));
        }
        if !info.size_mm[k].is_finite() {
            return bad(&format!("size_{axis}"));
        }
    }
    for (i, p) in info.symmetries_discrete.iter().enumerate() {
        if !pose_to_bop_4x4(p).iter().all(|x| x.is_finite()) {
            return bad(&format!("symmetries_discrete[{i}]"));
        }
    }
    for (i, s) in info.symmetries_continuous.iter().enumerate() {
        if !s.axis.iter().chain(&s.offset_mm).all(|x| x.is_finite()) {
            return bad(&format!("symmetries_continuous[{i}]"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;
    use crate::model::ContinuousSymmetry;

    #[test]
    fn layout_matches_bop_toolkit() {
        let mut infos = BTreeMap::new();
        infos.insert(
            10,
            ModelInfo {
                diameter_mm: 164.628,
                min_mm: [-75.0923, -53.5375, -34.6207],
                size_mm: [150.185, 107.075, 69.2414],
                symmetries_discrete: vec![Pose::IDENTITY],
                symmetries_continuous: vec![ContinuousSymmetry {
                    axis: [0.0, 0.0, 1.0],
                    offset_mm: [0.0, 0.0, 0.0],
                }],
            },
        );
        infos.insert(2, ModelInfo::default());
        let text = models_info_to_string(&infos).unwrap();
        let want = "{\n  \"2\": {\"diameter\": 0.0, \"min_x\": 0.0, \"min_y\": 0.0, \"min_z\": 0.0, \
            \"size_x\": 0.0, \"size_y\": 0.0, \"size_z\": 0.0},\n  \"10\": {\"diameter\": 164.628, \
            \"min_x\": -75.0923, \"min_y\": -53.5375, \"min_z\": -34.6207, \"size_x\": 150.185, \
            \"size_y\": 107.075, \"size_z\": 69.2414, \"symmetries_continuous\": [{\"axis\": \
            [0.0, 0.0, 1.0], \"offset\": [0.0, 0.0, 0.0]}], \"symmetries_discrete\": [[1.0, 0.0, \
            0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]]}\n}";
        assert_eq!(text, want);
        assert_eq!(models_info_to_string(&BTreeMap::new()).unwrap(), "{\n}");
        infos.get_mut(&2).unwrap().size_mm[1] = f64::NAN;
        let e = models_info_to_string(&infos).unwrap_err().to_string();
        assert!(e.contains("object 2") && e.contains("size_y"), "{e}");
    }
}
