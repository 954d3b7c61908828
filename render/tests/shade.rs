//! Shading against closed-form answers on hand-built scenes: brightness and inverse-square
//! falloff of a point light, shadows of a box, penumbrae of area lights, albedo from vertex
//! colours and textures, supersampling, ambient occlusion and determinism across thread counts.

use std::sync::Arc;

use glam::{Affine3A, DMat3, DVec3, Quat, Vec2, Vec3};
use pam_render::accel::{Blas, Instance, SceneAccel};
use pam_render::camera::{Camera, pose_to_affine};
use pam_render::gbuffer::GBuffer;
use pam_render::scene::{Light, LightShape, Material, ShadingInstance, View};
use pam_render::shade::{ShadeSettings, shade_view, to_srgb8};
use scenes::mesh::Texture;
use scenes::{Intrinsics, Mesh, Pose};

mod common;

const MATTE: Material = Material {
    specular: 0.0,
    roughness: 0.5,
    tint: Vec3::ONE,
    metallic: 0.0,
};

/// A white box centred at the origin with half-extents `h` (mm).
fn white_box(h: Vec3) -> Mesh {
    let mut m = common::box_mesh(h);
    m.colors = Some(vec![[255, 255, 255]; m.positions.len()]);
    m
}

/// A rectangle in z = 0 over `[x0, x1] x [y0, y1]` (mm), facing +Z, of one vertex colour.
fn plane(x0: f32, x1: f32, y0: f32, y1: f32, colour: [u8; 3]) -> Mesh {
    Mesh {
        positions: vec![
            Vec3::new(x0, y0, 0.0),
            Vec3::new(x1, y0, 0.0),
            Vec3::new(x1, y1, 0.0),
            Vec3::new(x0, y1, 0.0),
        ],
        uvs: Some(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ]),
        colors: Some(vec![colour; 4]),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Default::default()
    }
    .finish(std::path::Path::new("plane"))
    .unwrap()
}

