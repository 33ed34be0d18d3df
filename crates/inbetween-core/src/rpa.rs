//! Rest Pose Augmentation (METHOD §5, supplementary Algorithm 3): new global rotations for the
//! *unchanged* skeleton that move it as if its rest pose differed. Tail offsets `Δ` for the
//! symmetric pairs are drawn once per clip ([`TailDeltas::sample`]); every frame then goes through
//! root-local FK and two single-bone IKs per joint ([`augment_rotations`]).
//!
//! What it guarantees (derived from the algorithm, tested below): with `q_Δ` the rotation that
//! keeps bone n aimed at its old tip `e_n` from its new head `p̂_n`, the result is
//! `ĝ_n = q_Δ ⊗ R(T_n → T̂_n)` (shortest arcs), so in the bone's own frame the old tip is seen
//! at the constant direction `R(T̂_n → T_n)·T_n`: a constant rest-pose offset per bone, which FOQ
//! (METHOD §5) cancels where the head did not move; bones with `Δ_n = 0` keep aiming at `e_n`.

use glam::{Quat, Vec3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

use super::ik::{Roll, ik};
use super::{Anatomy, Skeleton};

/// Reference `Γ` of METHOD §5, metres.
pub const GAMMA_REFERENCE_M: f32 = 0.05;

/// Why an augmentation could not run.
#[derive(Debug, Error, PartialEq)]
pub enum RpaError {
    #[error("the augmentation range Γ must be finite and not negative, got {gamma_m} m")]
    BadGamma { gamma_m: f32 },
    #[error("{what}: expected {expected} values, got {got}")]
    WrongLength {
        what: &'static str,
        expected: usize,
        got: usize,
    },
}

/// Per-joint tail offsets `Δ_n` (in each joint's frame, metres): `T̂_n = T_n + Δ_n`.
#[derive(Clone, Debug, PartialEq)]
pub struct TailDeltas {
    pub delta_m: Vec<Vec3>,
}

impl TailDeltas {
    /// No augmentation.
    #[must_use]
    pub fn zero(num_joints: usize) -> Self {
        Self {
            delta_m: vec![Vec3::ZERO; num_joints],
        }
    }

    /// Draws `Δ_L ~ U[−Γ, Γ)³` for each symmetric pair (in `anatomy.pairs` order, x, y, z) and
    /// mirrors it across x for the right joint: `Δ_R = Δ_L ⊙ (−1, 1, 1)`. Other joints get 0, and
    /// so do invalid joints (they have no bone to tilt). Call once per clip, not per frame.
    pub fn sample(anatomy: &Anatomy, gamma_m: f32, rng: &mut ChaCha8Rng) -> Result<Self, RpaError> {
        if !(gamma_m.is_finite() && gamma_m >= 0.0) {
            return Err(RpaError::BadGamma { gamma_m });
        }
        let num_joints = anatomy.tails.len();
        let mut delta_m = vec![Vec3::ZERO; num_joints];
        for &(left, right) in &anatomy.pairs {
            // Always three draws per pair, so that one seed gives the same deltas whatever Γ.
            let unit = Vec3::new(
                rng.random::<f32>(),
                rng.random::<f32>(),
                rng.random::<f32>(),
            );
            let delta_left = (2.0 * unit - Vec3::ONE) * gamma_m;
            let is_valid = |j: usize| anatomy.valid.get(j).copied().unwrap_or(false);
            if is_valid(left) && is_valid(right) {
                delta_m[left] = delta_left;
                delta_m[right] = delta_left * Vec3::new(-1.0, 1.0, 1.0);
            }
        }
        Ok(Self { delta_m })
    }

    /// The augmented tails `T̂_n = T_n + Δ_n`.
    #[must_use]
    pub fn augmented_tails(&self, anatomy: &Anatomy) -> Vec<Vec3> {
        anatomy
            .tails
            .iter()
            .zip(&self.delta_m)
            .map(|(&t, &d)| t + d)
            .collect()
    }
}

/// Buffers of one frame, reused across the frames of a clip.
struct FrameScratch {
    head: Vec<Vec3>,
    tip: Vec<Vec3>,
    head_new: Vec<Vec3>,
}

/// Algorithm 3 on one frame: `rot_global` of the input, `out` the augmented global rotations.
fn augment_frame(
    parents: &[Option<usize>],
    offsets: &[Vec3],
    tails: &[Vec3],
    tails_new: &[Vec3],
    rot_global: &[Quat],
    scratch: &mut FrameScratch,
    out: &mut [Quat],
) {
    let FrameScratch {
        head,
        tip,
        head_new,
    } = scratch;
    // Root-local FK of the input: the root's head at the origin.
    for n in 0..parents.len() {
        head[n] = parents[n].map_or(Vec3::ZERO, |m| head[m] + rot_global[m] * offsets[n]);
        tip[n] = head[n] + rot_global[n] * tails[n];
    }
    for n in 0..parents.len() {
        head_new[n] = parents[n].map_or(Vec3::ZERO, |m| head_new[m] + out[m] * offsets[n]);
        let to_tip_new = tip[n] - head_new[n];
        // Keep the bone tip where it was, seen from the moved head ...
        let rot_delta = ik(tip[n] - head[n], to_tip_new, Roll::NONE) * rot_global[n];
        // ... then tilt the bone as if its rest tail were `T̂_n`.
        let q = ik(to_tip_new, rot_delta * tails_new[n], Roll::NONE) * rot_delta;
        out[n] = q.normalize();
    }
}

/// Applies fixed tail deltas to every frame of `rot_global` (`frames × joints`, global
/// rotations of `skeleton`); returns the augmented global rotations in the same layout. Uses the
/// prepared offsets and tails of `anatomy`; root positions are not needed (and not changed).
pub fn augment_rotations(
    skeleton: &Skeleton,
    anatomy: &Anatomy,
    deltas: &TailDeltas,
    rot_global: &[Quat],
) -> Result<Vec<Quat>, RpaError> {
    let n = skeleton.len();
    for (what, got) in [
        ("anatomy tails", anatomy.tails.len()),
        ("anatomy offsets", anatomy.offsets.len()),
        ("tail deltas", deltas.delta_m.len()),
    ] {
        if got != n {
            return Err(RpaError::WrongLength {
                what,
                expected: n,
                got,
            });
        }
    }
    if !rot_global.len().is_multiple_of(n) {
        let expected = rot_global.len().div_ceil(n) * n;
        return Err(RpaError::WrongLength {
            what: "global rotations (frames × joints)",
            expected,
            got: rot_global.len(),
        });
    }
    let parents: Vec<Option<usize>> = (0..n).map(|j| skeleton.parent(j)).collect();
    let tails_new = deltas.augmented_tails(anatomy);
    let mut scratch = FrameScratch {
        head: vec![Vec3::ZERO; n],
        tip: vec![Vec3::ZERO; n],
        head_new: vec![Vec3::ZERO; n],
    };
    let mut out = vec![Quat::IDENTITY; rot_global.len()];
    for (frame_in, frame_out) in rot_global.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
        augment_frame(
            &parents,
            &anatomy.offsets,
            &anatomy.tails,
            &tails_new,
            frame_in,
            &mut scratch,
            frame_out,
        );
    }
    Ok(out)
}

