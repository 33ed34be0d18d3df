//! The per-frame point encoder of the paper's decoder (METHOD §4): Point Transformer blocks
//! (vector attention over each point's K nearest neighbours, with a learned encoding of their
//! relative positions; Zhao et al. 2021), each level followed by a transition down —
//! farthest-point sampling keeps a quarter of the points, and each kept point max-pools its K
//! nearest neighbours of the level above — until one point is left: its feature is the frame's
//! vector (`256 → 64 → 16 → 4 → 1` points at the reference sizes).
//!
//! The neighbourhoods depend only on the input positions, never on learned weights, so they are
//! computed on the CPU (plain Rust, [`Hierarchy`]) and enter the network as gather indices.
//! Farthest-point sampling starts at the point farthest from the frame's centroid, so the encoder
//! does not depend on the order of the points.
//!
//! Left out of the original block: batch normalisation (the clouds are small and centred; the
//! residual keeps the stack trainable without it).

use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::activation::{gelu, softmax};
use burn::tensor::{Device, Int, Tensor, TensorData};
use glam::Vec3;

use super::geometry::{int_tensor, to_vec};

/// Neighbours per point, in the attention and in the pooling (METHOD: 8).
pub const NEIGHBOURS: usize = 8;

/// Points are divided by this at every transition down (METHOD: 4).
pub const DOWN_FACTOR: usize = 4;

/// Points per level for `points` input points and `levels` levels: each a quarter of the one
/// before (rounded up), never below one.
#[must_use]
pub fn level_sizes(points: usize, levels: usize) -> Vec<usize> {
    let mut sizes = vec![points.max(1)];
    for _ in 1..levels {
        let last = *sizes.last().expect("one level");
        sizes.push(last.div_ceil(DOWN_FACTOR).max(1));
    }
    sizes
}

/// `count` points of `pos` by farthest-point sampling, starting at the point farthest from the
/// centroid (ties: the lowest index). Returns indices into `pos`.
#[must_use]
pub fn farthest_points(pos: &[Vec3], count: usize) -> Vec<usize> {
    let count = count.min(pos.len());
    if count == 0 {
        return Vec::new();
    }
    let centroid = pos.iter().copied().sum::<Vec3>() / pos.len() as f32;
    let farthest = |d: &dyn Fn(usize) -> f32| {
        (0..pos.len()).fold(0, |best, i| if d(i) > d(best) { i } else { best })
    };
    let first = farthest(&|i| pos[i].distance_squared(centroid));
    let mut chosen = vec![first];
    let mut nearest: Vec<f32> = pos.iter().map(|p| p.distance_squared(pos[first])).collect();
    while chosen.len() < count {
        let next = farthest(&|i| nearest[i]);
        chosen.push(next);
        for (d, p) in nearest.iter_mut().zip(pos) {
            *d = d.min(p.distance_squared(pos[next]));
        }
    }
    chosen
}

/// For each of `queries`, the indices of its `k` nearest points of `pos` (nearest first; ties:
/// the lowest index). `k` is clamped to the number of points.
#[must_use]
pub fn nearest_points(pos: &[Vec3], queries: &[Vec3], k: usize) -> Vec<Vec<usize>> {
    let k = k.min(pos.len());
    queries
        .iter()
        .map(|q| {
            let mut order: Vec<(f32, usize)> = pos
                .iter()
                .enumerate()
                .map(|(i, p)| (p.distance_squared(*q), i))
                .collect();
            order.select_nth_unstable_by(k.saturating_sub(1), |a, b| {
                a.0.total_cmp(&b.0).then(a.1.cmp(&b.1))
            });
            order.truncate(k);
            order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            order.into_iter().map(|(_, i)| i).collect()
        })
        .collect()
}

