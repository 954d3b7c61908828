//! The datasets whose object ids and names are known: the LineMod and YCB-Video tables and
//! their symmetric-object lists.

use crate::symmetry;

/// The 21 YCB-Video objects; index + 1 is the BOP `ycbv` id (and DenseFusion's class id).
pub const YCBV_OBJECTS: [&str; 21] = [
    "002_master_chef_can",
    "003_cracker_box",
    "004_sugar_box",
    "005_tomato_soup_can",
    "006_mustard_bottle",
    "007_tuna_fish_can",
    "008_pudding_box",
    "009_gelatin_box",
    "010_potted_meat_can",
    "011_banana",
    "019_pitcher_base",
    "021_bleach_cleanser",
    "024_bowl",
    "025_mug",
    "035_power_drill",
    "036_wood_block",
    "037_scissors",
    "040_large_marker",
    "051_large_clamp",
    "052_extra_large_clamp",
    "061_foam_brick",
];

/// The 15 LineMod objects; index + 1 is the BOP `lm` id.
pub const LM_OBJECTS: [&str; 15] = [
    "ape",
    "benchvise",
    "bowl",
    "camera",
    "can",
    "cat",
    "cup",
    "driller",
    "duck",
    "eggbox",
    "glue",
    "holepuncher",
    "iron",
    "lamp",
    "phone",
];

/// The 13 LineMod objects of the usual benchmark (bowl and cup dropped).
pub const LM_BENCHMARK_IDS: [u32; 13] = [1, 2, 4, 5, 6, 8, 9, 10, 11, 12, 13, 14, 15];

/// A dataset whose object ids and names are known.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dataset {
    LineMod,
    YcbVideo,
}

impl Dataset {
    /// Object names in id order (id = index + 1).
    pub fn names(self) -> &'static [&'static str] {
        match self {
            Dataset::LineMod => &LM_OBJECTS,
            Dataset::YcbVideo => &YCBV_OBJECTS,
        }
    }

    pub fn name_of(self, id: u32) -> Option<&'static str> {
        let i = usize::try_from(id).ok()?.checked_sub(1)?;
        self.names().get(i).copied()
    }

    pub fn id_of(self, name: &str) -> Option<u32> {
        let i = self.names().iter().position(|n| *n == name)?;
        Some(i as u32 + 1)
    }

    /// The objects DenseFusion trains and evaluates as symmetric (ADD-S, symmetric loss).
    pub fn densefusion_symmetric(self) -> &'static [u32] {
        match self {
            Dataset::LineMod => &symmetry::DENSEFUSION_LM_SYMMETRIC,
            Dataset::YcbVideo => &symmetry::DENSEFUSION_YCBV_SYMMETRIC,
        }
    }

    /// The objects with symmetries in BOP's models_info.json for this dataset.
    pub fn bop_symmetric(self) -> &'static [u32] {
        match self {
            Dataset::LineMod => &symmetry::BOP_LM_SYMMETRIC,
            Dataset::YcbVideo => &symmetry::BOP_YCBV_SYMMETRIC,
        }
    }

    /// Recognises a BOP dataset folder name (`lm`, `lmo`, `linemod...`, `ycbv`, `ycb_video`).
    pub fn from_folder_name(name: &str) -> Option<Dataset> {
        let n = name.to_ascii_lowercase();
        if n == "lm" || n == "lmo" || n.starts_with("linemod") {
            Some(Dataset::LineMod)
        } else if n == "ycbv" || n.replace(['_', '-'], "").starts_with("ycbvideo") {
            Some(Dataset::YcbVideo)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_and_folder_names() {
        assert_eq!(Dataset::YcbVideo.id_of("024_bowl"), Some(13));
        assert_eq!(Dataset::YcbVideo.name_of(21), Some("061_foam_brick"));
        assert_eq!(Dataset::LineMod.name_of(10), Some("eggbox"));
        assert_eq!(Dataset::LineMod.name_of(0), None);
        assert_eq!(Dataset::LineMod.name_of(16), None);
        for id in LM_BENCHMARK_IDS {
            assert!(!["bowl", "cup"].contains(&Dataset::LineMod.name_of(id).unwrap()));
        }
        assert_eq!(Dataset::from_folder_name("LM"), Some(Dataset::LineMod));
        assert_eq!(
            Dataset::from_folder_name("ycb_video"),
            Some(Dataset::YcbVideo)
        );
        assert_eq!(Dataset::from_folder_name("tless"), None);
    }
}
