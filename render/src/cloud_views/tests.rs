//! Tests of the rendered-view cloud set: the points against the posed meshes (brute-force
//! distances, not the renderer's BVH), the written layout, and thread independence.

use std::collections::BTreeMap;
use std::path::Path;

use glam::DVec3;
use scenes::clouds::{ClassCloudSet, CloudOptions, Selection, Split};

use super::*;

/// The closest point of triangle `abc` to `p` (Ericson, Real-Time Collision Detection 5.1.5).
fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// The distance from `p` (model frame, mm) to the mesh, over every triangle.
fn distance_to_mesh(mesh: &scenes::Mesh, p: DVec3) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize].as_dvec3());
            closest_on_triangle(p, a, b, c).distance(p)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Every file under `root` by relative path, with its bytes.
fn files(root: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let rel = path
                    .strip_prefix(root)
                    .unwrap()
                    .to_string_lossy()
                    .into_owned();
                out.insert(rel, std::fs::read(&path).unwrap());
            }
        }
    }
    out
}

fn in_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

fn two_objects(out: &Path) -> CloudViewsConfig {
    CloudViewsConfig {
        objects: Some(vec![ObjectRef::from("mug"), ObjectRef::from("can")]),
        out: out.to_path_buf(),
        views: 3,
        seed: 11,
        ..Default::default()
    }
}

#[test]
fn closest_point_helper_matches_hand_values() {
    let (a, b, c) = (DVec3::ZERO, DVec3::X * 2.0, DVec3::Y * 2.0);
    // Above the face, beyond an edge, beyond a corner.
    let cases = [
        (DVec3::new(0.5, 0.5, 3.0), DVec3::new(0.5, 0.5, 0.0)),
        (DVec3::new(1.0, -1.0, 0.0), DVec3::new(1.0, 0.0, 0.0)),
        (DVec3::new(2.0, 2.0, 0.0), DVec3::new(1.0, 1.0, 0.0)),
        (DVec3::new(-1.0, -1.0, 1.0), DVec3::ZERO),
        (DVec3::new(3.0, -1.0, 0.0), DVec3::new(2.0, 0.0, 0.0)),
    ];
    for (p, want) in cases {
        let got = closest_on_triangle(p, a, b, c);
        assert!(got.distance(want) < 1e-12, "{p}: {got} != {want}");
    }
}

#[test]
fn two_objects_three_views_lie_on_their_surfaces_for_any_thread_count() {
    let one = tempfile::tempdir().unwrap();
    let two = tempfile::tempdir().unwrap();
    let summary = in_pool(1, || render_cloud_views(&two_objects(one.path())).unwrap());
    in_pool(2, || render_cloud_views(&two_objects(two.path())).unwrap());
    let (a, b) = (files(one.path()), files(two.path()));
    // 6 clouds and 3 lists.
    assert_eq!(a.len(), 9, "{:?}", a.keys().collect::<Vec<_>>());
    assert!(a == b, "the files differ between 1 and 2 threads");
    assert_eq!(
        (
            summary.views_rendered,
            summary.train_items,
            summary.test_items
        ),
        (6, 4, 2)
    );
    assert_eq!((summary.views_skipped, summary.views_padded), (0, 0));
    assert!(summary.min_visible_pixels > 1024, "{}", summary.report());

    let set = ClassCloudSet::open(one.path()).unwrap();
    assert_eq!(set.class_names, ["can", "mug"]);
    let names: Vec<(&str, Split)> = set
        .items
        .iter()
        .map(|i| (i.name.as_str(), i.split))
        .collect();
    assert_eq!(
        names,
        [
            ("can_0001", Split::Train),
            ("can_0002", Split::Train),
            ("mug_0001", Split::Train),
            ("mug_0002", Split::Train),
            ("can_0003", Split::Test),
            ("mug_0003", Split::Test),
        ]
    );

    let cfg = two_objects(one.path());
    let catalogue = scenes::Catalogue::builtin();
    let raw = CloudOptions {
        points: 1024,
        normals: true,
        normalize: false,
        selection: Selection::First,
        seed: 0,
    };
    for (index, item) in set.items.iter().enumerate() {
        let object = catalogue.by_name(&set.class_names[item.class_id]).unwrap();
        let view: u32 = item
            .name
            .rsplit_once('_')
            .unwrap()
            .1
            .parse::<u32>()
            .unwrap()
            - 1;
        let cloud = set.load(index, &raw).unwrap();
        assert_eq!(cloud.len(), 1024);
        assert!(cloud.centroid().length() < 1e-6, "{}", item.name);
        let max = cloud.points.iter().map(|p| p.length()).fold(0.0, f32::max);
        assert!((max - 1.0).abs() < 1e-6, "{}: max norm {max}", item.name);
        // Distinct pixels: nothing was padded.
        let mut sorted: Vec<[u32; 3]> = cloud
            .points
            .iter()
            .map(|p| p.to_array().map(f32::to_bits))
            .collect();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), 1024, "{}", item.name);

        // The renderer's own account of the view, to map the file's points back to the model.
        let library = ModelLibrary::build(vec![object.clone()], Vec::new());
        let rendered = render_view(&library.models[0], &cfg, view);
        let (canonical, to_camera) = rendered.canonical.as_ref().unwrap();
        assert_eq!(
            canonical, &cloud,
            "{}: the file is not the rendered cloud",
            item.name
        );
        // The object is in front of the camera, near its optical axis.
        let c = to_camera.centre;
        assert!(
            c.z > 0.0 && c.x.abs() < 0.3 * c.z && c.y.abs() < 0.3 * c.z,
            "{c}"
        );
        let to_model = rendered.object_to_camera.inverse();
        let normals = cloud.normals.as_ref().unwrap();
        let mut worst = 0.0f64;
        for (p, n) in cloud.points.iter().zip(normals) {
            let p_cam = to_camera.invert(*p);
            worst = worst.max(distance_to_mesh(
                &object.mesh,
                to_model.transform_point(p_cam),
            ));
            // Normals are unit and face the camera.
            assert!((n.length() - 1.0).abs() < 1e-5);
            assert!(
                n.as_dvec3().dot(p_cam) <= 1e-6,
                "{}: {n} at {p_cam}",
                item.name
            );
        }
        assert!(
            worst < 2e-3,
            "{}: a point lies {worst} mm off the mesh",
            item.name
        );
    }
}