/// The neighbourhoods of one batch of frames, level by level, as flat gather indices into the
/// level's `[frames · points]` rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Hierarchy {
    pub frames: usize,
    /// Points per frame at each level.
    pub sizes: Vec<usize>,
    /// Neighbours per point at each level (`min(K, points)`).
    pub k: Vec<usize>,
    /// Level `l`: for every point, its `k[l]` nearest points of the same level `[frames · n_l · k_l]`.
    pub attend: Vec<Vec<usize>>,
    /// Level `l → l + 1`: for every kept point, its `k[l]` nearest points of level `l`.
    pub pool: Vec<Vec<usize>>,
    /// Positions of every level, `[frames · n_l]`.
    pub pos: Vec<Vec<Vec3>>,
}

impl Hierarchy {
    /// From the positions of `frames` frames of `points` points each (row-major) and the number
    /// of levels.
    #[must_use]
    pub fn build(pos: &[Vec3], frames: usize, points: usize, levels: usize) -> Self {
        let sizes = level_sizes(points, levels);
        let k: Vec<usize> = sizes.iter().map(|&n| NEIGHBOURS.min(n)).collect();
        let mut attend = vec![Vec::new(); levels];
        let mut pool = vec![Vec::new(); levels.saturating_sub(1)];
        let mut level_pos = vec![Vec::new(); levels];
        for f in 0..frames {
            let mut here: Vec<Vec3> = pos[f * points..(f + 1) * points].to_vec();
            for l in 0..levels {
                let base = f * sizes[l];
                for nb in nearest_points(&here, &here, k[l]) {
                    attend[l].extend(nb.into_iter().map(|i| base + i));
                }
                level_pos[l].extend_from_slice(&here);
                if l + 1 < levels {
                    let kept: Vec<Vec3> = farthest_points(&here, sizes[l + 1])
                        .into_iter()
                        .map(|i| here[i])
                        .collect();
                    for nb in nearest_points(&here, &kept, k[l]) {
                        pool[l].extend(nb.into_iter().map(|i| base + i));
                    }
                    here = kept;
                }
            }
        }
        Self {
            frames,
            sizes,
            k,
            attend,
            pool,
            pos: level_pos,
        }
    }
}

/// One Point Transformer block: `x + W·Σ_j softmax_j(γ(φx_i − ψx_j + δ_ij)) ⊙ (αx_j + δ_ij)`,
/// `δ_ij = θ(p_i − p_j)`, over the `K` nearest neighbours `j` of `i`.
#[derive(Module, Debug)]
pub struct PointTransformerBlock {
    query: Linear,
    key: Linear,
    value: Linear,
    position_in: Linear,
    position_out: Linear,
    weight_in: Linear,
    weight_out: Linear,
    output: Linear,
}

impl PointTransformerBlock {
    fn new(width: usize, device: &Device) -> Self {
        let linear = |i, o| LinearConfig::new(i, o).init(device);
        Self {
            query: linear(width, width),
            key: linear(width, width),
            value: linear(width, width),
            position_in: linear(3, width),
            position_out: linear(width, width),
            weight_in: linear(width, width),
            weight_out: linear(width, width),
            output: linear(width, width),
        }
    }

    /// `x` `[M, C]`, positions `[M, 3]`, neighbour indices `[M · K]`.
    fn forward(
        &self,
        x: Tensor<2>,
        pos: &Tensor<2>,
        neighbours: &Tensor<1, Int>,
        k: usize,
    ) -> Tensor<2> {
        let [m, c] = x.dims();
        let gather =
            |t: Tensor<2>, width: usize| t.select(0, neighbours.clone()).reshape([m, k, width]);
        let relative = pos.clone().unsqueeze_dim::<3>(1) - gather(pos.clone(), 3);
        let delta = self
            .position_out
            .forward(gelu(self.position_in.forward(relative)));
        let q = self.query.forward(x.clone()).unsqueeze_dim::<3>(1);
        let key = gather(self.key.forward(x.clone()), c);
        let value = gather(self.value.forward(x.clone()), c);
        let logits = self
            .weight_out
            .forward(gelu(self.weight_in.forward(q - key + delta.clone())));
        let weights = softmax(logits, 1);
        let mixed = (weights * (value + delta)).sum_dim(1).reshape([m, c]);
        x + self.output.forward(mixed)
    }
}

