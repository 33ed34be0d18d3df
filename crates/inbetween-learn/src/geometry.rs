//! Differentiable geometry on tensors: quaternions, FK on global rotations (Algorithm 2) and the
//! point sampler of METHOD §3, batched over clips.
//!
//! Quaternions are `(w, x, y, z)` on the last axis (glam's `Quat` is `(x, y, z, w)`: convert at
//! the boundary with [`quat_to_wxyz`]). The target skeleton is precomputed once into a [`Rig`]:
//! which predicted rotation each joint uses, and an ancestor matrix that turns FK into one matmul.

use burn::tensor::{Device, Int, Tensor, TensorData};
use glam::{Quat, Vec3};

use inbetween_core::pointcloud::PointDraws;
use inbetween_core::{Anatomy, BodyGroup, Skeleton};

/// `(w, x, y, z)` of a glam quaternion.
#[must_use]
pub fn quat_to_wxyz(q: Quat) -> [f32; 4] {
    [q.w, q.x, q.y, q.z]
}

/// A glam quaternion from `(w, x, y, z)`.
#[must_use]
pub fn quat_from_wxyz(q: [f32; 4]) -> Quat {
    Quat::from_xyzw(q[1], q[2], q[3], q[0])
}

/// The components of the last axis, each kept as a size-1 axis.
fn components<const D: usize>(t: &Tensor<D>, n: usize) -> Vec<Tensor<D>> {
    (0..n).map(|i| t.clone().narrow(D - 1, i, 1)).collect()
}

/// Cross product on the last axis (size 3), broadcasting.
#[must_use]
pub fn cross<const D: usize>(a: &Tensor<D>, b: &Tensor<D>) -> Tensor<D> {
    let a = components(a, 3);
    let b = components(b, 3);
    Tensor::cat(
        vec![
            a[1].clone() * b[2].clone() - a[2].clone() * b[1].clone(),
            a[2].clone() * b[0].clone() - a[0].clone() * b[2].clone(),
            a[0].clone() * b[1].clone() - a[1].clone() * b[0].clone(),
        ],
        D - 1,
    )
}

/// `QR(v, q) = q v q⁻¹` for unit quaternions `q` (`…×4`) and vectors `v` (`…×3`), broadcasting:
/// `t = 2 u×v`, `v' = v + w t + u×t` with `q = (w, u)`.
#[must_use]
pub fn quat_rotate<const D: usize>(q: &Tensor<D>, v: &Tensor<D>) -> Tensor<D> {
    let w = q.clone().narrow(D - 1, 0, 1);
    let u = q.clone().narrow(D - 1, 1, 3);
    let t = cross(&u, v).mul_scalar(2.0);
    v.clone() + w * t.clone() + cross(&u, &t)
}

/// Hamilton product `a ⊗ b` on the last axis (size 4), broadcasting.
#[must_use]
pub fn quat_mul<const D: usize>(a: &Tensor<D>, b: &Tensor<D>) -> Tensor<D> {
    let a = components(a, 4);
    let b = components(b, 4);
    let (aw, ax, ay, az) = (&a[0], &a[1], &a[2], &a[3]);
    let (bw, bx, by, bz) = (&b[0], &b[1], &b[2], &b[3]);
    let m = |x: &Tensor<D>, y: &Tensor<D>| x.clone() * y.clone();
    Tensor::cat(
        vec![
            m(aw, bw) - m(ax, bx) - m(ay, by) - m(az, bz),
            m(aw, bx) + m(ax, bw) + m(ay, bz) - m(az, by),
            m(aw, by) - m(ax, bz) + m(ay, bw) + m(az, bx),
            m(aw, bz) + m(ax, by) - m(ay, bx) + m(az, bw),
        ],
        D - 1,
    )
}

/// Quaternions divided by their norm (with a small epsilon, so that zero stays finite).
#[must_use]
pub fn quat_normalize<const D: usize>(q: Tensor<D>) -> Tensor<D> {
    let norm = q.clone().square().sum_dim(D - 1).add_scalar(1e-12).sqrt();
    q / norm
}

