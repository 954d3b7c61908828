//! glTF and GLB built in the test: transforms, UVs, texture, skipped lines, errors.

use glam::{Vec2, Vec3};
use scenes::mesh::Mesh;

use super::support::*;

/// A textured unit quad in the xy plane (normals +z) plus a line primitive, under a parent
/// node translating by (10, 0, 0) and a child rotating 90 degrees about x.
fn gltf_json(buffer_uri: Option<&str>, image_uri: &str, buffer_len: usize) -> String {
    let uri = buffer_uri
        .map(|u| format!(r#""uri": "{u}", "#))
        .unwrap_or_default();
    let s = std::f32::consts::FRAC_1_SQRT_2;
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0]}}],
  "nodes": [
    {{"translation": [10, 0, 0], "children": [1]}},
    {{"rotation": [{s}, 0, 0, {s}], "mesh": 0}}
  ],
  "meshes": [{{"primitives": [
    {{"attributes": {{"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}}, "indices": 3, "material": 0}},
    {{"attributes": {{"POSITION": 0}}, "mode": 1}}
  ]}}],
  "materials": [{{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}}}}}],
  "textures": [{{"source": 0}}],
  "images": [{{"uri": "{image_uri}"}}],
  "buffers": [{{{uri}"byteLength": {buffer_len}}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 96, "byteLength": 32}},
    {{"buffer": 0, "byteOffset": 128, "byteLength": 12}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}},
    {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"}},
    {{"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"}},
    {{"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ]
}}"#
    )
}

const QUAD_UVS: [[f32; 2]; 4] = [[0.25, 0.75], [0.75, 0.75], [0.75, 0.25], [0.25, 0.25]];

fn gltf_buffer() -> Vec<u8> {
    let mut b = Vec::new();
    for p in [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0f32],
    ] {
        p.iter().for_each(|c| b.extend(c.to_le_bytes()));
    }
    for _ in 0..4 {
        [0.0, 0.0, 1.0f32]
            .iter()
            .for_each(|c| b.extend(c.to_le_bytes()));
    }
    QUAD_UVS
        .iter()
        .flatten()
        .for_each(|c| b.extend(c.to_le_bytes()));
    [0u16, 1, 2, 0, 2, 3]
        .iter()
        .for_each(|i| b.extend(i.to_le_bytes()));
    b
}

fn check_gltf_quad(m: &Mesh) {
    assert_eq!(
        (m.positions.len(), m.triangles.len()),
        (4, 2),
        "the line primitive is skipped"
    );
    // Rotating +90 degrees about x takes y to z: (x, y, 0) -> (x + 10, 0, y).
    for (got, want) in m.positions.iter().zip([
        [10.0, 0.0, 0.0],
        [11.0, 0.0, 0.0],
        [11.0, 0.0, 1.0],
        [10.0, 0.0, 1.0],
    ]) {
        assert!(
            (*got - Vec3::from_array(want)).length() < 1e-6,
            "{got} vs {want:?}"
        );
    }
    for n in &m.normals {
        assert!((*n - Vec3::new(0.0, -1.0, 0.0)).length() < 1e-6, "{n}");
    }
    let uvs = m.uvs.as_ref().unwrap();
    assert_eq!(
        uvs[..],
        QUAD_UVS.map(Vec2::from_array)[..],
        "glTF UVs are not flipped"
    );
    let t = m.texture.as_ref().expect("texture");
    // UV (0.25, 0.75): bottom-left quadrant of the image, blue.
    assert_eq!(t.sample_nearest(uvs[0]), [0, 0, 255]);
    // The material gives no factors: glTF's defaults, metallic 1 and roughness 1.
    assert_eq!(
        m.surface,
        Some(scenes::mesh::SurfaceFactors {
            metallic: 1.0,
            roughness: 1.0
        })
    );
}

#[test]
fn gltf_with_data_uri_buffer_and_glb_load_transformed() {
    let dir = tempfile::tempdir().unwrap();
    quadrant_image().save(dir.path().join("tex.png")).unwrap();
    let buf = gltf_buffer();
    let uri = format!("data:application/octet-stream;base64,{}", base64(&buf));
    let path = write(
        dir.path(),
        "quad.gltf",
        gltf_json(Some(&uri), "tex.png", buf.len()),
    );
    let (m, warns) = warnings(|| load(&path).unwrap_or_else(|e| panic!("{e}")));
    check_gltf_quad(&m);
    assert!(warns.iter().any(|w| w.contains("Lines")), "{warns:?}");

    // The same as GLB: JSON chunk, then the buffer as the BIN chunk.
    let mut json = gltf_json(None, "tex.png", buf.len()).into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut bin = buf.clone();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut glb = Vec::new();
    glb.extend(b"glTF");
    glb.extend(2u32.to_le_bytes());
    glb.extend(((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    glb.extend((json.len() as u32).to_le_bytes());
    glb.extend(b"JSON");
    glb.extend(&json);
    glb.extend((bin.len() as u32).to_le_bytes());
    glb.extend(b"BIN\0");
    glb.extend(&bin);
    let glb_path = write(dir.path(), "quad.glb", &glb);
    check_gltf_quad(&warnings(|| load(&glb_path).unwrap_or_else(|e| panic!("{e}"))).0);

    // A missing image: the mesh loads without texture and the warning names the file.
    let path = write(
        dir.path(),
        "noimg.gltf",
        gltf_json(Some(&uri), "nothere.png", buf.len()),
    );
    let (m, warns) = warnings(|| load(&path).unwrap());
    assert!(m.texture.is_none() && m.uvs.is_some());
    assert!(warns.iter().any(|w| w.contains("nothere.png")), "{warns:?}");

    // Corrupt files are errors naming the file.
    load_err(&write(dir.path(), "bad.glb", &glb[..glb.len() / 2]));
    load_err(&write(dir.path(), "bad.gltf", "{\"asset\": {\"version\": "));
}
