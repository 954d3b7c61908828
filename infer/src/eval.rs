//! Evaluating pose estimates (a BOP results CSV) against a BOP split with ground truth, with
//! the LineMod and YCB-Video protocols of [`crate::metrics`].
//!
//! Pairing: every ground-truth instance of the split (every `scene_gt.json` entry of every
//! image, or only of the images that have an estimate, see [`EvalOptions`]) is paired with an
//! estimate of the same scene, image and object. With one instance of the object in the image
//! that is the estimate with the highest score; with several, estimates are taken in
//! decreasing score and each goes to the still unpaired instance it is closest to (the
//! LineMod distance), as bop_toolkit's greedy matching does. An instance left without an
//! estimate is *missing* and fails every test; estimates left over are counted as unused.
//!
//! Distances are over every vertex of the catalogue's mesh (bop_toolkit evaluates with the
//! `models_eval` meshes; YCB_Video_toolbox with `points.xyz`), in mm.
//!
//! Symmetric objects (ADD-S in the LineMod test) come from [`SymmetrySource`]: by default
//! DenseFusion's lists (`scenes::catalogue::Dataset::densefusion_symmetric`: eggbox and glue
//! on LineMod; bowl, wood block, both clamps and foam brick on YCB-Video), which is what the
//! PAM and DenseFusion papers report; BOP's `models_info.json` symmetries on request. The
//! YCB figures use ADD-S (and ADD) for every object, whatever its symmetry.

use std::collections::{BTreeMap, HashMap};

use rayon::prelude::*;
use scenes::bop::{BopSplit, PoseEstimate};
use scenes::catalogue::Dataset;
use scenes::{Catalogue, Pose};
use serde::Serialize;

use crate::error::{InferError, Result};
use crate::metrics::{ModelPoints, ProtocolScores, linemod_passes};

/// Where the list of symmetric objects comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SymmetrySource {
    /// DenseFusion's lists for LineMod and YCB-Video; for a catalogue of neither dataset,
    /// the models' BOP symmetries.
    #[default]
    #[serde(rename = "densefusion")]
    DenseFusion,
    /// The `symmetries_discrete` / `symmetries_continuous` of `models_info.json` (BOP also
    /// counts the bowl and cup of LineMod, and the YCB-Video can, mug and marker).
    Bop,
    /// Either of the two (what `Catalogue::is_symmetric` says).
    Either,
}

/// What [`evaluate`] evaluates.
#[derive(Debug, Clone, Default)]
pub struct EvalOptions {
    pub symmetry: SymmetrySource,
    /// Evaluate only the images that have at least one estimate (for results that cover a
    /// subset of the split, such as YCB-Video's keyframes). Default: every annotated image.
    pub only_images_with_estimates: bool,
    /// Evaluate only these object ids; `None`: every object of the ground truth.
    pub objects: Option<Vec<u32>>,
}

/// One ground-truth instance and the estimate paired with it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InstanceResult {
    pub scene_id: u32,
    pub im_id: u32,
    /// The instance's index in its image's `scene_gt.json` list.
    pub gt_id: usize,
    pub obj_id: u32,
    /// The paired estimate's score; `None` when missing.
    pub score: Option<f64>,
    /// ADD in mm; `None` when missing.
    pub add_mm: Option<f64>,
    /// ADD-S in mm; `None` when missing.
    pub adi_mm: Option<f64>,
    /// Whether it passes the LineMod test (ADD, or ADD-S if symmetric, < 0.1 x diameter).
    pub lm_pass: bool,
    /// The rotation between the estimate and the ground truth, degrees, symmetries not
    /// taken into account (bop_toolkit's `re`); `None` when missing.
    pub rot_err_deg: Option<f64>,
    /// The distance between the estimated and the true translation, mm (bop_toolkit's `te`);
    /// `None` when missing.
    pub trans_err_mm: Option<f64>,
    /// The paired estimate's pose (for drawing it); not serialised.
    #[serde(skip)]
    pub estimate: Option<Pose>,
}

/// One object's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectResult {
    pub obj_id: u32,
    pub name: String,
    /// Whether the LineMod test used ADD-S.
    pub symmetric: bool,
    pub diameter_mm: f64,
    /// Ground-truth instances evaluated.
    pub instances: usize,
    /// Of those, how many had no estimate.
    pub missing: usize,
    pub scores: ProtocolScores,
}

