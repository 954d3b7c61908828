//! OBJ (groups, UV flip, material fallbacks, errors) and OFF (errors) on small files.

use glam::{Vec2, Vec3};
use scenes::LoadOptions;
use scenes::mesh::Mesh;

use super::support::*;

#[test]
fn obj_groups_merge_and_v_is_flipped() {
    let dir = tempfile::tempdir().unwrap();
    quadrant_image().save(dir.path().join("tex.png")).unwrap();
    std::fs::create_dir(dir.path().join("mat")).unwrap();
    write(
        dir.path(),
        "mat/m.mtl",
        "newmtl a\nKd 1 0 0\nmap_Kd ../tex.png\n",
    );
    let obj = write(
        dir.path(),
        "q.obj",
        "mtllib mat/m.mtl\n\
         v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 0 1 1\n\
         vt 0.25 0.25\nvt 0.75 0.25\nvt 0.75 0.75\nvt 0.25 0.75\n\
         o first\nusemtl a\nf 1/1 2/2 3/3 4/4\n\
         g second\nusemtl a\nf 5/1 6/2 7/4\n",
    );
    let m = load(&obj).unwrap();
    assert_eq!(m.triangles.len(), 3, "a quad and a triangle");
    assert_eq!(m.positions.len(), 7);
    let t = m.texture.as_ref().expect("texture beside the MTL's folder");
    let uvs = m.uvs.as_ref().unwrap();
    // OBJ vt (0.25, 0.25) is near the bottom-left of the image: blue.
    let i = m.positions.iter().position(|&p| p == Vec3::ZERO).unwrap();
    assert_eq!(uvs[i], Vec2::new(0.25, 0.75));
    assert_eq!(t.sample_nearest(uvs[i]), [0, 0, 255]);
    let j = m
        .positions
        .iter()
        .position(|&p| p == Vec3::new(1.0, 1.0, 0.0))
        .unwrap();
    assert_eq!(t.sample_nearest(uvs[j]), [0, 255, 0]);
    assert!(m.colors.is_none(), "textured: no fallback colours");
    assert_eq!(m.surface, None, "no Ns: no file roughness");
}

#[test]
fn an_mtl_phong_exponent_gives_the_mesh_a_roughness() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "m.mtl", "newmtl a\nKd 1 0 0\nNs 98\n");
    let obj = write(
        dir.path(),
        "t.obj",
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
    );
    let s = load(&obj).unwrap().surface.expect("a surface from Ns");
    // alpha = sqrt(2 / (98 + 2)), roughness = sqrt(alpha).
    assert!((s.roughness - 0.02f32.sqrt().sqrt()).abs() < 1e-6, "{s:?}");
    assert_eq!(s.metallic, 0.0);
}

#[test]
fn obj_missing_texture_and_mtl_fall_back_with_warnings() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "m.mtl",
        "newmtl a\nKd 0 0.5 1\nmap_Kd gone.jpg\n",
    );
    let geometry = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl a\nf 1/1 2/2 3/3\n";
    let obj = write(dir.path(), "kd.obj", format!("mtllib m.mtl\n{geometry}"));
    let (m, warns) = warnings(|| load(&obj).unwrap());
    assert!(m.texture.is_none());
    assert_eq!(
        m.colors,
        Some(vec![[0, 128, 255]; 3]),
        "Kd as vertex colours"
    );
    assert!(warns.iter().any(|w| w.contains("gone.jpg")), "{warns:?}");

    let coloured = "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl a\nf 1/1 2/2 3/3\n";
    let obj = write(dir.path(), "vc.obj", format!("mtllib m.mtl\n{coloured}"));
    let m = warnings(|| load(&obj).unwrap()).0;
    let mut c = m.colors.unwrap();
    c.sort();
    assert_eq!(
        c,
        vec![[0, 0, 255], [0, 255, 0], [255, 0, 0]],
        "vertex colours win over Kd"
    );

    let obj = write(
        dir.path(),
        "nomtl.obj",
        format!("mtllib absent.mtl\n{geometry}"),
    );
    let (m, warns) = warnings(|| load(&obj).unwrap());
    assert!(m.texture.is_none() && m.colors.is_none(), "flat colour");
    assert!(warns.iter().any(|w| w.contains("absent.mtl")), "{warns:?}");

    let obj = write(dir.path(), "skip.obj", format!("mtllib m.mtl\n{geometry}"));
    let skip = LoadOptions {
        skip_textures: true,
        ..Default::default()
    };
    let (m, warns) = warnings(|| Mesh::load(&obj, &skip).unwrap());
    assert!(m.texture.is_none() && warns.is_empty(), "{warns:?}");
}

