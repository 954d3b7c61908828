//! The bench's results: one [`TrainBenchRow`] per (size, variant, points), the optional
//! [`SplitTimes`], and the [`TrainBenchReport`] with its PAM/base ratios and Markdown tables.

use pam_infer::bench::NetSize;
use serde::Serialize;

use super::config::PamVariant;

/// Times of the instrumented copy of one training sample, medians in milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SplitTimes {
    /// Uploading the sample and the estimator's forward pass (autodiff, training mode).
    pub forward_ms: f64,
    /// The estimator loss and its two scalars read back, as the trainer reads them.
    pub loss_ms: f64,
    /// `backward()` and adding the gradients to the accumulator.
    pub backward_ms: f64,
    /// One Adam step over the accumulated gradients (the trainers' [`crate::optim::FusedAdam`]).
    pub adam_step_ms: f64,
    /// The same step through burn's `Adam` (the same numbers), for comparison.
    pub burn_adam_step_ms: f64,
    /// `forward + loss + backward + adam_step / accumulation`.
    pub total_ms: f64,
}

/// One measured (size, variant, points).
#[derive(Debug, Clone, Serialize)]
pub struct TrainBenchRow {
    pub config: NetSize,
    pub pam: PamVariant,
    pub points: usize,
    /// The crop before the crop scale, `[H, W]` pixels.
    pub crop: [usize; 2],
    /// What the colour encoder sees, `[H, W]` pixels.
    pub network_hw: [usize; 2],
    /// `sample_ms + adam_step_ms / accumulation`.
    pub ms_per_sample: f64,
    /// Samples per forward pass.
    pub batch_size: usize,
    pub samples_per_second: f64,
    /// Median of the timed samples without an Adam step (of the batches' times over their
    /// size).
    pub sample_ms: f64,
    pub sample_ms_min: f64,
    pub sample_ms_max: f64,
    /// What a sample with a step costs more than one without (median over those timed).
    pub adam_step_ms: f64,
    pub accumulation: usize,
    /// Samples timed, with and without a step.
    pub timed_samples: usize,
    /// The estimator's trained parameters (PyTorch's count).
    pub params: usize,
    pub threads: usize,
    pub backend: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub split: Option<SplitTimes>,
}

/// The whole report; `ms_per_sample` repeats the first row's.
#[derive(Debug, Clone, Serialize)]
pub struct TrainBenchReport {
    pub ms_per_sample: f64,
    pub backend: String,
    pub threads: usize,
    pub rows: Vec<TrainBenchRow>,
}

impl TrainBenchReport {
    /// PAM's ms per sample over the base's, for a size and point count measured both ways.
    pub fn pam_ratio(&self, size: NetSize, points: usize) -> Option<f64> {
        let find = |v: PamVariant| {
            self.rows
                .iter()
                .find(|r| r.config == size && r.points == points && r.pam == v)
                .map(|r| r.ms_per_sample)
        };
        Some(find(PamVariant::Pam)? / find(PamVariant::Base)?)
    }

    /// Markdown tables: the rows, the PAM/base ratios, and the splits where measured.
    pub fn to_table(&self) -> String {
        let Some(first) = self.rows.first() else {
            return format!("backend {}: nothing measured\n", self.backend);
        };
        let mut s = format!(
            "backend {}, {} threads, batches of {}; one estimator training sample (forward, \
             ADD loss, backward) plus the Adam step / {}\n\n\
             | config | PAM | points | crop (network input) | ms/sample | samples/s | sample \
             (min-max) | Adam step | params |\n\
             |---|---|---|---|---|---|---|---|---|\n",
            self.backend, self.threads, first.batch_size, first.accumulation
        );
        for r in &self.rows {
            s += &format!(
                "| {:?} | {:?} | {} | {}x{} ({}x{}) | {:.1} | {:.2} | {:.1} ({:.1}-{:.1}) | {:.1} \
                 | {:.2} M |\n",
                r.config,
                r.pam,
                r.points,
                r.crop[0],
                r.crop[1],
                r.network_hw[0],
                r.network_hw[1],
                r.ms_per_sample,
                r.samples_per_second,
                r.sample_ms,
                r.sample_ms_min,
                r.sample_ms_max,
                r.adam_step_ms,
                r.params as f64 / 1e6
            );
        }
        let mut ratios = String::new();
        for r in self.rows.iter().filter(|r| r.pam == PamVariant::Base) {
            if let Some(x) = self.pam_ratio(r.config, r.points) {
                ratios += &format!("| {:?} | {} | {x:.3} |\n", r.config, r.points);
            }
        }
        if !ratios.is_empty() {
            s += "\n| config | points | PAM / base |\n|---|---|---|\n";
            s += &ratios;
        }
        if self.rows.iter().any(|r| r.split.is_some()) {
            s += "\nSplit (an instrumented copy of the trainer's step, medians in ms):\n\n\
                  | config | PAM | points | forward | loss | backward | Adam step | burn's Adam \
                  step | sum |\n\
                  |---|---|---|---|---|---|---|---|---|\n";
            for r in &self.rows {
                if let Some(p) = &r.split {
                    s += &format!(
                        "| {:?} | {:?} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |\n",
                        r.config,
                        r.pam,
                        r.points,
                        p.forward_ms,
                        p.loss_ms,
                        p.backward_ms,
                        p.adam_step_ms,
                        p.burn_adam_step_ms,
                        p.total_ms
                    );
                }
            }
        }
        s
    }
}
