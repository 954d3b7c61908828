//! The workshop objects: a C-clamp, a cordless drill, a foam brick, a wooden block and a
//! marker, sized like their YCB counterparts (millimetres).

use std::f32::consts::{FRAC_PI_2, PI};

use glam::{DMat3, DVec3, Mat3, Vec2, Vec3};

use super::builder::{Builder, UvRect};
use super::groceries::box_cells;
use super::primitives::{Strip, arc, cuboid, extrude, join, revolve, rounded_polygon};
use super::textures::{Canvas, Rgb8, shade};
use crate::geometry::Pose;
use crate::mesh::Mesh;

const INK: Rgb8 = [24, 24, 26];
const WHITE: Rgb8 = [232, 232, 226];
const STEEL: Rgb8 = [160, 164, 170];

fn v2(x: f32, y: f32) -> Vec2 {
    Vec2::new(x, y)
}

/// A revolved part with one texture rectangle, placed with `rot` then `offset` (mm).
fn revolved(strips: &[Strip], segments: usize, rect: UvRect, rot: Mat3, offset: Vec3) -> Builder {
    let mut part = Builder::new();
    revolve(&mut part, strips, segments, rect);
    let mut b = Builder::new();
    b.append(&part, rot, offset);
    b
}

/// A cylinder-like profile `(0, 0) -> (r, 0) -> ... -> (0, top)` as three strips (bottom,
/// side, top) split at the given `v` fractions.
fn capped(side: Vec<Vec2>, v: [f32; 4]) -> Vec<Strip> {
    let (first, last) = (side[0], side[side.len() - 1]);
    vec![
        Strip::new(vec![v2(0.0, first.y), first], v[0], v[1]),
        Strip::new(side, v[1], v[2]),
        Strip::new(vec![last, v2(0.0, last.y)], v[2], v[3]),
    ]
}

/// A C-clamp lying on its side, about 90 x 150 x 26 mm: an extruded C frame with rounded
/// corners, a threaded screw through the lower jaw with a knob below it and a swivel pad
/// inside the jaws.
pub(crate) fn clamp() -> Mesh {
    let frame = rounded_polygon(
        &[
            (v2(0.0, 0.0), 10.0),
            (v2(70.0, 0.0), 3.0),
            (v2(70.0, 22.0), 3.0),
            (v2(18.0, 22.0), 6.0),
            (v2(18.0, 128.0), 6.0),
            (v2(90.0, 128.0), 3.0),
            (v2(90.0, 150.0), 3.0),
            (v2(0.0, 150.0), 10.0),
        ],
        4,
    );
    let wall = UvRect::new(0.0, 0.0, 1.0, 0.25);
    let (top, bottom) = (
        UvRect::new(0.0, 0.25, 0.5, 0.75),
        UvRect::new(0.5, 0.25, 1.0, 0.75),
    );
    let (screw, knob, pad) = (
        UvRect::new(0.0, 0.75, 0.5, 1.0),
        UvRect::new(0.5, 0.75, 0.75, 1.0),
        UvRect::new(0.75, 0.75, 1.0, 1.0),
    );
    let mut b = Builder::new();
    extrude(&mut b, &frame, (-8.0, 8.0), 30.0, [wall, top, bottom]);

    // Parts revolve about +Z; a quarter turn about X lays that axis along +Y.
    let along_y = Mat3::from_rotation_x(-FRAC_PI_2);
    let axis = |y: f32| Vec3::new(50.0, y, 0.0);
    let thread: Vec<Vec2> = (0..=89)
        .map(|k| v2(if k % 2 == 0 { 4.2 } else { 5.0 }, 1.5 * k as f32))
        .collect();
    let parts = [
        revolved(
            &capped(thread, [0.0, 0.05, 0.95, 1.0]),
            24,
            screw,
            along_y,
            axis(-32.0),
        ),
        revolved(
            &capped(
                join(&[
                    arc(v2(10.0, 3.0), 3.0, -FRAC_PI_2, 0.0, 3),
                    arc(v2(10.0, 12.0), 3.0, 0.0, FRAC_PI_2, 3),
                ])
                .0,
                [0.0, 0.3, 0.7, 1.0],
            ),
            32,
            knob,
            along_y,
            axis(-45.0),
        ),
        revolved(
            &capped(vec![v2(11.0, 0.0), v2(11.0, 4.0)], [0.0, 0.4, 0.6, 1.0]),
            32,
            pad,
            along_y,
            axis(100.0),
        ),
    ];
    for p in &parts {
        b.merge(p);
    }

    let mut c = Canvas::new(512, 256, 0xC1A5);
    let paint = [222, 96, 28];
    c.fill(UvRect::FULL, paint);
    c.fill(bottom, shade(paint, 0.85));
    // A stamped maker's plate and a scale on the top face only.
    c.fill(top.sub(0.02, 0.35, 0.18, 0.65), INK);
    c.text(top.sub(0.04, 0.4, 0.16, 0.6), 3, WHITE);
    c.checker(top.sub(0.3, 0.86, 0.95, 0.9), 30, 1, INK, paint);
    c.fill(bottom.sub(0.7, 0.05, 0.92, 0.12), WHITE);
    c.speckle(wall, 120, (0.5, 1.5), shade(paint, 0.7));
    c.fill(screw, STEEL);
    c.paint(screw, |_, t, old| {
        shade(old, 0.85 + 0.15 * (t * 180.0).sin().abs())
    });
    c.fill(knob, INK);
    c.fill(pad, shade(STEEL, 0.8));
    c.grain(UvRect::FULL, 0.04);
    b.into_mesh(c.into_texture())
}

