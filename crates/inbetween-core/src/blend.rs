//! Blending a fill toward another one by the length of each interval (beyond the paper).
//!
//! The cubic baseline is close to the motion where keys are dense and the learned in-betweener
//! wins where they are sparse, so the default recipe gives each in-between frame a share of the
//! cubic curve that depends on the length of its interval between keys ([`GapShares`]). The
//! share is chosen on the validation split (docs/EXPERIMENTS.md); a share of 0 everywhere is the
//! paper's fill.

use std::fmt;
use std::str::FromStr;

use glam::Quat;

use crate::Clip;
use crate::clip::ClipError;
use crate::interp::Keyframes;
use crate::math::{align_sign, slerp_shortest};

/// A share in `0..=1` for every interval length: piecewise linear through `(gap, share)` points
/// sorted by gap, and constant beyond the first and the last.
#[derive(Clone, Debug, PartialEq)]
pub struct GapShares {
    points: Vec<(usize, f32)>,
}

/// Why a [`GapShares`] was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GapSharesError {
    #[error("no shares given")]
    Empty,
    #[error("share {0} is not in 0..=1")]
    OutOfRange(f32),
    #[error("gaps must increase: {0} after {1}")]
    Unsorted(usize, usize),
    #[error("`{0}` is neither a share (0.3) nor a list of GAP:SHARE (5:0.6,30:0.1)")]
    Syntax(String),
}

impl GapShares {
    /// The same share at every gap.
    pub fn constant(share: f32) -> Result<Self, GapSharesError> {
        Self::new(vec![(1, share)])
    }

    /// Piecewise linear through `points` (strictly increasing gaps, shares in `0..=1`).
    pub fn new(points: Vec<(usize, f32)>) -> Result<Self, GapSharesError> {
        if points.is_empty() {
            return Err(GapSharesError::Empty);
        }
        for &(_, s) in &points {
            if !(0.0..=1.0).contains(&s) {
                return Err(GapSharesError::OutOfRange(s));
            }
        }
        for w in points.windows(2) {
            if w[1].0 <= w[0].0 {
                return Err(GapSharesError::Unsorted(w[1].0, w[0].0));
            }
        }
        Ok(Self { points })
    }

    /// The share for an interval of `gap` frames between its keys.
    #[must_use]
    pub fn at(&self, gap: usize) -> f32 {
        let p = &self.points;
        let i = p.partition_point(|&(g, _)| g <= gap);
        match (i.checked_sub(1).map(|i| p[i]), p.get(i)) {
            (None, Some(&(_, s))) | (Some((_, s)), None) => s,
            (Some((g0, s0)), Some(&(g1, s1))) => {
                let t = (gap - g0) as f32 / (g1 - g0) as f32;
                s0 + (s1 - s0) * t
            }
            (None, None) => 0.0,
        }
    }

    /// Zero at every gap: the blend changes nothing.
    #[must_use]
    pub fn is_zero(&self) -> bool {
        self.points.iter().all(|&(_, s)| s == 0.0)
    }
}

impl fmt::Display for GapShares {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let [(_, s)] = self.points[..] {
            return write!(f, "{s}");
        }
        let parts: Vec<String> = self
            .points
            .iter()
            .map(|(g, s)| format!("{g}:{s}"))
            .collect();
        f.write_str(&parts.join(","))
    }
}

impl FromStr for GapShares {
    type Err = GapSharesError;

    /// `0.3` (every gap) or `5:0.6,15:0.3,30:0.1`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let syntax = || GapSharesError::Syntax(text.to_string());
        if let Ok(s) = text.trim().parse::<f32>() {
            return Self::constant(s);
        }
        let points = text
            .split(',')
            .map(|part| {
                let (g, s) = part.split_once(':').ok_or_else(syntax)?;
                Ok((
                    g.trim().parse().map_err(|_| syntax())?,
                    s.trim().parse().map_err(|_| syntax())?,
                ))
            })
            .collect::<Result<Vec<_>, GapSharesError>>()?;
        Self::new(points)
    }
}

/// `fill` moved toward `toward` by `shares`: each in-between frame of an interval of `gap` frames
/// gets `shares.at(gap)` of the way, root position linearly and each local rotation on the
/// shortest arc. Key frames and frames outside the keys are `fill`'s, so keys stay exact when
/// both fills keep them. The result is sign-continuous frame to frame.
pub fn blend_toward(
    fill: &Clip,
    toward: &Clip,
    keys: &Keyframes,
    shares: &GapShares,
) -> Result<Clip, ClipError> {
    let each: Vec<f32> = keys
        .key_frames()
        .windows(2)
        .map(|pair| shares.at(pair[1] - pair[0]))
        .collect();
    blend_toward_each(fill, toward, keys, &each)
}

