//! Data-parallel gradients on the CPU: a batch split into parts, each part's forward and backward
//! on its own thread, the gradients summed (burn's CPU backend runs element-wise ops on
//! the calling thread, so one training thread used about one core of two).
//!
//! Each thread works on a replica of the model whose parameters are fresh autodiff leaves over
//! the same weights (same [`ParamId`](burn::module::ParamId)s, no copy of the data), so the
//! threads' graphs share no node: burn's autodiff merges graphs that share leaves into one graph
//! behind one lock, and a `backward` on one thread could then free steps of the other's. Each
//! part's loss is weighted by its share of the batch, so the summed gradient is the whole batch's
//! (to float rounding).

use burn::module::{Module, ModuleMapper, Param};
use burn::optim::{GradientsAccumulator, GradientsParams};
use burn::tensor::Tensor;
use rayon::prelude::*;

/// How many threads a training step uses by default: every core the process may use.
#[must_use]
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
}

/// Splits `n` items into at most `threads` contiguous ranges of near-equal size (none empty).
#[must_use]
pub fn split_ranges(n: usize, threads: usize) -> Vec<std::ops::Range<usize>> {
    let parts = threads.clamp(1, n.max(1));
    let (base, extra) = (n / parts, n % parts);
    let mut start = 0;
    (0..parts)
        .map(|i| {
            let len = base + usize::from(i < extra);
            let range = start..start + len;
            start += len;
            range
        })
        .filter(|r| !r.is_empty())
        .collect()
}

/// A training batch that splits into parts, each with its share of the batch.
pub trait Parts: Sized + Sync {
    /// At most `threads` parts with their shares (summing to 1).
    fn parts(&self, threads: usize) -> Vec<(Self, f32)>;
}

/// The gradients of a whole batch on `threads` threads, and each part's report with its share
/// (one thread: the batch on the calling thread, no copy, one report of share 1).
pub fn batch_gradients<M, B, T, F>(
    model: &M,
    batch: &B,
    threads: usize,
    loss: F,
) -> (GradientsParams, Vec<(T, f32)>)
where
    M: Module + Sync,
    B: Parts,
    T: Send,
    F: Fn(&M, &B) -> (Tensor<1>, T) + Sync,
{
    if threads <= 1 {
        let (l, report) = loss(model, batch);
        return (
            GradientsParams::from_grads(l.backward(), model),
            vec![(report, 1.0)],
        );
    }
    let parts = batch.parts(threads);
    let (grads, reports) = gradients(model, &parts, loss);
    let shares = parts.iter().map(|p| p.1);
    (grads, reports.into_iter().zip(shares).collect())
}

/// Fresh autodiff leaves over the same parameter values.
struct FreshLeaves;

impl ModuleMapper for FreshLeaves {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        param.map(|t| t.detach().require_grad())
    }
}

/// The gradients of the whole batch and each part's report.
///
/// `parts` are the batch's parts with their share of it (shares summing to 1); `loss` gives a
/// part's mean loss (with gradients) and what the caller wants back from it. One part runs on
/// this thread with `model` itself, exactly as a single-threaded step; more run on rayon's
/// pool.
pub fn gradients<M, P, T, F>(model: &M, parts: &[(P, f32)], loss: F) -> (GradientsParams, Vec<T>)
where
    M: Module + Sync,
    P: Sync,
    T: Send,
    F: Fn(&M, &P) -> (Tensor<1>, T) + Sync,
{
    if let [(part, _)] = parts {
        let (l, report) = loss(model, part);
        return (
            GradientsParams::from_grads(l.backward(), model),
            vec![report],
        );
    }
    // On rayon's pool, the one burn's matrix products already use: a part's products queue on
    // the same threads instead of adding more (scoped threads beside the pool made 4 busy
    // threads on 2 cores).
    let results: Vec<(GradientsParams, T)> = parts
        .par_iter()
        .map(|(part, share)| {
            let replica = model.clone().map(&mut FreshLeaves);
            let (l, report) = loss(&replica, part);
            let grads = GradientsParams::from_grads((l * *share).backward(), &replica);
            (grads, report)
        })
        .collect();
    let mut sum = GradientsAccumulator::<M>::new();
    let mut reports = Vec::with_capacity(results.len());
    for (grads, report) in results {
        sum.accumulate(model, grads);
        reports.push(report);
    }
    (sum.grads(), reports)
}

/// Every float parameter's gradient, flattened in the module's order (zeros where a
/// parameter has none).
#[cfg(test)]
pub(crate) fn flat_gradients<M: Module>(module: &M, grads: &GradientsParams) -> Vec<f32> {
    struct Collect<'a>(Vec<f32>, &'a GradientsParams);
    impl burn::module::ModuleVisitor for Collect<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            match self.1.get::<D>(param.id) {
                Some(g) => self.0.extend(g.into_data().iter::<f32>()),
                None => self
                    .0
                    .extend(std::iter::repeat_n(0.0, param.val().shape().num_elements())),
            }
        }
    }
    let mut collect = Collect(Vec::new(), grads);
    module.visit(&mut collect);
    collect.0
}

/// Checks that `batch`'s gradients split over two threads are the whole batch's (the shares
/// weigh parts of unequal size): a test of each trainer's [`Parts`].
#[cfg(test)]
pub(crate) fn assert_split_gradients_match<M, B, T, F>(model: &M, batch: &B, loss: F)
where
    M: Module + Sync,
    B: Parts,
    T: Send,
    F: Fn(&M, &B) -> (Tensor<1>, T) + Sync,
{
    let grads = |threads| {
        let (g, _) = gradients(model, &batch.parts(threads), &loss);
        flat_gradients(model, &g)
    };
    let (one, two) = (grads(1), grads(2));
    let scale = one.iter().fold(0.0_f32, |m, g| m.max(g.abs()));
    let apart = max_difference(&one, &two);
    assert!(scale > 1e-6, "no gradient");
    assert!(
        apart < 1e-4 * scale,
        "whole vs split gradients differ by {apart} (largest {scale})"
    );
}

/// The largest difference between two weight lists of the same model.
#[cfg(test)]
pub(crate) fn max_difference(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_cover_everything_once_and_are_near_equal() {
        assert_eq!(split_ranges(8, 2), vec![0..4, 4..8]);
        assert_eq!(split_ranges(7, 2), vec![0..4, 4..7]);
        assert_eq!(split_ranges(3, 8), vec![0..1, 1..2, 2..3]);
        assert_eq!(split_ranges(5, 1), vec![0..5]);
        assert_eq!(split_ranges(5, 0), vec![0..5]);
        assert!(split_ranges(0, 4).is_empty());
    }
}
