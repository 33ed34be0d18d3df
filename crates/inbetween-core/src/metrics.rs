//! The evaluation metrics of METHOD §6 — L2P, L2Q and NPSS — between a predicted and a
//! ground-truth window, both given as global motion from FK ([`GlobalMotion`], metres).
//! Sums run in f64 so that thousands of frames and joints add up without f32 drift.
//!
//! Definitions, as implemented (T frames scored, J joints, `c` = mean ground-truth root position
//! over the window's keyframes):
//! - **L2P** = mean over scored frames of `√(Σ_j ‖(p̂_tj − c) − (p_tj − c)‖²)`; the common offset
//!   `c` cancels, so this is the plain global position error (it matters only for NPSS).
//! - **L2Q** = mean over scored frames of `√(Σ_j Σ_{w,x,y,z} (q̂_tj − q_tj)²)` on global rotations,
//!   with no sign canonicalisation (the caller makes clips sign-continuous at load).
//! - **NPSS** (Gopalakrishnan et al. 2019, as in the CITL/PC-MRL evaluation code): features are,
//!   per frame, every joint's `p − c` (3) and global quaternion (4). For each feature d, over all
//!   frames of the window: power `P_d[f] = |FFT(x_d)[f]|²` for all T bins, normalised to sum 1
//!   (left at zero when the total is zero), cumulative sums over f, `EMD_d = Σ_f |cdf̂_d[f] −
//!   cdf_d[f]|`; the window's NPSS is `Σ_d EMD_d·W_d / Σ_d W_d` with `W_d = Σ_f P_d[f]` of the
//!   ground truth (0 if the ground truth has no power at all). Windows are then averaged.

use std::sync::Arc;

use glam::{DVec3, Quat};
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use super::kinematics::GlobalMotion;

/// L2P, L2Q and NPSS of one window (or their means over windows).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Metrics {
    /// Global position error, metres.
    pub l2p: f64,
    /// Global quaternion error (unitless).
    pub l2q: f64,
    /// Normalised power spectrum similarity (unitless, 0 = identical spectra).
    pub npss: f64,
}

/// The offset METHOD §6 subtracts from global positions: the mean ground-truth root position
/// over the keyframes (the CITL/PC-MRL code centres each window this way).
#[must_use]
pub fn keyframe_centre(gt: &GlobalMotion, key_frames: &[usize]) -> DVec3 {
    if key_frames.is_empty() {
        return DVec3::ZERO;
    }
    let sum: DVec3 = key_frames
        .iter()
        .map(|&t| gt.frame_pos(t)[0].as_dvec3())
        .sum();
    let count = key_frames.len() as f64;
    sum / count
}

/// L2P over `frames` (see the module doc), metres.
#[must_use]
pub fn l2p(pred: &GlobalMotion, gt: &GlobalMotion, frames: &[usize]) -> f64 {
    mean_over(frames, |t| {
        let sq: f64 = pred
            .frame_pos(t)
            .iter()
            .zip(gt.frame_pos(t))
            .map(|(a, b)| (a.as_dvec3() - b.as_dvec3()).length_squared())
            .sum();
        sq.sqrt()
    })
}

/// L2Q over `frames` (see the module doc), on global quaternions as stored.
#[must_use]
pub fn l2q(pred: &GlobalMotion, gt: &GlobalMotion, frames: &[usize]) -> f64 {
    mean_over(frames, |t| {
        let sq: f64 = pred
            .frame_rot(t)
            .iter()
            .zip(gt.frame_rot(t))
            .map(|(a, b)| quat_dist_sq(*a, *b))
            .sum();
        sq.sqrt()
    })
}

fn quat_dist_sq(a: Quat, b: Quat) -> f64 {
    a.to_array()
        .iter()
        .zip(b.to_array())
        .map(|(x, y)| (f64::from(*x) - f64::from(y)).powi(2))
        .sum()
}

fn mean_over(frames: &[usize], per_frame: impl Fn(usize) -> f64) -> f64 {
    if frames.is_empty() {
        return 0.0;
    }
    let count = frames.len() as f64;
    frames.iter().map(|&t| per_frame(t)).sum::<f64>() / count
}

/// Foot skate sums of one window ([`foot_skate`]): add them over windows, then
/// [`FootSkate::cm_per_frame`] and [`FootSkate::below_ground_share`] give the means.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FootSkate {
    /// Sum of horizontal foot displacements over contact frame pairs, in cm per frame at 30 fps.
    pub slide_cm: f64,
    /// Contact frame pairs (foot × frame) summed over.
    pub contact_pairs: usize,
    /// Frames with a foot below the ground.
    pub below_frames: usize,
    /// Frames looked at.
    pub frames: usize,
}

