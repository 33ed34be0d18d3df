//! Keys inside a pin: a pin locks its hand or foot where the first key inside it puts it, so the
//! other keys inside are solved to that place by two-bone IK of the limb (the keys otherwise keep
//! their own places, and the contact pass, which never changes a key, carries the foot from one
//! to the next). A key the limb cannot reach from is named, not changed.

use glam::Vec3;
use inbetween_core::contacts::ContactRange;
use inbetween_core::limb_ik::{LimbChain, solve_limb};

use crate::backend::{FillMethod, Keyframes, Skeleton, fk_local_frame};

/// A key inside a pin that puts the pinned joint elsewhere.
#[derive(Clone, Debug, PartialEq)]
pub struct PinnedKeyOff {
    pub pin: ContactRange,
    /// The key, and how far (metres) it puts the joint from where the pin holds it.
    pub frame: usize,
    pub off_m: f32,
}

/// Closer than this (metres) a key already keeps the pin.
const ON_PIN_M: f32 = 0.002;

/// Where `pin` holds its joint: where the first key inside it puts it (`None`: no key inside,
/// the contact pass holds the fill's mean place), and the pin's limb.
fn held(
    skeleton: &Skeleton,
    whole: &Keyframes,
    pin: &ContactRange,
) -> Option<(usize, Vec3, LimbChain)> {
    let chain = LimbChain::find(skeleton, pin.joint)?;
    let first = whole.key_frames().into_iter().find(|&f| pin.contains(f))?;
    let (pos, _) = fk_local_frame(skeleton, whole.get(first)?);
    Some((first, pos[pin.joint], chain))
}

/// The keys inside `pins` that put their joint elsewhere than the pin holds it.
#[must_use]
pub fn keys_off_pins(
    skeleton: &Skeleton,
    keys: &Keyframes,
    default: FillMethod,
    pins: &[ContactRange],
) -> Vec<PinnedKeyOff> {
    let whole = keys.whole_poses(default);
    let mut off = Vec::new();
    for pin in pins {
        let Some((first, at, _)) = held(skeleton, &whole, pin) else {
            continue;
        };
        for f in whole.key_frames() {
            if f <= first || !pin.contains(f) {
                continue;
            }
            let Some(pose) = whole.get(f) else { continue };
            let (pos, _) = fk_local_frame(skeleton, pose);
            let d = pos[pin.joint].distance(at);
            if d > ON_PIN_M {
                off.push(PinnedKeyOff {
                    pin: *pin,
                    frame: f,
                    off_m: d,
                });
            }
        }
    }
    off
}

/// `keys` with every key inside `pins` after the first one solved so that the pinned joint is
/// where the first puts it (only the limb's joints change, kept in the key's bend plane), and
/// the keys the limb cannot reach from, left as they were.
pub fn solve_keys_to_pins(
    skeleton: &Skeleton,
    keys: &Keyframes,
    default: FillMethod,
    pins: &[ContactRange],
) -> Result<(Keyframes, Vec<PinnedKeyOff>), inbetween_core::interp::KeyError> {
    let whole = keys.whole_poses(default);
    let mut out = keys.clone();
    let mut unreached = Vec::new();
    for off in keys_off_pins(skeleton, keys, default, pins) {
        let (Some((_, at, chain)), Some(pose)) =
            (held(skeleton, &whole, &off.pin), whole.get(off.frame))
        else {
            continue;
        };
        let mut solved = pose.clone();
        let result = solve_limb(skeleton, &mut solved, chain, at, None);
        if result.reached {
            out.insert_joints(off.frame, solved, &[chain.upper, chain.lower, chain.end])?;
        } else {
            unreached.push(off);
        }
    }
    Ok((out, unreached))
}
