//! The editor's one doorway into the motion core and `io`: every type and function the editor
//! uses from them is named here, so that a change below is a change of one line here.

pub use crate::core::kinematics::{GlobalMotion, fk_clip, rest_globals};
pub use crate::core::pointcloud::{PointCloudError, PointDraws, sample_frame};
pub use crate::core::{Anatomy, BodyGroup, Clip, Pose, Skeleton};
pub use crate::io::gltf::{CharacterMesh, MAX_SKIN_JOINTS, skinning_matrices};
pub use crate::io::{LoadOptions, Motion, Origin, load_motion, save_motion};

pub use crate::core::interp::{KeyError, Keyframes, baseline};

/// FK of one pose: global joint positions and rotations.
#[must_use]
pub fn fk_local_frame(skeleton: &Skeleton, pose: &Pose) -> (Vec<glam::Vec3>, Vec<glam::Quat>) {
    let n = skeleton.len();
    let mut pos = vec![glam::Vec3::ZERO; n];
    let mut rot = vec![glam::Quat::IDENTITY; n];
    if pose.rot_local.len() == n {
        crate::core::kinematics::fk_local(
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

pub use crate::learn::stage2::store::BLEND_WORK_DIR;
pub use crate::learn::stage2::{InbetweenConfig, MEMBERS_DIR, Pcmrl, store as model_store};

/// The baselines offered in the fill menu, by their names (the learned `pcmrl` comes first
/// when a model fits the skeleton).
pub const BASELINES: [&str; 2] = ["lerp", "cubic"];
/// The learned in-betweener's name.
pub const LEARNED: &str = "pcmrl";
