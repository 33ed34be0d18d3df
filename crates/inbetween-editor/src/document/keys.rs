//! Edits of many keys at once, on parts of keys: the key at a frame and some of its joints (a
//! dope sheet cell). The document carries them out as one undo step each
//! ([`EditCommand::RetimeKeys`](super::EditCommand::RetimeKeys),
//! [`EditCommand::DeleteKeys`](super::EditCommand::DeleteKeys), copy and paste).

use std::collections::{BTreeMap, BTreeSet};

use inbetween_core::interp::{KeyKind, KeyMeta};

use super::EditError;
use crate::backend::{Keyframes, Pose};

/// Part of a key: the key at `frame`, and the joints of it an edit acts on (`None`: all).
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct KeyPart {
    pub frame: usize,
    pub joints: Option<Vec<usize>>,
}

/// Keys copied from the dope sheet: frames relative to the first, poses, parts and kinds, and
/// the skeleton they belong to.
#[derive(Clone, Debug, PartialEq)]
pub struct CopiedKeys {
    pub fingerprint: String,
    pub keys: Vec<(usize, Pose, Option<Vec<usize>>, KeyKind)>,
}

/// `keys` with each part moved to its new frame: a whole key moves with its type and interval
/// method; part of a key leaves the rest where it is. Parts that land on one frame (or on a key
/// there) are merged joint by joint, the moved values winning. Fails when a frame leaves the clip.
pub fn retime(keys: &Keyframes, moves: &[(KeyPart, usize)]) -> Result<Keyframes, EditError> {
    let frames = keys.frames();
    let n = keys.num_joints();
    if let Some((_, to)) = moves.iter().find(|(_, to)| *to >= frames) {
        return Err(EditError::PastTheEnd { frame: *to, frames });
    }
    // Per source frame, the joints that leave it (None: all).
    let mut leaving: BTreeMap<usize, Option<BTreeSet<usize>>> = BTreeMap::new();
    for (part, _) in moves {
        let entry = leaving.entry(part.frame).or_insert(Some(BTreeSet::new()));
        match (&part.joints, entry.as_mut()) {
            (None, _) => *entry = None,
            (Some(js), Some(set)) => set.extend(js.iter().copied()),
            (Some(_), None) => {}
        }
    }
    // What stays: (frame, pose, meta) with the leaving joints taken out.
    let mut out: BTreeMap<usize, (Pose, KeyMeta)> = BTreeMap::new();
    for ((frame, pose), meta) in keys.as_slice().iter().zip(keys.metas()) {
        let held: Vec<usize> = (0..n).filter(|&j| meta.holds(j)).collect();
        let staying: Vec<usize> = match leaving.get(frame) {
            None => held,
            Some(None) => continue,
            Some(Some(gone)) => held.into_iter().filter(|j| !gone.contains(j)).collect(),
        };
        if staying.is_empty() {
            continue;
        }
        let joints = (staying.len() < n).then_some(staying);
        out.insert(
            *frame,
            (
                pose.clone(),
                KeyMeta {
                    joints,
                    ..meta.clone()
                },
            ),
        );
    }
    // What moves, merged into what is at its new frame.
    for (part, to) in moves {
        let (Some(pose), Some(meta)) = (keys.get(part.frame), keys.meta(part.frame)) else {
            return Err(EditError::NoKey(part.frame));
        };
        let joints: Vec<usize> = part
            .joints
            .clone()
            .unwrap_or_else(|| (0..n).filter(|&j| meta.holds(j)).collect());
        match out.get_mut(to) {
            Some((there, there_meta)) => {
                for &j in &joints {
                    there.rot_local[j] = pose.rot_local[j];
                    if j == 0 {
                        there.root_pos = pose.root_pos;
                    }
                }
                if let Some(held) = there_meta.joints.as_mut() {
                    held.extend(joints.iter().copied());
                    held.sort_unstable();
                    held.dedup();
                    if held.len() == n {
                        there_meta.joints = None;
                    }
                }
            }
            None => {
                let whole = part.joints.is_none();
                out.insert(
                    *to,
                    (
                        pose.clone(),
                        KeyMeta {
                            joints: (joints.len() < n).then_some(joints),
                            kind: meta.kind,
                            method_to_next: if whole { meta.method_to_next } else { None },
                        },
                    ),
                );
            }
        }
    }
    if out.is_empty() {
        return Err(EditError::NoKeyLeft);
    }
    Ok(Keyframes::with_meta(
        frames,
        n,
        out.into_iter().map(|(f, (p, m))| (f, p, m)).collect(),
    )?)
}