/// A world-to-camera pose looking from `eye` at `target` (OpenCV axes; world +Z up, or +Y
/// up when looking straight down).
fn look_at(eye: DVec3, target: DVec3) -> Pose {
    let z = (target - eye).normalize();
    let up = if z.cross(DVec3::Z).length() < 1e-9 {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let x = z.cross(up).normalize();
    let y = z.cross(x);
    let r = DMat3::from_cols(x, y, z).transpose();
    Pose::new(r, -(r * eye))
}

fn camera(w: u32, h: u32, f: f64, cx: f64, eye: DVec3, target: DVec3) -> Camera {
    let k = Intrinsics {
        fx: f,
        fy: f,
        cx,
        cy: (h as f64 - 1.0) / 2.0,
        width: w,
        height: h,
    };
    Camera::new(k, look_at(eye, target))
}

fn point_light(p: Vec3, intensity: f32) -> Light {
    Light {
        position_mm: p,
        colour: Vec3::ONE,
        intensity,
        shape: LightShape::Point,
    }
}

type Scene = common::PlacedScene;

/// Shades `view` of `scene`: its G-buffer and linear RGB.
trait Shade {
    fn render(&self, view: &View, s: &ShadeSettings, seed: u64) -> (GBuffer, Vec<Vec3>);
}

impl Shade for Scene {
    fn render(&self, view: &View, s: &ShadeSettings, seed: u64) -> (GBuffer, Vec<Vec3>) {
        self.with_accel(|accel, shading| {
            let g = GBuffer::trace(accel, &view.camera);
            let rgb = shade_view(accel, shading, view, &g, s, seed).unwrap();
            (g, rgb)
        })
    }
}

/// The world point seen by pixel `i`.
fn hit_point(view: &View, g: &GBuffer, i: usize) -> Vec3 {
    let (u, v) = ((i as u32 % g.width) as f64, (i as u32 / g.width) as f64);
    let c2w = view.camera.camera_to_world();
    let ray = view.camera.ray(&c2w, u, v);
    Vec3::from(ray.origin + ray.direction * g.depth_mm[i])
}

fn white_plane() -> Scene {
    Scene {
        meshes: vec![plane(-2000.0, 2000.0, -2000.0, 2000.0, [255; 3])],
        placed: vec![(0, Affine3A::IDENTITY, MATTE)],
    }
}

fn overhead_view(light_height: f32, intensity: f32) -> View {
    View {
        camera: camera(
            64,
            48,
            60.0,
            31.5,
            DVec3::new(0.0, 0.0, 1000.0),
            DVec3::ZERO,
        ),
        lights: vec![point_light(Vec3::new(0.0, 0.0, light_height), intensity)],
        ambient: Vec3::ZERO,
    }
}

#[test]
fn white_plane_facing_a_light_at_1m_is_full_scale_and_falls_off_with_inverse_square() {
    let scene = white_plane();
    for (height, intensity) in [
        (1000.0f32, 1.0f32),
        (2000.0, 1.0),
        (500.0, 1.0),
        (1000.0, 0.5),
    ] {
        let view = overhead_view(height, intensity);
        let (g, rgb) = scene.render(&view, &ShadeSettings::default(), 1);
        // Irradiance I (1 m / d)^2 cos: every pixel, also off-axis, and none speckled dark.
        for (i, c) in rgb.iter().enumerate() {
            let p = hit_point(&view, &g, i);
            let to_light = Vec3::new(0.0, 0.0, height) - p;
            let d = to_light.length();
            let expect = intensity * 1.0e6 / (d * d) * (to_light.z / d);
            assert!(
                (c.x - expect).abs() <= 2e-3 * expect && c.x == c.y && c.y == c.z,
                "light at {height} mm, pixel {i}: {c} expected {expect}"
            );
        }
        let centre = rgb[g.index(32, 24)].x;
        let head_on = intensity * (1000.0 / height).powi(2);
        assert!(
            (centre - head_on).abs() < 0.01 * head_on,
            "centre {centre} vs {head_on}"
        );
    }
}

#[test]
fn grazing_light_on_a_plane_has_no_shadow_acne() {
    // A tilted plane away from the origin, so that rounding errors of the hit points are
    // those of a real scene rather than of an axis-aligned one.
    let rot = Quat::from_axis_angle(Vec3::new(1.0, 2.0, 0.5).normalize(), 0.45);
    let centre = Vec3::new(300.0, -200.0, 150.0);
    let mut scene = white_plane();
    scene.placed[0].1 = Affine3A::from_rotation_translation(rot, centre);
    let (n, t) = (rot * Vec3::Z, rot * Vec3::X);
    let elevation = 8f32.to_radians();
    let eye = centre + rot * Vec3::new(-700.0, -900.0, 500.0);
    let view = View {
        camera: camera(80, 60, 70.0, 39.5, eye.as_dvec3(), centre.as_dvec3()),
        lights: vec![point_light(
            centre + (t * elevation.cos() + n * elevation.sin()) * 1500.0,
            2.0,
        )],
        ambient: Vec3::splat(0.1),
    };
    let on = ShadeSettings::default();
    let off = ShadeSettings {
        shadows: false,
        ..Default::default()
    };
    let (g, a) = scene.render(&view, &on, 3);
    let (_, b) = scene.render(&view, &off, 3);
    let hits = g.instance.iter().filter(|&&i| i == 0).count();
    assert!(hits > 3000, "{hits} plane pixels");
    let speckled = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert_eq!(speckled, 0, "{speckled} pixels darkened by self-shadowing");
}

/// A white 100 mm cube resting on a white plane at the origin.
fn box_scene() -> Scene {
    Scene {
        meshes: vec![
            plane(-1500.0, 1500.0, -1500.0, 1500.0, [255; 3]),
            white_box(Vec3::splat(50.0)),
        ],
        placed: vec![
            (0, Affine3A::IDENTITY, MATTE),
            (
                1,
                Affine3A::from_translation(Vec3::new(0.0, 0.0, 50.0)),
                MATTE,
            ),
        ],
    }
}

const LIGHT: Vec3 = Vec3::new(450.0, 150.0, 450.0);
const AMBIENT: f32 = 0.1;

fn box_view(light: Light, w: u32) -> View {
    View {
        camera: camera(
            w,
            w * 3 / 4,
            w as f64 * 2.5,
            (w as f64 - 1.0) / 2.0,
            DVec3::new(-350.0, -500.0, 600.0),
            DVec3::new(-80.0, 0.0, 20.0),
        ),
        lights: vec![light],
        ambient: Vec3::splat(AMBIENT),
    }
}

/// Whether the segment from `p` to `light` passes through the cube (f64 slab test).
fn shadowed(p: Vec3, light: Vec3) -> bool {
    let (o, d) = (p.as_dvec3(), (light - p).as_dvec3());
    let (lo, hi) = (DVec3::new(-50.0, -50.0, 0.0), DVec3::new(50.0, 50.0, 100.0));
    let (mut t0, mut t1) = (1e-9f64, 1.0f64);
    for a in 0..3 {
        let (ta, tb) = ((lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    t0 <= t1
}

#[test]
fn a_box_shadow_removes_exactly_the_direct_term() {
    let scene = box_scene();
    let view = box_view(point_light(LIGHT, 1.0), 120);
    let off = ShadeSettings {
        shadows: false,
        ..Default::default()
    };
    let (g, lit) = scene.render(&view, &ShadeSettings::default(), 5);
    let (_, unshadowed) = scene.render(&view, &off, 5);
    let (mut dark, mut bright) = (0, 0);
    for i in 0..g.len() {
        if g.instance[i] != 0 {
            continue;
        }
        let p = hit_point(&view, &g, i);
        let s = shadowed(p, LIGHT);
        // Skip pixels within 3 mm of the shadow's outline.
        let near_edge = [(3.0, 0.0), (-3.0, 0.0), (0.0, 3.0), (0.0, -3.0)]
            .iter()
            .any(|&(dx, dy)| shadowed(p + Vec3::new(dx, dy, 0.0), LIGHT) != s);
        if near_edge {
            continue;
        }
        if s {
            dark += 1;
            assert!(
                (lit[i].x - AMBIENT).abs() < 1e-6 && unshadowed[i].x > AMBIENT + 0.3,
                "shadowed pixel {i}: {} (unshadowed {})",
                lit[i].x,
                unshadowed[i].x
            );
        } else {
            bright += 1;
            assert_eq!(lit[i], unshadowed[i], "lit pixel {i} changed");
        }
    }
    assert!(
        dark > 1000 && bright > 3000,
        "{dark} shadowed, {bright} lit"
    );
}

/// Counts plane pixels in shadow, lit, and partially lit, from the fraction of the direct
/// term each keeps.
fn shadow_fractions(light: Light, s: &ShadeSettings) -> (usize, usize, usize) {
    let scene = box_scene();
    let view = box_view(light, 160);
    let off = ShadeSettings {
        shadows: false,
        ..s.clone()
    };
    let (g, lit) = scene.render(&view, s, 9);
    let (_, unshadowed) = scene.render(&view, &off, 9);
    let (mut dark, mut full, mut partial) = (0, 0, 0);
    for i in 0..g.len() {
        let direct = unshadowed[i].x - AMBIENT;
        if g.instance[i] != 0 || direct < 0.05 {
            continue;
        }
        let f = (lit[i].x - AMBIENT) / direct;
        if f < 1e-4 {
            dark += 1;
        } else if f > 1.0 - 1e-4 {
            full += 1;
        } else {
            partial += 1;
        }
    }
    (dark, full, partial)
}

#[test]
fn area_lights_give_a_penumbra_where_point_lights_give_a_hard_edge() {
    let s = ShadeSettings {
        area_light_samples: 16,
        ..Default::default()
    };
    let (dark, full, partial) = shadow_fractions(point_light(LIGHT, 1.0), &s);
    assert!(dark > 2000 && full > 5000, "point: {dark} dark, {full} lit");
    assert_eq!(partial, 0, "a point light gave {partial} partial pixels");
    let area = Light {
        shape: LightShape::Area {
            size_mm: 400.0,
            normal: -LIGHT.normalize(),
        },
        ..point_light(LIGHT, 1.0)
    };
    let (dark, full, partial) = shadow_fractions(area, &s);
    assert!(partial > 2000, "area: only {partial} partial pixels");
    assert!(dark > 300 && full > 3000, "area: {dark} dark, {full} lit");
}

#[test]
fn vertex_colours_and_textures_set_the_albedo() {
    let red = Scene {
        meshes: vec![plane(-2000.0, 2000.0, -2000.0, 2000.0, [255, 0, 0])],
        placed: vec![(0, Affine3A::IDENTITY, MATTE)],
    };
    let mut view = overhead_view(1000.0, 1.0);
    view.ambient = Vec3::splat(0.2);
    let (g, rgb) = red.render(&view, &ShadeSettings::default(), 1);
    let c = rgb[g.index(32, 24)];
    assert!(
        (c.x - 1.2).abs() < 0.012 && c.y == 0.0 && c.z == 0.0,
        "red plane: {c}"
    );
    let img = to_srgb8(&rgb, g.width, g.height);
    assert_eq!(img.get_pixel(32, 24).0, [255, 0, 0]);

    // A 2x1 texture, red on the left (x < 0), blue on the right; a tint scales it.
    let mut tex = image::RgbImage::new(2, 1);
    tex.put_pixel(0, 0, image::Rgb([200, 0, 0]));
    tex.put_pixel(1, 0, image::Rgb([0, 0, 200]));
    let mut m = plane(-2000.0, 2000.0, -2000.0, 2000.0, [0, 255, 0]);
    m.texture = Some(Arc::new(Texture { image: tex }));
    let tint = Material {
        tint: Vec3::new(1.0, 1.0, 0.5),
        ..MATTE
    };
    let textured = Scene {
        meshes: vec![m],
        placed: vec![(0, Affine3A::IDENTITY, tint)],
    };
    view.ambient = Vec3::ZERO;
    let (g, rgb) = textured.render(&view, &ShadeSettings::default(), 1);
    let lin200 = pam_render::shade::tonemap::srgb8_to_linear(200);
    let (left, right) = (rgb[g.index(20, 24)], rgb[g.index(44, 24)]);
    assert!(
        left.x > 0.9 * lin200 && left.y == 0.0 && left.z == 0.0,
        "{left}"
    );
    assert!(
        right.x == 0.0 && right.y == 0.0 && (right.z - 0.5 * left.x).abs() < 0.01,
        "{right}"
    );
}

#[test]
fn a_specular_lobe_adds_a_highlight_around_the_mirror_direction() {
    let shiny = Material {
        specular: 0.5,
        roughness: 0.4,
        tint: Vec3::ONE,
        metallic: 0.0,
    };
    let mut scene = white_plane();
    let view = overhead_view(1000.0, 1.0);
    let (g, matte) = scene.render(&view, &ShadeSettings::default(), 1);
    scene.placed[0].2 = shiny;
    let (_, glossy) = scene.render(&view, &ShadeSettings::default(), 1);
    let centre = g.index(32, 24);
    assert!(
        glossy[centre].x > matte[centre].x + 0.5,
        "{}",
        glossy[centre]
    );
    // 60 degrees off the mirror direction the lobe has died out.
    let corner = g.index(0, 0);
    assert!(glossy[corner].x - matte[corner].x < 0.01 * matte[corner].x);
}

#[test]
fn supersampling_blends_an_edge_pixel() {
    // White for x < 0, black for x > 0; the edge crosses pixel column 32 at u = 32.2.
    let scene = Scene {
        meshes: vec![
            plane(-2000.0, 0.0, -2000.0, 2000.0, [255; 3]),
            plane(0.0, 2000.0, -2000.0, 2000.0, [0; 3]),
        ],
        placed: vec![
            (0, Affine3A::IDENTITY, MATTE),
            (1, Affine3A::IDENTITY, MATTE),
        ],
    };
    let mut view = overhead_view(1000.0, 1.0);
    view.camera = camera(
        64,
        48,
        60.0,
        32.2,
        DVec3::new(0.0, 0.0, 1000.0),
        DVec3::ZERO,
    );
    let one = ShadeSettings::default();
    let many = ShadeSettings {
        samples_per_pixel: 16,
        ..Default::default()
    };
    let (g, a) = scene.render(&view, &one, 2);
    let (_, b) = scene.render(&view, &many, 2);
    // The camera's +x is world -x here, so find the edge column from the G-buffer.
    let v = 24;
    let edge = (1..64)
        .find(|&u| g.instance[g.index(u, v)] != g.instance[g.index(u - 1, v)])
        .unwrap();
    let white_side = if g.instance[g.index(edge, v)] == 0 {
        edge
    } else {
        edge - 1
    };
    let (i, j) = (g.index(white_side, v), g.index(white_side - 3, v));
    let ratio = b[i].x / a[i].x;
    assert!(a[i].x > 0.9, "the centre ray sees white: {}", a[i].x);
    assert!(ratio > 0.6 && ratio < 0.85, "blended ratio {ratio}");
    let inside = b[j].x / a[j].x;
    assert!((inside - 1.0).abs() < 0.01, "interior ratio {inside}");
}

#[test]
fn ambient_occlusion_darkens_the_foot_of_the_box_only() {
    let scene = box_scene();
    let mut view = box_view(point_light(LIGHT, 1.0), 120);
    view.lights.clear();
    view.ambient = Vec3::ONE;
    let s = ShadeSettings {
        ambient_occlusion: true,
        ao_rays: 8,
        ao_distance_mm: 60.0,
        ..Default::default()
    };
    let (g, rgb) = scene.render(&view, &s, 4);
    let (mut far, mut near_dark, mut near) = (0, 0, 0);
    for (i, c) in rgb.iter().enumerate() {
        if g.instance[i] != 0 {
            continue;
        }
        let p = hit_point(&view, &g, i);
        // Distance from the cube's footprint [-50, 50]^2.
        let dx = (p.x.abs() - 50.0).max(0.0);
        let dy = (p.y.abs() - 50.0).max(0.0);
        let d = (dx * dx + dy * dy).sqrt();
        if d > 65.0 {
            far += 1;
            assert_eq!(*c, Vec3::ONE, "open plane pixel {i} occluded");
        } else if d < 10.0 {
            near += 1;
            near_dark += usize::from(c.x < 0.9);
        }
    }
    assert!(far > 3000 && near > 100, "{far} far, {near} near");
    assert!(near_dark * 10 > near * 8, "{near_dark} of {near} darkened");
}

#[test]
fn same_seed_same_bytes_for_any_thread_count() {
    let scene = box_scene();
    let light = Light {
        shape: LightShape::Area {
            size_mm: 300.0,
            normal: -LIGHT.normalize(),
        },
        ..point_light(LIGHT, 1.0)
    };
    let view = box_view(light, 96);
    let s = ShadeSettings {
        samples_per_pixel: 3,
        ambient_occlusion: true,
        ao_rays: 2,
        ..Default::default()
    };
    let run = |threads: usize, seed: u64| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let (g, rgb) = scene.render(&view, &s, seed);
            to_srgb8(&rgb, g.width, g.height).into_raw()
        })
    };
    let one = run(1, 11);
    assert_eq!(one, run(2, 11), "1 and 2 threads differ");
    assert_eq!(one, run(2, 11), "two runs differ");
    assert_ne!(one, run(2, 12), "the seed has no effect");
}

#[test]
fn settings_follow_the_preset_and_bad_input_is_an_error() {
    let preset = scenes::preset::Render {
        samples_per_pixel: 8,
        shadows: false,
        ambient_occlusion: true,
        ..Default::default()
    };
    let s = ShadeSettings::from_preset(&preset);
    assert_eq!(
        (s.samples_per_pixel, s.shadows, s.ambient_occlusion),
        (8, false, true)
    );

    let scene = white_plane();
    let blases: Vec<Blas> = scene.meshes.iter().map(Blas::build).collect();
    let accel = SceneAccel::build(
        blases.iter().collect(),
        vec![Instance {
            blas: 0,
            model_to_world: pose_to_affine(&Pose::IDENTITY),
        }],
    );
    let view = overhead_view(1000.0, 1.0);
    let g = GBuffer::trace(&accel, &view.camera);
    let err = shade_view(&accel, &[], &view, &g, &s, 0).unwrap_err();
    assert!(err.to_string().contains("0 shading instances"), "{err}");
    let bad = ShadeSettings {
        exposure: f32::NAN,
        ..Default::default()
    };
    let inst = [ShadingInstance {
        mesh: &scene.meshes[0],
        model_to_world: Affine3A::IDENTITY,
        material: MATTE,
    }];
    assert!(shade_view(&accel, &inst, &view, &g, &bad, 0).is_err());
}
