//! The kitchen objects: a can, two printed boxes, a bowl, a mug and a banana, sized like
//! their YCB counterparts (millimetres).

use std::f32::consts::{FRAC_PI_2, PI};

use glam::{Vec2, Vec3};

use super::builder::{Builder, UvRect};
use super::primitives::{Strip, arc, cuboid, join, revolve, sweep};
use super::textures::{Canvas, Rgb8, shade};
use crate::mesh::Mesh;

const WHITE: Rgb8 = [236, 234, 228];
const INK: Rgb8 = [28, 26, 30];
const METAL: Rgb8 = [172, 174, 178];

fn v2(x: f32, y: f32) -> Vec2 {
    Vec2::new(x, y)
}

/// The six face rectangles of a box texture laid out 3 by 2 (+X, -X, +Y / -Y, +Z, -Z).
pub(crate) fn box_cells(r: UvRect) -> [UvRect; 6] {
    std::array::from_fn(|k| r.cell(k % 3, k / 3, 3, 2).sub(0.01, 0.01, 0.99, 0.99))
}

/// A food can, 102 x 102 x 140 mm: recessed lids behind beaded rims, a label with a front
/// panel and small print on one side, and a pull tab on the top lid.
pub(crate) fn can() -> Mesh {
    let (r, h) = (51.0, 140.0);
    // Image rows run top (v = 0) to bottom, so the label reads upright.
    let strips = [
        Strip::new(vec![v2(0.0, 3.0), v2(r - 5.0, 3.0)], 0.998, 0.94),
        Strip::new(
            vec![
                v2(r - 5.0, 3.0),
                v2(r - 4.0, 0.6),
                v2(r - 2.5, 0.0),
                v2(r - 1.0, 0.8),
                v2(r, 3.0),
            ],
            0.94,
            0.9,
        ),
        Strip::new(vec![v2(r, 3.0), v2(r, h - 3.0)], 0.9, 0.1),
        Strip::new(
            vec![
                v2(r, h - 3.0),
                v2(r - 1.0, h - 0.8),
                v2(r - 2.5, h),
                v2(r - 4.0, h - 0.6),
                v2(r - 5.0, h - 3.0),
            ],
            0.1,
            0.06,
        ),
        Strip::new(vec![v2(r - 5.0, h - 3.0), v2(0.0, h - 3.0)], 0.06, 0.0),
    ];
    let mut b = Builder::new();
    revolve(&mut b, &strips, 64, UvRect::FULL);

    let mut c = Canvas::new(512, 256, 0xCA17);
    let full = UvRect::FULL;
    c.fill(full, METAL);
    c.grain(full, 0.05);
    let label = full.sub(0.0, 0.1, 1.0, 0.9);
    let navy = [30, 48, 110];
    c.fill(label, navy);
    c.bands(
        label,
        &[(0.0, 0.06, [200, 160, 40]), (0.94, 1.0, [200, 160, 40])],
    );
    let front = label.sub(0.06, 0.14, 0.42, 0.86);
    c.fill(front, WHITE);
    c.disc(front, (0.5, 0.36), (0.32, 0.24), [190, 40, 36]);
    c.text(front.sub(0.1, 0.68, 0.9, 0.95), 3, INK);
    c.text(label.sub(0.55, 0.2, 0.92, 0.8), 9, WHITE);
    c.checker(label.sub(0.46, 0.7, 0.52, 0.86), 12, 1, WHITE, INK);
    // The pull tab, on one side of the top lid (polar: u around, v towards the centre).
    c.fill(full.sub(0.05, 0.015, 0.13, 0.045), shade(METAL, 0.6));
    c.grain(label, 0.04);
    b.into_mesh(c.into_texture())
}

/// Paints a printed carton's faces: a different design on each, so no face pair looks alike.
fn print_carton(c: &mut Canvas, cells: [UvRect; 6], base: Rgb8, accent: Rgb8, ink: Rgb8) {
    for (k, &f) in cells.iter().enumerate() {
        c.fill(f, if k % 2 == 0 { base } else { shade(base, 0.85) });
    }
    let [front, back, left, right, top, bottom] = cells;
    c.fill(front.sub(0.08, 0.06, 0.92, 0.3), accent);
    c.text(front.sub(0.14, 0.1, 0.86, 0.26), 2, ink);
    c.disc(front, (0.5, 0.6), (0.32, 0.18), [214, 180, 120]);
    c.speckle(
        front.sub(0.2, 0.45, 0.8, 0.75),
        30,
        (1.0, 2.5),
        [150, 100, 50],
    );
    c.text(front.sub(0.1, 0.84, 0.7, 0.95), 2, WHITE);
    c.fill(back.sub(0.1, 0.08, 0.9, 0.9), WHITE);
    c.text(back.sub(0.14, 0.12, 0.86, 0.86), 16, ink);
    c.bands(left, &[(0.1, 0.16, accent), (0.8, 0.86, accent)]);
    c.text(left.sub(0.1, 0.25, 0.9, 0.7), 8, WHITE);
    c.fill(right.sub(0.15, 0.7, 0.85, 0.92), WHITE);
    c.checker(right.sub(0.2, 0.74, 0.8, 0.88), 22, 1, WHITE, ink);
    c.disc(right, (0.5, 0.3), (0.3, 0.12), accent);
    c.text(top.sub(0.1, 0.2, 0.6, 0.8), 4, ink);
    c.fill(bottom.sub(0.55, 0.3, 0.9, 0.7), WHITE);
    c.grain(UvRect::FULL, 0.03);
}