/// A cordless drill standing on its battery, about 190 x 72 x 183 mm: a revolved motor
/// housing along +X, a chuck with a bit, a slanted extruded handle, a trigger and a battery
/// pack. A brand label on the +Y side and vents on top.
pub(crate) fn drill() -> Mesh {
    let housing_uv = UvRect::new(0.0, 0.0, 1.0, 0.3);
    let chuck_uv = UvRect::new(0.0, 0.3, 0.5, 0.45);
    let handle_uv = [
        UvRect::new(0.0, 0.45, 1.0, 0.6),
        UvRect::new(0.0, 0.6, 0.5, 0.8),
        UvRect::new(0.5, 0.6, 1.0, 0.8),
    ];
    let battery_uv = box_cells(UvRect::new(0.0, 0.8, 0.75, 1.0));
    let trigger_uv = [UvRect::new(0.76, 0.81, 0.99, 0.99); 6];

    // Revolved about +Z, then a quarter turn about Y lays that axis along +X.
    let along_x = Mat3::from_rotation_y(FRAC_PI_2);
    let dome: Vec<Vec2> = (0..=10)
        .map(|k| {
            let a = FRAC_PI_2 * k as f32 / 10.0;
            v2(31.0 * a.sin(), 22.0 - 22.0 * a.cos())
        })
        .collect();
    let (body, _) = join(&[dome, vec![v2(31.0, 22.0), v2(31.0, 95.0)]]);
    let housing = [
        Strip::new(body, 0.0, 0.7),
        Strip::new(vec![v2(31.0, 95.0), v2(24.0, 120.0)], 0.7, 0.9),
        Strip::new(vec![v2(24.0, 120.0), v2(0.0, 120.0)], 0.9, 1.0),
    ];
    let chuck = [
        Strip::new(vec![v2(0.0, 0.0), v2(15.0, 0.0)], 0.0, 0.05),
        Strip::new(vec![v2(15.0, 0.0), v2(15.0, 24.0)], 0.05, 0.4),
        Strip::new(
            vec![v2(15.0, 24.0), v2(12.0, 32.0), v2(5.0, 35.0)],
            0.4,
            0.5,
        ),
        Strip::new(vec![v2(5.0, 35.0), v2(2.5, 35.0)], 0.5, 0.52),
        Strip::new(vec![v2(2.5, 35.0), v2(2.5, 72.0)], 0.52, 0.95),
        Strip::new(vec![v2(2.5, 72.0), v2(0.0, 76.0)], 0.95, 1.0),
    ];
    let mut b = revolved(&housing, 48, housing_uv, along_x, Vec3::ZERO);
    b.merge(&revolved(
        &chuck,
        32,
        chuck_uv,
        along_x,
        Vec3::new(115.0, 0.0, 0.0),
    ));

    // The handle is drawn in the XZ plane and extruded across Y.
    let outline = rounded_polygon(
        &[
            (v2(28.0, -128.0), 8.0),
            (v2(78.0, -128.0), 8.0),
            (v2(88.0, -10.0), 8.0),
            (v2(38.0, -10.0), 8.0),
        ],
        4,
    );
    let mut handle = Builder::new();
    extrude(&mut handle, &outline, (-16.0, 16.0), 30.0, handle_uv);
    let [wall, top, _] = handle_uv;
    b.append(&handle, Mat3::from_rotation_x(FRAC_PI_2), Vec3::ZERO);
    let mut boxes = Builder::new();
    cuboid(&mut boxes, Vec3::new(48.0, 36.0, 16.0), battery_uv, 10.0);
    b.append(&boxes, Mat3::IDENTITY, Vec3::new(58.0, 0.0, -136.0));
    let mut trigger = Builder::new();
    cuboid(&mut trigger, Vec3::new(6.0, 7.0, 12.0), trigger_uv, 10.0);
    b.append(&trigger, Mat3::IDENTITY, Vec3::new(90.0, 0.0, -38.0));

    let mut c = Canvas::new(512, 512, 0xD811);
    let teal = [20, 120, 130];
    c.fill(UvRect::FULL, INK);
    c.fill(housing_uv, teal);
    c.bands(housing_uv, &[(0.62, 0.68, [240, 190, 30])]);
    // u = 0 faces down (-Z), 0.25 faces +Y, 0.5 up.
    let label = housing_uv.sub(0.18, 0.25, 0.32, 0.6);
    c.fill(label, WHITE);
    c.text(label.sub(0.1, 0.1, 0.9, 0.9), 4, INK);
    for k in 0..5 {
        let s = 0.44 + 0.025 * k as f32;
        c.fill(housing_uv.sub(s, 0.3, s + 0.012, 0.55), INK);
    }
    c.fill(chuck_uv.sub(0.0, 0.5, 1.0, 1.0), STEEL);
    c.checker(wall, 40, 1, INK, shade(INK, 1.8));
    c.fill(top.sub(0.2, 0.2, 0.5, 0.35), [240, 190, 30]);
    c.text(top.sub(0.2, 0.4, 0.6, 0.5), 2, shade(INK, 2.5));
    let [front, ..] = battery_uv;
    c.fill(front.sub(0.1, 0.2, 0.9, 0.5), [240, 190, 30]);
    c.text(front.sub(0.15, 0.6, 0.85, 0.9), 2, WHITE);
    c.fill(trigger_uv[0], shade(teal, 0.7));
    c.grain(UvRect::FULL, 0.04);
    b.into_mesh(c.into_texture())
}

