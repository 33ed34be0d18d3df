//! How far a retargeted clip is from a real clip of the same capture on the target skeleton, and
//! the naive baseline it must beat (copy local rotations between joints with matching names).
//!
//! Errors are measured on the head, hands and feet, with the root subtracted in every frame, at
//! the best frame shift within a small search range (two releases of one capture need not start
//! on the same frame).

use glam::{Quat, Vec3};

use inbetween_core::kinematics::fk_clip;
use inbetween_core::{Anatomy, Clip, Skeleton};

/// Position errors of the head, hands and feet, centimetres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EffectorErrors {
    /// Frames of `real` minus frames of `retargeted` at the best alignment.
    pub shift_frames: isize,
    pub frames: usize,
    pub mean_cm: f64,
    pub p95_cm: f64,
    /// Mean per joint: head, left hand, right hand, left foot, right foot.
    pub per_joint_mean_cm: [f64; 5],
}

/// Compares two clips on the same skeleton (same frame rate), trying shifts of up to
/// `max_shift` frames; `None` when they do not overlap.
#[must_use]
pub fn effector_errors(
    skeleton: &Skeleton,
    anatomy: &Anatomy,
    retargeted: &Clip,
    real: &Clip,
    max_shift: usize,
) -> Option<EffectorErrors> {
    let a = effector_tracks(skeleton, anatomy, retargeted);
    let b = effector_tracks(skeleton, anatomy, real);
    track_errors(&a, &b, max_shift)
}

/// The joints the comparison measures: head, left and right hand, left and right ankle.
#[must_use]
pub fn compared_joints(anatomy: &Anatomy) -> [usize; 5] {
    let [lh, rh, la, ra] = anatomy.end_effectors.landmarks();
    [anatomy.head, lh, rh, la, ra]
}

/// Head, hands and ankles relative to the root in every frame, on any skeleton: what
/// [`track_errors`] compares (two skeletons' clips of one capture can be compared this way).
#[must_use]
pub fn effector_tracks(skeleton: &Skeleton, anatomy: &Anatomy, clip: &Clip) -> Vec<[Vec3; 5]> {
    let joints = compared_joints(anatomy);
    let g = fk_clip(skeleton, clip);
    (0..g.frames())
        .map(|t| {
            let p = g.frame_pos(t);
            joints.map(|j| p[j] - p[0])
        })
        .collect()
}

/// [`effector_errors`] of two sets of tracks.
#[must_use]
pub fn track_errors(a: &[[Vec3; 5]], b: &[[Vec3; 5]], max_shift: usize) -> Option<EffectorErrors> {
    let mut best: Option<EffectorErrors> = None;
    for shift in -(max_shift as isize)..=(max_shift as isize) {
        let mut errors: Vec<f64> = Vec::new();
        let mut per_joint = [0.0_f64; 5];
        let mut count = 0_usize;
        for (t, at) in a.iter().enumerate() {
            let Some(u) = t.checked_add_signed(shift).filter(|&u| u < b.len()) else {
                continue;
            };
            for (i, (p, q)) in at.iter().zip(&b[u]).enumerate() {
                let e = f64::from((*p - *q).length()) * 100.0;
                per_joint[i] += e;
                errors.push(e);
            }
            count += 1;
        }
        if count == 0 {
            continue;
        }
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        if best.is_some_and(|b| b.mean_cm <= mean) {
            continue;
        }
        errors.sort_by(f64::total_cmp);
        #[allow(
            clippy::cast_precision_loss,
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss
        )]
        let p95 = errors[((errors.len() - 1) as f64 * 0.95).round() as usize];
        let per_joint_mean_cm = per_joint.map(|s| s / count as f64);
        best = Some(EffectorErrors {
            shift_frames: shift,
            frames: count,
            mean_cm: mean,
            p95_cm: p95,
            per_joint_mean_cm,
        });
    }
    best
}

