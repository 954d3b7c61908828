//! `[objects]`: which objects a scene holds and how many.

use std::fmt;

use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize};

use super::range::Range;

/// Where the object models come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectSet {
    /// The built-in procedural objects (no files needed).
    Builtin,
    /// The 21 YCB-Video objects, BOP ids 1-21 in `classes.txt` order.
    Ycbv,
    /// The 15 LineMod objects, BOP ids 1-15.
    Lm,
    /// Whatever the `--models` folder holds.
    Folder,
}

/// One object of the set, by name (`"002_master_chef_can"`) or by BOP `obj_id` (an integer:
/// the 1-based position in the set's catalogue order).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(untagged)]
pub enum ObjectRef {
    Name(String),
    Id(u32),
}

impl fmt::Display for ObjectRef {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self {
            ObjectRef::Name(n) => write!(f, "{n:?}"),
            ObjectRef::Id(i) => write!(f, "{i}"),
        }
    }
}

impl<'de> Deserialize<'de> for ObjectRef {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = ObjectRef;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object name (string) or a BOP obj_id (integer >= 1)")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<ObjectRef, E> {
                Ok(ObjectRef::Name(v.to_string()))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<ObjectRef, E> {
                match u32::try_from(v) {
                    Ok(id) if id >= 1 => Ok(ObjectRef::Id(id)),
                    _ => Err(E::invalid_value(de::Unexpected::Signed(v), &self)),
                }
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<ObjectRef, E> {
                match u32::try_from(v) {
                    Ok(id) if id >= 1 => Ok(ObjectRef::Id(id)),
                    _ => Err(E::invalid_value(de::Unexpected::Unsigned(v), &self)),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// What the unannotated clutter objects are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DistractorSource {
    /// Objects of the set that are not selected as targets (never annotated).
    Set,
    /// The built-in procedural shapes, as BlenderProc uses other datasets' objects.
    Builtin,
}

/// `[objects]`: the object set, the targets (annotated in `scene_gt.json`) and the distractors
/// (rendered, occluding, never annotated).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Objects {
    /// The object set.
    pub set: ObjectSet,
    /// The objects targets are drawn from, by name or BOP id; empty means the whole set.
    pub select: Vec<ObjectRef>,
    /// Annotated objects per scene, `[min, max]`.
    pub targets_per_scene: Range<u32>,
    /// Whether one object may appear more than once in a scene. BOP's PBR scenes never repeat
    /// (YCB-Video's `label.png` even needs unique classes).
    pub repeats: bool,
    /// Unannotated distractor objects per scene, `[min, max]`.
    pub distractors_per_scene: Range<u32>,
    /// What the distractors are.
    pub distractor_source: DistractorSource,
}

impl Default for Objects {
    fn default() -> Self {
        Objects {
            set: ObjectSet::Builtin,
            select: Vec::new(),
            targets_per_scene: Range::new(3, 6),
            repeats: false,
            distractors_per_scene: Range::new(0, 2),
            distractor_source: DistractorSource::Builtin,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    struct W {
        select: Vec<ObjectRef>,
    }

    #[test]
    fn names_and_ids_mix_in_one_list() {
        let w: W = toml::from_str(r#"select = ["011_banana", 5]"#).unwrap();
        assert_eq!(
            w.select,
            vec![ObjectRef::Name("011_banana".into()), ObjectRef::Id(5)]
        );
        for bad in [
            "select = [0]",
            "select = [-3]",
            "select = [1.5]",
            "select = [true]",
        ] {
            assert!(toml::from_str::<W>(bad).is_err(), "accepted {bad}");
        }
    }
}