/// `keys` without the parts (a key that keeps no joint goes). The last key cannot go.
pub fn delete_parts(keys: &Keyframes, parts: &[KeyPart]) -> Result<Keyframes, EditError> {
    let mut out = keys.clone();
    for part in parts {
        let gone = match &part.joints {
            None => out.remove(part.frame).map(|_| true),
            Some(js) => out.remove_joints(part.frame, js),
        };
        gone?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec3};

    fn keys() -> Keyframes {
        let pose = |a: f32| Pose {
            root_pos: Vec3::new(a, 1.0, 0.0),
            rot_local: vec![Quat::from_rotation_y(a); 4],
        };
        Keyframes::new(
            30,
            4,
            vec![(0, pose(0.0)), (10, pose(0.1)), (20, pose(0.2))],
        )
        .expect("keys")
    }

    #[test]
    fn moving_whole_keys_keeps_their_poses() {
        let k = keys();
        let moved = retime(
            &k,
            &[
                (
                    KeyPart {
                        frame: 10,
                        joints: None,
                    },
                    12,
                ),
                (
                    KeyPart {
                        frame: 20,
                        joints: None,
                    },
                    25,
                ),
            ],
        )
        .expect("retimed");
        assert_eq!(moved.key_frames(), vec![0, 12, 25]);
        assert_eq!(moved.get(12), k.get(10));
        assert_eq!(moved.get(25), k.get(20));
        // Moving onto each other's frames in one step works (a swap).
        let swapped = retime(
            &k,
            &[
                (
                    KeyPart {
                        frame: 10,
                        joints: None,
                    },
                    20,
                ),
                (
                    KeyPart {
                        frame: 20,
                        joints: None,
                    },
                    10,
                ),
            ],
        )
        .expect("swapped");
        assert_eq!(swapped.get(20), k.get(10));
        assert!(
            retime(
                &k,
                &[(
                    KeyPart {
                        frame: 10,
                        joints: None
                    },
                    99
                )]
            )
            .is_err()
        );
    }

    #[test]
    fn moving_part_of_a_key_splits_it() {
        let k = keys();
        let moved = retime(
            &k,
            &[(
                KeyPart {
                    frame: 10,
                    joints: Some(vec![2, 3]),
                },
                14,
            )],
        )
        .expect("retimed");
        assert_eq!(moved.key_frames(), vec![0, 10, 14, 20]);
        assert_eq!(moved.key_joints(10), Some(vec![0, 1]));
        assert_eq!(moved.key_joints(14), Some(vec![2, 3]));
        assert_eq!(
            moved.get(14).unwrap().rot_local[2],
            k.get(10).unwrap().rot_local[2]
        );
    }

    #[test]
    fn deleting_parts_of_keys() {
        let k = keys();
        let parts: Vec<KeyPart> = [10, 20]
            .into_iter()
            .map(|frame| KeyPart {
                frame,
                joints: None,
            })
            .collect();
        let fewer = delete_parts(&k, &parts[..1]).expect("deleted");
        assert_eq!(fewer.key_frames(), vec![0, 20]);
        let partial = delete_parts(
            &k,
            &[KeyPart {
                frame: 20,
                joints: Some(vec![1]),
            }],
        )
        .expect("deleted a joint");
        assert_eq!(partial.key_joints(20), Some(vec![0, 2, 3]));
    }
}