/// The outcome of [`evaluate`]: per-object figures, their mean over objects, the pooled
/// figures of all instances, and every instance's distances.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    /// The catalogue's dataset, which decides the table layout of [`EvalReport::to_markdown`].
    #[serde(serialize_with = "dataset_name")]
    pub dataset: Option<Dataset>,
    pub symmetry: SymmetrySource,
    /// In id order; only objects with at least one instance.
    pub objects: Vec<ObjectResult>,
    /// The mean of each figure over `objects` (the papers' "MEAN" rows).
    pub mean: ProtocolScores,
    /// Every instance pooled (DenseFusion's "ALL" rows).
    pub all: ProtocolScores,
    pub instances: usize,
    pub missing: usize,
    /// Estimates paired with no instance (extra estimates, or no such object in the image).
    pub unused_estimates: usize,
    /// Objects of the ground truth with no model in the catalogue; their instances are left
    /// out.
    pub objects_without_model: Vec<u32>,
    /// In split order (scene, image, gt_id).
    pub per_instance: Vec<InstanceResult>,
}

fn dataset_name<S: serde::Serializer>(d: &Option<Dataset>, s: S) -> Result<S::Ok, S::Error> {
    match d {
        Some(d) => s.serialize_some(dataset_label(*d)),
        None => s.serialize_none(),
    }
}

fn dataset_label(d: Dataset) -> &'static str {
    match d {
        Dataset::LineMod => "LineMod",
        Dataset::YcbVideo => "YCB-Video",
    }
}

/// The ground-truth instances of one object in one image, with the estimates for it.
struct Group<'a> {
    scene_id: u32,
    im_id: u32,
    obj_id: u32,
    /// (gt_id, pose).
    gts: Vec<(usize, Pose)>,
    /// Decreasing score; ties keep file order.
    estimates: Vec<&'a PoseEstimate>,
}

/// Evaluates `results` against the ground truth of `split`, with the models of `catalogue`.
/// See the module documentation for the pairing and symmetry rules.
pub fn evaluate(
    results: &[PoseEstimate],
    split: &BopSplit,
    catalogue: &Catalogue,
    opts: &EvalOptions,
) -> Result<EvalReport> {
    let mut by_key: HashMap<(u32, u32, u32), Vec<&PoseEstimate>> = HashMap::new();
    for e in results {
        by_key
            .entry((e.scene_id, e.im_id, e.obj_id))
            .or_default()
            .push(e);
    }
    let estimated_images: std::collections::HashSet<(u32, u32)> =
        results.iter().map(|e| (e.scene_id, e.im_id)).collect();
    let wanted = |obj_id: u32| opts.objects.as_ref().is_none_or(|o| o.contains(&obj_id));

    let mut groups = Vec::new();
    let mut without_model = std::collections::BTreeSet::new();
    for scene_id in split.scene_ids()? {
        let scene = split.scene(scene_id)?;
        for (&im_id, entries) in scene.gts() {
            if opts.only_images_with_estimates && !estimated_images.contains(&(scene_id, im_id)) {
                continue;
            }
            let mut per_obj: BTreeMap<u32, Vec<(usize, Pose)>> = BTreeMap::new();
            for (gt_id, gt) in entries.iter().enumerate() {
                if !wanted(gt.obj_id) {
                    continue;
                }
                if catalogue.get(gt.obj_id).is_none() {
                    without_model.insert(gt.obj_id);
                    continue;
                }
                per_obj.entry(gt.obj_id).or_default().push((gt_id, gt.pose));
            }
            for (obj_id, gts) in per_obj {
                let mut estimates = by_key
                    .get(&(scene_id, im_id, obj_id))
                    .cloned()
                    .unwrap_or_default();
                estimates.sort_by(|a, b| b.score.total_cmp(&a.score));
                groups.push(Group {
                    scene_id,
                    im_id,
                    obj_id,
                    gts,
                    estimates,
                });
            }
        }
    }
    for id in &without_model {
        tracing::warn!(
            "object {id} is annotated in {} but has no model in the catalogue; its instances \
             are not evaluated",
            split.dir().display()
        );
    }

    let symmetric = |obj_id: u32| is_symmetric(catalogue, obj_id, opts.symmetry);
    let mut needed: Vec<u32> = groups.iter().map(|g| g.obj_id).collect();
    needed.sort_unstable();
    needed.dedup();
    let points: HashMap<u32, ModelPoints> = needed
        .par_iter()
        .map(|&id| {
            let model = catalogue
                .get(id)
                .expect("groups hold catalogue objects only");
            (id, ModelPoints::from_mesh(&model.mesh))
        })
        .collect();
    if let Some(id) = needed.iter().find(|id| points[*id].is_empty()) {
        return Err(InferError::Invalid(format!(
            "object {id}: its model has no vertices; ADD and ADD-S need model points"
        )));
    }

    let per_group: Vec<Vec<InstanceResult>> = groups
        .par_iter()
        .map(|g| {
            let model = catalogue.get(g.obj_id).expect("checked above");
            pair_group(
                g,
                &points[&g.obj_id],
                model.info.diameter_mm,
                symmetric(g.obj_id),
            )
        })
        .collect();
    let per_instance: Vec<InstanceResult> = per_group.into_iter().flatten().collect();
    let used = per_instance.iter().filter(|r| r.score.is_some()).count();

    let mut objects = Vec::new();
    for &obj_id in &needed {
        let rows: Vec<&InstanceResult> =
            per_instance.iter().filter(|r| r.obj_id == obj_id).collect();
        let model = catalogue.get(obj_id).expect("checked above");
        let add: Vec<Option<f64>> = rows.iter().map(|r| r.add_mm).collect();
        let adi: Vec<Option<f64>> = rows.iter().map(|r| r.adi_mm).collect();
        objects.push(ObjectResult {
            obj_id,
            name: model.name.clone(),
            symmetric: symmetric(obj_id),
            diameter_mm: model.info.diameter_mm,
            instances: rows.len(),
            missing: rows.iter().filter(|r| r.score.is_none()).count(),
            scores: ProtocolScores::of_object(
                &add,
                &adi,
                model.info.diameter_mm,
                symmetric(obj_id),
            ),
        });
    }
    let add: Vec<Option<f64>> = per_instance.iter().map(|r| r.add_mm).collect();
    let adi: Vec<Option<f64>> = per_instance.iter().map(|r| r.adi_mm).collect();
    let passes: Vec<bool> = per_instance.iter().map(|r| r.lm_pass).collect();
    let object_scores: Vec<ProtocolScores> = objects.iter().map(|o| o.scores).collect();
    Ok(EvalReport {
        dataset: catalogue.dataset,
        symmetry: opts.symmetry,
        mean: ProtocolScores::mean(&object_scores),
        all: ProtocolScores::pooled(&add, &adi, &passes),
        instances: per_instance.len(),
        missing: per_instance.len() - used,
        unused_estimates: results.len() - used,
        objects_without_model: without_model.into_iter().collect(),
        objects,
        per_instance,
    })
}

