//! The temporal point-wise KNN loss of METHOD §4.
//!
//! Each point's trajectory over the clip is one vector of 3F numbers. For every source point the
//! K nearest predicted trajectories of the same body group are found (a detached search by
//! pairwise distances), then distances to them are recomputed with gradients and averaged, ÷√F.
//! Three terms: global trajectories, trajectories normalised per group and frame (own search),
//! and velocities gathered at the global term's neighbours. Each term averages over the source
//! points of a group, then over the groups present in the clip, then over clips.

use burn::tensor::{Device, Int, Tensor, TensorData};

use super::geometry::int_tensor;
use inbetween_core::BodyGroup;

const GROUPS: usize = BodyGroup::COUNT;

/// Body groups of the points of each clip of a batch, with what the loss derives from them.
pub struct CloudGroups {
    /// One-hot groups `[B, N, 5]`.
    one_hot: Tensor<3>,
    /// Per source point: 1 / (points of its group × groups present), so that a clip's sum is
    /// the mean over groups of the per-group mean `[B, N]`.
    weights: Tensor<2>,
}

impl CloudGroups {
    /// From each clip's point groups (every clip the same number of points).
    #[must_use]
    pub fn new(groups: &[&[BodyGroup]], device: &Device) -> Self {
        let b = groups.len();
        let n = groups.first().map_or(0, |g| g.len());
        let mut one_hot = vec![0.0_f32; b * n * GROUPS];
        let mut weights = vec![0.0_f32; b * n];
        for (c, g) in groups.iter().enumerate() {
            let mut counts = [0_usize; GROUPS];
            for gr in g.iter() {
                counts[gr.index()] += 1;
            }
            let present = counts.iter().filter(|&&x| x > 0).count().max(1);
            for (k, gr) in g.iter().enumerate() {
                one_hot[(c * n + k) * GROUPS + gr.index()] = 1.0;
                let w = 1.0 / (counts[gr.index()] * present) as f32;
                weights[c * n + k] = w;
            }
        }
        Self {
            one_hot: Tensor::from_data(TensorData::new(one_hot, [b, n, GROUPS]), device),
            weights: Tensor::from_data(TensorData::new(weights, [b, n]), device),
        }
    }
}

/// The loss terms of one batch (before weighting), as numbers for the log.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LossTerms {
    pub total: f32,
    pub global: f32,
    pub normalised: f32,
    pub velocity: f32,
    pub quat_norm: f32,
    pub end_effector: f32,
    /// The self-rebuild term (0 when it is off).
    pub self_rebuild: f32,
    /// The copied-pose term (0 when it is off).
    pub copied_pose: f32,
}

impl LossTerms {
    /// The terms of a batch from its parts' terms and shares (shares summing to 1).
    #[must_use]
    pub fn weighted_mean(parts: &[(Self, f32)]) -> Self {
        parts.iter().fold(Self::default(), |sum, &(t, w)| Self {
            total: sum.total + w * t.total,
            global: sum.global + w * t.global,
            normalised: sum.normalised + w * t.normalised,
            velocity: sum.velocity + w * t.velocity,
            quat_norm: sum.quat_norm + w * t.quat_norm,
            end_effector: sum.end_effector + w * t.end_effector,
            self_rebuild: sum.self_rebuild + w * t.self_rebuild,
            copied_pose: sum.copied_pose + w * t.copied_pose,
        })
    }
}

/// Weights and K of the loss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LossWeights {
    pub k_neighbours: usize,
    /// Weight of the normalised term (METHOD: ramps like the learning rate).
    pub normalised: f32,
    /// Weight of the unit-quaternion term (METHOD: 0.01).
    pub quat_norm: f32,
    /// Weight of the end-effector L1 term (reference 0).
    pub end_effector: f32,
}

/// Trajectories `[B, N, 3F]` from points `[B, F, N, 3]`.
#[must_use]
pub fn trajectories(points: Tensor<4>) -> Tensor<3> {
    let [b, f, n, _] = points.dims();
    points.swap_dims(1, 2).reshape([b, n, f * 3])
}

