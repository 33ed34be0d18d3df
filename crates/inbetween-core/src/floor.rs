//! Where the ground is, found from the feet. Files disagree on it: readers differ on whether a
//! BVH root's OFFSET adds to its position channels (CC_Base's is 105 cm, with channels that hold
//! the hips near 0 cm, so read without it the feet stand 1 m under the ground),
//! data sets put their floor a few centimetres either side of zero, and a file can stand its
//! character anywhere. The feet are the one thing every human clip agrees on: at their lowest they
//! touch the ground. So the floor is the height of the lowest foot point (ankle, toe, toe tip),
//! taken over the clip at a low percentile so that one bad frame does not sink it; without motion,
//! the rest pose's lowest foot point.

use crate::anatomy::Anatomy;
use crate::contacts::lowest_foot_y;
use crate::kinematics::{GlobalMotion, fk_clip, rest_globals};
use crate::{Clip, Skeleton};

/// The share of frames allowed below the floor found from a clip: a stumble through the ground
/// in one frame of fifty does not lower it.
pub const FLOOR_PERCENTILE: f32 = 0.02;

/// Where the floor was found, to tell the user.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FloorSource {
    /// The lowest foot point over this many frames of motion.
    Motion { frames: usize },
    /// The rest pose's lowest foot point (no motion).
    RestPose,
}

/// The ground's height in the clip's own coordinates (metres, Y up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Floor {
    pub height_m: f32,
    pub source: FloorSource,
}

/// The floor of `clips` on `skeleton` (all clips together: one file, one ground), or of its rest
/// pose when there are none. `None` when no foot height is finite.
#[must_use]
pub fn find_floor(skeleton: &Skeleton, anatomy: &Anatomy, clips: &[&Clip]) -> Option<Floor> {
    let mut lows = Vec::new();
    for clip in clips {
        if clip.num_joints() != skeleton.len() || clip.frames() == 0 {
            continue;
        }
        lows.extend(lowest_foot_y(&fk_clip(skeleton, clip), anatomy));
    }
    lows.retain(|y| y.is_finite());
    if lows.is_empty() {
        let (pos, rot) = rest_globals(skeleton);
        let rest = GlobalMotion {
            num_joints: skeleton.len(),
            pos,
            rot,
        };
        let height_m = *lowest_foot_y(&rest, anatomy).first()?;
        return height_m.is_finite().then_some(Floor {
            height_m,
            source: FloorSource::RestPose,
        });
    }
    let frames = lows.len();
    let k = ((frames as f32 * FLOOR_PERCENTILE) as usize).min(frames - 1);
    let (_, &mut height_m, _) = lows.select_nth_unstable_by(k, f32::total_cmp);
    Some(Floor {
        height_m,
        source: FloorSource::Motion { frames },
    })
}

#[cfg(test)]
mod tests {
    use glam::{Quat, Vec3};

    use super::*;
    use crate::Pose;
    use crate::fixtures::test_humanoid;

    #[test]
    fn the_floor_is_where_the_feet_are_whatever_the_root_height() {
        let s = test_humanoid();
        let a = Anatomy::analyse(&s).unwrap();
        let standing = find_floor(&s, &a, &[]).unwrap();
        assert_eq!(standing.source, FloorSource::RestPose);
        // Hips at 0.9, hip to ankle 0.87: the ankle at +0.03; the foot's 0.1 m tail points
        // 0.05 down for 0.12 forward, so the toe tip is 0.038 lower, at −0.008.
        assert!((standing.height_m + 0.0085).abs() < 0.001, "{standing:?}");

        // Sunk half a metre, with one frame through the ground: the floor follows the feet and
        // ignores the one frame.
        let poses: Vec<Pose> = (0..100)
            .map(|f| Pose {
                root_pos: Vec3::new(0.0, 0.4 - if f == 50 { 1.0 } else { 0.0 }, 0.01 * f as f32),
                rot_local: vec![Quat::IDENTITY; s.len()],
            })
            .collect();
        let clip = Clip::from_poses(&poses, s.len(), 30.0).unwrap();
        let floor = find_floor(&s, &a, &[&clip]).unwrap();
        assert_eq!(floor.source, FloorSource::Motion { frames: 100 });
        assert!(
            (floor.height_m - (standing.height_m - 0.5)).abs() < 1e-4,
            "{floor:?}"
        );
    }
}