/// The target skeleton as the tensors FK and sampling need, built once.
#[derive(Clone, Debug)]
pub struct Rig {
    pub num_joints: usize,
    /// The valid joints (METHOD §1) in skeleton order: the ones the decoder predicts.
    pub valid: Vec<usize>,
    /// For each joint, the index into the predicted rotations (`0..valid.len()`) whose rotation it
    /// carries: its own if valid, else its nearest valid ancestor's (local identity); `valid.len()`
    /// (the identity) when it has no valid ancestor.
    pub rotation_source: Vec<usize>,
    /// Parent of each joint (the root is its own parent; its offset is unused).
    pub parent: Vec<usize>,
    /// Prepared offsets `H_n` (metres), the root's set to zero.
    pub offsets: Vec<Vec3>,
    /// Prepared tails `T_n` (metres).
    pub tails: Vec<Vec3>,
    /// Body group of each joint.
    pub group: Vec<Option<BodyGroup>>,
    /// Hands and ankles.
    pub landmarks: [usize; 4],
}

impl Rig {
    /// Prepares a skeleton and its anatomy.
    #[must_use]
    pub fn new(skeleton: &Skeleton, anatomy: &Anatomy) -> Self {
        let n = skeleton.len();
        let valid = anatomy.valid_joints();
        let mut rotation_source = vec![valid.len(); n];
        for j in 0..n {
            rotation_source[j] = match valid.iter().position(|&v| v == j) {
                Some(i) => i,
                None => skeleton
                    .parent(j)
                    .map_or(valid.len(), |m| rotation_source[m]),
            };
        }
        let parent = (0..n).map(|j| skeleton.parent(j).unwrap_or(j)).collect();
        let mut offsets = anatomy.offsets.clone();
        offsets[0] = Vec3::ZERO;
        Self {
            num_joints: n,
            valid,
            rotation_source,
            parent,
            offsets,
            tails: anatomy.tails.clone(),
            group: anatomy.group.clone(),
            landmarks: anatomy.end_effectors.landmarks(),
        }
    }

    /// Global rotations of every joint `[B, F, J, 4]` from the predicted (normalised) rotations of
    /// the valid joints `[B, F, V, 4]`.
    #[must_use]
    pub fn all_rotations(&self, rot_valid: Tensor<4>) -> Tensor<4> {
        let [b, f, v, _] = rot_valid.dims();
        let device = rot_valid.device();
        let identity = Tensor::<4>::from_data(
            TensorData::new([1.0_f32, 0.0, 0.0, 0.0].repeat(b * f), [b, f, 1, 4]),
            &device,
        );
        debug_assert_eq!(v, self.valid.len());
        let padded = Tensor::cat(vec![rot_valid, identity], 2);
        padded.select(2, int_tensor(&self.rotation_source, &device))
    }

    /// FK on global rotations (Algorithm 2): joint positions `[B, F, J, 3]` from the root position
    /// `[B, F, 3]` and the global rotations of every joint `[B, F, J, 4]`.
    /// `p_n = p_0 + Σ_{a ∈ ancestors-or-self(n), a > 0} QR(H_a, g_parent(a))`: one gather, one
    /// batched rotation and one matmul by the ancestor matrix.
    #[must_use]
    pub fn fk(&self, root_pos: Tensor<3>, rot_global: &Tensor<4>) -> Tensor<4> {
        let [b, f, j, _] = rot_global.dims();
        let device = rot_global.device();
        let g_parent = rot_global
            .clone()
            .select(2, int_tensor(&self.parent, &device));
        let offsets: Vec<f32> = self.offsets.iter().flat_map(|o| o.to_array()).collect();
        let offsets = Tensor::<4>::from_data(TensorData::new(offsets, [1, 1, j, 3]), &device);
        let bones = quat_rotate(&g_parent, &offsets); // [B, F, J, 3]
        // ancestors[a, n] = 1 when a > 0 is n or one of its ancestors.
        let mut ancestors = vec![0.0_f32; j * j];
        for n in 1..j {
            let mut a = n;
            while a > 0 {
                ancestors[a * j + n] = 1.0;
                a = self.parent[a];
            }
        }
        let ancestors = Tensor::<2>::from_data(TensorData::new(ancestors, [j, j]), &device);
        let summed = bones
            .swap_dims(2, 3)
            .reshape([b * f * 3, j])
            .matmul(ancestors)
            .reshape([b, f, 3, j])
            .swap_dims(2, 3);
        summed + root_pos.unsqueeze_dim::<4>(2)
    }