/// [`blend_toward`] with a share for each interval between keys, in key order (an interval
/// without one keeps `fill`).
pub fn blend_toward_each(
    fill: &Clip,
    toward: &Clip,
    keys: &Keyframes,
    shares: &[f32],
) -> Result<Clip, ClipError> {
    let n = fill.num_joints();
    let mut root = fill.root_positions().to_vec();
    let mut rot: Vec<Quat> = fill.rotations().to_vec();
    let (to_root, to_rot) = (toward.root_positions(), toward.rotations());
    for (pair, &s) in keys.key_frames().windows(2).zip(shares) {
        let (a, b) = (pair[0], pair[1]);
        if s == 0.0 {
            continue;
        }
        for t in a + 1..b {
            root[t] = root[t].lerp(to_root[t], s);
            for j in 0..n {
                let q = slerp_shortest(rot[t * n + j], to_rot[t * n + j], s);
                rot[t * n + j] = align_sign(q, rot[(t - 1) * n + j]);
            }
        }
    }
    Clip::new(n, fill.fps(), root, rot)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Pose;
    use crate::fixtures::test_humanoid;
    use crate::interp::{Cubic, Interpolator, Lerp};
    use glam::Vec3;

    /// A 60-frame clip on the test humanoid, every joint swinging about its own axis.
    fn swinging_clip() -> (crate::Skeleton, Clip) {
        let skeleton = test_humanoid();
        let n = skeleton.len();
        let poses: Vec<Pose> = (0..60u16)
            .map(|t| {
                let x = f32::from(t) * 0.1;
                Pose {
                    root_pos: Vec3::new(x, 0.9 + 0.05 * (x * 3.0).sin(), 0.0),
                    rot_local: (0..n)
                        .map(|j| {
                            let axis = Vec3::new(1.0, j as f32 * 0.3, 0.5).normalize();
                            Quat::from_axis_angle(axis, (x * 1.7 + j as f32).sin())
                        })
                        .collect(),
                }
            })
            .collect();
        let clip = Clip::from_poses(&poses, n, 30.0).expect("clip");
        (skeleton, clip)
    }

    #[test]
    fn shares_are_piecewise_linear_and_constant_outside() {
        let s: GapShares = "5:0.6,15:0.2,30:0".parse().expect("valid");
        assert_eq!(s.at(1), 0.6);
        assert_eq!(s.at(5), 0.6);
        assert!((s.at(10) - 0.4).abs() < 1e-6);
        assert_eq!(s.at(30), 0.0);
        assert_eq!(s.at(90), 0.0);
        assert_eq!(s.to_string(), "5:0.6,15:0.2,30:0");
        assert_eq!("0.25".parse::<GapShares>().expect("one").at(7), 0.25);
        assert!(matches!(
            "5:1.5".parse::<GapShares>(),
            Err(GapSharesError::OutOfRange(_))
        ));
        assert!(matches!(
            "15:0.1,5:0.2".parse::<GapShares>(),
            Err(GapSharesError::Unsorted(5, 15))
        ));
        assert!(matches!(
            "fast".parse::<GapShares>(),
            Err(GapSharesError::Syntax(_))
        ));
    }

    #[test]
    fn blending_keeps_keys_and_reaches_the_other_fill_at_share_one() {
        let (skeleton, clip) = swinging_clip();
        let keys = Keyframes::from_clip(&clip, &[0, 5, 25, 59]).expect("keys");
        let lerp = Lerp.fill(&skeleton, &keys, 60, clip.fps()).expect("lerp");
        let cubic = Cubic.fill(&skeleton, &keys, 60, clip.fps()).expect("cubic");
        // Share 1 at the 5-frame gap, 0 from 20 frames on.
        let shares = GapShares::new(vec![(5, 1.0), (20, 0.0)]).expect("valid");
        let out = blend_toward(&lerp, &cubic, &keys, &shares).expect("blend");
        for &k in &[0, 5, 25, 59] {
            assert_eq!(out.pose(k).rot_local, clip.pose(k).rot_local, "key {k}");
            assert_eq!(out.pose(k).root_pos, clip.pose(k).root_pos, "key {k}");
        }
        let n = skeleton.len();
        for t in 1..5 {
            assert!(out.root_positions()[t].distance(cubic.root_positions()[t]) < 1e-5);
            for j in 0..n {
                let (a, b) = (out.rotations()[t * n + j], cubic.rotations()[t * n + j]);
                assert!(a.dot(b).abs() > 1.0 - 1e-5, "frame {t} joint {j}");
            }
        }
        for t in 26..59 {
            assert_eq!(out.root_positions()[t], lerp.root_positions()[t]);
        }
        // The 5..25 interval is 20 frames long: share 0, nothing moves.
        for t in 6..25 {
            assert_eq!(out.root_positions()[t], lerp.root_positions()[t]);
        }
    }
}