#[test]
fn small_views_are_padded_by_repetition_or_skipped() {
    let dir = tempfile::tempdir().unwrap();
    // A 64x48 image: a few hundred object pixels, fewer than the 1024 points.
    let cfg = CloudViewsConfig {
        objects: Some(vec![ObjectRef::from("can")]),
        out: dir.path().to_path_buf(),
        views: 2,
        intrinsics: Intrinsics::LINEMOD.scaled(0.1),
        ..Default::default()
    };
    let summary = render_cloud_views(&cfg).unwrap();
    assert_eq!((summary.views_padded, summary.views_skipped), (2, 0));
    let text = std::fs::read_to_string(dir.path().join("can/can_0001.txt")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1024);
    let library = ModelLibrary::build(load_objects(&cfg).unwrap(), Vec::new());
    let visible = render_view(&library.models[0], &cfg, 0).visible_pixels;
    assert!((100..1024).contains(&visible), "{visible}");
    // Every visible pixel is there floor(1024 / visible) or one more times, in a shuffled
    // order: the first `visible` lines are not the pixels in image order.
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for line in &lines {
        *counts.entry(line).or_default() += 1;
    }
    assert_eq!(counts.len(), visible);
    let least = 1024 / visible;
    assert!(counts.values().all(|&c| c == least || c == least + 1));
    let first: std::collections::BTreeSet<&str> = lines[..visible].iter().copied().collect();
    assert!(
        first.len() < visible,
        "the first {visible} lines are all distinct"
    );

    let skipped = tempfile::tempdir().unwrap();
    let cfg = CloudViewsConfig {
        out: skipped.path().to_path_buf(),
        min_pixels: 5000,
        ..cfg
    };
    let summary = render_cloud_views(&cfg).unwrap();
    assert_eq!((summary.views_skipped, summary.train_items), (2, 0));
    let written = files(skipped.path());
    assert_eq!(written.len(), 3, "{:?}", written.keys().collect::<Vec<_>>());
    assert_eq!(written["modelnet40_train.txt"], b"");
    assert_eq!(written["modelnet40_shape_names.txt"], b"can\n");
}