/// Indices (flat over the batch, into `B·Np` rows) of the K nearest predicted trajectories of the
/// same group for every source trajectory, `[B·Ns·K]`; found without gradients.
#[must_use]
pub fn nearest_same_group(
    source: &Tensor<3>,
    source_groups: &CloudGroups,
    pred: &Tensor<3>,
    pred_groups: &CloudGroups,
    k: usize,
) -> Tensor<1, Int> {
    let s = source.clone().detach();
    let p = pred.clone().detach();
    let [b, ns, _] = s.dims();
    let [_, np, _] = p.dims();
    let s_sq = s.clone().square().sum_dim(2); // [B, Ns, 1]
    let p_sq = p.clone().square().sum_dim(2).swap_dims(1, 2); // [B, 1, Np]
    let cross = s.matmul(p.swap_dims(1, 2)); // [B, Ns, Np]
    let same = source_groups
        .one_hot
        .clone()
        .matmul(pred_groups.one_hot.clone().swap_dims(1, 2)); // 1 where the groups agree
    let penalty = (same.neg().add_scalar(1.0)).mul_scalar(1e9);
    let dist_sq = s_sq + p_sq - cross.mul_scalar(2.0) + penalty;
    let k = k.min(np).max(1);
    let idx = dist_sq.neg().argtopk(k, 2); // [B, Ns, K]
    let device = idx.device();
    let offsets: Vec<usize> = (0..b).map(|c| c * np).collect();
    let offsets = int_tensor(&offsets, &device).reshape([b, 1, 1]);
    (idx + offsets).reshape([b * ns * k])
}

/// Mean distance from each source trajectory to its neighbours, averaged per group, then over
/// groups and clips, ÷√F.
fn gathered_distance(
    source: &Tensor<3>,
    pred: &Tensor<3>,
    neighbours: &Tensor<1, Int>,
    weights: &Tensor<2>,
    k: usize,
    frames: usize,
) -> Tensor<1> {
    let [b, ns, dim] = source.dims();
    let [_, np, _] = pred.dims();
    let k = k.min(np).max(1);
    let picked = pred
        .clone()
        .reshape([b * np, dim])
        .select(0, neighbours.clone())
        .reshape([b, ns, k, dim]);
    let diff = source.clone().unsqueeze_dim::<4>(2) - picked;
    let dist = diff.square().sum_dim(3).add_scalar(1e-12).sqrt(); // [B, Ns, K, 1]
    let per_point = dist.mean_dim(2).reshape([b, ns]);
    let scale = 1.0 / ((frames as f32).sqrt() * b as f32);
    (per_point * weights.clone()).sum().mul_scalar(scale)
}

/// Trajectories with each group's per-frame mean removed, divided by the group's per-frame spread
/// (RMS distance to that mean).
#[must_use]
pub fn normalise_per_group(traj: &Tensor<3>, groups: &CloudGroups, frames: usize) -> Tensor<3> {
    let [b, n, _] = traj.dims();
    let one_hot = groups.one_hot.clone(); // [B, N, G]
    let counts = one_hot.clone().sum_dim(1).clamp_min(1.0); // [B, 1, G]
    let to_group = one_hot.clone().swap_dims(1, 2) / counts.swap_dims(1, 2); // [B, G, N] means
    let mean = to_group.clone().matmul(traj.clone()); // [B, G, 3F]
    let dev = traj.clone() - one_hot.clone().matmul(mean); // [B, N, 3F]
    let sq = dev
        .clone()
        .reshape([b, n, frames, 3])
        .square()
        .sum_dim(3)
        .reshape([b, n, frames]);
    let spread_sq = to_group.matmul(sq); // [B, G, F]
    let spread = one_hot.matmul(spread_sq).add_scalar(1e-8).sqrt(); // [B, N, F]
    let spread = spread.unsqueeze_dim::<4>(3); // [B, N, F, 1]
    (dev.reshape([b, n, frames, 3]) / spread).reshape([b, n, frames * 3])
}