/// Transition down: each kept point max-pools `Linear([x_j, p_j − p_s])` over its `K` nearest
/// points `j` of the level above.
#[derive(Module, Debug)]
pub struct TransitionDown {
    linear: Linear,
}

impl TransitionDown {
    fn new(width_in: usize, width_out: usize, device: &Device) -> Self {
        Self {
            linear: LinearConfig::new(width_in + 3, width_out).init(device),
        }
    }

    /// `x` `[M, C]` and positions `[M, 3]` of the level above; kept positions `[M', 3]`;
    /// pooling indices `[M' · K]`. Returns `[M', C']`.
    fn forward(
        &self,
        x: Tensor<2>,
        pos: &Tensor<2>,
        kept_pos: &Tensor<2>,
        pool: &Tensor<1, Int>,
        k: usize,
    ) -> Tensor<2> {
        let [m_kept, _] = kept_pos.dims();
        let [_, c] = x.dims();
        let nb_x = x.select(0, pool.clone()).reshape([m_kept, k, c]);
        let nb_p = pos.clone().select(0, pool.clone()).reshape([m_kept, k, 3])
            - kept_pos.clone().unsqueeze_dim::<3>(1);
        let h = gelu(self.linear.forward(Tensor::cat(vec![nb_x, nb_p], 2)));
        let [_, _, width] = h.dims();
        h.max_dim(1).reshape([m_kept, width])
    }
}

/// The whole encoder: an embedding of each point to the first width, then per level a block
/// and a transition down to the next width; the frame vector has the last width.
#[derive(Module, Debug)]
pub struct PointTransformerEncoder {
    embed_in: Linear,
    embed_out: Linear,
    blocks: Vec<PointTransformerBlock>,
    downs: Vec<TransitionDown>,
}

impl PointTransformerEncoder {
    /// Widths per level (`[64, 128, 256, 512, 1024]` at the reference sizes: five levels).
    #[must_use]
    pub fn new(features: usize, widths: &[usize], device: &Device) -> Self {
        let first = widths[0];
        Self {
            embed_in: LinearConfig::new(features, first).init(device),
            embed_out: LinearConfig::new(first, first).init(device),
            blocks: widths
                .iter()
                .map(|&w| PointTransformerBlock::new(w, device))
                .collect(),
            downs: widths
                .windows(2)
                .map(|w| TransitionDown::new(w[0], w[1], device))
                .collect(),
        }
    }

    /// Number of levels (one per width).
    #[must_use]
    pub fn levels(&self) -> usize {
        self.blocks.len()
    }

