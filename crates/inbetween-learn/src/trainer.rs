//! The one trainer both stages use: a model with its AdamW state on an autodiff device, a step
//! counter, a data-parallel step ([`crate::parallel`]), and save and resume through
//! [`crate::checkpoint`]. What differs between the stages (the model, its loss, its metadata) is a
//! [`Stage`].

use std::path::Path;

use burn::module::Module;
use burn::optim::ModuleOptimizer;
use burn::store::ModuleSnapshot;
use burn::tensor::{Device, Tensor};

use crate::checkpoint::{self, ModelError, StageMeta, load_weights};
use crate::parallel::Parts;
use crate::target::Target;

/// What one training stage gives the [`Trainer`].
pub trait Stage {
    type Config: Clone + Sync;
    type Model: Module + ModuleSnapshot + Sync;
    type Meta: StageMeta;
    type Batch: Parts;
    /// The loss terms a step reports.
    type Terms: Send;
    /// The weights' file name in a model folder.
    const WEIGHTS_FILE: &'static str;

    /// A fresh model for `num_valid` target joints.
    fn new_model(config: &Self::Config, num_valid: usize, device: &Device) -> Self::Model;
    fn weight_decay(config: &Self::Config) -> f32;
    fn learning_rate_at(config: &Self::Config, step: usize, total_steps: usize) -> f64;
    /// The loss of a batch (with gradients) at learning rate `lr`, and its terms.
    fn loss(
        model: &Self::Model,
        config: &Self::Config,
        target: &Target,
        batch: &Self::Batch,
        lr: f64,
        device: &Device,
    ) -> (Tensor<1>, Self::Terms);
    /// The batch's terms from its parts' terms and shares.
    fn mean_terms(parts: &[(Self::Terms, f32)]) -> Self::Terms;
    /// A model folder's metadata, checked to be for `target`.
    fn read_meta_for(dir: &Path, target: &Target) -> Result<Self::Meta, ModelError>;
    fn config_of(meta: &Self::Meta) -> &Self::Config;
}

/// A stage's model with its optimizer, on an autodiff device.
pub struct Trainer<S: Stage> {
    pub config: S::Config,
    pub target: Target,
    pub model: S::Model,
    pub optimizer: ModuleOptimizer,
    pub device: Device,
    pub step: usize,
    pub total_steps: usize,
    /// Threads a step's batch is split over ([`crate::parallel`]); 1 = the whole batch on the
    /// calling thread.
    pub threads: usize,
}

impl<S: Stage> Trainer<S> {
    /// A fresh model for `target`, to be trained for `total_steps`.
    #[must_use]
    pub fn new(config: S::Config, target: Target, total_steps: usize, device: &Device) -> Self {
        let device = device.clone().autodiff();
        let model = S::new_model(&config, target.rig.valid.len(), &device);
        let optimizer = checkpoint::optimizer(S::weight_decay(&config));
        Self {
            config,
            target,
            model,
            optimizer,
            device,
            step: 0,
            total_steps,
            threads: crate::parallel::default_threads(),
        }
    }

    /// The same trainer, splitting each batch over `threads` threads.
    #[must_use]
    pub fn with_threads(mut self, threads: usize) -> Self {
        self.threads = threads.max(1);
        self
    }

    /// The learning rate of the next step.
    #[must_use]
    pub fn learning_rate(&self) -> f64 {
        S::learning_rate_at(&self.config, self.step, self.total_steps)
    }

    /// One optimisation step on a batch; returns its loss terms.
    pub fn train_step(&mut self, batch: &S::Batch) -> S::Terms {
        let lr = self.learning_rate();
        let (config, target, device) = (&self.config, &self.target, &self.device);
        let (grads, parts) =
            crate::parallel::batch_gradients(&self.model, batch, self.threads, |m, b| {
                S::loss(m, config, target, b, lr, device)
            });
        let terms = S::mean_terms(&parts);
        self.model = self.optimizer.step(lr, self.model.clone(), grads);
        self.step += 1;
        terms
    }

    /// Writes weights (the inference model), optimizer state and metadata into `dir`.
    pub fn save(&self, dir: &Path, meta: &S::Meta) -> Result<(), ModelError> {
        checkpoint::save(
            dir,
            S::WEIGHTS_FILE,
            &self.model.valid(),
            &self.optimizer,
            meta,
        )
    }

    /// Continues from [`Trainer::save`]'s files, for this target only: weights, configuration,
    /// optimizer state and step.
    pub fn resume(&mut self, dir: &Path) -> Result<S::Meta, ModelError> {
        let meta = S::read_meta_for(dir, &self.target)?;
        let config = S::config_of(&meta).clone();
        let mut model = S::new_model(&config, self.target.rig.valid.len(), &self.device);
        load_weights(&mut model, &dir.join(S::WEIGHTS_FILE))?;
        self.model = model;
        self.optimizer =
            checkpoint::resume_optimizer(dir, checkpoint::optimizer(S::weight_decay(&config)))?;
        self.config = config;
        self.step = meta.run().step;
        Ok(meta)
    }
}
