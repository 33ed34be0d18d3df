//! Single-bone IK with roll (METHOD §2, main paper Algorithm 1): the rotation that turns a rest
//! bone direction `u` into a target direction `v`, plus a twist about `u` given as the paper's
//! complex roll. [`roll_of`] is the inverse: it reads the roll back out of a rotation.

use glam::{Quat, Vec3};

use super::math::EPS_LEN;

/// Below this `|û × v̂|` (after removing rounding noise along `û`), opposite directions are
/// exactly opposite: the shortest arc has no unique axis.
const EPS_OPPOSITE_SIN: f32 = 1e-12;

/// The paper's complex roll `re + im·i`, the twist of a bone about its own rest direction.
///
/// Mapping to a twist angle `ψ` (radians, right-handed about `û`): `roll = i·e^{iψ/2}`, i.e.
/// `re = −sin(ψ/2)`, `im = cos(ψ/2)`. So `roll = i` ([`Roll::NONE`]) is no twist, and `roll` and
/// `−roll` are the same twist (like `q` and `−q`). Only the direction of `(re, im)` matters; a
/// zero or non-finite roll counts as no twist.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Roll {
    pub re: f32,
    pub im: f32,
}

impl Roll {
    /// `i`: no twist, [`ik`] gives the shortest arc.
    pub const NONE: Self = Self { re: 0.0, im: 1.0 };

    /// The roll of a twist by `twist_rad` about the bone's rest direction.
    #[must_use]
    pub fn from_twist_rad(twist_rad: f32) -> Self {
        let (sin_half, cos_half) = (0.5 * twist_rad).sin_cos();
        Self {
            re: -sin_half,
            im: cos_half,
        }
    }

    /// The twist angle in `(−π, π]`.
    #[must_use]
    pub fn twist_rad(self) -> f32 {
        let (re, im) = self.normalized();
        let twist = 2.0 * (-re).atan2(im);
        // `roll` and `−roll` are the same twist: fold the doubled half-angle back into one turn.
        if twist > std::f32::consts::PI {
            twist - std::f32::consts::TAU
        } else if twist <= -std::f32::consts::PI {
            twist + std::f32::consts::TAU
        } else {
            twist
        }
    }

    /// `(re, im)` scaled to unit length, or `NONE` when that is impossible.
    fn normalized(self) -> (f32, f32) {
        let len = self.re.hypot(self.im);
        if len.is_finite() && len > EPS_LEN {
            (self.re / len, self.im / len)
        } else {
            (Self::NONE.re, Self::NONE.im)
        }
    }
}

impl Default for Roll {
    fn default() -> Self {
        Self::NONE
    }
}

/// Direction of `v`, or `None` when `v` is shorter than [`EPS_LEN`] or not finite. Scales by the
/// largest component first so that huge vectors do not overflow `length()` to infinity.
fn direction(v: Vec3) -> Option<Vec3> {
    let scale = v.abs().max_element();
    if !scale.is_finite() || scale == 0.0 {
        return None;
    }
    let scaled = v / scale;
    let len_scaled = scaled.length();
    (len_scaled * scale >= EPS_LEN).then(|| scaled / len_scaled)
}

/// A unit vector perpendicular to the unit vector `u`: the cross product with the world axis
/// along which `u` is smallest, so that the choice is deterministic and well conditioned.
fn perpendicular(u: Vec3) -> Vec3 {
    let a = u.abs();
    let axis = if a.x <= a.y && a.x <= a.z {
        Vec3::X
    } else if a.y <= a.z {
        Vec3::Y
    } else {
        Vec3::Z
    };
    u.cross(axis).normalize()
}

/// Shortest-arc rotation between unit vectors: `normalise(1 + û·v̂, û × v̂)`. Beyond 90° the
/// scalar part `1 + û·v̂` would cancel away all its digits, so it is computed as
/// `|û × v̂|² / (1 − û·v̂)` instead, with the axis made exactly perpendicular to `û` (a rounding
/// error along `û` would send the tip elsewhere on a near half turn). Exactly opposite
/// directions get a half turn about [`perpendicular`].
fn shortest_arc(u: Vec3, v: Vec3) -> Quat {
    let cos = u.dot(v);
    let axis = u.cross(v);
    if cos >= 0.0 {
        return Quat::from_xyzw(axis.x, axis.y, axis.z, 1.0 + cos).normalize();
    }
    let axis = axis - u * axis.dot(u);
    let sin_sq = axis.length_squared();
    if sin_sq < EPS_OPPOSITE_SIN * EPS_OPPOSITE_SIN {
        let axis = perpendicular(u);
        return Quat::from_xyzw(axis.x, axis.y, axis.z, 0.0);
    }
    Quat::from_xyzw(axis.x, axis.y, axis.z, sin_sq / (1.0 - cos)).normalize()
}