impl FootSkate {
    /// Mean horizontal foot speed over the ground truth's contacts, cm per frame at 30 fps (0 when
    /// there was no contact).
    #[must_use]
    pub fn cm_per_frame(&self) -> f64 {
        if self.contact_pairs == 0 {
            0.0
        } else {
            self.slide_cm / self.contact_pairs as f64
        }
    }

    /// Share of frames with a foot below the ground (0 to 1).
    #[must_use]
    pub fn below_ground_share(&self) -> f64 {
        if self.frames == 0 {
            0.0
        } else {
            self.below_frames as f64 / self.frames as f64
        }
    }

    /// Both sums added.
    pub fn add(&mut self, other: &Self) {
        self.slide_cm += other.slide_cm;
        self.contact_pairs += other.contact_pairs;
        self.below_frames += other.below_frames;
        self.frames += other.frames;
    }
}

/// Foot skate of `pred` at `fps`: for each foot joint `feet[i]` and each pair of consecutive
/// frames `(t, t + 1)` where the ground truth has that foot in contact at both (`gt_contact[i]`,
/// one flag per frame), the horizontal (x, z) distance the predicted foot moves, in cm per frame
/// at 30 fps (`distance · 100 · fps / 30`); and per frame whether any of `ground_points` (per
/// frame, the lowest points of the feet) lies below `ground_y`.
#[must_use]
pub fn foot_skate(
    pred: &GlobalMotion,
    fps: f32,
    feet: &[usize],
    gt_contact: &[Vec<bool>],
    lowest_foot_y: &[f32],
    ground_y: f32,
) -> FootSkate {
    let frames = pred.frames();
    let scale = 100.0 * f64::from(fps) / 30.0;
    let mut out = FootSkate {
        frames: lowest_foot_y.len().min(frames),
        ..FootSkate::default()
    };
    for (&foot, contact) in feet.iter().zip(gt_contact) {
        for t in 0..frames
            .saturating_sub(1)
            .min(contact.len().saturating_sub(1))
        {
            if contact[t] && contact[t + 1] {
                let d = (pred.frame_pos(t + 1)[foot] - pred.frame_pos(t)[foot]).as_dvec3();
                out.slide_cm += (d.x * d.x + d.z * d.z).sqrt() * scale;
                out.contact_pairs += 1;
            }
        }
    }
    out.below_frames = lowest_foot_y[..out.frames]
        .iter()
        .filter(|&&y| y < ground_y)
        .count();
    out
}

/// Values per feature and frame of [`npss_features`]: 3 position + 4 quaternion values per joint.
pub const NPSS_FEATURES_PER_JOINT: usize = 7;

/// NPSS input of a window, `frames × (joints · 7)` row-major: per joint `p − centre` (x, y, z)
/// then the global quaternion (w, x, y, z).
#[must_use]
pub fn npss_features(motion: &GlobalMotion, centre: DVec3) -> Vec<f64> {
    let mut out = Vec::with_capacity(motion.frames() * motion.num_joints * NPSS_FEATURES_PER_JOINT);
    for t in 0..motion.frames() {
        for (p, q) in motion.frame_pos(t).iter().zip(motion.frame_rot(t)) {
            out.extend((p.as_dvec3() - centre).to_array());
            out.extend([q.w, q.x, q.y, q.z].map(f64::from));
        }
    }
    out
}

/// NPSS for sequences of a fixed number of frames; holds the FFT plan.
#[derive(Clone)]
pub struct Npss {
    frames: usize,
    fft: Arc<dyn Fft<f64>>,
}

/// The ground-truth side of NPSS, computed once and scored against any number of predictions.
#[derive(Clone, Debug, PartialEq)]
pub struct NpssReference {
    dims: usize,
    /// Cumulative normalised power, `dims × frames`.
    cdf: Vec<f64>,
    /// Total power of each feature (the weights `W_d`).
    total: Vec<f64>,
}

impl std::fmt::Debug for Npss {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Npss")
            .field("frames", &self.frames)
            .finish_non_exhaustive()
    }
}

impl Npss {
    #[must_use]
    pub fn new(frames: usize) -> Self {
        let fft = FftPlanner::new().plan_fft_forward(frames);
        Self { frames, fft }
    }

