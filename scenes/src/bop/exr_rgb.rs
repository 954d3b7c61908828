//! Linear RGB radiance as OpenEXR (`rgb_linear/{im:06}.exr`): the renderer's radiance at the
//! sRGB image's exposure, before sensor noise and tone mapping, as channels `R`, `G`, `B` of
//! f32. Not part of the BOP format; readers that do not know it ignore the folder.

use std::path::Path;

use exr::prelude::*;
use image::Rgb32FImage;

use crate::error::{Error, Result as SceneResult};

/// Longest side a linear RGB EXR may have when read back (the presets' image bound).
pub const MAX_SIDE: usize = 8192;

/// Writes linear RGB as a three-channel f32 EXR, atomically.
pub fn write_rgb_linear_exr(path: &Path, rgb: &Rgb32FImage) -> SceneResult<()> {
    let (w, h) = rgb.dimensions();
    let channel = |c: usize, name: &str| {
        let samples: Vec<f32> = rgb.as_raw().iter().skip(c).step_by(3).copied().collect();
        AnyChannel::new(name, FlatSamples::F32(samples))
    };
    super::exr_file::write_layer(
        path,
        (w as usize, h as usize),
        "rgb_linear",
        vec![channel(0, "R"), channel(1, "G"), channel(2, "B")],
    )
}

/// Reads the `R`, `G`, `B` channels (f32 or f16) of an EXR's first layer, such as one that
/// [`write_rgb_linear_exr`] wrote. Sides above [`MAX_SIDE`] are refused before reading.
pub fn read_rgb_linear_exr(path: &Path) -> SceneResult<Rgb32FImage> {
    super::exr_file::layer_size(path, MAX_SIDE)?;
    let image = read_first_flat_layer_from_file(path)
        .map_err(|e| Error::format(path, "EXR", e.to_string()))?;
    let layer = image.layer_data;
    let channel = |name: &str| -> SceneResult<Vec<f32>> {
        let c = layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .ok_or_else(|| {
                Error::format(
                    path,
                    "channels",
                    format!("no `{name}` channel; expected linear R, G and B"),
                )
            })?;
        match &c.sample_data {
            FlatSamples::F32(v) => Ok(v.clone()),
            FlatSamples::F16(v) => Ok(v.iter().map(|x| x.to_f32()).collect()),
            FlatSamples::U32(_) => Err(Error::format(
                path,
                format!("channel {name}"),
                "u32 samples; expected f32 or f16 radiance",
            )),
        }
    };
    let (r, g, b) = (channel("R")?, channel("G")?, channel("B")?);
    let n = layer.size.0 * layer.size.1;
    if r.len() != n || g.len() != n || b.len() != n {
        return Err(Error::format(
            path,
            "channels",
            "sample count does not match the image size",
        ));
    }
    let data = (0..n).flat_map(|i| [r[i], g[i], b[i]]).collect();
    Rgb32FImage::from_raw(layer.size.0 as u32, layer.size.1 as u32, data).ok_or_else(|| {
        Error::format(
            path,
            "channels",
            "sample count does not match the image size",
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_rgb_round_trips_exactly_and_a_cut_file_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.exr");
        let img = Rgb32FImage::from_fn(6, 4, |x, y| {
            image::Rgb([
                x as f32 * 0.37,
                y as f32 * 1.5e3,
                1.0 / (1.0 + (x * y) as f32),
            ])
        });
        write_rgb_linear_exr(&p, &img).unwrap();
        assert_eq!(read_rgb_linear_exr(&p).unwrap(), img);
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        let e = read_rgb_linear_exr(&p).unwrap_err().to_string();
        assert!(e.contains("c.exr"), "{e}");
    }
}
