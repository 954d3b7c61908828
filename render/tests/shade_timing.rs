//! Timing of shading and the sensor models, not a check (ignored by default): ten built-in
//! objects on a plane at 640x480, one point light with shadows, 1 spp, against the G-buffer
//! trace alone.

use glam::{Affine3A, DMat3, DVec3, Quat, Vec2, Vec3};
use pam_render::accel::{Blas, Instance, SceneAccel};
use pam_render::camera::Camera;
use pam_render::gbuffer::GBuffer;
use pam_render::scene::{Light, LightShape, Material, ShadingInstance, View};
use pam_render::shade::{ShadeSettings, shade_view, to_srgb8};
use scenes::{Intrinsics, Mesh, Pose};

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

fn point_light(p: Vec3, intensity: f32) -> Light {
    Light {
        position_mm: p,
        colour: Vec3::ONE,
        intensity,
        shape: LightShape::Point,
    }
}

/// `cargo test --release -p pam-render --test shade_timing -- --ignored
/// --nocapture`. Ten built-in objects on a plane at 640x480, one point light with shadows,
/// 1 spp, against the G-buffer trace alone.
#[test]
#[ignore]
fn timing_ten_objects_640x480() {
    let shapes = scenes::procedural::builtin_shapes();
    let mut meshes: Vec<Mesh> = shapes.into_iter().take(10).map(|s| s.mesh).collect();
    meshes.push(plane(-1000.0, 1000.0, -1000.0, 1000.0, [200, 190, 170]));
    let mut placed = Vec::new();
    for (k, m) in meshes.iter().enumerate().take(10) {
        let b = m.aabb();
        let (x, y) = (
            (k % 4) as f32 * 130.0 - 195.0,
            (k / 4) as f32 * 130.0 - 130.0,
        );
        let t = Vec3::new(x, y, -b.min.z);
        let yaw = Quat::from_rotation_z(k as f32 * 0.7);
        placed.push((
            k,
            Affine3A::from_rotation_translation(yaw, t),
            Material::default(),
        ));
    }
    placed.push((10, Affine3A::IDENTITY, Material::default()));
    let view = View {
        camera: Camera::new(
            Intrinsics::LINEMOD,
            look_at(DVec3::new(-300.0, -550.0, 600.0), DVec3::ZERO),
        ),
        lights: vec![point_light(Vec3::new(400.0, -300.0, 1000.0), 1.2)],
        ambient: Vec3::splat(0.2),
    };
    let blases: Vec<Blas> = meshes.iter().map(Blas::build).collect();
    let instances = placed
        .iter()
        .map(|&(blas, model_to_world, _)| Instance {
            blas,
            model_to_world,
        })
        .collect();
    let accel = SceneAccel::build(blases.iter().collect(), instances);
    let shading: Vec<ShadingInstance> = placed
        .iter()
        .map(|&(m, model_to_world, material)| ShadingInstance {
            mesh: &meshes[m],
            model_to_world,
            material,
        })
        .collect();
    let median = |f: &mut dyn FnMut()| {
        let mut t: Vec<f64> = (0..7)
            .map(|_| {
                let start = std::time::Instant::now();
                f();
                start.elapsed().as_secs_f64()
            })
            .collect();
        t.sort_by(f64::total_cmp);
        t[3]
    };
    let mut g = GBuffer::trace(&accel, &view.camera);
    let t_trace = median(&mut || g = GBuffer::trace(&accel, &view.camera));
    let s = ShadeSettings::default();
    let t_shade = median(&mut || {
        std::hint::black_box(shade_view(&accel, &shading, &view, &g, &s, 1).unwrap());
    });
    let bare = ShadeSettings {
        shadows: false,
        ..Default::default()
    };
    let t_bare = median(&mut || {
        std::hint::black_box(shade_view(&accel, &shading, &view, &g, &bare, 1).unwrap());
    });
    let rgb = shade_view(&accel, &shading, &view, &g, &s, 1).unwrap();
    let t_srgb = median(&mut || {
        std::hint::black_box(to_srgb8(&rgb, g.width, g.height));
    });
    let depth = scenes::preset::DepthSensor {
        noise: scenes::preset::DepthNoiseModel::Kinect,
        sigma_at_1m_mm: 1.9,
        sigma_z_exponent: 2.0,
        lateral_sigma_px: 0.5,
        grazing_dropout_deg: 80.0,
        edge_dropout_mm: 50.0,
        ..Default::default()
    };
    let t_depth = median(&mut || {
        std::hint::black_box(
            pam_render::sensor::noisy_depth(&g, &shading, &view.camera, &depth, 1).unwrap(),
        );
    });
    let noise = scenes::preset::RgbSensor {
        shot_noise: 1e-3,
        read_noise: 5e-3,
        blur_sigma_px: scenes::preset::Range::fixed(0.7),
        exposure_jitter_stops: 0.3,
        white_balance_jitter: 0.05,
    };
    let t_rgb = median(&mut || {
        std::hint::black_box(pam_render::sensor::noisy_rgb(&rgb, 640, 480, &noise, 1).unwrap());
    });
    println!(
        "shade_view without shadows {:.1} ms; to_srgb8 {:.1} ms; noisy_depth (kinect, all on) {:.1} ms; noisy_rgb (all on) {:.1} ms",
        t_bare * 1e3,
        t_srgb * 1e3,
        t_depth * 1e3,
        t_rgb * 1e3
    );
    let px = g.len() as f64;
    let hits = g.hits.iter().filter(|h| h.is_some()).count() as f64;
    let objects = g.instance.iter().filter(|&&i| i < 10).count();
    println!(
        "threads {}; {:.0}% of pixels hit, {objects} on objects",
        rayon::current_num_threads(),
        100.0 * hits / px
    );
    println!(
        "GBuffer::trace {:.1} ms ({:.2} Mrays/s); shade_view {:.1} ms (<= {:.0} shadow rays, {:.2} Mrays/s)",
        t_trace * 1e3,
        px / t_trace / 1e6,
        t_shade * 1e3,
        hits,
        hits / t_shade / 1e6
    );
}