    #[must_use]
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Cumulative normalised power spectra and total powers of `features` (`frames × dims`).
    fn spectra(&self, features: &[f64], dims: usize) -> (Vec<f64>, Vec<f64>) {
        let frames = self.frames;
        assert_eq!(
            features.len(),
            frames * dims,
            "NPSS features must be frames × dims"
        );
        let mut cdf = vec![0.0; dims * frames];
        let mut total = vec![0.0; dims];
        let mut buffer = vec![Complex::new(0.0, 0.0); frames];
        let mut scratch = vec![Complex::new(0.0, 0.0); self.fft.get_inplace_scratch_len()];
        for d in 0..dims {
            for (t, c) in buffer.iter_mut().enumerate() {
                *c = Complex::new(features[t * dims + d], 0.0);
            }
            self.fft.process_with_scratch(&mut buffer, &mut scratch);
            let row = &mut cdf[d * frames..(d + 1) * frames];
            for (dst, c) in row.iter_mut().zip(&buffer) {
                *dst = c.norm_sqr();
            }
            let sum: f64 = row.iter().sum();
            total[d] = sum;
            let scale = if sum > 0.0 { sum.recip() } else { 0.0 };
            let mut acc = 0.0;
            for v in row.iter_mut() {
                acc += *v * scale;
                *v = acc;
            }
        }
        (cdf, total)
    }

    /// The ground-truth spectra of a window, `frames × dims` features.
    #[must_use]
    pub fn reference(&self, gt_features: &[f64], dims: usize) -> NpssReference {
        let (cdf, total) = self.spectra(gt_features, dims);
        NpssReference { dims, cdf, total }
    }

    /// NPSS of a prediction against a reference.
    #[must_use]
    pub fn score(&self, reference: &NpssReference, pred_features: &[f64]) -> f64 {
        let dims = reference.dims;
        let (cdf_pred, _) = self.spectra(pred_features, dims);
        let frames = self.frames;
        let mut weighted = 0.0;
        let mut weight = 0.0;
        for d in 0..dims {
            let row = d * frames..(d + 1) * frames;
            let emd: f64 = cdf_pred[row.clone()]
                .iter()
                .zip(&reference.cdf[row])
                .map(|(a, b)| (a - b).abs())
                .sum();
            weighted += emd * reference.total[d];
            weight += reference.total[d];
        }
        if weight > 0.0 { weighted / weight } else { 0.0 }
    }

    /// NPSS of one sequence pair, both `frames × dims`.
    #[must_use]
    pub fn compute(&self, gt_features: &[f64], pred_features: &[f64], dims: usize) -> f64 {
        self.score(&self.reference(gt_features, dims), pred_features)
    }
}