#[test]
fn splits_options_and_objects() {
    let split = |views, train_fraction| {
        let cfg = CloudViewsConfig {
            views,
            train_fraction,
            ..Default::default()
        };
        (cfg.train_views(), cfg.split_of(views - 1))
    };
    assert_eq!(split(100, 0.8), (80, Split::Test));
    assert_eq!(split(3, 0.8), (2, Split::Test));
    assert_eq!(split(2, 1.0), (1, Split::Test));
    assert_eq!(split(1, 0.8), (1, Split::Train));
    for bad in [
        CloudViewsConfig {
            views: 0,
            ..Default::default()
        },
        CloudViewsConfig {
            fill: 1.5,
            ..Default::default()
        },
        CloudViewsConfig {
            train_fraction: -0.1,
            ..Default::default()
        },
    ] {
        assert!(render_cloud_views(&bad).is_err());
    }
    let cfg = CloudViewsConfig {
        objects: Some(vec![ObjectRef::from("teapot")]),
        ..Default::default()
    };
    let e = load_objects(&cfg).unwrap_err().to_string();
    assert!(e.contains("teapot") && e.contains("mug"), "{e}");
    let by_id = CloudViewsConfig {
        objects: Some(vec![ObjectRef::from(1u32), ObjectRef::from("can")]),
        ..Default::default()
    };
    // Id 1 is the can: listed twice, rendered once.
    assert_eq!(load_objects(&by_id).unwrap().len(), 1);
    // A view's set-up depends on the object and view, not on which other objects are in.
    let can = &load_objects(&by_id).unwrap()[0];
    let (p0, c0) = view_setup(can, &cfg, 0);
    let (p1, _) = view_setup(can, &cfg, 1);
    assert_ne!(p0, p1);
    assert!((p0.r.determinant() - 1.0).abs() < 1e-12);
    // The bounding-box centre sits at the world origin, where the camera looks.
    let centre = can.mesh.aabb().center().as_dvec3();
    assert!(p0.transform_point(centre).length() < 1e-9);
    let on_axis = c0.world_to_camera.transform_point(DVec3::ZERO);
    assert!(on_axis.x.abs() < 1e-9 && on_axis.y.abs() < 1e-9 && on_axis.z > 0.0);
}

#[test]
fn object_frame_and_fixed_scale_keep_alignment_and_size() {
    let camera_cfg = CloudViewsConfig {
        objects: Some(vec![ObjectRef::from("mug")]),
        views: 3,
        ..Default::default()
    };
    let object_cfg = CloudViewsConfig {
        frame: ViewFrame::Object,
        scale: ViewScale::FixedMm(100.0),
        ..camera_cfg.clone()
    };
    let objects = load_objects(&camera_cfg).unwrap();
    let mesh = objects[0].mesh.clone();
    let library = ModelLibrary::build(objects, Vec::new());
    for view in 0..3 {
        let seen = render_view(&library.models[0], &camera_cfg, view);
        let aligned = render_view(&library.models[0], &object_cfg, view);
        let (camera_cloud, to_camera) = seen.canonical.as_ref().unwrap();
        let (object_cloud, to_model) = aligned.canonical.as_ref().unwrap();
        assert_eq!(to_model.scale, 100.0);
        let to_model_pose = seen.object_to_camera.inverse();
        let mut worst_mesh = 0.0f64;
        let mut worst_pair = 0.0f64;
        for (p, q) in object_cloud.points.iter().zip(&camera_cloud.points) {
            // Read back with the fixed scale, the point is on the model in its own frame...
            let p_model = to_model.invert(*p);
            worst_mesh = worst_mesh.max(distance_to_mesh(&mesh, p_model));
            // ... and it is the camera-frame point of the same pixel, moved into that frame.
            let q_model = to_model_pose.transform_point(to_camera.invert(*q));
            worst_pair = worst_pair.max((p_model - q_model).length());
        }
        assert!(
            worst_mesh < 2e-3,
            "view {view}: {worst_mesh} mm off the mesh"
        );
        assert!(
            worst_pair < 1e-3,
            "view {view}: {worst_pair} mm between frames"
        );
        // The size survives: the radius in file units is the radius in mm over 100 mm.
        let radius = object_cloud
            .points
            .iter()
            .map(|p| p.length())
            .fold(0.0, f32::max);
        assert!(
            (radius as f64 * 100.0 - to_camera.scale).abs() < 1e-2,
            "{radius}"
        );
        // The file order is shuffled: the first 128 points are spread over the whole view
        // (in image order they would be its top rows, far from the centroid).
        let head: DVec3 = object_cloud.points[..128]
            .iter()
            .map(|p| p.as_dvec3())
            .sum::<DVec3>()
            / 128.0;
        assert!(head.length() < 0.2 * radius as f64, "view {view}: {head}");
    }
    let bad = CloudViewsConfig {
        scale: ViewScale::FixedMm(0.0),
        ..object_cfg
    };
    assert!(
        render_cloud_views(&bad)
            .unwrap_err()
            .to_string()
            .contains("scale")
    );
}
