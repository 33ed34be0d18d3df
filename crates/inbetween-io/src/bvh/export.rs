//! [`Skeleton`] + [`Clip`] → BVH text. Channels are chosen per joint first (the imported layout
//! where the motion fits it, else ZXY-style defaults), Euler angles are extracted in f64, and the
//! hierarchy is written depth-first with every frame on one line.

use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::Path;

use glam::{DQuat, Vec3};

use super::{Axis, BvhError, BvhExportOptions, Channel, ChannelLayout, RotationOrder};
use inbetween_core::clip::ClipError;
use inbetween_core::{Clip, Skeleton};

/// An appended rotation axis whose angle stays below this (degrees) in every frame is left out,
/// so that one- and two-axis joints keep their layout: 1e-4° moves a 1 m bone by under 2 µm.
const DROP_ANGLE_DEG: f64 = 1e-4;

/// Frame time written when there is no clip to take it from.
const DEFAULT_FRAME_TIME_SECS: f64 = 1.0 / 30.0;

/// Writes a skeleton and its motion (`None`: the rest pose only, zero frames) as BVH text.
///
/// Joints are written depth-first from the root (the skeleton's own order for any skeleton that
/// came from BVH). Names are made BVH-safe: whitespace and braces become `_`, and a name that
/// would collide gets a numeric suffix. A clip for another number of joints is left out (zero
/// frames); [`save_bvh`] refuses it instead.
#[must_use]
pub fn write_bvh(skeleton: &Skeleton, clip: Option<&Clip>, opts: &BvhExportOptions) -> String {
    let clip = clip.filter(|c| c.num_joints() == skeleton.len());
    let order = depth_first(skeleton);
    let plans: Vec<JointPlan> = (0..skeleton.len())
        .map(|j| JointPlan::new(skeleton, clip, j, opts))
        .collect();
    let units_per_metre = if opts.metres_per_unit.is_finite() && opts.metres_per_unit > 0.0 {
        1.0 / opts.metres_per_unit
    } else {
        1.0
    };

    let frames = clip.map_or(0, Clip::frames);
    let values_per_frame: usize = plans.iter().map(|p| p.channels.len()).sum();
    let mut out = String::with_capacity(4096 + frames * values_per_frame * 11);
    out.push_str("HIERARCHY\n");
    write_hierarchy(&mut out, skeleton, &order, &plans, units_per_metre);

    let frame_time_secs = opts
        .frame_time_secs
        .filter(|t| t.is_finite() && *t > 0.0)
        .or_else(|| clip.map(|c| 1.0 / f64::from(c.fps())))
        .filter(|t| t.is_finite() && *t > 0.0)
        .unwrap_or(DEFAULT_FRAME_TIME_SECS);
    let _ = writeln!(out, "MOTION\nFrames: {frames}");
    out.push_str("Frame Time: ");
    push_frame_time(&mut out, frame_time_secs);
    out.push('\n');

    if let Some(clip) = clip {
        for t in 0..clip.frames() {
            let mut first = true;
            for &j in &order {
                let plan = &plans[j];
                let position = joint_position(skeleton, clip, j, t);
                for channel in &plan.channels {
                    if !first {
                        out.push(' ');
                    }
                    first = false;
                    match *channel {
                        Channel::Position(axis) => {
                            push_number(
                                &mut out,
                                f64::from(position[axis.index()]) * units_per_metre,
                                6,
                            );
                        }
                        Channel::Rotation(axis) => {
                            let angle = plan.angle_deg(t, axis);
                            push_number(&mut out, angle, 6);
                        }
                    }
                }
            }
            out.push('\n');
        }
    }
    out
}

