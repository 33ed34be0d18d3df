//! Temporally consistent point clouds (METHOD §3), the skeleton "obfuscation" the models read.
//!
//! [`PointDraws::sample`] draws, once per clip, each point's bone, place along it and offset in the
//! bone's frame; [`sample_clip`] (or [`sample_frame`], for the editor) then moves those points with
//! the bones in every frame: `x[t,k] = p[t,j_k] + g[t,j_k]·(u_k·T_{j_k} + ε_k)`.

use glam::{Affine3A, DVec3, Quat, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use thiserror::Error;

use super::kinematics::GlobalMotion;
use super::{Anatomy, BodyGroup, Skeleton};

/// Reference `σ` of METHOD §3, metres.
pub const SIGMA_REFERENCE_M: f32 = 0.05;
/// Reference point counts of METHOD §3: the clouds the decoder reads, and those drawn from its
/// prediction.
pub const NUM_POINTS_SOURCE: usize = 256;
pub const NUM_POINTS_PREDICTION: usize = 1024;

/// Why points could not be drawn or placed.
#[derive(Debug, Error, PartialEq)]
pub enum PointCloudError {
    #[error("the point spread σ must be finite and not negative, got {sigma_m} m")]
    BadSigma { sigma_m: f32 },
    #[error(
        "the skeleton has no bone longer than 1e-6 m in a body group, so there is nothing to put points on"
    )]
    NoBones,
    #[error("{what}: expected {expected} values, got {got}")]
    WrongLength {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("point {point} belongs to joint {joint}, but the skeleton has {num_joints} joints")]
    JointOutOfRange {
        point: usize,
        joint: usize,
        num_joints: usize,
    },
}

/// What is drawn once per clip for each point: which bone it sticks to and where.
#[derive(Clone, Debug, PartialEq)]
pub struct PointDraws {
    /// The joint whose bone carries each point (`j_k`).
    pub joint: Vec<usize>,
    /// Position along the bone, `u_k ∈ [0, 1)` (0 = head, 1 = tail).
    pub along: Vec<f32>,
    /// Offset from the bone in the bone's frame, metres (`ε_k ~ N(0, σ² I₃)`).
    pub offset_m: Vec<Vec3>,
    /// Body group of each point (that of its joint).
    pub group: Vec<BodyGroup>,
    /// The `σ` the offsets were drawn with, metres.
    pub sigma_m: f32,
    /// The seed they were drawn from.
    pub seed: u64,
}

impl PointDraws {
    /// Draws `num_points` points from `seed`: a joint with probability proportional to its bone
    /// length (among valid joints that have a body group), `u ~ U[0, 1)` and `ε ~ N(0, σ² I₃)`.
    pub fn sample(
        anatomy: &Anatomy,
        num_points: usize,
        sigma_m: f32,
        seed: u64,
    ) -> Result<Self, PointCloudError> {
        if !(sigma_m.is_finite() && sigma_m >= 0.0) {
            return Err(PointCloudError::BadSigma { sigma_m });
        }
        // Cumulative bone lengths (f64, so that long skeletons do not lose small bones).
        let mut eligible: Vec<(usize, BodyGroup)> = Vec::new();
        let mut cumulative: Vec<f64> = Vec::new();
        let mut total = 0.0_f64;
        for (j, tail) in anatomy.tails.iter().enumerate() {
            let group = anatomy.group.get(j).copied().flatten();
            let valid = anatomy.valid.get(j).copied().unwrap_or(false);
            let len = f64::from(tail.length());
            if let (Some(group), true, true) = (group, valid, len > 1e-6) {
                total += len;
                eligible.push((j, group));
                cumulative.push(total);
            }
        }
        if eligible.is_empty() {
            return Err(PointCloudError::NoBones);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut draws = Self {
            joint: Vec::with_capacity(num_points),
            along: Vec::with_capacity(num_points),
            offset_m: Vec::with_capacity(num_points),
            group: Vec::with_capacity(num_points),
            sigma_m,
            seed,
        };
        for _ in 0..num_points {
            let r = rng.random::<f64>() * total;
            // First bone whose cumulative length exceeds `r`: a zero-length bone never does.
            let pick = cumulative
                .partition_point(|&c| c <= r)
                .min(eligible.len() - 1);
            let (joint, group) = eligible[pick];
            let along = rng.random::<f32>();
            // Standard normals scaled by σ, so that one seed gives the same points at every σ.
            let unit = Vec3::new(
                rng.sample::<f32, _>(StandardNormal),
                rng.sample::<f32, _>(StandardNormal),
                rng.sample::<f32, _>(StandardNormal),
            );
            draws.joint.push(joint);
            draws.along.push(along);
            draws.offset_m.push(unit * sigma_m);
            draws.group.push(group);
        }
        Ok(draws)
    }

    /// Number of points.
    #[must_use]
    pub fn len(&self) -> usize {
        self.joint.len()
    }

    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.joint.is_empty()
    }

