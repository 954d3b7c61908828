//! The model card: everything a weights folder needs besides the tensors, as `card.json`.
//!
//! It says which network the tensors belong to (the full configurations), which object each
//! class index is (BOP id, name, symmetric or not), how inputs were prepared (points per object,
//! the camera it was trained for), and where the weights came from.

use std::path::Path;

use scenes::Intrinsics;
use scenes::catalogue::{Dataset, LM_BENCHMARK_IDS};
use serde::{Deserialize, Serialize};

use crate::error::{InferError, Result};
use crate::model::segnet::SegNetConfig;
use crate::model::{PoseNetConfig, PoseRefineNetConfig};

/// The card format this build writes and reads.
pub const CARD_FORMAT: &str = "pam-weights/1";

/// One object class of the heads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CardObject {
    /// Row of this object in the heads' K outputs.
    pub class_index: usize,
    /// BOP object id.
    pub obj_id: u32,
    pub name: String,
    /// Trained with the symmetric (ADD-S) loss and evaluated with ADD-S.
    pub symmetric: bool,
}

/// Where the weights came from.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// `densefusion-checkpoint`, `pam-train`, `random-init`, ...
    pub source: String,
    /// Input files (checkpoints, dataset folders), as given by the user.
    #[serde(default)]
    pub inputs: Vec<String>,
    /// Training run: seed, epochs, preset, final test distance, ... (free-form).
    #[serde(default)]
    pub training: serde_json::Map<String, serde_json::Value>,
    /// The pam version that wrote the card.
    pub written_by: String,
}

/// `card.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelCard {
    pub format: String,
    pub estimator: PoseNetConfig,
    pub refiner: Option<PoseRefineNetConfig>,
    /// The segmentation decoder; label `k + 1` is class index `k`, label 0 the background.
    #[serde(default)]
    pub segmentation: Option<SegNetConfig>,
    /// Class index -> object.
    pub objects: Vec<CardObject>,
    /// The camera of the training data (inputs from other cameras work through their own
    /// intrinsics; this is informative).
    pub camera: Option<Intrinsics>,
    /// Refinement iterations the pipeline runs by default.
    pub refine_iterations: usize,
    pub provenance: Provenance,
}

impl ModelCard {
    /// A card for `estimator` and `refiner` over `objects`.
    pub fn new(
        estimator: PoseNetConfig,
        refiner: Option<PoseRefineNetConfig>,
        objects: Vec<CardObject>,
        provenance: Provenance,
    ) -> Self {
        ModelCard {
            format: CARD_FORMAT.to_string(),
            estimator,
            refiner,
            segmentation: None,
            objects,
            camera: None,
            refine_iterations: 2,
            provenance,
        }
    }

    /// Reads and checks `card.json`.
    pub fn load(path: &Path) -> Result<Self> {
        let card: ModelCard = scenes::io::read_json_upgraded(path, |v| {
            if let Some(estimator) = v.get_mut("estimator") {
                crate::model::PoseNetConfig::upgrade_json(estimator);
            }
            upgrade_segmentation(v);
        })?;
        card.validate(path)?;
        Ok(card)
    }

    /// Consistency of the card with itself; errors name the field.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let fail = |place: &str, message: String| -> Result<()> {
            Err(InferError::Scenes(scenes::Error::format(
                path, place, message,
            )))
        };
        if self.format != CARD_FORMAT {
            return fail(
                "field \"format\"",
                format!("`{}`: this build reads `{CARD_FORMAT}`", self.format),
            );
        }
        if let Err(message) = self.estimator.validate() {
            return fail("field \"estimator\"", message);
        }
        let k = self.estimator.num_objects;
        if self.objects.len() != k {
            return fail(
                "field \"objects\"",
                format!(
                    "{} objects, but the estimator has K = {k} classes",
                    self.objects.len()
                ),
            );
        }
        for (i, o) in self.objects.iter().enumerate() {
            if o.class_index != i {
                return fail(
                    &format!("field \"objects\"[{i}].class_index"),
                    format!(
                        "{}: expected {i} (objects are listed in class order)",
                        o.class_index
                    ),
                );
            }
        }
        if let Some(refiner) = &self.refiner {
            if refiner.num_objects != k {
                return fail(
                    "field \"refiner\".num_objects",
                    format!("{}: expected the estimator's {k}", refiner.num_objects),
                );
            }
            if let Err(message) = refiner.validate() {
                return fail("field \"refiner\".sites", message);
            }
        }
        if let Some(Err(message)) = self.segmentation.as_ref().map(SegNetConfig::validate) {
            return fail("field \"segmentation\"", message);
        }
        if let Some(seg) = &self.segmentation
            && seg.num_classes != k + 1
        {
            return fail(
                "field \"segmentation\".num_classes",
                format!(
                    "{}: expected K + 1 = {} (the objects and the background)",
                    seg.num_classes,
                    k + 1
                ),
            );
        }
        Ok(())
    }

    /// The class index of BOP object `obj_id`.
    pub fn class_of(&self, obj_id: u32) -> Option<usize> {
        self.objects.iter().position(|o| o.obj_id == obj_id)
    }
}

/// DenseFusion's class lists: LineMod's 13 benchmark objects (class = position in
/// [1, 2, 4, 5, 6, 8, 9, 10, 11, 12, 13, 14, 15]) or YCB-Video's 21 (class = id - 1), with
/// DenseFusion's symmetric objects.
pub fn densefusion_objects(dataset: Dataset) -> Vec<CardObject> {
    let ids: Vec<u32> = match dataset {
        Dataset::LineMod => LM_BENCHMARK_IDS.to_vec(),
        Dataset::YcbVideo => (1..=dataset.names().len() as u32).collect(),
    };
    ids.into_iter()
        .enumerate()
        .map(|(class_index, obj_id)| CardObject {
            class_index,
            obj_id,
            name: dataset.name_of(obj_id).unwrap_or("unknown").to_string(),
            symmetric: dataset.densefusion_symmetric().contains(&obj_id),
        })
        .collect()
}

