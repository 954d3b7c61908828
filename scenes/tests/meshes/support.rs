//! Helpers shared by the mesh tests: the SOURCES.md table, temp files, a warning recorder.

use std::fmt::Debug;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use glam::Vec3;
use scenes::LoadOptions;
use scenes::mesh::Mesh;

/// One row of the extent table in SOURCES.md.
pub struct Row {
    pub file: String,
    pub verts: usize,
    pub tris: usize,
    pub extent: Vec3,
}

pub fn table(meshes: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(meshes.join("SOURCES.md")).unwrap();
    text.lines()
        .filter(|l| {
            ["ycbv/", "lm/", "modelnet/"]
                .iter()
                .any(|p| l.starts_with(p))
        })
        .map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            let f = |i: usize| w[i].parse::<f32>().unwrap();
            Row {
                file: w[0].to_string(),
                verts: w[1].parse().unwrap(),
                tris: w[2].parse().unwrap(),
                extent: Vec3::new(f(6), f(7), f(8)),
            }
        })
        .collect()
}

pub fn row<'a>(rows: &'a [Row], file: &str) -> &'a Row {
    rows.iter()
        .find(|r| r.file == file)
        .unwrap_or_else(|| panic!("{file} is not in the SOURCES.md table"))
}

/// The table prints 4 significant digits.
pub fn assert_extent(file: &str, mesh: &Mesh, want: Vec3) {
    let got = mesh.aabb().size();
    for k in 0..3 {
        let rel = (got[k] - want[k]).abs() / want[k];
        assert!(rel < 1e-3, "{file}: extent {got} vs {want}");
    }
}

pub fn small_textures() -> LoadOptions {
    LoadOptions {
        max_texture_size: Some(256),
        ..Default::default()
    }
}

pub fn load(path: &Path) -> scenes::Result<Mesh> {
    Mesh::load(path, &LoadOptions::default())
}

pub fn load_err(path: &Path) -> String {
    let e = load(path).expect_err("expected an error");
    let s = e.to_string();
    eprintln!("{s}");
    let name = path.file_name().unwrap().to_string_lossy();
    assert!(s.contains(&*name), "error does not name {name}: {s}");
    s
}

pub fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// Records the messages of `warn!`/`error!` events emitted while `f` runs on this thread.
pub fn warnings<T>(f: impl FnOnce() -> T) -> (T, Vec<String>) {
    let seen = Arc::new(Mutex::new(Vec::new()));
    let out = tracing::subscriber::with_default(Capture(seen.clone()), f);
    let seen = seen.lock().unwrap().clone();
    (out, seen)
}

pub struct Capture(Arc<Mutex<Vec<String>>>);

impl tracing::Subscriber for Capture {
    fn register_callsite(
        &self,
        _: &'static tracing::Metadata<'static>,
    ) -> tracing::subscriber::Interest {
        // Other test threads run without this subscriber; ask per event.
        tracing::subscriber::Interest::sometimes()
    }
    fn enabled(&self, m: &tracing::Metadata<'_>) -> bool {
        *m.level() <= tracing::Level::WARN
    }
    fn new_span(&self, _: &tracing::span::Attributes<'_>) -> tracing::span::Id {
        tracing::span::Id::from_u64(1)
    }
    fn record(&self, _: &tracing::span::Id, _: &tracing::span::Record<'_>) {}
    fn record_follows_from(&self, _: &tracing::span::Id, _: &tracing::span::Id) {}
    fn event(&self, event: &tracing::Event<'_>) {
        struct Message(String);
        impl tracing::field::Visit for Message {
            fn record_debug(&mut self, f: &tracing::field::Field, v: &dyn Debug) {
                if f.name() == "message" {
                    self.0 = format!("{v:?}");
                }
            }
        }
        let mut m = Message(String::new());
        event.record(&mut m);
        self.0.lock().unwrap().push(m.0);
    }
    fn enter(&self, _: &tracing::span::Id) {}
    fn exit(&self, _: &tracing::span::Id) {}
}

/// A 2x2 image: top row red, green; bottom row blue, white.
pub fn quadrant_image() -> image::RgbImage {
    image::RgbImage::from_fn(2, 2, |x, y| {
        image::Rgb(match (x, y) {
            (0, 0) => [255, 0, 0],
            (1, 0) => [0, 255, 0],
            (0, 1) => [0, 0, 255],
            _ => [255, 255, 255],
        })
    })
}

pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}