/// A foam brick, 50 x 75 x 50 mm, red foam with speckle, laid out so that a half turn about
/// Z leaves its appearance unchanged (see [`half_turn_z`]).
pub(crate) fn brick() -> Mesh {
    // Whole-pixel rectangles, so that mirroring pixels mirrors texture space exactly.
    let [sides_x, sides_y, top, bottom] =
        [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(i, j)| UvRect::FULL.cell(i, j, 2, 2));
    let mut b = Builder::new();
    // Opposite side faces share a rectangle: the half turn maps one onto the other.
    cuboid(
        &mut b,
        Vec3::new(25.0, 37.5, 25.0),
        [sides_x, sides_x, sides_y, sides_y, top, bottom],
        10.0,
    );
    let mut c = Canvas::new(256, 256, 0xB41C);
    let foam = [196, 40, 36];
    c.fill(UvRect::FULL, foam);
    c.speckle(UvRect::FULL, 900, (0.5, 1.6), shade(foam, 0.65));
    c.speckle(UvRect::FULL, 300, (0.5, 1.2), shade(foam, 1.25));
    // A printed mark at one end of each side face breaks every symmetry but the half turn.
    c.fill(sides_x.sub(0.05, 0.1, 0.2, 0.3), WHITE);
    c.fill(sides_y.sub(0.7, 0.75, 0.9, 0.85), WHITE);
    c.fill(top.sub(0.1, 0.1, 0.3, 0.2), WHITE);
    c.point_symmetric(top);
    c.point_symmetric(bottom);
    b.into_mesh(c.into_texture())
}