    /// Points of each clip in every frame, `[B, F, K, 3]` (not centred), from joint positions
    /// `[B, F, J, 3]`, global rotations `[B, F, J, 4]` and one set of draws per clip (drawn on this
    /// rig's anatomy): `x[t,k] = p[t,j_k] + QR(u_k·T_{j_k} + ε_k, g[t,j_k])`.
    #[must_use]
    pub fn sample_points(
        &self,
        pos: &Tensor<4>,
        rot_global: &Tensor<4>,
        draws: &[PointDraws],
    ) -> Tensor<4> {
        let [b, f, j, _] = pos.dims();
        assert_eq!(b, draws.len(), "one set of draws per clip");
        let k = draws.first().map_or(0, PointDraws::len);
        let device = pos.device();
        let mut index = Vec::with_capacity(b * f * k);
        let mut in_bone = Vec::with_capacity(b * k * 3);
        for (c, d) in draws.iter().enumerate() {
            assert_eq!(d.len(), k, "every clip needs the same number of points");
            for t in 0..f {
                index.extend(d.joint.iter().map(|&jk| (c * f + t) * j + jk));
            }
            for ((&jk, &u), &eps) in d.joint.iter().zip(&d.along).zip(&d.offset_m) {
                in_bone.extend((u * self.tails[jk] + eps).to_array());
            }
        }
        let index = int_tensor(&index, &device);
        let p = pos.clone().reshape([b * f * j, 3]).select(0, index.clone());
        let q = rot_global.clone().reshape([b * f * j, 4]).select(0, index);
        let p = p.reshape([b, f, k, 3]);
        let q = q.reshape([b, f, k, 4]);
        let in_bone = Tensor::<4>::from_data(TensorData::new(in_bone, [b, 1, k, 3]), &device);
        p + quat_rotate(&q, &in_bone)
    }
    /// The decoder's input for motion of this skeleton: [`Self::sample_points`] centred on the
    /// mean of all points over all frames, then the one-hot body group of each point, as
    /// `inbetween_core::pointcloud::sample_clip` and `PointCloud::features` make it on the CPU.
    /// Returns the features `[B, F, K, 3 + 5]` and the centres `[B, 1, 1, 3]`.
    #[must_use]
    pub fn cloud_features(
        &self,
        pos: &Tensor<4>,
        rot_global: &Tensor<4>,
        draws: &[PointDraws],
    ) -> (Tensor<4>, Tensor<4>) {
        let points = self.sample_points(pos, rot_global, draws);
        let [b, f, k, _] = points.dims();
        let centre = points.clone().mean_dim(1).mean_dim(2);
        let mut groups = vec![0.0_f32; b * k * BodyGroup::COUNT];
        for (c, d) in draws.iter().enumerate() {
            for (i, g) in d.group.iter().enumerate() {
                groups[(c * k + i) * BodyGroup::COUNT + g.index()] = 1.0;
            }
        }
        let groups = Tensor::<4>::from_data(
            TensorData::new(groups, [b, 1, k, BodyGroup::COUNT]),
            &points.device(),
        )
        .repeat_dim(1, f);
        let features = Tensor::cat(vec![points - centre.clone(), groups], 3);
        (features, centre)
    }
}

/// An `Int` tensor of indices.
#[must_use]
pub fn int_tensor(values: &[usize], device: &Device) -> Tensor<1, Int> {
    let data: Vec<i64> = values
        .iter()
        .map(|&v| i64::try_from(v).unwrap_or(i64::MAX))
        .collect();
    Tensor::<1, Int>::from_data(TensorData::new(data, [values.len()]), device)
}

