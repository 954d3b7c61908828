//! Float depth as OpenEXR (`depth_exr/{im:06}.exr`): the exact z-depth in mm, one `Z` channel
//! of f32, beside BOP's quantised 16-bit PNG. Not part of the BOP format; readers that do not
//! know it ignore the folder.

use std::path::Path;

use exr::prelude::*;

use super::images::DepthMm;
use crate::error::{Error, Result as SceneResult};

/// Writes depth (mm, 0 = missing) as a single-channel f32 EXR, atomically.
pub fn write_depth_exr(path: &Path, depth_mm: &DepthMm) -> SceneResult<()> {
    let (w, h) = depth_mm.dimensions();
    let channel = AnyChannel::new("Z", FlatSamples::F32(depth_mm.as_raw().clone()));
    super::exr_file::write_layer(path, (w as usize, h as usize), "depth_mm", vec![channel])
}

/// Reads a depth EXR written by [`write_depth_exr`] (or any EXR whose first layer has a `Z`
/// channel of f32 or f16 samples), in mm.
pub fn read_depth_exr(path: &Path) -> SceneResult<DepthMm> {
    let image = read_first_flat_layer_from_file(path)
        .map_err(|e| Error::format(path, "EXR", e.to_string()))?;
    let layer = image.layer_data;
    let size = layer.size;
    let z = layer
        .channel_data
        .list
        .iter()
        .find(|c| c.name.to_string() == "Z")
        .ok_or_else(|| {
            Error::format(
                path,
                "channels",
                "no `Z` channel; expected the depth in mm as channel Z",
            )
        })?;
    let values: Vec<f32> = match &z.sample_data {
        FlatSamples::F32(v) => v.clone(),
        FlatSamples::F16(v) => v.iter().map(|x| x.to_f32()).collect(),
        FlatSamples::U32(_) => {
            return Err(Error::format(
                path,
                "channel Z",
                "u32 samples; expected f32 or f16 depth in mm",
            ));
        }
    };
    DepthMm::from_raw(size.0 as u32, size.1 as u32, values).ok_or_else(|| {
        Error::format(
            path,
            "channel Z",
            "sample count does not match the image size",
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_depth_round_trips_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.exr");
        let depth = DepthMm::from_fn(7, 5, |x, y| {
            image::Luma([if x == 3 {
                0.0
            } else {
                600.0 + x as f32 * 0.123 + y as f32 * 17.0
            }])
        });
        write_depth_exr(&p, &depth).unwrap();
        assert_eq!(read_depth_exr(&p).unwrap(), depth);
        std::fs::write(&p, b"not an exr").unwrap();
        let e = read_depth_exr(&p).unwrap_err().to_string();
        assert!(e.contains("d.exr"), "{e}");
    }
}
