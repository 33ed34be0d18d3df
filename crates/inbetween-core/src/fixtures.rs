//! Small skeletons for tests and examples in every crate of the workspace.

use glam::Vec3;

use crate::{Joint, Skeleton};

/// A small humanoid used by tests across the workspace: 17 joints, metres, Y up, +Z forward.
pub fn test_humanoid() -> Skeleton {
    let j = |name: &str, parent: Option<usize>, offset: [f32; 3]| Joint {
        name: name.to_string(),
        parent,
        offset: Vec3::from_array(offset),
        end_site: None,
    };
    let mut joints = vec![
        j("Hips", None, [0.0, 0.9, 0.0]),
        j("Spine", Some(0), [0.0, 0.1, 0.0]),
        j("Chest", Some(1), [0.0, 0.25, 0.0]),
        j("Neck", Some(2), [0.0, 0.2, 0.0]),
        j("Head", Some(3), [0.0, 0.1, 0.0]),
        j("LeftArm", Some(2), [0.18, 0.15, 0.0]),
        j("LeftForeArm", Some(5), [0.28, 0.0, 0.0]),
        j("LeftHand", Some(6), [0.25, 0.0, 0.0]),
        j("RightArm", Some(2), [-0.18, 0.15, 0.0]),
        j("RightForeArm", Some(8), [-0.28, 0.0, 0.0]),
        j("RightHand", Some(9), [-0.25, 0.0, 0.0]),
        j("LeftUpLeg", Some(0), [0.1, -0.05, 0.0]),
        j("LeftLeg", Some(11), [0.0, -0.42, 0.0]),
        j("LeftFoot", Some(12), [0.0, -0.4, 0.0]),
    ];
    joints[4].end_site = Some(Vec3::new(0.0, 0.2, 0.0));
    joints[7].end_site = Some(Vec3::new(0.08, 0.0, 0.0));
    joints[10].end_site = Some(Vec3::new(-0.08, 0.0, 0.0));
    joints[13].end_site = Some(Vec3::new(0.0, -0.05, 0.12));
    joints.push(j("RightUpLeg", Some(0), [-0.1, -0.05, 0.0]));
    joints.push(j("RightLeg", Some(14), [0.0, -0.42, 0.0]));
    joints.push(j("RightFoot", Some(15), [0.0, -0.4, 0.0]));
    joints[16].end_site = Some(Vec3::new(0.0, -0.05, 0.12));
    Skeleton::new(joints).expect("test humanoid is valid")
}
