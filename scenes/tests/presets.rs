//! Scene presets: the shipped files, parsing errors, every validation rule, object checks,
//! and resolving a name or a file.

mod common;

use scenes::Intrinsics;
use scenes::preset::{
    CameraModel, CustomIntrinsics, DepthNoiseModel, DistractorSource, LightKind, ObjectRef,
    ObjectSet, Placement, Preset, Range, RgbFormat, Support, Visibility,
};

fn builtin(name: &str) -> Preset {
    Preset::builtin(name).unwrap_or_else(|| panic!("no shipped preset {name}"))
}

/// The error text of `from_toml_str(text)`, which must fail.
fn parse_err(text: &str) -> String {
    match Preset::from_toml_str(text, "test.toml") {
        Ok(p) => panic!("accepted:\n{text}\n{p:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn shipped_presets_parse_validate_and_round_trip() {
    assert_eq!(
        Preset::names(),
        ["builtin", "ycbv", "lm", "ycbv_pbr", "lm_pbr"]
    );
    for &name in Preset::names() {
        let p = builtin(name);
        assert_eq!(p.name, name);
        assert!(!p.description.is_empty());
        p.validate().unwrap();
        let text = p.to_toml_string().unwrap();
        let q = Preset::from_toml_str(&text, "saved.toml").unwrap();
        assert_eq!(p, q, "{name} changed in the round trip:\n{text}");
        assert_eq!(q.to_toml_string().unwrap(), text, "{name}: unstable output");
        assert_eq!(q.origin().to_str(), Some("saved.toml"));
        assert!(
            p.sensor.is_clean(),
            "{name}: shipped presets have a clean sensor"
        );
    }
    assert!(Preset::builtin("tless").is_none());
}

#[test]
fn shipped_presets_follow_their_recipes() {
    let b = builtin("builtin");
    assert_eq!(b.objects.set, ObjectSet::Builtin);
    assert_eq!(
        (b.intrinsics().width, b.intrinsics().height),
        (640, 480),
        "builtin camera size"
    );

    let y = builtin("ycbv");
    assert_eq!(y.objects.set, ObjectSet::Ycbv);
    assert_eq!(y.intrinsics(), Intrinsics::YCBV_CAMERA_1);
    assert_eq!(y.camera.depth_scale, 0.1);
    assert_eq!(y.camera.distance_mm, Range::new(613.0, 1244.0));
    assert_eq!(y.camera.elevation_deg, Range::new(5.0, 89.0));
    assert_eq!(y.objects.targets_per_scene, Range::new(10, 10));
    assert!(!y.objects.repeats);
    assert_eq!(y.scene.placement, Placement::Physics);
    assert_eq!(y.render.rgb_format, RgbFormat::Jpg);
    assert_eq!(y.render.visib_delta_mm, 15.0);
    assert_eq!(y.render.visibility, Visibility::Bop19);
    assert_eq!(builtin("builtin").render.visibility, Visibility::Exact);

    let l = builtin("lm");
    assert_eq!(l.render.visibility, Visibility::Bop19);
    assert_eq!(l.objects.set, ObjectSet::Lm);
    assert_eq!(l.intrinsics(), Intrinsics::LINEMOD);
    assert_eq!(l.camera.depth_scale, 1.0);
    assert_eq!(l.camera.distance_mm, Range::new(601.0, 1102.0));
    assert_eq!(l.camera.elevation_deg, Range::new(0.0, 90.0));
    assert_eq!(l.scene.placement, Placement::Stable);
    assert!(l.scene.upright);
}

#[test]
fn shipped_object_selections_fit_the_shared_meshes() {
    let Some(ycbv) = common::shared("meshes/ycbv") else {
        return;
    };
    let mut names: Vec<String> = std::fs::read_dir(&ycbv)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    assert_eq!(names.len(), 21);
    builtin("ycbv").validate_objects(&names).unwrap();

    let Some(lm) = common::shared("meshes/lm/object_names.json") else {
        return;
    };
    let map: std::collections::BTreeMap<String, String> =
        serde_json::from_str(&std::fs::read_to_string(lm).unwrap()).unwrap();
    let mut known: Vec<(u32, &str)> = map
        .iter()
        .map(|(id, n)| (id.parse().unwrap(), n.as_str()))
        .collect();
    known.sort();
    let chosen = builtin("lm").selected_objects(&known).unwrap();
    assert_eq!(chosen.len(), known.len());
}

#[test]
fn omitted_sections_take_defaults() {
    let p = Preset::from_toml_str("name = \"tiny\"", "tiny.toml").unwrap();
    assert_eq!(p.description, "");
    assert_eq!(p.objects.set, ObjectSet::Builtin);
    assert!(p.sensor.is_clean());
    assert_eq!(p.render.visib_delta_mm, 15.0);
    assert_eq!(p.render.visibility, Visibility::Exact);
    let p = Preset::from_toml_str(
        "name = \"t\"\n[camera]\nviews_per_scene = 2\ndistance_mm = { min = 700, max = 800 }",
        "t.toml",
    )
    .unwrap();
    assert_eq!(p.camera.views_per_scene, 2);
    assert_eq!(p.camera.distance_mm, Range::new(700.0, 800.0));
    assert_eq!(
        p.camera.depth_scale, 0.1,
        "untouched field keeps its default"
    );
    assert!(parse_err("description = \"no name\"").contains("name"));
}

#[test]
fn every_optional_field_round_trips() {
    let mut p = builtin("builtin");
    p.objects.select = vec![ObjectRef::Name("cube".into()), ObjectRef::Id(3)];
    p.objects.distractor_source = DistractorSource::Set;
    p.camera.intrinsics = CameraModel::Custom(CustomIntrinsics {
        fx: 500.5,
        fy: 501.25,
        cx: 159.5,
        cy: 119.5,
        width: 320,
        height: 240,
    });
    p.render.image_size_px = Some([640, 480]);
    p.scene.support = Support::Table;
    p.lighting.kinds = vec![LightKind::Area];
    p.sensor.depth.noise = DepthNoiseModel::Kinect;
    p.sensor.depth.sigma_at_1m_mm = 1.9;
    p.sensor.depth.sigma_z_exponent = 2.0;
    p.sensor.depth.range_mm = Some(Range::new(400.0, 4000.0));
    p.sensor.rgb.blur_sigma_px = Range::new(0.0, 0.8);
    p.validate().unwrap();
    let text = p.to_toml_string().unwrap();
    let q = Preset::from_toml_str(&text, "saved.toml").unwrap();
    assert_eq!(p, q, "{text}");
    assert!(!q.sensor.is_clean());
    // The override doubles the 320x240 camera.
    let k = q.intrinsics();
    assert_eq!((k.width, k.height), (640, 480));
    assert_eq!(k.fx, 1001.0);
    assert_eq!(k.cx, (159.5 + 0.5) * 2.0 - 0.5);
}

#[test]
fn unknown_fields_are_rejected_with_name_and_line() {
    let e = parse_err("name = \"x\"\n\n[camera]\nviews_per_scene = 3\nfocal_mm = 4.0\n");
    assert!(e.contains("focal_mm"), "{e}");
    assert!(e.contains("line 5"), "{e}");
    assert!(e.contains("test.toml"), "{e}");
    let e = parse_err("name = \"x\"\n[lights]\ncount = 1\n");
    assert!(e.contains("lights") && e.contains("line 2"), "{e}");
    let e = parse_err(
        "name = \"x\"\n[camera]\nintrinsics = { fx = 1.0, fy = 1.0, cx = 0.0, cy = 0.0, width = 4, height = 4, skew = 0.0 }\n",
    );
    assert!(e.contains("skew") && e.contains("line 3"), "{e}");
    let e = parse_err("name = \"x\"\n[camera]\nintrinsics = \"kinect2\"\n");
    assert!(e.contains("kinect2") && e.contains("ycbv1"), "{e}");
    let e = parse_err("name = \"x\"\n[scene]\nplacement = \"float\"\n");
    assert!(e.contains("float") && e.contains("line 3"), "{e}");
}

#[test]
fn type_errors_carry_line_and_column() {
    let e = parse_err("name = \"x\"\n[camera]\nviews_per_scene = \"many\"\n");
    assert!(e.contains("line 3, column 19"), "{e}");
    let e = parse_err("name = \"x\"\n[objects]\ntargets_per_scene = [1, 2, 3]\n");
    assert!(e.contains("line 3"), "{e}");
    let e = parse_err("name = \"x\"\n[render]\nshadows = 1\n");
    assert!(e.contains("line 3, column 11"), "{e}");
    let e = parse_err("name = \"x\"\n[render\n");
    assert!(e.contains("line 2"), "{e}");
}

#[test]
fn validation_errors_name_the_field_and_its_line() {
    let text = "name = \"x\"\n[camera]\ndistance_mm = [900, 600]\n";
    let e = parse_err(text);
    assert!(e.contains("camera.distance_mm (line 3)"), "{e}");
    assert!(e.contains("min 900 > max 600"), "{e}");
    let e = parse_err("name = \"x\"\n[lighting]\nkinds = [\"point\", \"point\"]\n");
    assert!(e.contains("lighting.kinds[1] (line 3)"), "{e}");
}

type Breaker = fn(&mut Preset);

/// A custom camera with `fy = 1` and `cx = 1`.
fn custom(fx: f64, cy: f64, width: u32, height: u32) -> CameraModel {
    CameraModel::Custom(CustomIntrinsics {
        fx,
        fy: 1.0,
        cx: 1.0,
        cy,
        width,
        height,
    })
}

#[test]
fn every_validation_rule_has_a_failing_case() {
    // (field path in the message, what the message says, how to break the builtin preset)
    let cases: &[(&str, &str, Breaker)] = &[
        ("name", "non-empty", |p| p.name = " ".into()),
        ("objects.targets_per_scene", "min 5 > max 2", |p| {
            p.objects.targets_per_scene = Range::new(5, 2)
        }),
        ("objects.targets_per_scene", "at least 1", |p| {
            p.objects.targets_per_scene = Range::new(0, 2)
        }),
        ("objects.distractors_per_scene", "min <= max", |p| {
            p.objects.distractors_per_scene = Range::new(3, 1)
        }),
        ("objects.targets_per_scene", "at most 256", |p| {
            p.objects.repeats = true;
            p.objects.targets_per_scene = Range::new(u32::MAX, u32::MAX)
        }),
        ("objects.distractors_per_scene", "at most 256", |p| {
            p.objects.distractors_per_scene = Range::new(1, 257)
        }),
        ("objects.select[1]", "twice", |p| {
            p.objects.select = vec![ObjectRef::Id(2), ObjectRef::Id(2)]
        }),
        ("camera.intrinsics.fx", "> 0", |p| {
            p.camera.intrinsics = custom(0.0, 1.0, 2, 2)
        }),
        ("camera.intrinsics.width", "at least 1", |p| {
            p.camera.intrinsics = custom(1.0, 1.0, 0, 2)
        }),
        ("camera.intrinsics.cy", "finite", |p| {
            p.camera.intrinsics = custom(1.0, f64::NAN, 2, 2)
        }),
        ("camera.intrinsics.width", "at most 8192", |p| {
            p.camera.intrinsics = custom(1.0, 1.0, 100_000, 100_000)
        }),
        ("camera.intrinsics", "at most 16777216", |p| {
            p.camera.intrinsics = custom(1.0, 1.0, 8192, 8192)
        }),
        ("camera.depth_scale", "> 0", |p| p.camera.depth_scale = 0.0),
        ("camera.depth_scale", "> 0", |p| p.camera.depth_scale = -0.1),
        ("camera.views_per_scene", "at least 1", |p| {
            p.camera.views_per_scene = 0
        }),
        ("camera.views_per_scene", "at most 10000", |p| {
            p.camera.views_per_scene = u32::MAX
        }),
        ("camera.distance_mm", "min 900 > max 600", |p| {
            p.camera.distance_mm = Range::new(900.0, 600.0)
        }),
        ("camera.distance_mm", "min > 0", |p| {
            p.camera.distance_mm = Range::new(0.0, 600.0)
        }),
        ("camera.distance_mm", "16-bit", |p| {
            p.camera.depth_scale = 0.01;
            p.camera.distance_mm = Range::new(500.0, 900.0)
        }),
        ("camera.elevation_deg", "[-90, 90]", |p| {
            p.camera.elevation_deg = Range::new(10.0, 95.0)
        }),
        ("camera.azimuth_deg", "360", |p| {
            p.camera.azimuth_deg = Range::new(-180.0, 270.0)
        }),
        ("camera.roll_deg", "[-180, 180]", |p| {
            p.camera.roll_deg = Range::new(-200.0, 0.0)
        }),
        ("camera.look_at_targets", "at least 1", |p| {
            p.camera.look_at_targets = 0
        }),
        ("camera.look_at_jitter_mm", ">= 0", |p| {
            p.camera.look_at_jitter_mm = -1.0
        }),
        ("camera.min_clearance_mm", "every view", |p| {
            p.camera.min_clearance_mm = 1000.0
        }),
        ("scene.support_size_mm[1]", "> 0", |p| {
            p.scene.support_size_mm = [100.0, 0.0]
        }),
        ("scene.wall_height_mm", "> 0", |p| {
            p.scene.walls = true;
            p.scene.wall_height_mm = 0.0
        }),
        ("scene.placement_area_mm[0]", "fit on the support", |p| {
            p.scene.placement_area_mm = [3000.0, 100.0]
        }),
        ("scene.placement_area_mm[1]", "> 0", |p| {
            p.scene.placement_area_mm = [100.0, -5.0]
        }),
        ("scene.placement", "support", |p| {
            p.scene.support = Support::None;
            p.scene.placement = Placement::Stable
        }),
        ("scene.neighbour_distance_mm", "min <= max", |p| {
            p.scene.neighbour_distance_mm = Range::new(50.0, 10.0)
        }),
        ("scene.max_tries", "at least 1", |p| p.scene.max_tries = 0),
        ("scene.physics.drop_height_mm", "[0, inf]", |p| {
            p.scene.physics.drop_height_mm = Range::new(-10.0, 10.0)
        }),
        ("scene.physics.settle_time_s", "min > 0", |p| {
            p.scene.physics.settle_time_s = Range::new(0.0, 1.0)
        }),
        ("scene.physics.substeps", "at least 1", |p| {
            p.scene.physics.substeps = 0
        }),
        ("scene.physics.solver_iterations", "at least 1", |p| {
            p.scene.physics.solver_iterations = 0
        }),
        ("scene.physics.friction", ">= 0", |p| {
            p.scene.physics.friction = -1.0
        }),
        ("scene.physics.damping", "[0, 1]", |p| {
            p.scene.physics.damping = 1.5
        }),
        ("lighting.count", "1..=4", |p| {
            p.lighting.count = Range::new(1, 5)
        }),
        ("lighting.count", "1..=4", |p| {
            p.lighting.count = Range::new(0, 2)
        }),
        ("lighting.count", "min <= max", |p| {
            p.lighting.count = Range::new(3, 2)
        }),
        ("lighting.kinds", "at least one", |p| {
            p.lighting.kinds.clear()
        }),
        ("lighting.distance_mm", "min > 0", |p| {
            p.lighting.distance_mm = Range::new(0.0, 10.0)
        }),
        ("lighting.elevation_deg", "[-90, 90]", |p| {
            p.lighting.elevation_deg = Range::new(-100.0, 10.0)
        }),
        ("lighting.rgb", "[0, 1]", |p| {
            p.lighting.rgb = Range::new(0.5, 1.2)
        }),
        ("lighting.temperature_k", "[1000, 40000]", |p| {
            p.lighting.temperature_k = Range::new(500.0, 6000.0)
        }),
        ("lighting.intensity", "max > 0", |p| {
            p.lighting.intensity = Range::fixed(0.0)
        }),
        ("lighting.intensity", "finite", |p| {
            p.lighting.intensity = Range::new(1.0, f64::INFINITY)
        }),
        ("lighting.area_size_mm", "min > 0", |p| {
            p.lighting.area_size_mm = Range::new(0.0, 100.0)
        }),
        ("lighting.ambient", "[0, 1]", |p| {
            p.lighting.ambient = Range::new(0.0, 2.0)
        }),
        ("lighting.ceiling.size_mm", "min > 0", |p| {
            p.lighting.ceiling = Some(scenes::preset::CeilingLight {
                size_mm: Range::new(0.0, 100.0),
                ..Default::default()
            })
        }),
        ("lighting.ceiling.intensity", "finite", |p| {
            p.lighting.ceiling = Some(scenes::preset::CeilingLight {
                intensity: Range::new(1.0, f64::NAN),
                ..Default::default()
            })
        }),
        ("materials.metallic", "[0, 1]", |p| {
            p.materials.metallic = Range::new(0.0, 1.5)
        }),
        ("scene.surface_specular", "[0, 1]", |p| {
            p.scene.surface_specular = Some(Range::new(-0.5, 0.5))
        }),
        ("scene.surface_roughness", "[0, 1]", |p| {
            p.scene.surface_roughness = Some(Range::new(0.5, 2.0))
        }),
        ("materials.specular", "min <= max", |p| {
            p.materials.specular = Range::new(0.9, 0.1)
        }),
        ("materials.roughness", "[0, 1]", |p| {
            p.materials.roughness = Range::new(-0.1, 0.5)
        }),
        ("materials.colour_jitter", "[0, 1]", |p| {
            p.materials.colour_jitter = 1.5
        }),
        ("materials.brightness_jitter", "[0, 1]", |p| {
            p.materials.brightness_jitter = -0.5
        }),
        ("render.samples_per_pixel", "at least 1", |p| {
            p.render.samples_per_pixel = 0
        }),
        ("render.samples_per_pixel", "at most 65536", |p| {
            p.render.samples_per_pixel = u32::MAX
        }),
        ("render.jpeg_quality", "1..=100", |p| {
            p.render.jpeg_quality = 0
        }),
        ("render.jpeg_quality", "1..=100", |p| {
            p.render.jpeg_quality = 101
        }),
        ("render.visib_delta_mm", ">= 0", |p| {
            p.render.visib_delta_mm = -15.0
        }),
        ("render.max_depth", "at least 1", |p| p.render.max_depth = 0),
        ("render.max_depth", "at most 64", |p| {
            p.render.max_depth = 65
        }),
        ("render.image_size_px[0]", "at least 1", |p| {
            p.render.image_size_px = Some([0, 480])
        }),
        ("render.image_size_px[0]", "at most 8192", |p| {
            p.render.image_size_px = Some([100_000, 75_000])
        }),
        ("render.image_size_px", "expected [320, 240]", |p| {
            p.render.image_size_px = Some([320, 200])
        }),
        ("sensor.depth.sigma_at_1m_mm", "no effect", |p| {
            p.sensor.depth.sigma_at_1m_mm = 2.0
        }),
        ("sensor.depth.sigma_at_1m_mm", "> 0", |p| {
            p.sensor.depth.noise = DepthNoiseModel::Azure
        }),
        ("sensor.depth.sigma_z_exponent", "[0, 4]", |p| {
            p.sensor.depth.sigma_z_exponent = 5.0
        }),
        ("sensor.depth.lateral_sigma_px", ">= 0", |p| {
            p.sensor.depth.lateral_sigma_px = -0.5
        }),
        ("sensor.depth.grazing_dropout_deg", "[0, 90]", |p| {
            p.sensor.depth.grazing_dropout_deg = 120.0
        }),
        ("sensor.depth.grazing_dropout_deg", "> 0", |p| {
            p.sensor.depth.grazing_dropout_deg = 0.0
        }),
        ("sensor.depth.edge_dropout_mm", ">= 0", |p| {
            p.sensor.depth.edge_dropout_mm = -1.0
        }),
        ("sensor.depth.dropout_probability", "[0, 1]", |p| {
            p.sensor.depth.dropout_probability = 1.01
        }),
        ("sensor.depth.quantisation_mm", ">= 0", |p| {
            p.sensor.depth.quantisation_mm = -1.0
        }),
        ("sensor.depth.range_mm", "min <= max", |p| {
            p.sensor.depth.range_mm = Some(Range::new(900.0, 100.0))
        }),
        ("sensor.depth.range_mm", "max > 0", |p| {
            p.sensor.depth.range_mm = Some(Range::fixed(0.0))
        }),
        ("sensor.rgb.shot_noise", ">= 0", |p| {
            p.sensor.rgb.shot_noise = -0.01
        }),
        ("sensor.rgb.read_noise", "finite", |p| {
            p.sensor.rgb.read_noise = f64::NAN
        }),
        ("sensor.rgb.blur_sigma_px", "[0, inf]", |p| {
            p.sensor.rgb.blur_sigma_px = Range::new(-1.0, 1.0)
        }),
        ("sensor.rgb.exposure_jitter_stops", "[0, 4]", |p| {
            p.sensor.rgb.exposure_jitter_stops = 10.0
        }),
        ("sensor.rgb.white_balance_jitter", "[0, 1)", |p| {
            p.sensor.rgb.white_balance_jitter = 1.0
        }),
    ];
    let base = builtin("builtin");
    base.validate().unwrap();
    for (path, says, breaker) in cases {
        let mut p = base.clone();
        breaker(&mut p);
        let e = match p.validate() {
            Ok(()) => panic!("{path}: the broken preset validated"),
            Err(e) => e.to_string(),
        };
        assert!(
            e.contains(&format!("{path}:")) || e.contains(&format!("{path} (line")),
            "{path}: wrong field in: {e}"
        );
        assert!(e.contains(says), "{path}: expected {says:?} in: {e}");
        assert!(e.contains("built-in preset \"builtin\""), "{e}");
    }
}

#[test]
fn validate_objects_checks_names_ids_and_counts() {
    let known = ["ape", "benchvise", "cam", "can", "cat"];
    let mut p = builtin("builtin");
    p.objects.repeats = false;
    p.objects.targets_per_scene = Range::new(1, 3);
    p.validate_objects(&known).unwrap();

    p.objects.select = vec![ObjectRef::Name("duck".into())];
    let e = p.validate_objects(&known).unwrap_err().to_string();
    assert!(
        e.contains("objects.select[0]") && e.contains("\"duck\""),
        "{e}"
    );
    assert!(
        e.contains("1 ape") && e.contains("5 cat"),
        "lists known: {e}"
    );

    p.objects.select = vec![ObjectRef::Id(6)];
    let e = p.validate_objects(&known).unwrap_err().to_string();
    assert!(
        e.contains("objects.select[0]") && e.contains("unknown object 6"),
        "{e}"
    );

    p.objects.select = vec![ObjectRef::Name("can".into()), ObjectRef::Id(4)];
    let e = p.validate_objects(&known).unwrap_err().to_string();
    assert!(
        e.contains("objects.select[1]") && e.contains("second time"),
        "{e}"
    );

    p.objects.select = vec![ObjectRef::Name("cat".into()), ObjectRef::Id(2)];
    let e = p.validate_objects(&known).unwrap_err().to_string();
    assert!(
        e.contains("objects.targets_per_scene") && e.contains("2 selectable"),
        "{e}"
    );
    p.objects.repeats = true;
    let known_ids: Vec<(u32, &str)> = (1..).zip(known).collect();
    assert_eq!(p.selected_objects(&known_ids).unwrap(), vec![4, 1]);

    p.objects.select.clear();
    p.objects.distractor_source = DistractorSource::Set;
    p.objects.distractors_per_scene = Range::new(0, 1);
    let e = p.validate_objects(&known).unwrap_err().to_string();
    assert!(e.contains("objects.distractors_per_scene"), "{e}");

    let e = p.validate_objects(&[]).unwrap_err().to_string();
    assert!(e.contains("objects.set"), "{e}");

    // LineMod's ids have gaps: id 4 is the third object.
    let lm = [(1, "ape"), (2, "benchvise"), (4, "camera")];
    p.objects.select = vec![ObjectRef::Id(4)];
    p.objects.distractors_per_scene = Range::fixed(0);
    assert_eq!(p.selected_objects(&lm).unwrap(), vec![2]);
    p.objects.select = vec![ObjectRef::Id(3)];
    assert!(p.selected_objects(&lm).is_err());
}

#[test]
fn resolve_takes_a_name_or_a_file() {
    assert_eq!(Preset::resolve("ycbv").unwrap(), builtin("ycbv"));

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mine.toml");
    let mut p = builtin("lm");
    p.name = "mine".into();
    p.camera.views_per_scene = 3;
    p.save(&path).unwrap();
    let q = Preset::resolve(path.to_str().unwrap()).unwrap();
    assert_eq!(q, p);
    assert_eq!(q.origin(), path);

    std::fs::write(&path, "name = \"m\"\n[camera]\nroll_deg = [10, -10]\n").unwrap();
    let e = Preset::resolve(path.to_str().unwrap())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("mine.toml") && e.contains("camera.roll_deg (line 3)"),
        "{e}"
    );

    let e = Preset::resolve("tless").unwrap_err().to_string();
    assert!(
        e.contains("tless") && e.contains("builtin, ycbv, lm"),
        "{e}"
    );
    let missing = dir.path().join("missing.toml");
    let e = Preset::resolve(missing.to_str().unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.toml"), "{e}");
}