/// Whether `obj_id` is evaluated with ADD-S in the LineMod test.
pub fn is_symmetric(catalogue: &Catalogue, obj_id: u32, source: SymmetrySource) -> bool {
    let bop = catalogue.get(obj_id).is_some_and(|m| m.info.is_symmetric());
    match (source, catalogue.dataset) {
        (SymmetrySource::DenseFusion, Some(d)) => d.densefusion_symmetric().contains(&obj_id),
        (SymmetrySource::DenseFusion, None) | (SymmetrySource::Bop, _) => bop,
        (SymmetrySource::Either, _) => catalogue.is_symmetric(obj_id),
    }
}

/// Pairs a group's estimates with its instances (see the module documentation) and computes
/// each instance's distances.
fn pair_group(
    g: &Group,
    points: &ModelPoints,
    diameter_mm: f64,
    symmetric: bool,
) -> Vec<InstanceResult> {
    // (add, adi, score, pose) per instance, once paired.
    let mut paired: Vec<Option<(f64, f64, f64, Pose)>> = vec![None; g.gts.len()];
    for est in &g.estimates {
        let open: Vec<usize> = (0..g.gts.len()).filter(|&i| paired[i].is_none()).collect();
        if open.is_empty() {
            break;
        }
        let distances = |i: usize| {
            let gt = &g.gts[i].1;
            (points.add(&est.pose, gt), points.adi(&est.pose, gt))
        };
        let (best, (add, adi)) = if open.len() == 1 {
            (open[0], distances(open[0]))
        } else {
            let lm = |d: &(f64, f64)| if symmetric { d.1 } else { d.0 };
            open.iter()
                .map(|&i| (i, distances(i)))
                .min_by(|a, b| lm(&a.1).total_cmp(&lm(&b.1)))
                .expect("open is not empty")
        };
        paired[best] = Some((add, adi, est.score, est.pose));
    }
    g.gts
        .iter()
        .zip(paired)
        .map(|(&(gt_id, gt), p)| {
            let (add_mm, adi_mm) = (p.map(|p| p.0), p.map(|p| p.1));
            let errors = p.map(|p| p.3.distance_to(&gt));
            InstanceResult {
                scene_id: g.scene_id,
                im_id: g.im_id,
                gt_id,
                obj_id: g.obj_id,
                score: p.map(|p| p.2),
                add_mm,
                adi_mm,
                lm_pass: linemod_passes(if symmetric { adi_mm } else { add_mm }, diameter_mm),
                rot_err_deg: errors.map(|e| e.0.to_degrees()),
                trans_err_mm: errors.map(|e| e.1),
                estimate: p.map(|p| p.3),
            }
        })
        .collect()
}