    /// Clouds `[B, F, N, features]` (positions in the first three) → frame vectors `[B, F, C]`.
    #[must_use]
    pub fn forward(&self, clouds: Tensor<4>) -> Tensor<3> {
        let [b, f, n, c] = clouds.dims();
        let device = clouds.device();
        let frames = b * f;
        let flat = clouds.reshape([frames * n, c]);
        let positions: Vec<Vec3> = to_vec(flat.clone().narrow(1, 0, 3))
            .chunks_exact(3)
            .map(Vec3::from_slice)
            .collect();
        let hierarchy = Hierarchy::build(&positions, frames, n, self.levels());
        let pos_tensor = |l: usize| {
            let data: Vec<f32> = hierarchy.pos[l].iter().flat_map(|p| p.to_array()).collect();
            Tensor::<2>::from_data(
                TensorData::new(data, [frames * hierarchy.sizes[l], 3]),
                &device,
            )
        };
        let mut x = self.embed_out.forward(gelu(self.embed_in.forward(flat)));
        let mut pos = pos_tensor(0);
        for l in 0..self.levels() {
            let attend = int_tensor(&hierarchy.attend[l], &device);
            x = self.blocks[l].forward(x, &pos, &attend, hierarchy.k[l]);
            if l + 1 < self.levels() {
                let kept = pos_tensor(l + 1);
                let pool = int_tensor(&hierarchy.pool[l], &device);
                x = self.downs[l].forward(x, &pos, &kept, &pool, hierarchy.k[l]);
                pos = kept;
            }
        }
        // One point per frame at the reference sizes; with fewer levels, a max over the rest.
        let last = *hierarchy.sizes.last().expect("one level");
        let [_, width] = x.dims();
        x.reshape([frames, last, width])
            .max_dim(1)
            .reshape([b, f, width])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_quarter_down_to_one() {
        assert_eq!(level_sizes(256, 5), vec![256, 64, 16, 4, 1]);
        assert_eq!(level_sizes(128, 4), vec![128, 32, 8, 2]);
        assert_eq!(level_sizes(5, 3), vec![5, 2, 1]);
    }

    #[test]
    fn farthest_points_start_far_out_and_spread() {
        // Points on a line: the first is an end, the second the other end, then the middle.
        let pos: Vec<Vec3> = (0..9).map(|i| Vec3::new(i as f32, 0.0, 0.0)).collect();
        let chosen = farthest_points(&pos, 3);
        assert_eq!(chosen[..2], [0, 8]);
        assert_eq!(chosen[2], 4);
        assert_eq!(farthest_points(&pos, 20).len(), 9);
    }

    #[test]
    fn nearest_points_match_brute_force() {
        let pos: Vec<Vec3> = (0..30)
            .map(|i| {
                let t = i as f32;
                Vec3::new((t * 1.7).sin(), (t * 0.9).cos(), t * 0.05)
            })
            .collect();
        let found = nearest_points(&pos, &pos[..5], 4);
        for (q, nb) in pos[..5].iter().zip(&found) {
            let mut all: Vec<usize> = (0..pos.len()).collect();
            all.sort_by(|&a, &b| {
                pos[a]
                    .distance_squared(*q)
                    .total_cmp(&pos[b].distance_squared(*q))
            });
            assert_eq!(nb, &all[..4]);
        }
        assert_eq!(nearest_points(&pos[..2], &pos[..1], 8)[0].len(), 2);
    }

    #[test]
    fn the_hierarchy_indexes_its_own_frame() {
        let points = 20;
        let pos: Vec<Vec3> = (0..2 * points)
            .map(|i| Vec3::new((i as f32 * 0.37).sin(), (i as f32 * 0.11).cos(), 0.0))
            .collect();
        let h = Hierarchy::build(&pos, 2, points, 3);
        assert_eq!(h.sizes, vec![20, 5, 2]);
        assert_eq!(h.k, vec![8, 5, 2]);
        for l in 0..3 {
            let n = h.sizes[l];
            assert_eq!(h.attend[l].len(), 2 * n * h.k[l]);
            // Frame 1's neighbours are frame 1's points; every point is its own nearest.
            for (row, nb) in h.attend[l].chunks(h.k[l]).enumerate() {
                let frame = row / n;
                assert!(nb.iter().all(|&i| i / n == frame));
                assert_eq!(nb[0], row);
            }
        }
        assert_eq!(h.pool[0].len(), 2 * 5 * 8);
        assert!(h.pool[0][5 * 8..].iter().all(|&i| (20..40).contains(&i)));
    }

    #[test]
    fn the_encoder_ignores_the_order_of_the_points() {
        let device = Device::flex();
        let encoder = PointTransformerEncoder::new(8, &[8, 16, 24], &device);
        let (n, c) = (24, 8);
        let values: Vec<f32> = (0..2 * n * c).map(|i| ((i as f32) * 0.731).sin()).collect();
        let shuffled: Vec<f32> = (0..2)
            .flat_map(|f| {
                (0..n)
                    .rev()
                    .flat_map(move |p| (0..c).map(move |k| (f, p, k)))
            })
            .map(|(f, p, k)| values[(f * n + p) * c + k])
            .collect();
        let run = |v: Vec<f32>| {
            let t = Tensor::<4>::from_data(TensorData::new(v, [1, 2, n, c]), &device);
            to_vec(encoder.forward(t))
        };
        let (a, b) = (run(values), run(shuffled));
        assert_eq!(a.len(), 2 * 24);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-4, "{x} vs {y}");
        }
        // Different frames give different vectors.
        assert!(
            a[..24]
                .iter()
                .zip(&a[24..])
                .any(|(x, y)| (x - y).abs() > 1e-4)
        );
    }
}
