//! `pam-render preview`: one frame as a picture to look at: RGB, colourised depth, and the
//! visible masks over a dimmed RGB with each amodal silhouette's outline, side by side.

use std::path::Path;

use image::{Rgb, RgbImage};
use scenes::preset::Preset;
use scenes::{Error, Result};

use crate::frame::{Frame, FrameSettings, with_scene};

/// Which frame to preview.
#[derive(Debug, Clone)]
pub struct PreviewConfig {
    pub preset: Preset,
    pub models_dir: Option<std::path::PathBuf>,
    pub seed: u64,
    pub scene: u32,
    pub view: u32,
}

/// Renders the frame (the same bytes a dataset run would write for it) and returns it.
pub fn render_single_frame(cfg: &PreviewConfig) -> Result<Frame> {
    let preset = &cfg.preset;
    if cfg.view >= preset.camera.views_per_scene {
        return Err(Error::Invalid(format!(
            "--view {}: the preset has {} views per scene",
            cfg.view, preset.camera.views_per_scene
        )));
    }
    let settings = FrameSettings::from_preset(preset);
    with_scene(
        preset,
        cfg.models_dir.as_deref(),
        cfg.seed,
        cfg.scene as u64,
        |_, layout, prepared| {
            prepared.render(
                &layout.views[cfg.view as usize],
                &settings,
                cfg.seed,
                cfg.scene as u64,
                cfg.view as u64,
            )
        },
    )
}

/// Renders the frame and writes the three panels as one PNG.
pub fn write_preview(cfg: &PreviewConfig, out: &Path) -> Result<()> {
    let frame = render_single_frame(cfg)?;
    let sheet = contact_sheet(&frame);
    let mut bytes = Vec::new();
    sheet
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| Error::Invalid(format!("encoding the preview: {e}")))?;
    scenes::io::write_atomic(out, &bytes)
}

/// RGB | depth | masks, side by side.
pub fn contact_sheet(frame: &Frame) -> RgbImage {
    let (w, h) = frame.rgb.dimensions();
    let mut sheet = RgbImage::new(3 * w, h);
    let valid: Vec<f32> = frame
        .depth_mm
        .pixels()
        .map(|p| p[0])
        .filter(|&d| d > 0.0)
        .collect();
    let lo = valid.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = valid.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    for y in 0..h {
        for x in 0..w {
            let c = *frame.rgb.get_pixel(x, y);
            sheet.put_pixel(x, y, c);
            let d = frame.depth_mm.get_pixel(x, y)[0];
            let depth_colour = if d > 0.0 && hi > lo {
                colormap(1.0 - (d - lo) / (hi - lo))
            } else {
                Rgb([0, 0, 0])
            };
            sheet.put_pixel(w + x, y, depth_colour);
            sheet.put_pixel(2 * w + x, y, Rgb(c.0.map(|v| v / 3)));
        }
    }
    for (i, a) in frame.annotations.iter().enumerate() {
        let col = palette(i);
        for y in 0..h {
            for x in 0..w {
                if a.mask_visib.get_pixel(x, y)[0] > 0 {
                    let base = sheet.get_pixel(2 * w + x, y).0;
                    let mix = |k: usize| ((base[k] as u16 + col[k] as u16 * 2) / 3) as u8;
                    sheet.put_pixel(2 * w + x, y, Rgb([mix(0), mix(1), mix(2)]));
                }
                // The amodal outline: silhouette pixels with a background 4-neighbour.
                let inside = |xx: i64, yy: i64| {
                    xx >= 0
                        && yy >= 0
                        && xx < w as i64
                        && yy < h as i64
                        && a.mask.get_pixel(xx as u32, yy as u32)[0] > 0
                };
                let (xi, yi) = (x as i64, y as i64);
                if inside(xi, yi)
                    && !(inside(xi - 1, yi)
                        && inside(xi + 1, yi)
                        && inside(xi, yi - 1)
                        && inside(xi, yi + 1))
                {
                    sheet.put_pixel(2 * w + x, y, Rgb(col));
                }
            }
        }
    }
    sheet
}

/// A perceptually ordered blue-to-yellow ramp for depth (near = bright).
fn colormap(t: f32) -> Rgb<u8> {
    let t = t.clamp(0.0, 1.0);
    let stops = [
        [48.0, 18.0, 59.0],
        [33.0, 145.0, 140.0],
        [253.0, 231.0, 37.0],
    ];
    let (a, b, f) = if t < 0.5 {
        (stops[0], stops[1], t * 2.0)
    } else {
        (stops[1], stops[2], t * 2.0 - 1.0)
    };
    Rgb([0, 1, 2].map(|k| (a[k] + (b[k] - a[k]) * f) as u8))
}

fn palette(i: usize) -> [u8; 3] {
    const P: [[u8; 3]; 8] = [
        [230, 25, 75],
        [60, 180, 75],
        [255, 225, 25],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 240, 240],
        [240, 50, 230],
    ];
    P[i % P.len()]
}