/// Rest Pose Augmentation of one clip: draws the deltas once from `rng`, then applies them to
/// every frame (see [`TailDeltas::sample`] and [`augment_rotations`]).
pub fn rest_pose_augmentation(
    skeleton: &Skeleton,
    anatomy: &Anatomy,
    rot_global: &[Quat],
    gamma_m: f32,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Quat>, RpaError> {
    let deltas = TailDeltas::sample(anatomy, gamma_m, rng)?;
    augment_rotations(skeleton, anatomy, &deltas, rot_global)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::test_humanoid;
    use crate::kinematics::local_to_global;
    use crate::pointcloud::tests::test_anatomy;
    use rand::SeedableRng;

    fn random_unit_quat(rng: &mut ChaCha8Rng, max_angle_rad: f32) -> Quat {
        let axis = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        Quat::from_axis_angle(
            axis.try_normalize().unwrap_or(Vec3::X),
            rng.random_range(-max_angle_rad..max_angle_rad),
        )
    }

    /// Global rotations of a random clip (`frames × joints`); signs flipped at random, since RPA
    /// must not care about quaternion signs.
    fn random_clip(skeleton: &Skeleton, frames: usize, seed: u64) -> Vec<Quat> {
        let n = skeleton.len();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = vec![Quat::IDENTITY; frames * n];
        let mut local = vec![Quat::IDENTITY; n];
        for frame in out.chunks_exact_mut(n) {
            for q in &mut local {
                *q = random_unit_quat(&mut rng, 1.5);
                if rng.random::<bool>() {
                    *q = -*q;
                }
            }
            local_to_global(skeleton, &local, frame);
        }
        out
    }

    fn same_rotation(a: Quat, b: Quat, tol: f32) -> bool {
        a.dot(b).abs() > 1.0 - tol
    }

    /// Root-local FK with the anatomy's offsets (what the algorithm uses).
    fn heads(skeleton: &Skeleton, anatomy: &Anatomy, rot: &[Quat]) -> Vec<Vec3> {
        let mut p = vec![Vec3::ZERO; rot.len()];
        for n in 1..rot.len() {
            let m = skeleton.parent(n).unwrap();
            p[n] = p[m] + rot[m] * anatomy.offsets[n];
        }
        p
    }

    #[test]
    fn zero_gamma_gives_the_input_back() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let clip = random_clip(&s, 10, 1);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let out = rest_pose_augmentation(&s, &a, &clip, 0.0, &mut rng).unwrap();
        for (i, (q, g)) in out.iter().zip(&clip).enumerate() {
            assert!(same_rotation(*q, *g, 1e-5), "element {i}: {q:?} vs {g:?}");
        }
    }

    #[test]
    fn output_is_unit_finite_and_deterministic() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let clip = random_clip(&s, 30, 2);
        let run = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rest_pose_augmentation(&s, &a, &clip, GAMMA_REFERENCE_M, &mut rng).unwrap()
        };
        let first = run(11);
        assert!(first.iter().all(|q| q.is_finite() && q.is_normalized()));
        assert_eq!(first, run(11), "same seed, same output");
        let other = run(12);
        let changed = first
            .iter()
            .zip(&other)
            .filter(|(a, b)| !same_rotation(**a, **b, 1e-6))
            .count();
        assert!(
            changed > clip.len() / 4,
            "another seed changed only {changed} rotations"
        );
        // And the augmentation did something.
        let moved = first
            .iter()
            .zip(&clip)
            .filter(|(a, b)| !same_rotation(**a, **b, 1e-6))
            .count();
        assert!(moved > clip.len() / 4, "only {moved} rotations moved");
    }

    #[test]
    fn deltas_are_mirrored_bounded_and_only_on_pairs() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let gamma_m = 0.05;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..50 {
            let d = TailDeltas::sample(&a, gamma_m, &mut rng).unwrap();
            for &(l, r) in &a.pairs {
                assert_eq!(d.delta_m[r], d.delta_m[l] * Vec3::new(-1.0, 1.0, 1.0));
                assert!(d.delta_m[l].abs().max_element() <= gamma_m);
                assert!(d.delta_m[l] != Vec3::ZERO);
            }
            for j in [0, 1, 2, 3, 4] {
                assert_eq!(d.delta_m[j], Vec3::ZERO, "spine joint {j} got a delta");
            }
        }
        assert_eq!(
            TailDeltas::sample(&a, -0.1, &mut rng),
            Err(RpaError::BadGamma { gamma_m: -0.1 })
        );
        assert!(TailDeltas::sample(&a, f32::NAN, &mut rng).is_err());
    }

    #[test]
    fn invalid_joints_get_no_delta() {
        let s = test_humanoid();
        let mut a = test_anatomy(&s);
        a.tails[7] = Vec3::ZERO;
        a.valid[7] = false;
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let d = TailDeltas::sample(&a, 0.05, &mut rng).unwrap();
        assert_eq!(d.delta_m[7], Vec3::ZERO);
        assert_eq!(d.delta_m[10], Vec3::ZERO);
        // A zero-length bone keeps its rotation.
        let clip = random_clip(&s, 5, 5);
        let out = augment_rotations(&s, &a, &d, &clip).unwrap();
        for t in 0..5 {
            assert!(same_rotation(
                out[t * s.len() + 7],
                clip[t * s.len() + 7],
                1e-6
            ));
        }
    }

    /// The deltas are drawn once: every frame uses the same ones, so augmenting the clip equals
    /// augmenting each frame alone with the same deltas.
    #[test]
    fn deltas_are_per_clip_not_per_frame() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let n = s.len();
        let pose = random_clip(&s, 1, 6);
        let clip: Vec<Quat> = (0..5).flat_map(|_| pose.iter().copied()).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let out = rest_pose_augmentation(&s, &a, &clip, 0.05, &mut rng).unwrap();
        for t in 1..5 {
            assert_eq!(
                out[t * n..(t + 1) * n],
                out[..n],
                "frame {t} differs from frame 0"
            );
        }
    }

    /// The invariant the algorithm guarantees (module doc): in the augmented bone frame `ĝ_n`,
    /// the old tip `e_n` is seen from the new head `p̂_n` at the constant direction
    /// `R(T̂_n → T_n)·T_n`; heads `p̂` are the FK of `ĝ` on the unchanged skeleton.
    #[test]
    fn old_tips_are_seen_at_a_constant_bone_local_direction() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let n = s.len();
        let clip = random_clip(&s, 40, 9);
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        let deltas = TailDeltas::sample(&a, 0.05, &mut rng).unwrap();
        let out = augment_rotations(&s, &a, &deltas, &clip).unwrap();
        let tails_new = deltas.augmented_tails(&a);
        for t in 0..40 {
            let (g, g_new) = (&clip[t * n..(t + 1) * n], &out[t * n..(t + 1) * n]);
            let (p, p_new) = (heads(&s, &a, g), heads(&s, &a, g_new));
            for j in 0..n {
                let tip_old = p[j] + g[j] * a.tails[j];
                let seen = (g_new[j].inverse() * (tip_old - p_new[j])).normalize();
                let expected = (ik(tails_new[j], a.tails[j], Roll::NONE) * a.tails[j]).normalize();
                assert!(
                    (seen - expected).length() < 1e-4,
                    "frame {t} joint {j}: {seen:?} vs {expected:?}"
                );
                if deltas.delta_m[j] == Vec3::ZERO {
                    // Unaugmented bones keep aiming at their old tip.
                    let aim = (g_new[j] * a.tails[j]).normalize();
                    assert!(
                        (aim - (tip_old - p_new[j]).normalize()).length() < 1e-4,
                        "joint {j}"
                    );
                }
            }
        }
    }

    /// Where a bone's head did not move (parents unaugmented), the augmentation is a constant
    /// offset on the right, `ĝ = g ⊗ R(T → T̂)`, so first-frame offsets `g_t ⊗ g_0⁻¹` are unchanged.
    #[test]
    fn bones_with_fixed_heads_get_a_constant_rest_offset() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let n = s.len();
        let clip = random_clip(&s, 20, 13);
        let mut rng = ChaCha8Rng::seed_from_u64(14);
        let deltas = TailDeltas::sample(&a, 0.05, &mut rng).unwrap();
        let out = augment_rotations(&s, &a, &deltas, &clip).unwrap();
        let tails_new = deltas.augmented_tails(&a);
        for j in [5, 8, 11, 14] {
            let offset = ik(a.tails[j], tails_new[j], Roll::NONE);
            for t in 0..20 {
                let (g, g_new) = (clip[t * n + j], out[t * n + j]);
                assert!(
                    same_rotation(g_new, g * offset, 1e-5),
                    "frame {t} joint {j}"
                );
                let foq = g * clip[j].inverse();
                let foq_new = g_new * out[j].inverse();
                assert!(
                    same_rotation(foq, foq_new, 1e-5),
                    "FOQ changed: frame {t} joint {j}"
                );
            }
        }
    }

    /// A mirror-symmetric pose stays mirror-symmetric, since the right deltas mirror the left.
    #[test]
    fn symmetric_poses_stay_symmetric() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let n = s.len();
        // Mirroring across x maps a rotation (w, x, y, z) to (w, x, −y, −z).
        let mirror = |q: Quat| Quat::from_xyzw(q.x, -q.y, -q.z, q.w);
        let mut rng = ChaCha8Rng::seed_from_u64(15);
        let mut local = vec![Quat::IDENTITY; n];
        // The spine (joints 0..5) bends about x only, which the mirror keeps.
        for q in local.iter_mut().take(5) {
            *q = Quat::from_rotation_x(rng.random_range(-0.8..0.8));
        }
        for &(l, r) in &a.pairs {
            local[l] = random_unit_quat(&mut rng, 1.5);
            local[r] = mirror(local[l]);
        }
        let mut global = vec![Quat::IDENTITY; n];
        local_to_global(&s, &local, &mut global);
        let out = rest_pose_augmentation(&s, &a, &global, 0.05, &mut rng).unwrap();
        for &(l, r) in &a.pairs {
            assert!(
                same_rotation(out[r], mirror(out[l]), 1e-5),
                "pair ({l}, {r}): {:?} vs {:?}",
                out[r],
                out[l]
            );
        }
    }

    #[test]
    fn refuses_mismatched_lengths() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let d = TailDeltas::zero(s.len());
        assert!(matches!(
            augment_rotations(&s, &a, &d, &[Quat::IDENTITY; 5]),
            Err(RpaError::WrongLength {
                expected: 17,
                got: 5,
                ..
            })
        ));
        assert!(augment_rotations(&s, &a, &TailDeltas::zero(3), &[]).is_err());
        assert_eq!(augment_rotations(&s, &a, &d, &[]), Ok(vec![]));
    }
}