/// A float tensor's values.
#[must_use]
pub fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_core::Clip;
    use inbetween_core::fixtures::test_humanoid;
    use inbetween_core::kinematics::fk_clip;
    use inbetween_core::pointcloud::sample_clip;

    fn device() -> Device {
        Device::flex()
    }

    #[test]
    fn rotation_and_product_match_glam() {
        let q1 = Quat::from_euler(glam::EulerRot::ZXY, 0.3, -1.1, 2.0);
        let q2 = Quat::from_euler(glam::EulerRot::ZXY, -0.7, 0.4, 0.2);
        let v = Vec3::new(0.3, -0.2, 1.5);
        let d = device();
        let t =
            |q: Quat| Tensor::<2>::from_data(TensorData::new(quat_to_wxyz(q).to_vec(), [1, 4]), &d);
        let tv = Tensor::<2>::from_data(TensorData::new(v.to_array().to_vec(), [1, 3]), &d);
        let rotated = to_vec(quat_rotate(&t(q1), &tv));
        let expect = q1 * v;
        for (a, b) in rotated.iter().zip(expect.to_array()) {
            assert!((a - b).abs() < 1e-5, "{rotated:?} vs {expect:?}");
        }
        let product = to_vec(quat_mul(&t(q1), &t(q2)));
        let expect = quat_to_wxyz(q1 * q2);
        for (a, b) in product.iter().zip(expect) {
            assert!((a - b).abs() < 1e-5, "{product:?} vs {expect:?}");
        }
    }

    /// A clip whose invalid joints have identity local rotations (the decoder's convention).
    fn wavy_clip(skeleton: &Skeleton, anatomy: &Anatomy, frames: usize) -> Clip {
        let n = skeleton.len();
        let mut rot = Vec::new();
        let mut root = Vec::new();
        for t in 0..frames {
            let s = t as f32 * 0.1;
            root.push(Vec3::new(s, 0.9 + 0.05 * s.sin(), -s));
            for j in 0..n {
                let a = j as f32;
                rot.push(if anatomy.valid[j] {
                    Quat::from_euler(glam::EulerRot::ZXY, 0.2 * (s + a).sin(), 0.3 * a.cos(), s)
                } else {
                    Quat::IDENTITY
                });
            }
        }
        Clip::new(n, 30.0, root, rot).expect("valid clip")
    }

    #[test]
    fn fk_and_sampling_match_the_core() {
        let skeleton = test_humanoid();
        let anatomy = Anatomy::analyse(&skeleton).expect("humanoid");
        let rig = Rig::new(&skeleton, &anatomy);
        let frames = 5;
        let d = device();
        let clips: Vec<Clip> = (0..2)
            .map(|i| {
                wavy_clip(&skeleton, &anatomy, frames + i)
                    .window(i, frames)
                    .expect("window")
            })
            .collect();
        let draws: Vec<PointDraws> = (0..2)
            .map(|i| PointDraws::sample(&anatomy, 64, 0.05, 7 + i).expect("draws"))
            .collect();
        let v = rig.valid.len();
        let (mut root, mut rot) = (Vec::new(), Vec::new());
        let mut expected = Vec::new();
        for (clip, dr) in clips.iter().zip(&draws) {
            let global = fk_clip(&skeleton, clip);
            for t in 0..frames {
                root.extend(global.frame_pos(t)[0].to_array());
                for &j in &rig.valid {
                    rot.extend(quat_to_wxyz(global.frame_rot(t)[j]));
                }
            }
            let cloud = sample_clip(&skeleton, &anatomy, &global, dr).expect("cloud");
            expected.push((global, cloud));
        }
        let root = Tensor::<3>::from_data(TensorData::new(root, [2, frames, 3]), &d);
        let rot = Tensor::<4>::from_data(TensorData::new(rot, [2, frames, v, 4]), &d);
        let g = rig.all_rotations(rot);
        let pos = rig.fk(root, &g);
        let points = rig.sample_points(&pos, &g, &draws);
        let pos = to_vec(pos);
        let points = to_vec(points);
        let j = skeleton.len();
        for (c, (global, cloud)) in expected.iter().enumerate() {
            for t in 0..frames {
                for n in 0..j {
                    let got = &pos[((c * frames + t) * j + n) * 3..][..3];
                    let want = global.frame_pos(t)[n];
                    assert!(
                        (Vec3::from_slice(got) - want).length() < 1e-4,
                        "clip {c} frame {t} joint {n}: {got:?} vs {want:?}"
                    );
                }
                for k in 0..64 {
                    let got = Vec3::from_slice(&points[((c * frames + t) * 64 + k) * 3..][..3]);
                    let want = cloud.pos_in_world(t, k);
                    assert!(
                        (got - want).length() < 1e-4,
                        "clip {c} frame {t} point {k}: {got} vs {want}"
                    );
                }
            }
        }
    }
}