/// A printed carton of `size` mm on a 512 x 256 texture.
fn carton(size: Vec3, seed: u64, base: Rgb8, accent: Rgb8, ink: Rgb8) -> Mesh {
    let cells = box_cells(UvRect::FULL);
    let mut b = Builder::new();
    cuboid(&mut b, size * 0.5, cells, 10.0);
    let mut c = Canvas::new(512, 256, seed);
    print_carton(&mut c, cells, base, accent, ink);
    b.into_mesh(c.into_texture())
}

/// A tall cracker box, 60 x 158 x 210 mm, red with a yellow title.
pub(crate) fn cracker_box() -> Mesh {
    carton(
        Vec3::new(60.0, 158.0, 210.0),
        0xC4AC,
        [178, 30, 32],
        [246, 206, 40],
        INK,
    )
}

/// A sugar box, 45 x 90 x 175 mm, yellow with a blue title.
pub(crate) fn sugar_box() -> Mesh {
    carton(
        Vec3::new(45.0, 90.0, 175.0),
        0x5A6A,
        [240, 208, 70],
        [40, 70, 150],
        [120, 30, 30],
    )
}

/// A ceramic bowl, 160 mm across and 57 mm high: flat foot, a curved wall 4 mm thick and a
/// rounded rim. Its texture depends on height only, so it keeps its rotational symmetry.
pub(crate) fn bowl() -> Mesh {
    let quarter = |c: Vec2, ax: Vec2, a0: f32, a1: f32| -> Vec<Vec2> {
        (0..=16)
            .map(|k| {
                let a = a0 + (a1 - a0) * k as f32 / 16.0;
                c + v2(ax.x * a.sin(), -ax.y * a.cos())
            })
            .collect()
    };
    let (wall, wall_at) = join(&[
        quarter(v2(40.0, 55.0), v2(40.0, 50.0), 0.0, FRAC_PI_2),
        arc(v2(78.0, 55.0), 2.0, 0.0, PI, 8),
        quarter(v2(36.0, 55.0), v2(40.0, 46.0), FRAC_PI_2, 0.0),
        vec![v2(36.0, 9.0), v2(18.0, 9.0), v2(0.0, 9.0)],
    ]);
    let v_wall = |f: f32| 0.2 + 0.79 * f;
    let strips = [
        Strip::new(vec![v2(0.0, 0.0), v2(40.0, 0.0)], 0.0, 0.1),
        Strip::new(vec![v2(40.0, 0.0), v2(40.0, 5.0)], 0.1, 0.2),
        Strip::new(wall, v_wall(0.0), v_wall(1.0)),
    ];
    let mut b = Builder::new();
    revolve(&mut b, &strips, 64, UvRect::FULL);

    let mut c = Canvas::new(64, 256, 0xB0B1);
    let glaze = [226, 220, 200];
    let blue = [46, 84, 150];
    c.fill(UvRect::FULL, glaze);
    c.fill(UvRect::FULL.sub(0.0, 0.0, 1.0, 0.2), [170, 140, 110]);
    let rim = v_wall(wall_at[1]);
    let inner_end = v_wall(wall_at[3]);
    c.fill(UvRect::new(0.0, rim - 0.1, 1.0, rim - 0.06), blue);
    c.fill(UvRect::new(0.0, rim - 0.02, 1.0, rim + 0.04), blue);
    c.fill(UvRect::new(0.0, inner_end - 0.03, 1.0, inner_end), blue);
    // Row-wise shading only: per-pixel noise would break the symmetry the bowl declares.
    let shades: Vec<f32> = (0..256)
        .map(|k| 0.94 + 0.06 * ((k * 37 % 11) as f32 / 10.0))
        .collect();
    c.paint(UvRect::FULL, |_, t, old| {
        shade(old, shades[((t * 256.0) as usize).min(255)])
    });
    b.into_mesh(c.into_texture())
}