/// `IK(u, v, roll)`: the rotation `q` with `q·û = v̂` that first twists about `û` by `roll`
/// and then swings `û` onto `v̂` along the shortest arc (`q = swing ⊗ twist`).
///
/// Identity when `|u|` or `|v|` is below 1e-6 or not finite; never NaN.
#[must_use]
pub fn ik(u: Vec3, v: Vec3, roll: Roll) -> Quat {
    let (Some(u), Some(v)) = (direction(u), direction(v)) else {
        return Quat::IDENTITY;
    };
    let swing = shortest_arc(u, v);
    let (re, im) = roll.normalized();
    if re == 0.0 && im == 1.0 {
        return swing;
    }
    // `roll = i·e^{iψ/2}` ⇒ `cos(ψ/2) = im`, `sin(ψ/2) = −re`.
    let twist = Quat::from_xyzw(-re * u.x, -re * u.y, -re * u.z, im);
    (swing * twist).normalize()
}

/// The roll that [`ik`] needs to rebuild `q` from the bone direction `u`:
/// `ik(u, q·u, roll_of(q, u)) == ±q`. [`Roll::NONE`] for a degenerate `u` or `q`.
#[must_use]
pub fn roll_of(q: Quat, u: Vec3) -> Roll {
    let Some(u) = direction(u) else {
        return Roll::NONE;
    };
    let q = super::math::normalize_or_identity(q);
    // `q = swing ⊗ twist`, so `twist = swing⁻¹ ⊗ q`, a rotation about `û` only.
    let twist = shortest_arc(u, q * u).inverse() * q;
    let roll = Roll {
        re: -twist.xyz().dot(u),
        im: twist.w,
    };
    let (re, im) = roll.normalized();
    Roll { re, im }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::test_humanoid;
    use crate::kinematics::local_to_global;
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn same_rotation(a: Quat, b: Quat, tol: f32) -> bool {
        a.dot(b).abs() > 1.0 - tol
    }

    fn random_unit_quat(rng: &mut ChaCha8Rng) -> Quat {
        loop {
            let q = Quat::from_xyzw(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if q.length() > 0.1 {
                return q.normalize();
            }
        }
    }

    fn random_vec(rng: &mut ChaCha8Rng) -> Vec3 {
        Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
    }

    #[test]
    fn no_twist_is_the_shortest_arc() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..1000 {
            let (u, v) = (random_vec(&mut rng), random_vec(&mut rng));
            let q = ik(u, v, Roll::NONE);
            let expected = Quat::from_rotation_arc(u.normalize(), v.normalize());
            assert!(
                same_rotation(q, expected, 1e-5),
                "{u:?} → {v:?}: {q:?} vs {expected:?}"
            );
            assert!((q * u.normalize() - v.normalize()).length() < 1e-5);
            // The shortest arc's axis is perpendicular to both directions: no twist about `u`.
            assert!(q.xyz().dot(u).abs() < 1e-4, "twist left in {q:?}");
        }
    }

    #[test]
    fn roll_maps_to_twist_angle_and_back() {
        assert_eq!(Roll::NONE, Roll { re: 0.0, im: 1.0 });
        assert!(Roll::from_twist_rad(0.0).twist_rad().abs() < 1e-7);
        for twist in [-3.0_f32, -1.0, -0.2, 0.0, 0.5, 1.5, 3.1] {
            let roll = Roll::from_twist_rad(twist);
            assert!(
                (roll.twist_rad() - twist).abs() < 1e-5,
                "{twist} → {roll:?}"
            );
            // `−roll` is the same twist.
            let neg = Roll {
                re: -roll.re,
                im: -roll.im,
            };
            assert!((neg.twist_rad() - twist).abs() < 1e-5, "{twist} → {neg:?}");
            let u = Vec3::new(0.3, -1.0, 0.2);
            let q = ik(u, u, roll);
            let expected = Quat::from_axis_angle(u.normalize(), twist);
            assert!(
                same_rotation(q, expected, 1e-6),
                "{twist}: {q:?} vs {expected:?}"
            );
            assert!(same_rotation(ik(u, u, neg), expected, 1e-6));
        }
        // A scaled roll is the same roll.
        let r = Roll::from_twist_rad(0.7);
        let u = Vec3::Y;
        let v = Vec3::new(1.0, 1.0, 0.0);
        assert!(same_rotation(
            ik(u, v, r),
            ik(
                u,
                v,
                Roll {
                    re: 5.0 * r.re,
                    im: 5.0 * r.im
                }
            ),
            1e-6
        ));
    }

    #[test]
    fn twist_comes_before_the_swing() {
        let (u, v) = (Vec3::Y, Vec3::X);
        let twist = 0.8;
        let q = ik(u, v, Roll::from_twist_rad(twist));
        let expected = Quat::from_rotation_arc(u, v) * Quat::from_axis_angle(u, twist);
        assert!(same_rotation(q, expected, 1e-6), "{q:?} vs {expected:?}");
        assert!((q * u - v).length() < 1e-6);
    }

    #[test]
    fn parallel_directions_give_identity_plus_twist() {
        let u = Vec3::new(0.0, 0.4, 0.3);
        assert!(same_rotation(
            ik(u, 3.0 * u, Roll::NONE),
            Quat::IDENTITY,
            1e-7
        ));
        let q = ik(u, 3.0 * u, Roll::from_twist_rad(1.0));
        assert!(same_rotation(
            q,
            Quat::from_axis_angle(u.normalize(), 1.0),
            1e-6
        ));
    }

    #[test]
    fn opposite_directions_give_a_deterministic_half_turn() {
        for u in [
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            Vec3::new(0.3, -0.2, 0.9),
            Vec3::new(-1e-3, 1.0, 1e-3),
        ] {
            let q = ik(u, -u, Roll::NONE);
            assert!(q.is_normalized());
            assert!(q.w.abs() < 1e-6, "not a half turn: {q:?}");
            assert!(q.xyz().dot(u).abs() < 1e-6, "axis not perpendicular: {q:?}");
            assert!((q * u.normalize() + u.normalize()).length() < 1e-6);
            assert_eq!(q, ik(u, -u, Roll::NONE), "deterministic");
            // With a twist the tip still lands on `v`.
            let qt = ik(u, -2.0 * u, Roll::from_twist_rad(0.4));
            assert!((qt * u.normalize() + u.normalize()).length() < 1e-5);
        }
    }

    #[test]
    fn nearly_opposite_directions_stay_accurate() {
        let u = Vec3::Y;
        for angle_off in [1e-2_f32, 1e-3, 1e-4, 3e-6, 1e-7] {
            let v = Quat::from_rotation_z(std::f32::consts::PI - angle_off) * u;
            let q = ik(u, v, Roll::NONE);
            assert!(
                (q * u - v).length() < 2e-6,
                "{angle_off}: {:?} vs {v:?}",
                q * u
            );
        }
    }

    #[test]
    fn degenerate_inputs_give_identity() {
        let roll = Roll::from_twist_rad(1.0);
        for (u, v) in [
            (Vec3::ZERO, Vec3::X),
            (Vec3::X, Vec3::ZERO),
            (Vec3::splat(1e-7), Vec3::Y),
            (Vec3::Y, Vec3::new(0.0, 9e-7, 0.0)),
            (Vec3::NAN, Vec3::Y),
            (Vec3::Y, Vec3::new(f32::INFINITY, 0.0, 0.0)),
        ] {
            assert_eq!(ik(u, v, roll), Quat::IDENTITY, "{u:?} → {v:?}");
        }
        assert_eq!(roll_of(Quat::from_rotation_x(1.0), Vec3::ZERO), Roll::NONE);
        // A zero or NaN roll means no twist.
        let (u, v) = (Vec3::Y, Vec3::Z);
        assert_eq!(ik(u, v, Roll { re: 0.0, im: 0.0 }), ik(u, v, Roll::NONE));
        assert_eq!(
            ik(
                u,
                v,
                Roll {
                    re: f32::NAN,
                    im: 1.0
                }
            ),
            ik(u, v, Roll::NONE)
        );
    }

    #[test]
    fn huge_and_tiny_vectors_keep_their_direction() {
        let u = Vec3::new(3e37, -2e37, 1e37);
        let v = Vec3::new(2e-6, 1e-6, 0.0);
        let q = ik(u, v, Roll::NONE);
        assert!(q.is_normalized());
        let scale = u.abs().max_element();
        assert!((q * (u / scale).normalize() - v.normalize()).length() < 1e-5);
    }

    #[test]
    fn quaternion_sign_does_not_matter() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..200 {
            let q = random_unit_quat(&mut rng);
            let u = random_vec(&mut rng);
            let (r1, r2) = (roll_of(q, u), roll_of(-q, u));
            assert!(
                (r1.twist_rad() - r2.twist_rad()).abs() < 1e-4,
                "{r1:?} vs {r2:?}"
            );
            assert!(same_rotation(ik(u, q * u, r1), ik(u, -q * u, r2), 1e-5));
        }
    }

    #[test]
    fn roll_of_inverts_ik() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..1000 {
            let q = random_unit_quat(&mut rng);
            let u = random_vec(&mut rng);
            let back = ik(u, q * u, roll_of(q, u));
            assert!(same_rotation(back, q, 1e-5), "{q:?} from {u:?}: {back:?}");
        }
    }

    /// FK → IK per bone: the swing found from rest tail to posed tail reaches the posed tail, and
    /// with the twist read back it is the bone's global rotation itself.
    #[test]
    fn fk_ik_round_trip_on_a_random_pose() {
        let skeleton = test_humanoid();
        let n = skeleton.len();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for _ in 0..20 {
            let rot_local: Vec<Quat> = (0..n).map(|_| random_unit_quat(&mut rng)).collect();
            let mut rot_global = vec![Quat::IDENTITY; n];
            local_to_global(&skeleton, &rot_local, &mut rot_global);
            for (joint, &g) in rot_global.iter().enumerate() {
                // Each joint's bone: towards its first child, else its end site.
                let tail_rest = skeleton
                    .children(joint)
                    .first()
                    .map(|&c| skeleton.joint(c).offset)
                    .or(skeleton.joint(joint).end_site)
                    .expect("every test joint has a tail");
                let tail_posed = g * tail_rest;
                let swing = ik(tail_rest, tail_posed, Roll::NONE);
                assert!(
                    (swing * tail_rest - tail_posed).length() < 1e-5,
                    "joint {joint} tail missed"
                );
                let back = ik(tail_rest, tail_posed, roll_of(g, tail_rest));
                assert!(
                    same_rotation(back, g, 1e-5),
                    "joint {joint}: {back:?} vs {g:?}"
                );
            }
        }
    }

    #[test]
    fn zero_length_bones_give_identity() {
        let g = Quat::from_rotation_y(0.5);
        assert_eq!(ik(Vec3::ZERO, g * Vec3::ZERO, Roll::NONE), Quat::IDENTITY);
        assert_eq!(
            ik(Vec3::X, Vec3::ZERO, Roll::from_twist_rad(0.3)),
            Quat::IDENTITY
        );
    }

    fn component() -> impl Strategy<Value = f32> {
        prop_oneof![
            Just(0.0_f32),
            Just(-0.0_f32),
            -1e-6_f32..1e-6,
            -1e-30_f32..1e-30,
            -10.0_f32..10.0,
            -1e38_f32..1e38,
            Just(f32::MAX),
            Just(f32::MIN_POSITIVE),
            Just(f32::NAN),
            Just(f32::INFINITY),
        ]
    }

    fn vector() -> impl Strategy<Value = Vec3> {
        (component(), component(), component()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    proptest! {
        #[test]
        fn never_nan(u in vector(), v in vector(), re in component(), im in component()) {
            let q = ik(u, v, Roll { re, im });
            prop_assert!(q.is_finite(), "{:?}", q);
            prop_assert!(q.is_normalized(), "{:?}", q);
            let roll = roll_of(q, u);
            prop_assert!(roll.re.is_finite() && roll.im.is_finite());
            let twist = Roll { re, im }.twist_rad();
            prop_assert!(twist.is_finite(), "{}", twist);
        }

        #[test]
        fn reaches_the_target_direction(u in vector(), v in vector(), twist in -3.1_f32..3.1) {
            let q = ik(u, v, Roll::from_twist_rad(twist));
            if let (Some(du), Some(dv)) = (direction(u), direction(v)) {
                prop_assert!((q * du - dv).length() < 1e-5, "{:?} → {:?}", q * du, dv);
            } else {
                prop_assert_eq!(q, Quat::IDENTITY);
            }
        }
    }
}