    /// Each point in its bone's frame, `u_k·T_{j_k} + ε_k`, metres: the same in every frame.
    #[must_use]
    pub fn pos_in_bone(&self, anatomy: &Anatomy) -> Vec<Vec3> {
        self.joint
            .iter()
            .zip(&self.along)
            .zip(&self.offset_m)
            .map(|((&j, &u), &eps)| u * anatomy.tails[j] + eps)
            .collect()
    }

    /// Each point's distance to its bone segment (head to tail), metres. Rigid motion keeps it, so
    /// it is the same in every frame (the editor shows its histogram).
    #[must_use]
    pub fn distance_to_bone_m(&self, anatomy: &Anatomy) -> Vec<f32> {
        self.joint
            .iter()
            .zip(self.pos_in_bone(anatomy))
            .map(|(&j, p)| distance_to_segment(p, Vec3::ZERO, anatomy.tails[j]))
            .collect()
    }

    /// Checks that every point's joint exists in a skeleton of `num_joints` joints.
    fn check_joints(&self, num_joints: usize) -> Result<(), PointCloudError> {
        match self.joint.iter().position(|&j| j >= num_joints) {
            Some(point) => Err(PointCloudError::JointOutOfRange {
                point,
                joint: self.joint[point],
                num_joints,
            }),
            None => Ok(()),
        }
    }
}