/// Writes BVH to `path` atomically: a temporary file next to it, then a rename, so that a reader
/// never sees half a file and a failed write leaves the old file in place.
pub fn save_bvh(
    path: &Path,
    skeleton: &Skeleton,
    clip: Option<&Clip>,
    opts: &BvhExportOptions,
) -> Result<(), BvhError> {
    let file = path.display().to_string();
    let io = |source| BvhError::Io {
        file: file.clone(),
        source,
    };
    if let Some(c) = clip.filter(|c| c.num_joints() != skeleton.len()) {
        let source = ClipError::WrongLength {
            what: "clip joints",
            expected: skeleton.len(),
            got: c.num_joints(),
        };
        return Err(BvhError::Clip { file, source });
    }
    let text = write_bvh(skeleton, clip, opts);
    crate::write_atomic(path, text.as_bytes()).map_err(io)
}

/// The position a joint's position channels write in frame `t`: the root's world position, or
/// a joint's animated offset.
fn joint_position(skeleton: &Skeleton, clip: &Clip, joint: usize, t: usize) -> Vec3 {
    if joint == 0 {
        clip.root_positions()
            .get(t)
            .copied()
            .unwrap_or(skeleton.joint(0).offset)
    } else {
        clip.frame_offsets(t)
            .and_then(|o| o.get(joint).copied())
            .unwrap_or(skeleton.joint(joint).offset)
    }
}

/// Tabs of indentation at most: deeper joints indent no further, so that the text stays linear
/// in the number of joints (BVH readers ignore the indentation).
const MAX_INDENT: usize = 32;

/// Joint indices, depth-first from the root, children in skeleton order.
fn depth_first(skeleton: &Skeleton) -> Vec<usize> {
    let mut order = Vec::with_capacity(skeleton.len());
    let mut stack = vec![0_usize];
    while let Some(j) = stack.pop() {
        order.push(j);
        stack.extend(skeleton.children(j).iter().rev());
    }
    order
}

/// Channels of one joint and its Euler angles over the clip.
struct JointPlan {
    channels: Vec<Channel>,
    /// Where each axis (by index) sits in the extraction order of `angles_deg`.
    slot_of_axis: [usize; 3],
    /// `frames` triples of degrees, in `axes` order.
    angles_deg: Vec<[f64; 3]>,
}

impl JointPlan {
    fn new(
        skeleton: &Skeleton,
        clip: Option<&Clip>,
        joint: usize,
        opts: &BvhExportOptions,
    ) -> Self {
        let listed = opts
            .layout
            .as_ref()
            .filter(|l: &&ChannelLayout| l.joints.len() == skeleton.len())
            .and_then(|l| l.joints.get(joint));

        let (axes, kept_listed) = rotation_axes(listed, opts);
        let order = RotationOrder::from_axes(axes).unwrap_or_default();
        let angles_deg = euler_angles_deg(clip, joint, order);
        let rot_axes: Vec<Axis> = (0..3)
            .filter(|&k| k < kept_listed || angles_deg.iter().any(|a| a[k].abs() >= DROP_ANGLE_DEG))
            .map(|k| axes[k])
            .collect();
        let channels = position_channels(skeleton, clip, joint, listed);

        // Keep the listed interleaving where the channel set is unchanged. `planned` has no
        // duplicates, so equal lengths and every planned channel listed make a permutation (a
        // listed `Xrotation Xrotation` does not pass for `Yposition Xrotation`).
        let rotations = rot_axes.iter().map(|&a| Channel::Rotation(a));
        let planned: Vec<Channel> = channels.iter().copied().chain(rotations).collect();
        let channels = match listed {
            Some(cs) if cs.len() == planned.len() && planned.iter().all(|c| cs.contains(c)) => {
                cs.clone()
            }
            _ => planned,
        };
        let mut slot_of_axis = [0; 3];
        for (k, a) in axes.iter().enumerate() {
            slot_of_axis[a.index()] = k;
        }
        Self {
            channels,
            slot_of_axis,
            angles_deg,
        }
    }

    fn angle_deg(&self, frame: usize, axis: Axis) -> f64 {
        self.angles_deg
            .get(frame)
            .map_or(0.0, |a| a[self.slot_of_axis[axis.index()]])
    }
}