/// The brick's symmetry: a half turn about Z through its centre.
pub(crate) fn half_turn_z() -> Pose {
    Pose::new(
        DMat3::from_cols(DVec3::NEG_X, DVec3::NEG_Y, DVec3::Z),
        DVec3::ZERO,
    )
}

/// A wooden block, 85 x 85 x 200 mm, each face with its own grain.
pub(crate) fn wood_block() -> Mesh {
    let cells = box_cells(UvRect::FULL);
    let mut b = Builder::new();
    cuboid(&mut b, Vec3::new(42.5, 42.5, 100.0), cells, 10.0);
    let mut c = Canvas::new(384, 256, 0x300D);
    for &cell in &cells {
        c.wood(cell, [214, 170, 112], [150, 100, 58]);
    }
    c.grain(UvRect::FULL, 0.03);
    b.into_mesh(c.into_texture())
}

/// A marker lying along Y, about 21 x 24 x 130 mm: nib, barrel, a wider cap and a clip on
/// top of the cap. A label on one side.
pub(crate) fn marker() -> Mesh {
    let (tip, _) = join(&[
        vec![v2(3.0, 6.0), v2(8.0, 10.0)],
        arc(v2(7.5, 12.0), 2.0, -PI / 4.0, 0.0, 2),
        vec![v2(9.5, 12.0), v2(9.5, 95.0)],
    ]);
    let body = [
        Strip::new(vec![v2(0.0, 0.0), v2(3.0, 0.0)], 0.0, 0.02),
        Strip::new(vec![v2(3.0, 0.0), v2(3.0, 6.0)], 0.02, 0.06),
        Strip::new(tip, 0.06, 0.72),
        Strip::new(vec![v2(9.5, 95.0), v2(10.5, 95.0)], 0.72, 0.73),
        Strip::new(
            join(&[
                vec![v2(10.5, 95.0), v2(10.5, 128.0)],
                arc(v2(8.5, 128.0), 2.0, 0.0, FRAC_PI_2, 3),
            ])
            .0,
            0.73,
            0.97,
        ),
        Strip::new(vec![v2(8.5, 130.0), v2(0.0, 130.0)], 0.97, 1.0),
    ];
    let rect = UvRect::new(0.0, 0.0, 1.0, 0.9);
    let mut part = Builder::new();
    revolve(&mut part, &body, 32, rect);
    let clip = [UvRect::new(0.02, 0.91, 0.98, 0.99); 6];
    let mut c_part = Builder::new();
    cuboid(&mut c_part, Vec3::new(2.0, 1.5, 14.0), clip, 10.0);
    part.append(&c_part, Mat3::IDENTITY, Vec3::new(0.0, -11.5, 112.0));
    let mut b = Builder::new();
    // Local +Z (the axis) becomes +Y, local -Y (the clip) becomes +Z.
    b.append(&part, Mat3::from_rotation_x(-FRAC_PI_2), Vec3::ZERO);

    let mut c = Canvas::new(256, 256, 0x3A2C);
    let blue = [30, 60, 160];
    c.fill(UvRect::FULL, WHITE);
    c.fill(rect.sub(0.0, 0.0, 1.0, 0.06), INK);
    c.fill(rect.sub(0.0, 0.06, 1.0, 0.1), blue);
    c.fill(rect.sub(0.0, 0.72, 1.0, 1.0), blue);
    c.fill(rect.sub(0.0, 0.62, 1.0, 0.66), blue);
    // Local u = 0.5 faces local -X; the label sits a quarter turn from the clip.
    let label = rect.sub(0.4, 0.2, 0.6, 0.58);
    c.fill(label, blue);
    c.text(label.sub(0.15, 0.05, 0.85, 0.95), 3, WHITE);
    c.fill(UvRect::new(0.0, 0.9, 1.0, 1.0), shade(blue, 0.8));
    c.grain(UvRect::FULL, 0.03);
    b.into_mesh(c.into_texture())
}
