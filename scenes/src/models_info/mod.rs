//! BOP `models_info.json`: per-object diameter, bounding box and symmetries, in millimetres.
//!
//! The file maps decimal object ids to objects with `diameter`, `min_x`, `min_y`, `min_z`,
//! `size_x`, `size_y`, `size_z` and optionally `symmetries_discrete` (row-major 4x4 matrices,
//! translation in mm) and `symmetries_continuous` (`{"axis": [3], "offset": [3 mm]}`).
//!
//! The writer reproduces bop_toolkit's `inout.save_json` layout byte for byte: one object per
//! line, `"id": {...}` with the object's keys sorted, `", "` and `": "` separators, Python's
//! float notation (`1.0`, `1e-05`), no newline after the closing brace. Ids are written in
//! numeric order. Every read error names the file, the object key and the field.
//!
//! - `read`: [`read_models_info`], [`parse_models_info`].
//! - `write`: [`write_models_info`], [`models_info_to_string`].
//! - `python_float`: Python's float notation ([`python_float_repr`]) and separators.

mod python_float;
mod read;
mod write;

pub use python_float::python_float_repr;
pub use read::{parse_models_info, read_models_info};
pub use write::{models_info_to_string, write_models_info};

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use crate::geometry::Pose;
    use crate::model::{ContinuousSymmetry, ModelInfo};

    fn sample_infos() -> BTreeMap<u32, ModelInfo> {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut infos = BTreeMap::new();
        for id in [1u32, 2, 10, 11, 100] {
            // Full-precision values: the round trip must hold to the last bit.
            let mut r = || rng.random_range(-300.0..300.0f64);
            let mut info = ModelInfo {
                diameter_mm: r().abs(),
                min_mm: [r(), r(), r()],
                size_mm: [r().abs(), r().abs(), r().abs() * 1e-9],
                ..Default::default()
            };
            if id == 10 {
                let q = crate::geometry::Quaternion::new(r(), r(), r(), r()).normalized();
                info.symmetries_discrete = vec![Pose::from_quaternion(
                    q,
                    glam::DVec3::new(r(), r(), r() * 1e20),
                )];
            }
            if id == 11 {
                info.symmetries_continuous = vec![ContinuousSymmetry {
                    axis: [r(), r(), r()],
                    offset_mm: [r(), 0.0, -0.0],
                }];
            }
            infos.insert(id, info);
        }
        infos
    }

    #[test]
    fn write_then_read_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("models/models_info.json");
        let infos = sample_infos();
        write_models_info(&path, &infos).unwrap();
        let back = read_models_info(&path).unwrap();
        assert_eq!(back, infos);
        // Ids in numeric order (a string sort would put "10" before "2").
        let text = std::fs::read_to_string(&path).unwrap();
        let pos = |k: &str| text.find(&format!("\"{k}\": {{")).unwrap();
        assert!(pos("1") < pos("2") && pos("2") < pos("10") && pos("10") < pos("100"));
    }
}
