//! The editor's one doorway into the motion core and `io`: every type and function the editor
//! uses from them is named here, so that a change below is a change of one line here.

pub use inbetween_core::anatomy::subtree;
pub use inbetween_core::kinematics::{GlobalMotion, fk_clip, rest_globals};
pub use inbetween_core::pointcloud::{PointCloudError, PointDraws, sample_frame};
pub use inbetween_core::{Anatomy, BodyGroup, Clip, Pose, Skeleton};
pub use inbetween_io::gltf::{CharacterMesh, MAX_SKIN_JOINTS, skinning_matrices};
pub use inbetween_io::{FloorPlacement, LoadOptions, Motion, Origin, load_motion, save_motion};

pub use inbetween_core::interp::{KeyError, Keyframes};

/// FK of one pose: global joint positions and rotations.
#[must_use]
pub fn fk_local_frame(skeleton: &Skeleton, pose: &Pose) -> (Vec<glam::Vec3>, Vec<glam::Quat>) {
    let n = skeleton.len();
    let mut pos = vec![glam::Vec3::ZERO; n];
    let mut rot = vec![glam::Quat::IDENTITY; n];
    if pose.rot_local.len() == n {
        inbetween_core::kinematics::fk_local(
            skeleton,
            pose.root_pos,
            &pose.rot_local,
            None,
            &mut pos,
            &mut rot,
        );
    }
    (pos, rot)
}

pub use inbetween_learn::stage2::{Pcmrl, store as model_store};

pub use inbetween_core::interp::FillMethod;
