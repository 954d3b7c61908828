//! Ground-truth object poses: the entries of `scene_gt.json`.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::json::{self, Place};
use crate::error::Result;
use crate::geometry::Pose;

/// One annotated object instance in one image. Its index in the image's list is BOP's
/// `gt_id`, which names its mask files.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GtEntry {
    /// The object id (`obj_{obj_id:06}.ply` in the models folder).
    pub obj_id: u32,
    /// Model to camera: `cam_R_m2c` (row-major in the file) and `cam_t_m2c` in millimetres.
    pub pose: Pose,
}

/// The serialised form; fields in sorted order (`R` sorts before `t` in ASCII).
#[derive(Serialize)]
#[allow(non_snake_case)]
struct GtJson {
    cam_R_m2c: [f64; 9],
    cam_t_m2c: [f64; 3],
    obj_id: u32,
}

/// The `  "ID": [...]` line of `scene_gt.json`.
pub(crate) fn gt_line(file: &Path, im_id: u32, entries: &[GtEntry]) -> Result<String> {
    let what = format!("{}: image {im_id}", file.display());
    let mut list = Vec::with_capacity(entries.len());
    for (i, e) in entries.iter().enumerate() {
        let what = format!("{what}, entry {i}");
        let r = e.pose.r_row_major();
        let t = e.pose.t_mm.to_array();
        json::check_finite(&what, "cam_R_m2c", &r)?;
        json::check_finite(&what, "cam_t_m2c", &t)?;
        list.push(GtJson {
            cam_R_m2c: r,
            cam_t_m2c: t,
            obj_id: e.obj_id,
        });
    }
    json::entry_line(file, &im_id.to_string(), &list)
}

/// The whole `scene_gt.json` for these entries, in bop_toolkit's layout.
pub fn scene_gt_to_json(entries: &BTreeMap<u32, Vec<GtEntry>>) -> Result<String> {
    let file = Path::new(super::layout::SCENE_GT_JSON);
    json::scene_file(entries, |id, e| gt_line(file, id, e))
}

/// Reads `scene_gt.json`: image id -> its annotated instances, in file order.
pub fn read_scene_gt(path: &Path) -> Result<BTreeMap<u32, Vec<GtEntry>>> {
    let mut out = BTreeMap::new();
    for (id, key, value) in json::read_image_map(path)? {
        let p = Place::image(path, &key);
        let list = p.list(&value)?;
        let mut entries = Vec::with_capacity(list.len());
        for (i, item) in list.iter().enumerate() {
            let p = p.entry(i);
            let obj = p.object(item)?;
            entries.push(GtEntry {
                obj_id: p.u32(obj, "obj_id")?,
                pose: Pose::from_row_major(
                    p.f64s::<9>(obj, "cam_R_m2c")?,
                    p.f64s::<3>(obj, "cam_t_m2c")?,
                ),
            });
        }
        out.insert(id, entries);
    }
    Ok(out)
}