/// Frame differences of trajectories `[B, N, 3F]` → `[B, N, 3(F−1)]`.
#[must_use]
pub fn velocities(traj: &Tensor<3>, frames: usize) -> Tensor<3> {
    let [b, n, _] = traj.dims();
    let t = traj.clone().reshape([b, n, frames, 3]);
    let v = t.clone().narrow(2, 1, frames - 1) - t.narrow(2, 0, frames - 1);
    v.reshape([b, n, (frames - 1) * 3])
}

/// Everything the loss compares, for one batch.
pub struct LossInput<'a> {
    /// Source points `[B, F, Ns, 3]` (centred), no gradient.
    pub source: Tensor<4>,
    pub source_groups: &'a CloudGroups,
    /// Points drawn from the prediction `[B, F, Np, 3]`.
    pub pred: Tensor<4>,
    pub pred_groups: &'a CloudGroups,
    /// The decoder's raw quaternions `[B, F, V, 4]`.
    pub raw_quats: Tensor<4>,
    /// End effectors (hands, feet) of source and prediction `[B, F, 4, 3]`, when that term is on.
    pub end_effectors: Option<(Tensor<4>, Tensor<4>)>,
}

/// The weighted loss (a scalar tensor with gradients) and its terms.
#[must_use]
pub fn knn_loss(input: LossInput<'_>, weights: &LossWeights) -> (Tensor<1>, LossTerms) {
    let [_, frames, _, _] = input.source.dims();
    let k = weights.k_neighbours;
    let s = trajectories(input.source);
    let p = trajectories(input.pred);
    let w = &input.source_groups.weights;

    let nn = nearest_same_group(&s, input.source_groups, &p, input.pred_groups, k);
    let global = gathered_distance(&s, &p, &nn, w, k, frames);

    let s_norm = normalise_per_group(&s, input.source_groups, frames);
    let p_norm = normalise_per_group(&p, input.pred_groups, frames);
    let nn_norm = nearest_same_group(&s_norm, input.source_groups, &p_norm, input.pred_groups, k);
    let normalised = gathered_distance(&s_norm, &p_norm, &nn_norm, w, k, frames);

    let velocity = if frames > 1 {
        gathered_distance(
            &velocities(&s, frames),
            &velocities(&p, frames),
            &nn,
            w,
            k,
            frames,
        )
    } else {
        global.zeros_like()
    };

    let q = input.raw_quats;
    let quat_norm = q
        .square()
        .sum_dim(3)
        .sqrt()
        .neg()
        .add_scalar(1.0)
        .abs()
        .mean();

    let end_effector = match input.end_effectors {
        Some((a, b)) => (a - b).abs().mean(),
        None => global.zeros_like(),
    };

    let total = global.clone()
        + normalised.clone().mul_scalar(weights.normalised)
        + velocity.clone()
        + quat_norm.clone().mul_scalar(weights.quat_norm)
        + end_effector.clone().mul_scalar(weights.end_effector);
    let scalar = |t: &Tensor<1>| t.clone().into_scalar::<f32>();
    let terms = LossTerms {
        total: scalar(&total),
        global: scalar(&global),
        normalised: scalar(&normalised),
        velocity: scalar(&velocity),
        quat_norm: scalar(&quat_norm),
        end_effector: scalar(&end_effector),
        self_rebuild: 0.0,
        copied_pose: 0.0,
    };
    (total, terms)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn device() -> Device {
        Device::flex()
    }

    /// A little cloud `[1, F, N, 3]`: points on a line that moves and wobbles.
    fn cloud(frames: usize, n: usize, shift: [f32; 3]) -> Tensor<4> {
        let mut v = Vec::new();
        for t in 0..frames {
            for k in 0..n {
                let (t, k) = (t as f32, k as f32);
                v.extend([
                    0.1 * k + 0.05 * t + shift[0],
                    (0.3 * t + k).sin() * 0.2 + shift[1],
                    0.02 * k * t + shift[2],
                ]);
            }
        }
        Tensor::from_data(TensorData::new(v, [1, frames, n, 3]), &device())
    }

    fn groups(n: usize) -> Vec<BodyGroup> {
        (0..n)
            .map(|k| {
                if k % 2 == 0 {
                    BodyGroup::SpineHead
                } else {
                    BodyGroup::LeftArm
                }
            })
            .collect()
    }

    fn weights(k: usize) -> LossWeights {
        LossWeights {
            k_neighbours: k,
            normalised: 1.0,
            quat_norm: 0.01,
            end_effector: 0.0,
        }
    }

    fn unit_quats() -> Tensor<4> {
        Tensor::from_data(
            TensorData::new(vec![1.0_f32, 0.0, 0.0, 0.0], [1, 1, 1, 4]),
            &device(),
        )
    }

    #[test]
    fn identical_clouds_give_zero() {
        let (f, n) = (6, 10);
        let g = groups(n);
        let cg = CloudGroups::new(&[&g], &device());
        let (_, terms) = knn_loss(
            LossInput {
                source: cloud(f, n, [0.0; 3]),
                source_groups: &cg,
                pred: cloud(f, n, [0.0; 3]),
                pred_groups: &cg,
                raw_quats: unit_quats(),
                end_effectors: None,
            },
            &weights(1),
        );
        assert!(terms.total.abs() < 1e-4, "{terms:?}");
    }

    #[test]
    fn a_known_shift_gives_the_known_distance_and_no_velocity() {
        let (f, n) = (6, 10);
        let g = groups(n);
        let cg = CloudGroups::new(&[&g], &device());
        // A shift of 0.3 m in every frame: each trajectory is √F·0.3 away, ÷√F = 0.3; the
        // points are spread enough that the nearest (K = 1) is the shifted copy.
        let (_, terms) = knn_loss(
            LossInput {
                source: cloud(f, n, [0.0; 3]),
                source_groups: &cg,
                pred: cloud(f, n, [0.0, 0.0, 0.3]),
                pred_groups: &cg,
                raw_quats: unit_quats(),
                end_effectors: None,
            },
            &weights(1),
        );
        assert!((terms.global - 0.3).abs() < 1e-4, "{terms:?}");
        assert!(
            terms.velocity.abs() < 1e-4,
            "velocity ignores a constant offset: {terms:?}"
        );
        assert!(
            terms.normalised.abs() < 1e-3,
            "normalisation removes a shift: {terms:?}"
        );
    }

    #[test]
    fn neighbours_stay_in_their_group() {
        // Two points per group; the prediction swaps positions across groups, so a group-blind
        // search would find distance 0, the per-group one cannot.
        let d = device();
        let src = Tensor::<4>::from_data(
            TensorData::new(vec![0.0_f32, 0.0, 0.0, 1.0, 0.0, 0.0], [1, 1, 2, 3]),
            &d,
        );
        let pred = Tensor::<4>::from_data(
            TensorData::new(vec![1.0_f32, 0.0, 0.0, 0.0, 0.0, 0.0], [1, 1, 2, 3]),
            &d,
        );
        let g = [BodyGroup::SpineHead, BodyGroup::LeftLeg];
        let cg = CloudGroups::new(&[&g], &d);
        let (_, terms) = knn_loss(
            LossInput {
                source: src,
                source_groups: &cg,
                pred,
                pred_groups: &cg,
                raw_quats: unit_quats(),
                end_effectors: None,
            },
            &weights(1),
        );
        assert!((terms.global - 1.0).abs() < 1e-4, "{terms:?}");
    }

    #[test]
    fn quaternion_term_measures_the_norm() {
        let d = device();
        let q = Tensor::<4>::from_data(
            TensorData::new(vec![2.0_f32, 0.0, 0.0, 0.0], [1, 1, 1, 4]),
            &d,
        );
        let g = groups(4);
        let cg = CloudGroups::new(&[&g], &d);
        let (_, terms) = knn_loss(
            LossInput {
                source: cloud(3, 4, [0.0; 3]),
                source_groups: &cg,
                pred: cloud(3, 4, [0.0; 3]),
                pred_groups: &cg,
                raw_quats: q,
                end_effectors: None,
            },
            &weights(1),
        );
        assert!((terms.quat_norm - 1.0).abs() < 1e-5, "{terms:?}");
        assert!((terms.total - 0.01).abs() < 1e-4, "{terms:?}");
    }
}