/// One class per catalogue object, in id order; symmetric where BOP's model info lists a
/// symmetry (or where `symmetric_ids` says so).
pub fn catalogue_objects(
    catalogue: &scenes::Catalogue,
    symmetric_ids: Option<&[u32]>,
) -> Vec<CardObject> {
    catalogue
        .iter()
        .enumerate()
        .map(|(class_index, model)| CardObject {
            class_index,
            obj_id: model.id,
            name: model.name.clone(),
            symmetric: match symmetric_ids {
                Some(ids) => ids.contains(&model.id),
                None => model.info.is_symmetric(),
            },
        })
        .collect()
}

/// The card of untrained CPU-sized networks for every object of `catalogue`: the estimator
/// at `num_points` points, its matching refiner and a SegNet (background + one class per
/// object), provenance "random-init". With [`super::Weights::random`] it gives a weights
/// folder that exercises the whole pipeline without a training run.
pub fn random_init_card(catalogue: &scenes::Catalogue, num_points: usize) -> ModelCard {
    let objects = catalogue_objects(catalogue, None);
    let k = objects.len();
    let config = PoseNetConfig::cpu(num_points, k);
    let mut card = ModelCard::new(
        config.clone(),
        Some(config.matching_refiner()),
        objects,
        Provenance {
            source: "random-init".into(),
            ..Default::default()
        },
    );
    card.segmentation = Some(SegNetConfig::cpu(k + 1));
    card
}

/// A card written before the segmentation had an input scale: the scale its training run
/// recorded (`provenance.training.segmentation.image_scale`, the size the network learnt its
/// objects at), else 1.
fn upgrade_segmentation(card: &mut serde_json::Value) {
    let recorded = card
        .pointer("/provenance/training/segmentation/image_scale")
        .cloned();
    if let Some(seg) = card.get_mut("segmentation").filter(|s| s.is_object()) {
        SegNetConfig::upgrade_json_trained_at(seg, recorded);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A card written before the point-input options existed loads with DenseFusion's input.
    #[test]
    fn a_card_without_the_newer_estimator_fields_loads_with_their_defaults() {
        let estimator = PoseNetConfig::cpu(50, 1)
            .with_centre_points(true)
            .with_point_input_scale(30.0);
        let objects = vec![CardObject {
            class_index: 0,
            obj_id: 1,
            name: "can".into(),
            symmetric: false,
        }];
        let card = ModelCard::new(estimator, None, objects, Provenance::default());
        let mut json = serde_json::to_value(&card).unwrap();
        for key in PoseNetConfig::ADDED_FIELDS {
            json["estimator"].as_object_mut().unwrap().remove(key);
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("card.json");
        std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
        let old = ModelCard::load(&path).unwrap();
        assert!(!old.estimator.centre_points && !old.estimator.offsets_from_centroid);
        assert_eq!(old.estimator.point_input_scale, 1.0);
        assert_eq!(old.estimator.num_points, 50);
        // The same card as written loads unchanged.
        std::fs::write(&path, serde_json::to_string(&card).unwrap()).unwrap();
        assert_eq!(ModelCard::load(&path).unwrap(), card);
    }

    /// A card whose segmentation predates `input_scale` runs the network at the scale its
    /// training recorded, else at the frame's size.
    #[test]
    fn an_older_segmentation_entry_takes_the_recorded_training_scale_and_no_skips() {
        let objects = vec![CardObject {
            class_index: 0,
            obj_id: 1,
            name: "can".into(),
            symmetric: false,
        }];
        let mut card = ModelCard::new(
            PoseNetConfig::cpu(50, 1),
            None,
            objects,
            Provenance::default(),
        );
        card.segmentation = Some(SegNetConfig::cpu(2).with_input_scale(0.5));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("card.json");
        let load_without_scale = |recorded: Option<f64>| {
            let mut json = serde_json::to_value(&card).unwrap();
            json["segmentation"]
                .as_object_mut()
                .unwrap()
                .remove("input_scale");
            if let Some(s) = recorded {
                json["provenance"]["training"]["segmentation"] =
                    serde_json::json!({"image_scale": s});
            }
            std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
            ModelCard::load(&path)
                .unwrap()
                .segmentation
                .unwrap()
                .input_scale
        };
        assert_eq!(load_without_scale(Some(0.25)), 0.25);
        assert_eq!(load_without_scale(None), 1.0);
        // A card written before the skip connections existed ran the network without them.
        let mut json = serde_json::to_value(&card).unwrap();
        assert_eq!(json["segmentation"]["skip_connections"], true);
        json["segmentation"]
            .as_object_mut()
            .unwrap()
            .remove("skip_connections");
        std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
        let old = ModelCard::load(&path).unwrap().segmentation.unwrap();
        assert!(!old.skip_connections);
        // A written scale wins, and a bad one is refused with the field named.
        std::fs::write(&path, serde_json::to_string(&card).unwrap()).unwrap();
        assert_eq!(ModelCard::load(&path).unwrap(), card);
        card.segmentation = Some(SegNetConfig::cpu(2).with_input_scale(0.0));
        std::fs::write(&path, serde_json::to_string(&card).unwrap()).unwrap();
        let e = ModelCard::load(&path).unwrap_err().to_string();
        assert!(
            e.contains("segmentation") && e.contains("input_scale"),
            "{e}"
        );
    }
}
