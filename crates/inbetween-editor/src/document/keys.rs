//! Edits of many keys at once, on parts of keys: the key at a frame and some of its joints (a
//! dope sheet cell). The document carries them out as one undo step each
//! ([`EditCommand::RetimeKeys`](super::EditCommand::RetimeKeys),
//! [`EditCommand::DeleteKeys`](super::EditCommand::DeleteKeys), copy and paste).

use std::collections::{BTreeMap, BTreeSet};

use inbetween_core::interp::{KeyKind, KeyMeta, TangentMode};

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

/// `keys` with each part moved to its new frame: a whole key moves with its type, interval
/// method and tangents (part of a key with its joints' free tangents); part of a key leaves the rest where it is. Parts that land on one frame (or on a key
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
        // Free tangents stay with the joints they belong to.
        let free_tangents = meta
            .free_tangents
            .iter()
            .filter(|t| staying.contains(&t.channel.joint()))
            .copied()
            .collect();
        let joints = (staying.len() < n).then_some(staying);
        out.insert(
            *frame,
            (
                pose.clone(),
                KeyMeta {
                    joints,
                    free_tangents,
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
                // The moved joints bring their free tangents (the values moved win).
                there_meta
                    .free_tangents
                    .retain(|t| !joints.contains(&t.channel.joint()));
                there_meta.free_tangents.extend(
                    meta.free_tangents
                        .iter()
                        .filter(|t| joints.contains(&t.channel.joint())),
                );
                there_meta.free_tangents.sort_by_key(|t| t.channel);
            }
            None => {
                let whole = part.joints.is_none();
                out.insert(
                    *to,
                    (
                        pose.clone(),
                        KeyMeta {
                            free_tangents: meta
                                .free_tangents
                                .iter()
                                .filter(|t| joints.contains(&t.channel.joint()))
                                .copied()
                                .collect(),
                            joints: (joints.len() < n).then_some(joints),
                            kind: meta.kind,
                            method_to_next: if whole { meta.method_to_next } else { None },
                            tangent: if whole {
                                meta.tangent
                            } else {
                                TangentMode::Auto
                            },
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

/// Where a retime takes the parts of keys: the moves for [`retime`], the clip's length after it,
/// and the keys that joined a key that stays because they landed one frame from it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScaledKeys {
    pub moves: Vec<(KeyPart, usize)>,
    pub frames: usize,
    /// (the frame a key came from, the frame of the key it joined).
    pub joined: Vec<(usize, usize)>,
}

/// The parts scaled in time by `factor` about `pivot`, rounded to frames. Keys that land past
/// the end lengthen the clip (slowing a motion down makes it longer); a key that lands one frame
/// from a key that stays joins that key, so a retime never leaves two keys a frame apart that
/// were not. Fails for a factor that is not a positive number and for a key that would land
/// before frame 0.
pub fn scale(
    keys: &Keyframes,
    parts: &[KeyPart],
    pivot: usize,
    factor: f32,
) -> Result<ScaledKeys, EditError> {
    if !(factor.is_finite() && factor > 0.0) {
        return Err(EditError::RetimeFactor(factor));
    }
    let whole_moves: BTreeSet<usize> = parts
        .iter()
        .filter(|p| p.joints.is_none())
        .map(|p| p.frame)
        .collect();
    let staying: BTreeSet<usize> = keys
        .key_frames()
        .into_iter()
        .filter(|f| !whole_moves.contains(f))
        .collect();
    let mut moves = Vec::with_capacity(parts.len());
    let mut joined = Vec::new();
    let mut frames = keys.frames();
    for part in parts {
        let to = pivot as f64 + (part.frame as f64 - pivot as f64) * f64::from(factor);
        let to = to.round();
        if to < 0.0 {
            return Err(EditError::RetimeBeforeStart {
                frame: part.frame,
                to: to as i64,
            });
        }
        let mut to = to as usize;
        if !staying.contains(&to) {
            let beside = [to.checked_sub(1), to.checked_add(1)]
                .into_iter()
                .flatten()
                .find(|f| staying.contains(f));
            if let Some(f) = beside {
                joined.push((part.frame, f));
                to = f;
            }
        }
        frames = frames.max(to + 1);
        moves.push((part.clone(), to));
    }
    Ok(ScaledKeys {
        moves,
        frames,
        joined,
    })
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
    fn retimed_keys_take_their_tangents_along() {
        use inbetween_core::interp::{FreeTangent, TangentChannel};
        let mut k = keys();
        k.set_tangent_mode(10, TangentMode::Flat).expect("key");
        for j in [1, 2] {
            k.set_free_tangent(
                10,
                FreeTangent {
                    channel: TangentChannel::Rotation(j),
                    velocity: Vec3::X * j as f32,
                },
            )
            .expect("held");
        }
        let part = |frame, joints| KeyPart { frame, joints };
        // The whole key: mode and free tangents go with it.
        let moved = retime(&k, &[(part(10, None), 12)]).expect("in range");
        assert_eq!(moved.meta(12).map(|m| m.tangent), Some(TangentMode::Flat));
        assert_eq!(moved.meta(12).map(|m| m.free_tangents.len()), Some(2));
        // Joint 2 alone: its free tangent goes, joint 1's stays with the key left behind.
        let moved = retime(&k, &[(part(10, Some(vec![2])), 14)]).expect("in range");
        let (stay, went) = (moved.meta(10).expect("key"), moved.meta(14).expect("key"));
        assert_eq!(stay.tangent, TangentMode::Flat);
        assert_eq!(
            stay.free_tangent(TangentChannel::Rotation(1)),
            Some(Vec3::X)
        );
        assert_eq!(stay.free_tangent(TangentChannel::Rotation(2)), None);
        assert_eq!(
            went.free_tangent(TangentChannel::Rotation(2)),
            Some(Vec3::X * 2.0)
        );
        assert_eq!(
            went.tangent,
            TangentMode::Auto,
            "a part does not take the key's mode"
        );
        // Joint 2 onto the key at 20: it brings its tangent there.
        let moved = retime(&k, &[(part(10, Some(vec![2])), 20)]).expect("in range");
        let there = moved.meta(20).expect("key");
        assert_eq!(
            there.free_tangent(TangentChannel::Rotation(2)),
            Some(Vec3::X * 2.0)
        );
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

    fn whole(frame: usize) -> KeyPart {
        KeyPart {
            frame,
            joints: None,
        }
    }

    #[test]
    fn a_retime_past_the_end_lengthens_the_clip() {
        // Keys 0, 10, 20 of 30 frames, the last two ×2 about frame 0: 20 and 40.
        let scaled = scale(&keys(), &[whole(10), whole(20)], 0, 2.0).expect("scaled");
        assert_eq!(scaled.moves, vec![(whole(10), 20), (whole(20), 40)]);
        assert_eq!(scaled.frames, 41);
        assert!(scaled.joined.is_empty());
    }

    #[test]
    fn a_key_landing_a_frame_from_a_key_that_stays_joins_it() {
        // 10 ×2 about 1 lands at 19, a frame from the key at 20 that stays: it joins that key.
        let scaled = scale(&keys(), &[whole(10)], 1, 2.0).expect("scaled");
        assert_eq!(scaled.moves, vec![(whole(10), 20)]);
        assert_eq!(scaled.joined, vec![(10, 20)]);
        assert_eq!(scaled.frames, 30);
    }

    #[test]
    fn a_retime_before_the_start_or_by_nothing_is_refused() {
        assert_eq!(
            scale(&keys(), &[whole(0)], 10, 2.0),
            Err(EditError::RetimeBeforeStart { frame: 0, to: -10 })
        );
        assert!(matches!(
            scale(&keys(), &[whole(10)], 0, f32::NAN),
            Err(EditError::RetimeFactor(_))
        ));
        assert!(matches!(
            scale(&keys(), &[whole(10)], 0, 0.0),
            Err(EditError::RetimeFactor(_))
        ));
    }
}
