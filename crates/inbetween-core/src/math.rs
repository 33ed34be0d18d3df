//! Quaternion and vector helpers on top of `glam`: the safe versions of operations that can
//! produce NaN, and the sign conventions the method relies on.

use glam::{Quat, Vec3};

/// Below this length a vector has no direction.
pub const EPS_LEN: f32 = 1e-6;

/// Normalises `q`, or returns the identity for a (near) zero or non-finite quaternion.
#[must_use]
pub fn normalize_or_identity(q: Quat) -> Quat {
    let len_sq = q.length_squared();
    if len_sq.is_finite() && len_sq > 1e-12 {
        q * len_sq.sqrt().recip()
    } else {
        Quat::IDENTITY
    }
}

/// Returns `q` unchanged when it is already unit to f32 precision, else [`normalize_or_identity`].
///
/// Unlike normalising, this is idempotent bit for bit, so a pose stored with it survives every
/// later `Clip::new` / `Clip::set_pose` exactly (keyframes must come back unchanged).
#[must_use]
pub fn unit_or_normalized(q: Quat) -> Quat {
    /// `|q|² − 1` below this is rounding noise (a few ulps), not a scale to remove.
    const UNIT_TOLERANCE_SQ: f32 = 2e-6;
    if (q.length_squared() - 1.0).abs() <= UNIT_TOLERANCE_SQ {
        q
    } else {
        normalize_or_identity(q)
    }
}

/// Returns `q` or `-q`, whichever is closer to `reference` (same rotation, continuous sign).
#[must_use]
pub fn align_sign(q: Quat, reference: Quat) -> Quat {
    if q.dot(reference) < 0.0 { -q } else { q }
}

/// Makes a sequence of quaternions sign-continuous in place (flip `q_t` when `q_t · q_{t−1} < 0`).
pub fn make_sign_continuous(seq: &mut [Quat]) {
    for t in 1..seq.len() {
        seq[t] = align_sign(seq[t], seq[t - 1]);
    }
}

/// SLERP on the shortest arc, robust to nearly equal and opposite inputs.
#[must_use]
pub fn slerp_shortest(a: Quat, b: Quat, s: f32) -> Quat {
    let b = align_sign(b, a);
    let dot = a.dot(b).clamp(-1.0, 1.0);
    if dot > 0.9995 {
        return normalize_or_identity(a + (b - a) * s);
    }
    let theta = dot.acos();
    let sin_theta = theta.sin();
    let wa = ((1.0 - s) * theta).sin() / sin_theta;
    let wb = (s * theta).sin() / sin_theta;
    normalize_or_identity(a * wa + b * wb)
}

/// A vector with every component finite.
#[must_use]
pub fn is_finite_vec(v: Vec3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}

/// A quaternion with every component finite.
#[must_use]
pub fn is_finite_quat(q: Quat) -> bool {
    q.x.is_finite() && q.y.is_finite() && q.z.is_finite() && q.w.is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_of_zero_is_identity() {
        assert_eq!(
            normalize_or_identity(Quat::from_xyzw(0.0, 0.0, 0.0, 0.0)),
            Quat::IDENTITY
        );
        assert_eq!(
            normalize_or_identity(Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0)),
            Quat::IDENTITY
        );
    }

    #[test]
    fn unit_or_normalized_is_idempotent_bit_for_bit() {
        // A fixed sweep of awkward scales and directions; plain normalising fails this for
        // about a third of them, oscillating between neighbouring floats.
        for i in 0..2000_u16 {
            let f = f32::from(i);
            let q = Quat::from_xyzw(
                (f * 0.37).sin(),
                (f * 1.13).cos(),
                (f * 0.71).sin() * 3.0,
                0.5 + f * 1e-3,
            ) * (0.01 + f * 0.05);
            let once = unit_or_normalized(q);
            assert_eq!(unit_or_normalized(once), once, "sample {i}: {q:?}");
            assert!((once.length() - 1.0).abs() < 1e-6, "sample {i}: {once:?}");
        }
        assert_eq!(
            unit_or_normalized(Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0)),
            Quat::IDENTITY
        );
    }

    #[test]
    fn slerp_takes_the_short_way_for_flipped_signs() {
        let a = Quat::from_rotation_y(0.1);
        let b = -Quat::from_rotation_y(0.3);
        let mid = slerp_shortest(a, b, 0.5);
        assert!(
            mid.angle_between(Quat::from_rotation_y(0.2)) < 1e-4,
            "{mid:?}"
        );
    }

    #[test]
    fn sign_continuity_flips_only_negative_dots() {
        let q = Quat::from_rotation_x(0.2);
        let mut seq = vec![q, -q, q, -q];
        make_sign_continuous(&mut seq);
        assert!(seq.iter().all(|s| s.dot(q) > 0.0));
    }
}