/// Distance from `point` to the segment `a`–`b` (to `a` when the segment has no length).
#[must_use]
pub fn distance_to_segment(point: Vec3, a: Vec3, b: Vec3) -> f32 {
    let ab = b - a;
    let len_sq = ab.length_squared();
    let s = if len_sq > 0.0 {
        ((point - a).dot(ab) / len_sq).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (point - (a + s * ab)).length()
}

/// The point cloud of a clip, centred on the mean of all its points over all frames.
#[derive(Clone, Debug, PartialEq)]
pub struct PointCloud {
    pub frames: usize,
    pub points: usize,
    /// Positions, `frames × points`, metres; the world position is `pos + centre`.
    pub pos: Vec<Vec3>,
    /// Body group of each point (the same in every frame).
    pub group: Vec<BodyGroup>,
    /// The mean that was subtracted from every position (world, metres).
    pub centre: Vec3,
}

impl PointCloud {
    /// Positions of one frame (centred).
    #[must_use]
    pub fn frame(&self, frame: usize) -> &[Vec3] {
        &self.pos[frame * self.points..(frame + 1) * self.points]
    }

    /// World position of one point in one frame.
    #[must_use]
    pub fn pos_in_world(&self, frame: usize, point: usize) -> Vec3 {
        self.pos[frame * self.points + point] + self.centre
    }

    /// Undoes the centring: positions become world positions and `centre` becomes zero.
    pub fn uncentre(&mut self) {
        let centre = self.centre;
        for p in &mut self.pos {
            *p += centre;
        }
        self.centre = Vec3::ZERO;
    }

    /// Model input: `frames × points × (3 + 5)` numbers, the position then the one-hot group.
    #[must_use]
    pub fn features(&self) -> Vec<f32> {
        const WIDTH: usize = 3 + BodyGroup::COUNT;
        let mut out = vec![0.0; self.pos.len() * WIDTH];
        for (row, (p, group)) in out
            .chunks_exact_mut(WIDTH)
            .zip(self.pos.iter().zip(self.group.iter().cycle()))
        {
            row[..3].copy_from_slice(&p.to_array());
            row[3 + group.index()] = 1.0;
        }
        out
    }
}

/// Places the points of one frame in the world: `out[k] = p[j_k] + g[j_k]·(u_k·T_{j_k} + ε_k)`.
/// `global_pos_frame` and `global_rot_frame` are one frame of a [`GlobalMotion`]; `out` holds one
/// position per point. No centring (the editor draws the cloud where the body is).
pub fn sample_frame(
    global_pos_frame: &[Vec3],
    global_rot_frame: &[Quat],
    anatomy: &Anatomy,
    draws: &PointDraws,
    out: &mut [Vec3],
) -> Result<(), PointCloudError> {
    let num_joints = global_pos_frame.len();
    check_len(
        "global rotations of the frame",
        num_joints,
        global_rot_frame.len(),
    )?;
    check_len("anatomy tails", num_joints, anatomy.tails.len())?;
    check_len("output points", draws.len(), out.len())?;
    draws.check_joints(num_joints)?;
    for (k, x) in out.iter_mut().enumerate() {
        let j = draws.joint[k];
        let in_bone = draws.along[k] * anatomy.tails[j] + draws.offset_m[k];
        *x = global_pos_frame[j] + global_rot_frame[j] * in_bone;
    }
    Ok(())
}

/// Samples every frame of a clip with fixed draws and centres the result on the mean of all its
/// points over all frames (kept in [`PointCloud::centre`]). Rotations must be unit quaternions
/// (normalise a network's raw output first).
pub fn sample_clip(
    skeleton: &Skeleton,
    anatomy: &Anatomy,
    global: &GlobalMotion,
    draws: &PointDraws,
) -> Result<PointCloud, PointCloudError> {
    let num_joints = skeleton.len();
    check_len("joints of the motion", num_joints, global.num_joints)?;
    check_len("anatomy tails", num_joints, anatomy.tails.len())?;
    let frames = global.frames();
    check_len(
        "global positions (frames × joints)",
        frames * num_joints,
        global.pos.len(),
    )?;
    check_len(
        "global rotations (frames × joints)",
        frames * num_joints,
        global.rot.len(),
    )?;
    draws.check_joints(num_joints)?;

    let in_bone = draws.pos_in_bone(anatomy);
    let centre = clip_mean(global, draws, &in_bone);
    let mut pos = Vec::with_capacity(frames * draws.len());
    // One pass over the output: each frame's bone transforms (with the centre folded into their
    // translations) are built once, then every point is one affine transform.
    let mut world_from_bone = vec![Affine3A::IDENTITY; num_joints];
    for (pos_frame, rot_frame) in global
        .pos
        .chunks_exact(num_joints)
        .zip(global.rot.chunks_exact(num_joints))
    {
        for ((xf, &p), &q) in world_from_bone.iter_mut().zip(pos_frame).zip(rot_frame) {
            *xf = Affine3A::from_rotation_translation(q, p - centre);
        }
        pos.extend(
            draws
                .joint
                .iter()
                .zip(&in_bone)
                .map(|(&j, &local)| world_from_bone[j].transform_point3(local)),
        );
    }
    Ok(PointCloud {
        frames,
        points: draws.len(),
        pos,
        group: draws.group.clone(),
        centre,
    })
}

/// The mean of all points over all frames without placing them: per frame
/// `Σ_k x[t,k] = Σ_j (c_j·p[t,j] + g[t,j]·S_j)`, with `c_j` the points on bone j and `S_j` the sum
/// of their bone-local positions. Costs frames × joints, not frames × points; f64 so that it does
/// not drift over long clips.
fn clip_mean(global: &GlobalMotion, draws: &PointDraws, in_bone: &[Vec3]) -> Vec3 {
    let num_joints = global.num_joints;
    let mut count = vec![0.0_f64; num_joints];
    let mut sum_in_bone = vec![DVec3::ZERO; num_joints];
    for (&j, &local) in draws.joint.iter().zip(in_bone) {
        count[j] += 1.0;
        sum_in_bone[j] += local.as_dvec3();
    }
    let mut sum = DVec3::ZERO;
    for (pos_frame, rot_frame) in global
        .pos
        .chunks_exact(num_joints)
        .zip(global.rot.chunks_exact(num_joints))
    {
        for j in 0..num_joints {
            if count[j] > 0.0 {
                sum +=
                    count[j] * pos_frame[j].as_dvec3() + rot_frame[j].as_dquat() * sum_in_bone[j];
            }
        }
    }
    let total = (global.frames() * draws.len()) as f64;
    if total > 0.0 {
        (sum / total).as_vec3()
    } else {
        Vec3::ZERO
    }
}

fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), PointCloudError> {
    if expected == got {
        Ok(())
    } else {
        Err(PointCloudError::WrongLength {
            what,
            expected,
            got,
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::Clip;
    use crate::anatomy::EndEffectors;
    use crate::fixtures::test_humanoid;
    use crate::kinematics::fk_clip;

    /// A hand-built anatomy of [`test_humanoid`] (until `Anatomy::analyse` exists): METHOD §1's
    /// tails (first child, spine towards the head, end sites; hands and feet rescaled to 0.1 m).
    pub(crate) fn test_anatomy(skeleton: &Skeleton) -> Anatomy {
        use BodyGroup::{LeftArm, LeftLeg, RightArm, RightLeg, SpineHead};
        let n = skeleton.len();
        assert_eq!(n, 17, "made for test_humanoid");
        let limb = |upper: usize| crate::anatomy::Limb {
            root: None,
            upper,
            lower: upper + 1,
            end: upper + 2,
            tip: None,
        };
        let tails: Vec<Vec3> = (0..n)
            .map(|j| {
                let tail = match skeleton.children(j).first() {
                    Some(&c) => skeleton.joint(c).offset,
                    None => skeleton
                        .joint(j)
                        .end_site
                        .expect("test leaves have end sites"),
                };
                if [7, 10, 13, 16].contains(&j) {
                    tail.normalize() * 0.1
                } else {
                    tail
                }
            })
            .collect();
        Anatomy {
            group: [
                [SpineHead; 5].as_slice(),
                &[LeftArm; 3],
                &[RightArm; 3],
                &[LeftLeg; 3],
                &[RightLeg; 3],
            ]
            .concat()
            .into_iter()
            .map(Some)
            .collect(),
            pairs: vec![(5, 8), (6, 9), (7, 10), (11, 14), (12, 15), (13, 16)],
            end_effectors: EndEffectors {
                left_hand: 7,
                right_hand: 10,
                left_foot: 13,
                right_foot: 16,
                left_ankle: 13,
                right_ankle: 16,
            },
            spine_chain: vec![0, 1, 2, 3, 4],
            pelvis: 0,
            head: 4,
            limbs: crate::anatomy::Limbs {
                left_arm: limb(5),
                right_arm: limb(8),
                left_leg: limb(11),
                right_leg: limb(14),
            },
            neck: Some(3),
            outside: vec![],
            offsets: skeleton.offsets().collect(),
            valid: tails.iter().map(|t| t.length() > 1e-6).collect(),
            tails,
            warnings: vec![],
        }
    }

    /// A clip of `frames` random poses (large rotations, moving root) and its global motion.
    fn random_motion(skeleton: &Skeleton, frames: usize, seed: u64) -> GlobalMotion {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = skeleton.len();
        let mut rot = Vec::with_capacity(frames * n);
        for _ in 0..frames * n {
            let axis = Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            rot.push(Quat::from_axis_angle(
                axis.try_normalize().unwrap_or(Vec3::Y),
                rng.random_range(-2.0..2.0),
            ));
        }
        let root = (0..frames)
            .map(|t| Vec3::new(0.05 * t as f32, 0.9, rng.random_range(-1.0..1.0)))
            .collect();
        fk_clip(skeleton, &Clip::new(n, 30.0, root, rot).unwrap())
    }

    #[test]
    fn points_keep_bone_local_coordinates_and_group_every_frame() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let motion = random_motion(&s, 25, 1);
        let draws = PointDraws::sample(&a, 300, SIGMA_REFERENCE_M, 2).unwrap();
        let cloud = sample_clip(&s, &a, &motion, &draws).unwrap();
        assert_eq!((cloud.frames, cloud.points), (25, 300));
        let in_bone = draws.pos_in_bone(&a);
        for t in 0..cloud.frames {
            for (k, &local) in in_bone.iter().enumerate() {
                let j = draws.joint[k];
                let x = cloud.pos_in_world(t, k);
                let back = motion.frame_rot(t)[j].inverse() * (x - motion.frame_pos(t)[j]);
                assert!(
                    (back - local).length() < 1e-5,
                    "frame {t} point {k}: {back:?} vs {local:?}"
                );
                let expected = draws.along[k] * a.tails[j] + draws.offset_m[k];
                assert!((local - expected).length() < 1e-7);
            }
        }
        for k in 0..cloud.points {
            assert_eq!(Some(cloud.group[k]), a.group[draws.joint[k]], "point {k}");
            assert!((0.0..1.0).contains(&draws.along[k]));
        }
    }

    #[test]
    fn zero_sigma_puts_every_point_on_a_bone() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let motion = random_motion(&s, 10, 3);
        let draws = PointDraws::sample(&a, 500, 0.0, 4).unwrap();
        let cloud = sample_clip(&s, &a, &motion, &draws).unwrap();
        for t in 0..cloud.frames {
            for k in 0..cloud.points {
                let j = draws.joint[k];
                let head = motion.frame_pos(t)[j];
                let tail = head + motion.frame_rot(t)[j] * a.tails[j];
                let d = distance_to_segment(cloud.pos_in_world(t, k), head, tail);
                assert!(d < 1e-5, "frame {t} point {k} is {d} m off its bone");
            }
        }
        assert!(draws.distance_to_bone_m(&a).iter().all(|&d| d < 1e-6));
    }

    /// `erfc(x)·e^{x²}` for `x ≥ 0` (Abramowitz & Stegun 7.1.26, error < 1.5e-7 relative to e^{−x²}).
    fn erfcx(x: f64) -> f64 {
        let t = 1.0 / (1.0 + 0.327_591_1 * x);
        t * (0.254_829_592
            + t * (-0.284_496_736 + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))))
    }

    /// Standard normal CDF.
    fn phi(z: f64) -> f64 {
        let x = z.abs() / std::f64::consts::SQRT_2;
        let upper = 0.5 * erfcx(x) * (-x * x).exp();
        if z >= 0.0 { 1.0 - upper } else { upper }
    }

    /// Exact mean distance of `u·T + ε` (u ~ U[0,1), ε ~ N(0, σ²I₃)) to the segment 0–T, by
    /// quadrature: split ε into its 2-D radial part `R` (Rayleigh) and its axial part; the axial
    /// coordinate `a = u·ℓ + ε_a` has density `(Φ(a/σ) − Φ((a−ℓ)/σ))/ℓ`. Inside the segment the
    /// distance is `R`; past an end by `s` it is `√(R² + s²)`, whose mean over R is
    /// `s + σ√(π/2)·erfcx(s/(σ√2))`.
    fn expected_distance_to_segment(len: f64, sigma: f64) -> f64 {
        let mean_given_overshoot = |s: f64| {
            s + sigma
                * (std::f64::consts::PI / 2.0).sqrt()
                * erfcx(s / (sigma * std::f64::consts::SQRT_2))
        };
        let density = |a: f64| (phi(a / sigma) - phi((a - len) / sigma)) / len;
        let (lo, hi) = (-10.0 * sigma, len + 10.0 * sigma);
        let steps = 20_000;
        let h = (hi - lo) / steps as f64;
        // Simpson's rule.
        (0..=steps)
            .map(|i| {
                let a = lo + h * i as f64;
                let overshoot = if a < 0.0 { -a } else { (a - len).max(0.0) };
                let w = if i == 0 || i == steps {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * density(a) * mean_given_overshoot(overshoot)
            })
            .sum::<f64>()
            * h
            / 3.0
    }

    #[test]
    fn quadrature_of_the_expected_distance_is_sane() {
        // A long bone: almost all points lie beside it, so the mean is the Rayleigh mean.
        let rayleigh = 0.05 * (std::f64::consts::PI / 2.0).sqrt();
        assert!((expected_distance_to_segment(1000.0, 0.05) - rayleigh).abs() < 1e-5);
        // A point-like bone: the mean distance of a 3-D Gaussian to a point, 2σ√(2/π).
        let point = 2.0 * 0.05 * (2.0 / std::f64::consts::PI).sqrt();
        assert!((expected_distance_to_segment(1e-6, 0.05) - point).abs() < 1e-5);
    }

    #[test]
    fn spread_around_bones_grows_with_sigma_as_expected() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let num_points = 40_000;
        let total_len: f64 = (0..s.len()).map(|j| f64::from(a.bone_length(j))).sum();
        for sigma_m in [0.01_f32, 0.05, 0.1] {
            let draws = PointDraws::sample(&a, num_points, sigma_m, 5).unwrap();
            // Distance to the bone's (infinite) axis: the radial part of ε, Rayleigh with mean σ√(π/2).
            let mean_axis: f64 = draws
                .joint
                .iter()
                .zip(&draws.offset_m)
                .map(|(&j, &eps)| {
                    let axis = a.tails[j].normalize();
                    f64::from((eps - eps.dot(axis) * axis).length())
                })
                .sum::<f64>()
                / num_points as f64;
            let rayleigh = f64::from(sigma_m) * (std::f64::consts::PI / 2.0).sqrt();
            assert!(
                (mean_axis / rayleigh - 1.0).abs() < 0.02,
                "σ = {sigma_m}: axis distance {mean_axis} vs {rayleigh}"
            );
            // Distance to the segment: the exact expectation mixed over bones by length.
            let mean_segment: f64 = draws
                .distance_to_bone_m(&a)
                .iter()
                .map(|&d| f64::from(d))
                .sum::<f64>()
                / num_points as f64;
            let expected: f64 = (0..s.len())
                .map(|j| {
                    let len = f64::from(a.bone_length(j));
                    len / total_len * expected_distance_to_segment(len, f64::from(sigma_m))
                })
                .sum();
            assert!(
                (mean_segment / expected - 1.0).abs() < 0.02,
                "σ = {sigma_m}: segment distance {mean_segment} vs {expected}"
            );
        }
    }

    #[test]
    fn one_seed_gives_one_set_of_draws() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let first = PointDraws::sample(&a, 256, 0.05, 42).unwrap();
        assert_eq!(first, PointDraws::sample(&a, 256, 0.05, 42).unwrap());
        let other = PointDraws::sample(&a, 256, 0.05, 43).unwrap();
        assert_ne!(first.joint, other.joint);
        assert_ne!(first.along, other.along);
        assert_ne!(first.offset_m, other.offset_m);
        // σ only scales the offsets of a seed.
        let wider = PointDraws::sample(&a, 256, 0.1, 42).unwrap();
        assert_eq!(first.joint, wider.joint);
        for (e1, e2) in first.offset_m.iter().zip(&wider.offset_m) {
            assert!((*e1 * 2.0 - *e2).length() < 1e-7);
        }
    }

    #[test]
    fn zero_length_and_groupless_joints_are_never_chosen() {
        let s = test_humanoid();
        let mut a = test_anatomy(&s);
        for j in [3, 7, 12] {
            a.tails[j] = Vec3::ZERO;
            a.valid[j] = false;
        }
        a.group[1] = None;
        let draws = PointDraws::sample(&a, 20_000, 0.05, 6).unwrap();
        for j in [1, 3, 7, 12] {
            assert!(!draws.joint.contains(&j), "joint {j} was chosen");
        }
        let mut none = a.clone();
        none.valid = vec![false; 17];
        assert_eq!(
            PointDraws::sample(&none, 10, 0.05, 1),
            Err(PointCloudError::NoBones)
        );
        assert_eq!(
            PointDraws::sample(&a, 10, -1.0, 1),
            Err(PointCloudError::BadSigma { sigma_m: -1.0 })
        );
    }

    /// Joint counts against lengths: Pearson's χ² with 16 degrees of freedom stays below 39.3
    /// (p = 0.001) for a fair draw; the seed is fixed, so this is not flaky.
    #[test]
    fn joints_are_chosen_in_proportion_to_bone_length() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let num_points = 100_000;
        let draws = PointDraws::sample(&a, num_points, 0.05, 7).unwrap();
        let mut counts = vec![0_usize; s.len()];
        for &j in &draws.joint {
            counts[j] += 1;
        }
        let total_len: f64 = (0..s.len()).map(|j| f64::from(a.bone_length(j))).sum();
        let chi_sq: f64 = (0..s.len())
            .map(|j| {
                let expected = num_points as f64 * f64::from(a.bone_length(j)) / total_len;
                (counts[j] as f64 - expected).powi(2) / expected
            })
            .sum();
        assert!(chi_sq < 39.3, "χ² = {chi_sq}, counts {counts:?}");
    }

    #[test]
    fn centring_is_by_the_clip_mean_and_can_be_undone() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let motion = random_motion(&s, 12, 8);
        let draws = PointDraws::sample(&a, 200, 0.05, 9).unwrap();
        let mut cloud = sample_clip(&s, &a, &motion, &draws).unwrap();
        let mean = cloud.pos.iter().copied().sum::<Vec3>() / cloud.pos.len() as f32;
        assert!(mean.length() < 1e-5, "centred cloud has mean {mean:?}");
        assert!(
            cloud.centre.length() > 0.1,
            "the clip is not at the origin, so the centre is not either"
        );
        let centred = cloud.clone();
        cloud.uncentre();
        assert_eq!(cloud.centre, Vec3::ZERO);
        let mut world = vec![Vec3::ZERO; draws.len()];
        for t in 0..cloud.frames {
            sample_frame(
                motion.frame_pos(t),
                motion.frame_rot(t),
                &a,
                &draws,
                &mut world,
            )
            .unwrap();
            for (k, &x) in world.iter().enumerate() {
                assert!((cloud.frame(t)[k] - x).length() < 1e-5);
                assert!((centred.pos_in_world(t, k) - x).length() < 1e-5);
            }
        }
    }

    #[test]
    fn features_are_positions_then_one_hot_groups() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let motion = random_motion(&s, 3, 10);
        let draws = PointDraws::sample(&a, 20, 0.05, 11).unwrap();
        let cloud = sample_clip(&s, &a, &motion, &draws).unwrap();
        let f = cloud.features();
        assert_eq!(f.len(), 3 * 20 * 8);
        let row = &f[(2 * 20 + 5) * 8..(2 * 20 + 6) * 8];
        assert_eq!(row[..3], cloud.frame(2)[5].to_array());
        assert_eq!(row[3..].iter().sum::<f32>(), 1.0);
        assert_eq!(row[3 + cloud.group[5].index()], 1.0);
    }

    #[test]
    fn mismatched_inputs_are_refused() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let motion = random_motion(&s, 2, 12);
        let mut draws = PointDraws::sample(&a, 10, 0.05, 13).unwrap();
        let mut out = vec![Vec3::ZERO; 9];
        assert!(matches!(
            sample_frame(
                motion.frame_pos(0),
                motion.frame_rot(0),
                &a,
                &draws,
                &mut out
            ),
            Err(PointCloudError::WrongLength { .. })
        ));
        draws.joint[3] = 40;
        assert_eq!(
            sample_clip(&s, &a, &motion, &draws),
            Err(PointCloudError::JointOutOfRange {
                point: 3,
                joint: 40,
                num_joints: 17
            })
        );
        let empty = GlobalMotion {
            num_joints: 17,
            pos: vec![],
            rot: vec![],
        };
        let draws = PointDraws::sample(&a, 10, 0.05, 13).unwrap();
        let cloud = sample_clip(&s, &a, &empty, &draws).unwrap();
        assert_eq!(
            (cloud.frames, cloud.pos.len(), cloud.centre),
            (0, 0, Vec3::ZERO)
        );
    }

    #[test]
    fn distance_to_segment_cases() {
        let (a, b) = (Vec3::ZERO, Vec3::new(0.0, 2.0, 0.0));
        assert!((distance_to_segment(Vec3::new(1.0, 1.0, 0.0), a, b) - 1.0).abs() < 1e-7);
        assert!((distance_to_segment(Vec3::new(0.0, 3.0, 0.0), a, b) - 1.0).abs() < 1e-7);
        assert!((distance_to_segment(Vec3::new(0.0, -0.5, 0.0), a, b) - 0.5).abs() < 1e-7);
        assert!((distance_to_segment(Vec3::X, a, a) - 1.0).abs() < 1e-7);
    }

    /// Speed of the reference prediction cloud: 1024 points × 128 frames. Run with
    /// `cargo test --release -- --ignored --nocapture sampling_speed`.
    #[test]
    #[ignore = "timing; run in release"]
    fn sampling_speed() {
        let s = test_humanoid();
        let a = test_anatomy(&s);
        let motion = random_motion(&s, 128, 14);
        let draws = PointDraws::sample(&a, NUM_POINTS_PREDICTION, SIGMA_REFERENCE_M, 15).unwrap();
        let runs = 200;
        let mut best = f64::INFINITY;
        let mut total = 0.0;
        let mut checksum = 0.0;
        for _ in 0..runs {
            let start = std::time::Instant::now();
            let cloud = sample_clip(&s, &a, &motion, &draws).unwrap();
            let secs = start.elapsed().as_secs_f64();
            checksum += f64::from(cloud.pos[7].x);
            best = best.min(secs);
            total += secs;
        }
        println!(
            "sample_clip 1024 points × 128 frames: best {:.3} ms, mean {:.3} ms (checksum {checksum})",
            best * 1e3,
            total / f64::from(runs) * 1e3
        );
        let start = std::time::Instant::now();
        let mut out = vec![Vec3::ZERO; draws.len()];
        for t in 0..128 {
            sample_frame(
                motion.frame_pos(t),
                motion.frame_rot(t),
                &a,
                &draws,
                &mut out,
            )
            .unwrap();
        }
        println!(
            "sample_frame × 128: {:.3} ms",
            start.elapsed().as_secs_f64() * 1e3
        );
    }
}