/// Rotation axes in extraction order and how many of them were listed: the listed axes first,
/// completed to three in the default order; axes that were not listed are written only where the
/// motion needs them.
fn rotation_axes(listed: Option<&Vec<Channel>>, opts: &BvhExportOptions) -> ([Axis; 3], usize) {
    let listed_rot: Vec<Axis> = listed
        .map(|cs| {
            cs.iter()
                .filter_map(|c| {
                    if let Channel::Rotation(a) = c {
                        Some(*a)
                    } else {
                        None
                    }
                })
                .collect()
        })
        .unwrap_or_default();
    let distinct = listed_rot
        .iter()
        .enumerate()
        .all(|(i, a)| !listed_rot[..i].contains(a));
    if listed.is_some() && distinct && listed_rot.len() <= 3 {
        let mut axes = listed_rot.clone();
        axes.extend(
            opts.rotation_order
                .axes()
                .into_iter()
                .filter(|a| !listed_rot.contains(a)),
        );
        ([axes[0], axes[1], axes[2]], listed_rot.len())
    } else {
        (opts.rotation_order.axes(), 3)
    }
}

/// The joint's rotation in every frame of the clip as Euler angles in `order`, degrees (none
/// without a clip).
fn euler_angles_deg(clip: Option<&Clip>, joint: usize, order: RotationOrder) -> Vec<[f64; 3]> {
    clip.map_or_else(Vec::new, |c| {
        (0..c.frames())
            .map(|t| {
                let q = c.frame_rotations(t).get(joint).copied().unwrap_or_default();
                let q = DQuat::from_xyzw(
                    f64::from(q.x),
                    f64::from(q.y),
                    f64::from(q.z),
                    f64::from(q.w),
                );
                let q = if q.length_squared() > 0.0 {
                    q.normalize()
                } else {
                    DQuat::IDENTITY
                };
                let (a, b, c) = q.to_euler(order.glam());
                [a.to_degrees(), b.to_degrees(), c.to_degrees()]
            })
            .collect()
    })
}

/// Position channels, in axis order: the listed channels, plus whatever component the motion
/// moves that they lack. Without a layout the root always gets all three.
fn position_channels(
    skeleton: &Skeleton,
    clip: Option<&Clip>,
    joint: usize,
    listed: Option<&Vec<Channel>>,
) -> Vec<Channel> {
    let mut channels: Vec<Channel> = match listed {
        Some(cs) => cs
            .iter()
            .filter(|c| matches!(c, Channel::Position(_)))
            .copied()
            .collect(),
        None if joint == 0 => Axis::ALL.map(Channel::Position).to_vec(),
        None => Vec::new(),
    };
    let rest = skeleton.joint(joint).offset;
    for axis in Axis::ALL {
        let has = channels.contains(&Channel::Position(axis));
        let moves = clip.is_some_and(|c| {
            (0..c.frames())
                .any(|t| joint_position(skeleton, c, joint, t)[axis.index()] != rest[axis.index()])
        });
        if moves && !has {
            channels.push(Channel::Position(axis));
        }
    }
    channels.sort_by_key(|c| {
        if let Channel::Position(a) = c {
            a.index()
        } else {
            3
        }
    });
    channels
}

/// BVH-safe, unique names (whitespace and braces would split or end a name when read back).
fn safe_names(skeleton: &Skeleton) -> Vec<String> {
    let mut used = HashSet::new();
    skeleton
        .joints()
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let mut base: String = j
                .name
                .chars()
                .map(|c| {
                    if c.is_whitespace() || c == '{' || c == '}' {
                        '_'
                    } else {
                        c
                    }
                })
                .collect();
            if base.is_empty() {
                base = format!("joint{i}");
            }
            let mut name = base.clone();
            let mut k = 2;
            while !used.insert(name.clone()) {
                name = format!("{base}_{k}");
                k += 1;
            }
            name
        })
        .collect()
}