impl EvalReport {
    /// The report as Markdown: for LineMod, the PAM paper's Table III layout (object,
    /// ADD(-S) accuracy); for YCB-Video, its Table IV (object, ADD-S AUC, ADD-S < 2 cm); both
    /// for another dataset; then every figure per object. Each table ends with the MEAN
    /// (over objects) and ALL (pooled instances) rows. Symmetric objects are starred.
    pub fn to_markdown(&self) -> String {
        let mut out = String::new();
        let title = self.dataset.map_or("pose estimates", dataset_label);
        out.push_str(&format!("# Evaluation of {title}\n\n"));
        out.push_str(&format!(
            "{} ground-truth instances, {} without an estimate; {} estimates unused.\n",
            self.instances, self.missing, self.unused_estimates
        ));
        if !self.objects_without_model.is_empty() {
            let ids: Vec<String> = self
                .objects_without_model
                .iter()
                .map(u32::to_string)
                .collect();
            out.push_str(&format!(
                "Not evaluated (no model): objects {}.\n",
                ids.join(", ")
            ));
        }
        let lm = self.dataset != Some(Dataset::YcbVideo);
        let ycb = self.dataset != Some(Dataset::LineMod);
        if lm {
            out.push_str("\n## LineMod protocol (Table III layout)\n\n");
            self.table(&mut out, &["ADD(-S) < 0.1 d (%)"], |s| {
                vec![s.lm_accuracy_pct]
            });
        }
        if ycb {
            out.push_str("\n## YCB-Video protocol (Table IV layout)\n\n");
            self.table(&mut out, &["ADD-S AUC (%)", "ADD-S < 2 cm (%)"], |s| {
                vec![s.auc_adi_pct, s.adi_below_20mm_pct]
            });
        }
        out.push_str("\n## All figures\n\n");
        self.table(
            &mut out,
            &[
                "ADD(-S) < 0.1 d (%)",
                "ADD-S AUC (%)",
                "ADD AUC (%)",
                "ADD-S < 2 cm (%)",
            ],
            |s| {
                vec![
                    s.lm_accuracy_pct,
                    s.auc_adi_pct,
                    s.auc_add_pct,
                    s.adi_below_20mm_pct,
                ]
            },
        );
        let symmetry = match self.symmetry {
            SymmetrySource::DenseFusion => "DenseFusion's lists",
            SymmetrySource::Bop => "BOP models_info.json",
            SymmetrySource::Either => "DenseFusion's lists or BOP models_info.json",
        };
        out.push_str(&format!(
            "\n\\* symmetric ({symmetry}): ADD-S in the LineMod test. AUC: YCB_Video_toolbox's \
             VOCap up to 10 cm. MEAN: over objects; ALL: over instances. A missing estimate \
             fails.\n"
        ));
        out
    }

    fn table(
        &self,
        out: &mut String,
        columns: &[&str],
        values: impl Fn(&ProtocolScores) -> Vec<f64>,
    ) {
        out.push_str("| Object | Instances |");
        for c in columns {
            out.push_str(&format!(" {c} |"));
        }
        out.push_str("\n|---|---:|");
        out.push_str(&"---:|".repeat(columns.len()));
        out.push('\n');
        let mut row = |name: &str, n: usize, s: &ProtocolScores| {
            out.push_str(&format!("| {name} | {n} |"));
            for v in values(s) {
                if v.is_finite() {
                    out.push_str(&format!(" {v:.2} |"));
                } else {
                    out.push_str(" - |");
                }
            }
            out.push('\n');
        };
        for o in &self.objects {
            let star = if o.symmetric { "\\*" } else { "" };
            let label = scenes::model::object_label(o.obj_id, &o.name);
            row(&format!("{label}{star}"), o.instances, &o.scores);
        }
        row("MEAN", self.instances, &self.mean);
        row("ALL", self.instances, &self.all);
    }
}