#[test]
fn obj_errors_name_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("trunc.obj", "v 0 0 0\nv 1 0 0\nv 0 1", "line 3"),
        (
            "badface.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n",
            "line 4",
        ),
        (
            "nan.obj",
            "v 0 0 0\nv NaN 0 0\nv 0 1 0\nf 1 2 3\n",
            "line 2",
        ),
        (
            "past.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\n# c\nf 1 2 3\nf 1 2 9\n",
            "line 6",
        ),
        (
            "flat.obj",
            "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
            "surface area",
        ),
        // Cut inside the face list: tobj alone would load the first face and drop the rest.
        (
            "cut.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3",
            "line 6",
        ),
    ];
    for (name, text, place) in cases {
        let e = load_err(&write(dir.path(), name, text));
        assert!(e.contains(place), "{name}: {e}");
    }
}

#[test]
fn obj_cut_off_is_an_error_and_a_comment_without_newline_is_not() {
    let dir = tempfile::tempdir().unwrap();
    let faces = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3";
    let e = load_err(&write(dir.path(), "cut.obj", faces));
    assert!(e.contains("cut.obj") && e.contains("cut off"), "{e}");
    let m = load(&write(dir.path(), "whole.obj", format!("{faces}\n"))).unwrap();
    assert_eq!(m.triangles.len(), 2);
    let m = load(&write(dir.path(), "c.obj", format!("{faces}\n# end"))).unwrap();
    assert_eq!(m.triangles.len(), 2);
}

#[test]
fn a_cut_jpeg_texture_is_a_warning_that_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut jpeg = Vec::new();
    image::DynamicImage::ImageRgb8(quadrant_image())
        .write_to(
            &mut std::io::Cursor::new(&mut jpeg),
            image::ImageFormat::Jpeg,
        )
        .unwrap();
    assert!(scenes::mesh::texture::jpeg_is_complete(&jpeg));
    write(dir.path(), "whole.jpg", &jpeg);
    write(dir.path(), "cut.jpg", &jpeg[..jpeg.len() * 2 / 3]);
    let geometry = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl a\nf 1/1 2/2 3/3\n";
    for (name, whole) in [("whole.jpg", true), ("cut.jpg", false)] {
        write(
            dir.path(),
            "m.mtl",
            format!("newmtl a\nKd 1 1 1\nmap_Kd {name}\n"),
        );
        let obj = write(dir.path(), "t.obj", format!("mtllib m.mtl\n{geometry}"));
        let (m, warns) = warnings(|| load(&obj).unwrap());
        assert_eq!(m.texture.is_some(), whole, "{name}");
        assert_eq!(
            warns
                .iter()
                .any(|w| w.contains(name) && w.contains("cut short")),
            !whole,
            "{name}: {warns:?}"
        );
    }
}

// OFF

#[test]
fn off_errors_name_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "hdr.off",
            "OF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
            "line 1",
        ),
        (
            "counts.off",
            "OFF\n3 one 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
            "line 2",
        ),
        (
            "short.off",
            "OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
            "line 6: vertex 3 has more",
        ),
        (
            "trunc.off",
            "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
            "line 7",
        ),
        (
            "nan.off",
            "OFF\n3 1 0\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n",
            "line 4",
        ),
        (
            "past.off",
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
            "line 6",
        ),
        (
            "flat.off",
            "OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n",
            "surface area",
        ),
    ];
    for (name, text, place) in cases {
        let e = load_err(&write(dir.path(), name, text));
        assert!(e.contains(place), "{name}: {e}");
    }
}