/// A joint name reduced to a canonical body part, for the naive baseline: `Left`/`l` prefixes
/// and common synonyms (`UpLeg`/`Thigh`, `Leg`/`Shin`, `Arm`/`Shldr`, `Shoulder`/`Collar`,
/// `Hips`/`hip`, `Spine`/`abdomen`, `Spine1`/`chest`).
#[must_use]
pub fn canonical_name(name: &str) -> String {
    let lower = name.to_ascii_lowercase();
    let (side, rest) = if let Some(r) = lower.strip_prefix("left") {
        ("l", r)
    } else if let Some(r) = lower.strip_prefix("right") {
        ("r", r)
    } else if lower.len() > 1
        && (lower.starts_with('l') || lower.starts_with('r'))
        && name.chars().nth(1).is_some_and(char::is_uppercase)
    {
        (&lower[..1], &lower[1..])
    } else {
        ("", lower.as_str())
    };
    let part = match rest {
        "upleg" | "thigh" => "thigh",
        "leg" | "shin" => "shin",
        "arm" | "shldr" => "upperarm",
        "shoulder" | "collar" => "collar",
        "forearm" => "forearm",
        "hips" | "hip" => "hips",
        "spine" | "abdomen" => "spine",
        "spine1" | "chest" => "chest",
        other => other,
    };
    format!("{side}{part}")
}

/// The naive baseline: each target joint takes the local rotation of the source joint with the
/// same canonical name (identity when none); the root position is copied.
#[must_use]
pub fn naive_retarget(source: &Skeleton, clip: &Clip, target: &Skeleton) -> Clip {
    let map: Vec<Option<usize>> = target
        .joints()
        .iter()
        .map(|tj| {
            let want = canonical_name(&tj.name);
            source
                .joints()
                .iter()
                .position(|sj| canonical_name(&sj.name) == want)
        })
        .collect();
    let n = target.len();
    let mut rot = Vec::with_capacity(clip.frames() * n);
    for t in 0..clip.frames() {
        let src = clip.frame_rotations(t);
        rot.extend(map.iter().map(|m| m.map_or(Quat::IDENTITY, |s| src[s])));
    }
    let root: Vec<Vec3> = clip.root_positions().to_vec();
    Clip::new(n, clip.fps(), root, rot).expect("rotations come from a valid clip")
}

/// How many target joints the naive baseline could match by name.
#[must_use]
pub fn naive_matches(source: &Skeleton, target: &Skeleton) -> usize {
    target
        .joints()
        .iter()
        .filter(|tj| {
            let want = canonical_name(&tj.name);
            source
                .joints()
                .iter()
                .any(|sj| canonical_name(&sj.name) == want)
        })
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_core::fixtures::test_humanoid;

    #[test]
    fn names_of_two_cmu_releases_match() {
        for (a, b) in [
            ("LeftUpLeg", "lThigh"),
            ("RightLeg", "rShin"),
            ("LeftArm", "lShldr"),
            ("RightShoulder", "rCollar"),
            ("Hips", "hip"),
            ("LeftHand", "lHand"),
            ("Head", "head"),
        ] {
            assert_eq!(canonical_name(a), canonical_name(b), "{a} vs {b}");
        }
        assert_ne!(canonical_name("LeftHand"), canonical_name("rHand"));
    }

    #[test]
    fn a_clip_has_no_error_against_itself_and_finds_a_shift() {
        let s = test_humanoid();
        let anatomy = Anatomy::analyse(&s).expect("humanoid");
        let n = s.len();
        let frames = 20;
        let mut rot = Vec::new();
        for t in 0..frames {
            let a = t as f32 * 0.2;
            rot.extend((0..n).map(|_| Quat::from_rotation_x(a.sin() * 0.5)));
        }
        let clip = Clip::new(n, 30.0, vec![Vec3::Y; frames], rot).expect("clip");
        let same = effector_errors(&s, &anatomy, &clip, &clip, 3).expect("overlap");
        assert!(same.mean_cm < 1e-6 && same.shift_frames == 0, "{same:?}");
        let later = clip.window(2, 15).expect("window");
        let found = effector_errors(&s, &anatomy, &later, &clip, 3).expect("overlap");
        assert_eq!(found.shift_frames, 2, "{found:?}");
        assert!(found.mean_cm < 1e-6, "{found:?}");
        let copy = naive_retarget(&s, &clip, &s);
        let again = effector_errors(&s, &anatomy, &copy, &clip, 0).expect("overlap");
        assert!(again.mean_cm < 1e-4, "{again:?}");
    }
}