fn write_hierarchy(
    out: &mut String,
    skeleton: &Skeleton,
    order: &[usize],
    plans: &[JointPlan],
    units_per_metre: f64,
) {
    let names = safe_names(skeleton);
    let depths = skeleton.depths();
    let indent = |out: &mut String, depth: usize| {
        out.extend(std::iter::repeat_n('\t', depth.min(MAX_INDENT)))
    };
    let push_vec3 = |out: &mut String, v: Vec3| {
        for c in v.to_array() {
            out.push(' ');
            push_number(out, f64::from(c) * units_per_metre, 6);
        }
    };
    // Blocks close when the walk leaves a subtree: before a joint at depth d, close everything
    // deeper than or at d.
    let mut open: Vec<usize> = Vec::new();
    let close = |out: &mut String, open: &mut Vec<usize>, down_to: usize| {
        while let Some(&j) = open.last() {
            if depths[j] < down_to {
                break;
            }
            open.pop();
            write_end_site(out, skeleton, j, depths[j] + 1, &push_vec3);
            indent(out, depths[j]);
            out.push_str("}\n");
        }
    };
    for &j in order {
        let depth = depths[j];
        close(out, &mut open, depth);
        indent(out, depth);
        out.push_str(if j == 0 { "ROOT " } else { "JOINT " });
        out.push_str(&names[j]);
        out.push('\n');
        indent(out, depth);
        out.push_str("{\n");
        indent(out, depth + 1);
        out.push_str("OFFSET");
        push_vec3(out, skeleton.joint(j).offset);
        out.push('\n');
        let channels = &plans[j].channels;
        if !channels.is_empty() {
            indent(out, depth + 1);
            let _ = write!(out, "CHANNELS {}", channels.len());
            for c in channels {
                let _ = write!(out, " {c}");
            }
            out.push('\n');
        }
        open.push(j);
    }
    close(out, &mut open, 0);
}

/// The End Site of a joint: its own, or for a leaf a short tip continuing its bone.
fn write_end_site(
    out: &mut String,
    skeleton: &Skeleton,
    joint: usize,
    depth: usize,
    push_vec3: &dyn Fn(&mut String, Vec3),
) {
    let tip = skeleton.joint(joint).end_site.or_else(|| {
        skeleton.children(joint).is_empty().then(|| {
            let offset = skeleton.joint(joint).offset;
            let dir = offset.try_normalize().unwrap_or(Vec3::Y);
            // A quarter of the bone, at least 2 cm and at most 10 cm.
            dir * (0.25 * offset.length()).clamp(0.02, 0.1)
        })
    });
    let Some(tip) = tip else { return };
    let indent =
        |out: &mut String, d: usize| out.extend(std::iter::repeat_n('\t', d.min(MAX_INDENT)));
    indent(out, depth);
    out.push_str("End Site\n");
    indent(out, depth);
    out.push_str("{\n");
    indent(out, depth + 1);
    out.push_str("OFFSET");
    push_vec3(out, tip);
    out.push('\n');
    indent(out, depth);
    out.push_str("}\n");
}

/// Appends a frame time: ten decimals where they hold it to 1e-9 relative (`0.0083333`), else
/// every digit, so that a tiny frame time never becomes `0`.
fn push_frame_time(out: &mut String, secs: f64) {
    let start = out.len();
    push_number(out, secs, 10);
    let written = out[start..].parse::<f64>().unwrap_or(0.0);
    if (written - secs).abs() > 1e-9 * secs {
        out.truncate(start);
        let _ = write!(out, "{secs}");
    }
}

/// Appends `value` with `decimals` fixed decimals, trailing zeros trimmed, and no `-0`.
fn push_number(out: &mut String, value: f64, decimals: usize) {
    let start = out.len();
    let _ = write!(out, "{value:.decimals$}");
    let bytes = &out.as_bytes()[start..];
    if bytes.contains(&b'.') {
        let mut len = bytes.len();
        while len > 1 && bytes[len - 1] == b'0' {
            len -= 1;
        }
        if bytes[len - 1] == b'.' {
            len -= 1;
        }
        out.truncate(start + len);
    }
    if out.as_bytes()[start..] == *b"-0" {
        out.truncate(start);
        out.push('0');
    }
}