/// All three metrics of one window. `key_frames` fix the centring offset; L2P and L2Q average
/// over `scored_frames` (all frames for METHOD §6); NPSS always uses the whole window.
#[must_use]
pub fn window_metrics(
    pred: &GlobalMotion,
    gt: &GlobalMotion,
    key_frames: &[usize],
    scored_frames: &[usize],
) -> Metrics {
    let centre = keyframe_centre(gt, key_frames);
    let dims = gt.num_joints * NPSS_FEATURES_PER_JOINT;
    let npss = Npss::new(gt.frames()).compute(
        &npss_features(gt, centre),
        &npss_features(pred, centre),
        dims,
    );
    Metrics {
        l2p: l2p(pred, gt, scored_frames),
        l2q: l2q(pred, gt, scored_frames),
        npss,
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use glam::Vec3;

    use super::*;

    fn motion(pos: Vec<Vec3>, rot: Vec<Quat>, num_joints: usize) -> GlobalMotion {
        GlobalMotion {
            num_joints,
            pos,
            rot,
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn foot_skate_of_a_known_slide() {
        // Two feet (joints 0 and 1) over 20 frames. Foot 0 slides 3 cm/frame along x and 4 cm/frame
        // along z (5 cm/frame horizontally) and bobs 1 cm/frame vertically (not counted) during
        // frames 5..=14, where the ground truth has it planted; foot 1 moves 10 cm/frame but the
        // ground truth never has it in contact.
        let frames = 20;
        let mut pos = Vec::new();
        for t in 0..frames {
            let s = t.clamp(5, 14) as f32 - 5.0;
            pos.push(Vec3::new(0.03 * s, 0.05 + 0.01 * (t % 2) as f32, 0.04 * s));
            pos.push(Vec3::new(0.1 * t as f32, 0.3, 0.0));
        }
        let pred = motion(pos, vec![Quat::IDENTITY; 2 * frames], 2);
        let contact0: Vec<bool> = (0..frames).map(|t| (5..=14).contains(&t)).collect();
        let contact1 = vec![false; frames];
        let mut lowest = vec![0.02f32; frames];
        lowest[3] = -0.01;
        lowest[7] = -0.2;
        let s = foot_skate(
            &pred,
            30.0,
            &[0, 1],
            &[contact0.clone(), contact1.clone()],
            &lowest,
            0.0,
        );
        assert_eq!(s.contact_pairs, 9);
        assert!(
            (s.cm_per_frame() - 5.0).abs() < 1e-4,
            "{}",
            s.cm_per_frame()
        );
        assert_eq!(s.below_frames, 2);
        assert!((s.below_ground_share() - 0.1).abs() < 1e-12);
        // At 60 fps the same per-frame slide is twice as fast: 10 cm per frame at 30 fps.
        let s60 = foot_skate(&pred, 60.0, &[0, 1], &[contact0, contact1], &lowest, 0.0);
        assert!((s60.cm_per_frame() - 10.0).abs() < 1e-4);
        // Pooling two windows, one without contacts, keeps the mean over contact frames.
        let mut pooled = s;
        pooled.add(&FootSkate {
            frames: 20,
            ..FootSkate::default()
        });
        assert!((pooled.cm_per_frame() - 5.0).abs() < 1e-4);
        assert!((pooled.below_ground_share() - 0.05).abs() < 1e-12);
        assert_eq!(FootSkate::default().cm_per_frame(), 0.0);
    }

    #[test]
    fn l2p_by_hand() {
        // 2 frames, 1 joint. Frame 0: no error. Frame 1: error (3, 4, 0), √(9 + 16) = 5.
        // L2P = (0 + 5) / 2 = 2.5.
        let id = vec![Quat::IDENTITY; 2];
        let gt = motion(vec![Vec3::ZERO, Vec3::ZERO], id.clone(), 1);
        let pred = motion(vec![Vec3::ZERO, Vec3::new(3.0, 4.0, 0.0)], id, 1);
        assert!(close(l2p(&pred, &gt, &[0, 1]), 2.5));
        assert!(
            close(l2p(&pred, &gt, &[1]), 5.0),
            "only the scored frames count"
        );

        // 2 frames, 2 joints; ground truth away from the origin (the keyframe offset cancels).
        // Frame 0: errors (1, 2, 2) and (0, 0, 0): √(1 + 4 + 4 + 0) = 3.
        // Frame 1: errors (1, 0, 0) and (0, 1, 0): √(1 + 1) = √2.   L2P = (3 + √2) / 2.
        let g = [
            Vec3::new(5.0, 1.0, -2.0),
            Vec3::new(5.0, 2.0, -2.0),
            Vec3::new(6.0, 1.0, -2.0),
            Vec3::new(6.0, 2.0, -2.0),
        ];
        let e = [Vec3::new(1.0, 2.0, 2.0), Vec3::ZERO, Vec3::X, Vec3::Y];
        let gt = motion(g.to_vec(), vec![Quat::IDENTITY; 4], 2);
        let pred = motion(
            g.iter().zip(&e).map(|(a, b)| *a + *b).collect(),
            vec![Quat::IDENTITY; 4],
            2,
        );
        assert!(close(
            l2p(&pred, &gt, &[0, 1]),
            (3.0 + 2.0_f64.sqrt()) / 2.0
        ));
    }

    #[test]
    fn l2q_by_hand_and_sign_sensitive() {
        // 1 joint, 2 frames, ground truth identity (w, x, y, z) = (1, 0, 0, 0) in both.
        // Frame 0: pred = a half turn about x = (0, 1, 0, 0): diff (−1, 1, 0, 0), √2.
        // Frame 1: pred = −identity (the same rotation): diff (−2, 0, 0, 0), 2.
        // L2Q = (√2 + 2) / 2: the sign counts, by design.
        let gt = motion(vec![Vec3::ZERO; 2], vec![Quat::IDENTITY; 2], 1);
        let half_turn = Quat::from_xyzw(1.0, 0.0, 0.0, 0.0);
        let pred = motion(vec![Vec3::ZERO; 2], vec![half_turn, -Quat::IDENTITY], 1);
        assert!(close(
            l2q(&pred, &gt, &[0, 1]),
            (2.0_f64.sqrt() + 2.0) / 2.0
        ));
        assert!(close(l2q(&gt, &gt, &[0, 1]), 0.0));
    }

    #[test]
    fn keyframe_centre_is_the_mean_key_root() {
        // Roots (0,0,0), (9,9,9), (2,4,6); keys at frames 0 and 2: centre (1, 2, 3).
        // Joint 1 sits 1 m above the root and is not part of the centre.
        let pos = vec![
            Vec3::ZERO,
            Vec3::Y,
            Vec3::splat(9.0),
            Vec3::splat(9.0) + Vec3::Y,
            Vec3::new(2.0, 4.0, 6.0),
            Vec3::new(2.0, 5.0, 6.0),
        ];
        let m = motion(pos, vec![Quat::IDENTITY; 6], 2);
        let c = keyframe_centre(&m, &[0, 2]);
        assert_eq!(c, DVec3::new(1.0, 2.0, 3.0));
        let f = npss_features(&m, c);
        assert_eq!(f.len(), 3 * 2 * 7);
        // Frame 0, joint 1: (0, 1, 0) − (1, 2, 3) = (−1, −1, −3), then quaternion (1, 0, 0, 0).
        assert_eq!(&f[7..14], &[-1.0, -1.0, -3.0, 1.0, 0.0, 0.0, 0.0]);
    }

    /// `frames × dims` features from per-dimension functions of the frame index.
    fn features(frames: usize, dims: &[&dyn Fn(f64) -> f64]) -> Vec<f64> {
        (0..frames)
            .flat_map(|t| dims.iter().map(move |f| f(t as f64)))
            .collect()
    }

    #[test]
    fn npss_of_identical_sequences_is_zero() {
        let a = features(16, &[&|t| (t * 0.3).sin() + 0.1 * t, &|t| t * t * 0.01]);
        assert!(close(Npss::new(16).compute(&a, &a, 2), 0.0));
    }

    #[test]
    fn npss_of_a_frequency_shift_by_hand() {
        // T = 8. gt = cos(2πt/8): FFT bins 1 and 7 hold 4 each, power 16 + 16 = 32, normalised
        // 0.5 at bins 1 and 7; cdf = [0, .5, .5, .5, .5, .5, .5, 1].
        // pred = cos(4πt/8): bins 2 and 6; cdf = [0, 0, .5, .5, .5, .5, 1, 1].
        // |cdf difference| = .5 at bins 1 and 6, EMD = 1, so NPSS = 1.
        let gt = features(8, &[&|t| (2.0 * PI * t / 8.0).cos()]);
        let pred = features(8, &[&|t| (4.0 * PI * t / 8.0).cos()]);
        let npss = Npss::new(8);
        assert!(
            close(npss.compute(&gt, &pred, 1), 1.0),
            "{}",
            npss.compute(&gt, &pred, 1)
        );

        // Add a constant feature 1, predicted exactly: bin 0 holds 8, power 64, EMD 0.
        // Weighted: (0·64 + 1·32) / (64 + 32) = 1/3.
        let gt = features(8, &[&|_| 1.0, &|t| (2.0 * PI * t / 8.0).cos()]);
        let pred = features(8, &[&|_| 1.0, &|t| (4.0 * PI * t / 8.0).cos()]);
        assert!(
            close(npss.compute(&gt, &pred, 2), 1.0 / 3.0),
            "{}",
            npss.compute(&gt, &pred, 2)
        );
    }

    #[test]
    fn npss_ignores_circular_time_shifts_and_silent_features() {
        // |FFT|² does not see a circular shift: NPSS is a spectrum metric, not a pose metric.
        let gt = features(
            8,
            &[&|t| (2.0 * PI * t / 8.0).sin() + 0.5 * (6.0 * PI * t / 8.0).cos()],
        );
        let shifted = features(
            8,
            &[&|t| (2.0 * PI * (t + 3.0) / 8.0).sin() + 0.5 * (6.0 * PI * (t + 3.0) / 8.0).cos()],
        );
        let npss = Npss::new(8);
        assert!(close(npss.compute(&gt, &shifted, 1), 0.0));
        // A feature with no ground-truth power has weight 0, whatever is predicted for it.
        let gt = features(8, &[&|_| 0.0, &|t| (2.0 * PI * t / 8.0).cos()]);
        let pred = features(8, &[&|t| t, &|t| (2.0 * PI * t / 8.0).cos()]);
        assert!(close(npss.compute(&gt, &pred, 2), 0.0));
        // All-silent ground truth: defined as 0, not NaN.
        let zeros = features(8, &[&|_| 0.0]);
        assert!(close(npss.compute(&zeros, &features(8, &[&|t| t]), 1), 0.0));
    }

    #[test]
    fn window_metrics_are_zero_for_a_perfect_prediction() {
        let pos: Vec<Vec3> = (0..20_u8)
            .map(|i| Vec3::new(f32::from(i) * 0.1, 1.0, 0.0))
            .collect();
        let rot: Vec<Quat> = (0..20_u8)
            .map(|i| Quat::from_rotation_y(f32::from(i) * 0.05))
            .collect();
        let gt = motion(pos, rot, 2);
        let all: Vec<usize> = (0..10).collect();
        assert_eq!(window_metrics(&gt, &gt, &[0, 9], &all), Metrics::default());
    }
}
