//! The direct shader's output is pinned byte for byte: the fast mode must not change when the
//! path tracer or anything shared with it changes. The pinned digests are of frames rendered
//! before the path tracer existed; a deliberate change to the direct shader updates them
//! here, with the reason in the commit.

use pam_render::frame::{FrameSettings, with_scene};
use scenes::preset::{LightKind, Preset, Range};

/// FNV-1a over bytes: a digest that needs no dependency.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The digest of the RGB and depth of view 0 of scene 0 of `preset` at 160x120.
fn digest(mut preset: Preset, seed: u64) -> u64 {
    preset.render.image_size_px = Some([160, 120]);
    let settings = FrameSettings::from_preset(&preset);
    with_scene(&preset, None, seed, 0, |_, layout, prepared| {
        let frame = prepared.render(&layout.views[0], &settings, seed, 0, 0)?;
        let depth: Vec<u8> = frame
            .depth_mm
            .as_raw()
            .iter()
            .flat_map(|d| d.to_le_bytes())
            .collect();
        Ok(fnv1a(frame.rgb.as_raw()) ^ fnv1a(&depth).rotate_left(1))
    })
    .unwrap()
}

#[test]
fn the_builtin_preset_renders_the_pinned_bytes() {
    let preset = Preset::builtin("builtin").unwrap();
    assert_eq!(
        digest(preset, 7),
        14517877304240121849,
        "builtin preset, seed 7"
    );
}

#[test]
fn area_lights_ambient_occlusion_and_supersampling_render_the_pinned_bytes() {
    let mut preset = Preset::builtin("builtin").unwrap();
    preset.lighting.kinds = vec![LightKind::Area];
    preset.lighting.count = Range::new(2, 2);
    preset.render.ambient_occlusion = true;
    preset.render.samples_per_pixel = 4;
    assert_eq!(
        digest(preset, 8),
        13461677287302101170,
        "area lights with AO at 4 spp, seed 8"
    );
}
