//! Everything a run needs before training starts ([`Prepared`]): the catalogue, the config
//! (new or resumed), the object table and the training and validation loaders.

use std::sync::Arc;

use pam_train::data::{Loader, LoaderOptions, ObjectTable, Pastes};
use pam_train::pose::{PoseRunData, PoseTrainingConfig};
use pam_train::{Result, TrainError};
use scenes::Catalogue;

use super::args::PoseArgs;
use super::config::config_for;
use super::models::open_models;
use super::sources::open_sources;

/// The loaders and objects of a run, from the command line.
pub struct Prepared {
    pub config: PoseTrainingConfig,
    pub catalogue: Catalogue,
    pub table: Arc<ObjectTable>,
    pub train: Loader,
    pub val: Loader,
    pub inputs: Vec<String>,
}

impl Prepared {
    pub fn data(&self) -> PoseRunData<'_> {
        PoseRunData {
            train: &self.train,
            val: &self.val,
            objects: &self.table,
            catalogue: &self.catalogue,
            inputs: self.inputs.clone(),
        }
    }
}

/// Reads the models, the config and the frame sources named by `args`.
pub fn prepare(args: &PoseArgs) -> Result<Prepared> {
    let models = open_models(args)?;
    let catalogue = models.catalogue().clone();
    let objects: Vec<u32> = if args.objects.is_empty() {
        catalogue.ids()
    } else {
        args.objects.clone()
    };
    let config = if args.run.resume {
        let (_, mut saved): (_, PoseTrainingConfig) = pam_train::run_dir::RunDir::open_upgraded(
            &args.run.out,
            PoseTrainingConfig::upgrade_json,
        )?;
        if let Some(e) = args.run.epochs {
            saved.epochs = e;
        }
        saved
    } else {
        config_for(args, objects.len())?
    };
    let table = Arc::new(ObjectTable::from_catalogue(
        &catalogue,
        &objects,
        ObjectTable::DEFAULT_POOL_SIZE,
        config.seed,
    )?);
    let sources = open_sources(args, models, &catalogue, config.seed)?;
    let (train_source, val_source) = (sources.train, sources.val);
    let pastes = Pastes {
        backgrounds: None,
        occluders: config
            .samples
            .augment
            .occlusion
            .is_some()
            .then(|| train_source.clone()),
    };
    let loader_options = |seed: u64, shuffle: bool| LoaderOptions {
        seed,
        shuffle,
        workers: args.workers,
        prefetch: 4,
    };
    let train = Loader::new(
        train_source.clone(),
        table.clone(),
        config.samples,
        pastes,
        loader_options(config.seed, true),
    )?;
    let val = Loader::new(
        val_source,
        table.clone(),
        config.samples.without_augmentation(),
        Pastes::none(),
        loader_options(config.seed ^ 0x7a1, true),
    )?;
    if train.is_empty() {
        return Err(TrainError::Invalid(format!(
            "{}: no training instance of the objects {objects:?}",
            train_source.name()
        )));
    }
    Ok(Prepared {
        config,
        catalogue,
        table,
        train,
        val,
        inputs: sources.inputs,
    })
}