/// A mug, 80 mm across and 85 mm high with a D-shaped handle at +X: a revolved cup with a
/// 4 mm wall and a swept handle whose ends sit inside the wall. A logo on one side.
pub(crate) fn mug() -> Mesh {
    let (r, h, t) = (40.0, 85.0, 4.0);
    let (profile, at) = join(&[
        vec![v2(0.0, 0.0), v2(r - 3.0, 0.0)],
        arc(v2(r - 3.0, 3.0), 3.0, -FRAC_PI_2, 0.0, 4),
        vec![v2(r, 3.0), v2(r, h)],
        arc(v2(r - t / 2.0, h), t / 2.0, 0.0, PI, 8),
        vec![v2(r - t, h), v2(r - t, 10.0)],
        arc(v2(r - t - 4.0, 10.0), 4.0, 0.0, -FRAC_PI_2, 4),
        vec![v2(r - t - 4.0, 6.0), v2(0.0, 6.0)],
    ]);
    let body = UvRect::new(0.0, 0.0, 1.0, 0.8);
    let mut b = Builder::new();
    revolve(&mut b, &[Strip::new(profile, 1.0, 0.0)], 48, body);

    let (zc, ax, az) = (h * 0.5 + 2.0, 32.0, 26.0);
    let path: Vec<Vec3> = (0..=32)
        .map(|k| {
            let a = -FRAC_PI_2 + PI * k as f32 / 32.0;
            Vec3::new(r - 2.0 + ax * a.cos(), 0.0, zc + az * a.sin())
        })
        .collect();
    let handle = UvRect::new(0.0, 0.8, 0.8, 1.0);
    let cap = UvRect::new(0.8, 0.8, 1.0, 1.0);
    sweep(
        &mut b,
        &path,
        Vec3::Y,
        |_, d| v2(5.5 * d.x, 7.5 * d.y),
        16,
        handle,
        [cap, cap],
    );

    let mut c = Canvas::new(256, 256, 0x3064);
    let glaze = [40, 110, 90];
    c.fill(UvRect::FULL, glaze);
    // The profile runs from the outer bottom (v = 1) to the inner bottom (v = 0).
    let v = |f: f32| body.at(0.0, 1.0 - f).y;
    let (wall_lo, wall_hi, inside) = (v(at[2]), v(at[3]), v(at[4]));
    c.fill(UvRect::new(0.0, 0.0, 1.0, inside), WHITE);
    c.fill(UvRect::new(0.0, v(at[1]), 1.0, 0.8), shade(glaze, 0.6));
    let outer = UvRect::new(0.0, wall_hi, 1.0, wall_lo);
    c.bands(outer, &[(0.06, 0.1, WHITE)]);
    // The logo faces +Y, a quarter turn from the handle.
    let logo = outer.sub(0.17, 0.25, 0.33, 0.8);
    c.fill(logo, WHITE);
    c.disc(logo, (0.5, 0.35), (0.3, 0.22), [220, 120, 30]);
    c.text(logo.sub(0.1, 0.65, 0.9, 0.95), 2, INK);
    c.grain(UvRect::FULL, 0.03);
    b.into_mesh(c.into_texture())
}

/// A banana, about 170 x 55 x 32 mm: a ridged, tapering tube swept along an arc in the XY
/// plane, a green stem at one end, a dark tip at the other, brown speckles and a sticker on
/// top.
pub(crate) fn banana() -> Mesh {
    let (rc, half) = (120.0f32, 45f32.to_radians());
    let path: Vec<Vec3> = (0..=40)
        .map(|k| {
            let a = -half + 2.0 * half * k as f32 / 40.0;
            Vec3::new(rc * a.sin(), rc * a.cos(), 0.0)
        })
        .collect();
    let radius = |s: f32| 3.5 + 14.5 * (PI * s.powf(1.15)).sin().max(0.0).powf(0.6);
    let section = |s: f32, d: Vec2| {
        // Five soft ridges, flatter top to bottom.
        let ridge = 1.0 + 0.06 * (5.0 * d.y.atan2(d.x)).cos();
        radius(s) * ridge * v2(d.x, 0.88 * d.y)
    };
    let tube = UvRect::new(0.0, 0.0, 1.0, 0.85);
    let caps = [
        UvRect::new(0.0, 0.85, 0.5, 1.0),
        UvRect::new(0.5, 0.85, 1.0, 1.0),
    ];
    let mut b = Builder::new();
    sweep(&mut b, &path, Vec3::Z, section, 20, tube, caps);

    let mut c = Canvas::new(256, 256, 0xBA7A);
    let yellow = [232, 200, 60];
    c.fill(UvRect::FULL, yellow);
    c.paint(tube, |s, t, old| {
        let ridge = (s * 5.0 - (s * 5.0).round()).abs();
        let mut px = if ridge < 0.04 { shade(old, 0.8) } else { old };
        if t > 0.8 {
            let g = (t - 0.8) / 0.2;
            px = [
                (px[0] as f32 * (1.0 - 0.5 * g)) as u8,
                px[1],
                (px[2] as f32 * (1.0 - 0.3 * g)) as u8,
            ];
        }
        px
    });
    c.speckle(
        tube.sub(0.0, 0.05, 1.0, 0.9),
        140,
        (0.6, 2.0),
        [110, 70, 30],
    );
    c.fill(tube.sub(0.0, 0.0, 1.0, 0.04), [70, 50, 30]);
    c.fill(tube.sub(0.0, 0.95, 1.0, 1.0), [90, 110, 50]);
    c.fill(caps[0], [50, 36, 24]);
    c.fill(caps[1], [110, 120, 70]);
    // The sticker, on top (the section's +Z side is a quarter of the way round).
    c.disc(tube, (0.25, 0.45), (0.06, 0.05), [30, 80, 170]);
    c.disc(tube, (0.25, 0.45), (0.03, 0.025), WHITE);
    c.grain(UvRect::FULL, 0.05);
    b.into_mesh(c.into_texture())
}
