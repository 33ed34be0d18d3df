//! The editor's one doorway into the motion core and `io`: every type and function the editor
//! uses from them is named here, so that a change below is a change of one line here.
//!
//! `core::interp` (keyframes and the baselines) has not landed on this branch yet; until it does,
//! [`pending`] stands in with the same signatures and a "hold the previous key" fill, so the
//! editor builds and runs. When it lands, the `pub use pending::…` line becomes
//! `pub use crate::core::interp::…` and [`pending`] goes.

pub use crate::core::kinematics::{GlobalMotion, fk_clip};
pub use crate::core::pointcloud::{PointCloudError, PointDraws, sample_frame};
pub use crate::core::{Anatomy, BodyGroup, Clip, Pose, Skeleton};
pub use crate::io::{LoadOptions, Motion, load_motion};

pub use pending::{InterpError, Interpolator, KeyError, Keyframes, baseline};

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

/// The interpolators offered in the fill menu, by their names.
pub const INTERPOLATORS: [&str; 2] = ["lerp", "cubic"];

/// Stand-in for `core::interp` until it lands (same names and signatures).
pub mod pending {
    use thiserror::Error;

    use crate::core::{Clip, Pose, Skeleton};

    #[derive(Debug, Error, PartialEq, Eq)]
    pub enum KeyError {
        #[error("a keyframe set needs at least one key")]
        Empty,
        #[error("key frame {frame} is outside a clip of {frames} frames")]
        OutOfRange { frame: usize, frames: usize },
        #[error("frame {frame} already holds a key")]
        Occupied { frame: usize },
        #[error("there is no key at frame {frame}")]
        NoKeyAt { frame: usize },
        #[error("the key at frame {frame} is the only one and cannot be removed")]
        LastKey { frame: usize },
    }

    #[derive(Debug, Error, PartialEq)]
    pub enum InterpError {
        #[error("the keyframes have {keys} joints but the skeleton has {skeleton}")]
        JointCountMismatch { keys: usize, skeleton: usize },
        #[error("could not build the filled clip: {0}")]
        Clip(#[from] crate::core::clip::ClipError),
    }

    #[derive(Clone, Debug, PartialEq)]
    pub struct Keyframes {
        frames: usize,
        num_joints: usize,
        keys: Vec<(usize, Pose)>,
    }

    impl Keyframes {
        pub fn new(
            frames: usize,
            num_joints: usize,
            mut keys: Vec<(usize, Pose)>,
        ) -> Result<Self, KeyError> {
            if keys.is_empty() {
                return Err(KeyError::Empty);
            }
            keys.sort_by_key(|k| k.0);
            if let Some(k) = keys.iter().find(|k| k.0 >= frames) {
                return Err(KeyError::OutOfRange { frame: k.0, frames });
            }
            if let Some(w) = keys.windows(2).find(|w| w[0].0 == w[1].0) {
                return Err(KeyError::Occupied { frame: w[0].0 });
            }
            Ok(Self {
                frames,
                num_joints,
                keys,
            })
        }
        #[must_use]
        pub fn frames(&self) -> usize {
            self.frames
        }
        #[must_use]
        pub fn num_joints(&self) -> usize {
            self.num_joints
        }
        #[must_use]
        pub fn len(&self) -> usize {
            self.keys.len()
        }
        #[must_use]
        pub fn is_empty(&self) -> bool {
            self.keys.is_empty()
        }
        pub fn iter(&self) -> impl ExactSizeIterator<Item = (usize, &Pose)> + '_ {
            self.keys.iter().map(|(f, p)| (*f, p))
        }
        #[must_use]
        pub fn key_frames(&self) -> Vec<usize> {
            self.keys.iter().map(|k| k.0).collect()
        }
        #[must_use]
        pub fn last_frame(&self) -> usize {
            self.keys.last().map_or(0, |k| k.0)
        }
        #[must_use]
        pub fn get(&self, frame: usize) -> Option<&Pose> {
            self.position(frame).ok().map(|i| &self.keys[i].1)
        }
        #[must_use]
        pub fn contains(&self, frame: usize) -> bool {
            self.position(frame).is_ok()
        }
        pub fn insert(&mut self, frame: usize, pose: Pose) -> Result<Option<Pose>, KeyError> {
            if frame >= self.frames {
                return Err(KeyError::OutOfRange {
                    frame,
                    frames: self.frames,
                });
            }
            match self.position(frame) {
                Ok(i) => Ok(Some(std::mem::replace(&mut self.keys[i].1, pose))),
                Err(i) => {
                    self.keys.insert(i, (frame, pose));
                    Ok(None)
                }
            }
        }
        pub fn remove(&mut self, frame: usize) -> Result<Pose, KeyError> {
            let i = self
                .position(frame)
                .map_err(|_| KeyError::NoKeyAt { frame })?;
            if self.keys.len() == 1 {
                return Err(KeyError::LastKey { frame });
            }
            Ok(self.keys.remove(i).1)
        }
        pub fn move_key(&mut self, from: usize, to: usize) -> Result<(), KeyError> {
            let i = self
                .position(from)
                .map_err(|_| KeyError::NoKeyAt { frame: from })?;
            if from == to {
                return Ok(());
            }
            if to >= self.frames {
                return Err(KeyError::OutOfRange {
                    frame: to,
                    frames: self.frames,
                });
            }
            if self.contains(to) {
                return Err(KeyError::Occupied { frame: to });
            }
            let (_, pose) = self.keys.remove(i);
            let j = self.position(to).unwrap_or_else(|j| j);
            self.keys.insert(j, (to, pose));
            Ok(())
        }
        pub fn set_frames(&mut self, frames: usize) -> Result<(), KeyError> {
            let last = self.last_frame();
            if last >= frames {
                return Err(KeyError::OutOfRange {
                    frame: last,
                    frames,
                });
            }
            self.frames = frames;
            Ok(())
        }
        fn position(&self, frame: usize) -> Result<usize, usize> {
            self.keys.binary_search_by_key(&frame, |(f, _)| *f)
        }
    }

    pub trait Interpolator: Send + Sync {
        fn name(&self) -> &str;
        fn fill(
            &self,
            skeleton: &Skeleton,
            keys: &Keyframes,
            frames: usize,
            fps: f32,
        ) -> Result<Clip, InterpError>;
    }

    /// Holds each key until the next one: a placeholder, not an in-betweener.
    struct Hold(&'static str);

    impl Interpolator for Hold {
        fn name(&self) -> &str {
            self.0
        }
        fn fill(
            &self,
            skeleton: &Skeleton,
            keys: &Keyframes,
            frames: usize,
            fps: f32,
        ) -> Result<Clip, InterpError> {
            if keys.num_joints() != skeleton.len() {
                return Err(InterpError::JointCountMismatch {
                    keys: keys.num_joints(),
                    skeleton: skeleton.len(),
                });
            }
            let poses: Vec<Pose> = (0..frames)
                .map(|t| {
                    keys.keys
                        .iter()
                        .rev()
                        .find(|k| k.0 <= t)
                        .unwrap_or(&keys.keys[0])
                        .1
                        .clone()
                })
                .collect();
            Ok(Clip::from_poses(&poses, skeleton.len(), fps)?)
        }
    }

    #[must_use]
    pub fn baseline(name: &str) -> Option<Box<dyn Interpolator>> {
        match name {
            "lerp" => Some(Box::new(Hold("lerp"))),
            "cubic" => Some(Box::new(Hold("cubic"))),
            _ => None,
        }
    }
}
