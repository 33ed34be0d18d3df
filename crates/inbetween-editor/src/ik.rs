//! Posing by IK: a handle on each hand, foot (ankle) and the head, and one on the hips.
//!
//! Dragging a hand or foot solves its limb with two-bone IK ([`inbetween_core::limb_ik`]): a foot
//! slides on the level it stands on (the ground, for a planted foot), a hand moves in the view
//! plane; the knee or elbow stays in its bend plane, which the pole handle of the selected limb
//! swings. The head pulls the spine along (FABRIK from the hips). The hips move in the view plane
//! and the feet on the ground stay where they are. Each drag is one undo step and keys the
//! playhead, as the rotate gizmo does.
//!
//! [`handles`] and [`solve`] are plain functions of the skeleton and a pose, for tests and the
//! document; [`ik_input`] and [`draw_ik`] are the viewport's part.

use eframe::egui::{self, Color32, Pos2, Rect, Response, Stroke};
use glam::Vec3;

use inbetween_core::limb_ik::{LimbChain, current_pole, move_root_keep, solve_chain, solve_limb};

use crate::backend::{Anatomy, Pose, Skeleton, fk_local_frame};
use crate::camera::OrbitCamera;
use crate::document::{Document, EditCommand};
use crate::viewport::FramePose;

/// How close (points) the pointer must be to a handle to take it.
const HIT_PT: f32 = 9.0;
/// Half the side of a handle's square, points.
const HANDLE_PT: f32 = 5.5;
/// A foot whose ankle is this low (metres) stands on the ground: it stays put when the hips move,
/// and a drag slides it over the ground.
pub const ON_GROUND_M: f32 = 0.15;
/// FABRIK passes for the head.
const CHAIN_ITERATIONS: usize = 12;
const HANDLE_COLOR: Color32 = Color32::from_rgb(255, 200, 60);
const POLE_COLOR: Color32 = Color32::from_rgb(200, 140, 255);

/// What a handle moves.
#[derive(Clone, Debug, PartialEq)]
pub enum IkKind {
    /// A hand or a foot: two-bone IK of its limb.
    Limb { chain: LimbChain, foot: bool },
    /// The head: FABRIK along the spine from the hips.
    Head { chain: Vec<usize> },
    /// The whole body, by its root position.
    Hips,
}

/// One IK handle.
#[derive(Clone, Debug, PartialEq)]
pub struct IkHandle {
    /// The joint the handle sits on (and that reaches for the target).
    pub joint: usize,
    pub kind: IkKind,
    pub label: &'static str,
}

/// The handles of a body: hands, feet (at the ankles), head and hips; those whose limb the
/// skeleton lacks are left out.
#[must_use]
pub fn handles(skeleton: &Skeleton, anatomy: &Anatomy) -> Vec<IkHandle> {
    let limbs = &anatomy.limbs;
    let mut out = Vec::new();
    // The anatomy's own limb joints (twist and helper bones already left out of them).
    for (limb, foot, label) in [
        (limbs.left_arm, false, "left hand"),
        (limbs.right_arm, false, "right hand"),
        (limbs.left_leg, true, "left foot"),
        (limbs.right_leg, true, "right foot"),
    ] {
        let chain = LimbChain {
            upper: limb.upper,
            lower: limb.lower,
            end: limb.end,
        };
        let n = skeleton.len();
        let distinct = chain.upper != chain.lower && chain.lower != chain.end;
        if distinct && chain.upper < n && chain.lower < n && chain.end < n {
            out.push(IkHandle {
                joint: chain.end,
                kind: IkKind::Limb { chain, foot },
                label,
            });
        }
    }
    // The spine from the pelvis (or the chain's start) to the head.
    let spine = &anatomy.spine_chain;
    let from = spine.iter().position(|&j| j == anatomy.pelvis).unwrap_or(0);
    let chain: Vec<usize> = spine[from..].to_vec();
    if chain.len() >= 3 {
        out.push(IkHandle {
            joint: anatomy.head,
            kind: IkKind::Head { chain },
            label: "head",
        });
    }
    out.push(IkHandle {
        joint: anatomy.pelvis.min(skeleton.len().saturating_sub(1)),
        kind: IkKind::Hips,
        label: "hips",
    });
    out
}

/// The feet that stand on the ground in `pose`, with where their ankles are: what a hips drag
/// keeps in place.
#[must_use]
pub fn planted_feet(
    skeleton: &Skeleton,
    handles: &[IkHandle],
    pose: &Pose,
) -> Vec<(LimbChain, Vec3)> {
    let (pos, _) = fk_local_frame(skeleton, pose);
    handles
        .iter()
        .filter_map(|h| match h.kind {
            IkKind::Limb { chain, foot: true } if pos[chain.end].y < ON_GROUND_M => {
                Some((chain, pos[chain.end]))
            }
            _ => None,
        })
        .collect()
}

/// `pose` with `handle` reaching for `target` (for the hips: the pelvis moved to `target`, the
/// `keep` limbs' ends held where they are), the knee or elbow toward `pole` when given.
#[must_use]
pub fn solve(
    skeleton: &Skeleton,
    handle: &IkHandle,
    pose: &Pose,
    target: Vec3,
    pole: Option<Vec3>,
    keep: &[(LimbChain, Vec3)],
) -> Pose {
    let mut out = pose.clone();
    if !target.is_finite() {
        return out;
    }
    match &handle.kind {
        IkKind::Limb { chain, .. } => {
            solve_limb(skeleton, &mut out, *chain, target, pole);
        }
        IkKind::Head { chain } => {
            // A chain that cannot be solved leaves the pose as it was.
            if solve_chain(skeleton, &mut out, chain, target, CHAIN_ITERATIONS).is_err() {
                return pose.clone();
            }
        }
        IkKind::Hips => {
            let (pos, _) = fk_local_frame(skeleton, pose);
            let moved = target - pos[handle.joint];
            move_root_keep(skeleton, &mut out, pose.root_pos + moved, keep);
        }
    }
    out
}

/// What is being dragged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Part {
    Handle,
    Pole,
}

/// An IK drag in progress.
#[derive(Clone, Debug)]
pub struct IkDrag {
    handle: usize,
    part: Part,
    /// The plane the pointer moves the target in.
    plane_point: Vec3,
    plane_normal: Vec3,
    /// From the point under the pointer to the target, so that the handle does not jump.
    grab_offset: Vec3,
    start_pose: Pose,
    /// The limb end's position when dragging its pole.
    end_at_start: Vec3,
    keep: Vec<(LimbChain, Vec3)>,
}

/// What [`ik_input`] found this frame, for [`draw_ik`].
#[derive(Clone, Debug, Default)]
pub struct IkFrame {
    /// An IK drag owns the pointer (no orbit, no gizmo).
    pub owns_pointer: bool,
    hovered: Option<(usize, bool)>,
    /// The selected limb's pole, to draw.
    pole: Option<(usize, Vec3)>,
    /// This frame's handles (found once, drawn by [`draw_ik`]).
    handles: Vec<IkHandle>,
}

fn screen_of(camera: &OrbitCamera, rect: Rect, p: Vec3) -> Option<Pos2> {
    camera.project(rect, p)
}

/// The pole handle: the selected joint's limb (its end, or a joint of it).
fn pole_of_selection(doc: &Document, handles: &[IkHandle], key: &Pose) -> Option<(usize, Vec3)> {
    let selected = doc.view.selected_joint?;
    handles.iter().enumerate().find_map(|(i, h)| match h.kind {
        IkKind::Limb { chain, .. } if [chain.upper, chain.lower, chain.end].contains(&selected) => {
            Some((i, current_pole(&doc.skeleton, key, chain)))
        }
        _ => None,
    })
}

/// The handle (or the pole: `true`) under `pointer`.
fn hit(
    camera: &OrbitCamera,
    rect: Rect,
    handles: &[IkHandle],
    pose: &FramePose,
    pole: Option<(usize, Vec3)>,
    pointer: Pos2,
) -> Option<(usize, bool)> {
    if let Some((i, p)) = pole
        && screen_of(camera, rect, p).is_some_and(|s| s.distance(pointer) < HIT_PT)
    {
        return Some((i, true));
    }
    handles
        .iter()
        .enumerate()
        .filter_map(|(i, h)| {
            let s = screen_of(camera, rect, *pose.pos.get(h.joint)?)?;
            let d = s.distance(pointer);
            (d < HIT_PT).then_some((i, d))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| (i, false))
}

/// Runs IK drags in the viewport. Call before the rotate gizmo: a drag that starts on a handle
/// is the handle's.
#[allow(clippy::too_many_arguments)]
pub fn ik_input(
    ui: &egui::Ui,
    response: &Response,
    rect: Rect,
    camera: &OrbitCamera,
    doc: &Document,
    pose: &FramePose,
    drag: &mut Option<IkDrag>,
    commands: &mut Vec<EditCommand>,
) -> IkFrame {
    let Some(anatomy) = doc.anatomy.as_deref() else {
        if drag.take().is_some() {
            commands.push(EditCommand::EndGroup);
        }
        return IkFrame::default();
    };
    let handles = handles(&doc.skeleton, anatomy);
    let frame = doc.view.playhead;
    let key = doc
        .keys
        .get(frame)
        .cloned()
        .unwrap_or_else(|| doc.pose_at(frame));
    let pole = pole_of_selection(doc, &handles, &key);

    if response.drag_started()
        && let Some(start) = ui.input(|i| i.pointer.press_origin())
        && let Some((i, on_pole)) = hit(camera, rect, &handles, pose, pole, start)
    {
        let handle = &handles[i];
        let at = if on_pole {
            pole.map_or(Vec3::ZERO, |(_, p)| p)
        } else {
            pose.pos[handle.joint]
        };
        // A foot slides over the level it stands on, unless the view looks along it.
        let level = matches!(handle.kind, IkKind::Limb { foot: true, .. }) && !on_pole;
        let normal = if level && camera.back().y.abs() > 0.15 {
            Vec3::Y
        } else {
            camera.back()
        };
        let under = camera
            .pointer_on_plane(rect, start, at, normal)
            .unwrap_or(at);
        let keep = match handle.kind {
            IkKind::Hips => planted_feet(&doc.skeleton, &handles, &key),
            _ => Vec::new(),
        };
        *drag = Some(IkDrag {
            handle: i,
            part: if on_pole { Part::Pole } else { Part::Handle },
            plane_point: at,
            plane_normal: normal,
            grab_offset: at - under,
            start_pose: key.clone(),
            end_at_start: pose.pos[handle.joint],
            keep,
        });
        commands.push(EditCommand::BeginGroup);
    }
    if let Some(d) = drag.as_ref() {
        if let Some(pointer) = response.interact_pointer_pos()
            && response.dragged()
            && let Some(h) = handles.get(d.handle)
            && let Some(under) =
                camera.pointer_on_plane(rect, pointer, d.plane_point, d.plane_normal)
        {
            let moved_to = under + d.grab_offset;
            let solved = match d.part {
                Part::Handle => solve(&doc.skeleton, h, &d.start_pose, moved_to, None, &d.keep),
                Part::Pole => solve(
                    &doc.skeleton,
                    h,
                    &d.start_pose,
                    d.end_at_start,
                    Some(moved_to),
                    &[],
                ),
            };
            commands.push(EditCommand::SetPose {
                label: "IK",
                pose: solved,
            });
        }
        if response.drag_stopped() || !ui.input(|i| i.pointer.any_down()) {
            *drag = None;
            commands.push(EditCommand::EndGroup);
        }
    }
    let hovered = drag
        .as_ref()
        .map(|d| (d.handle, d.part == Part::Pole))
        .or_else(|| {
            response
                .hover_pos()
                .and_then(|p| hit(camera, rect, &handles, pose, pole, p))
        });
    IkFrame {
        owns_pointer: drag.is_some(),
        hovered,
        pole,
        handles,
    }
}

/// Draws the handles (squares) and the selected limb's pole (a ring, joined to its knee or
/// elbow by a dashed line).
pub fn draw_ik(
    painter: &egui::Painter,
    rect: Rect,
    camera: &OrbitCamera,
    pose: &FramePose,
    frame: &IkFrame,
) {
    for (i, h) in frame.handles.iter().enumerate() {
        let Some(s) = pose
            .pos
            .get(h.joint)
            .and_then(|p| screen_of(camera, rect, *p))
        else {
            continue;
        };
        let hot = frame.hovered == Some((i, false));
        let half = if hot { HANDLE_PT + 1.5 } else { HANDLE_PT };
        let square = Rect::from_center_size(s, egui::vec2(2.0 * half, 2.0 * half));
        let stroke = Stroke::new(if hot { 2.5 } else { 1.5 }, HANDLE_COLOR);
        if matches!(h.kind, IkKind::Hips) {
            painter.circle_stroke(s, half + 2.0, stroke);
        } else {
            painter.rect_stroke(square, 1.0, stroke, egui::StrokeKind::Middle);
        }
        if let IkKind::Limb { chain, .. } = h.kind
            && let Some((pi, p)) = frame.pole
            && pi == i
            && let (Some(ps), Some(knee)) = (
                screen_of(camera, rect, p),
                pose.pos
                    .get(chain.lower)
                    .and_then(|k| screen_of(camera, rect, *k)),
            )
        {
            let hot = frame.hovered == Some((i, true));
            painter.add(egui::Shape::dashed_line(
                &[knee, ps],
                Stroke::new(1.0, POLE_COLOR),
                4.0,
                3.0,
            ));
            painter.circle_stroke(
                ps,
                if hot { 7.0 } else { 5.5 },
                Stroke::new(2.0, POLE_COLOR),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_io::character::default_character;

    fn setup() -> (Skeleton, Anatomy, Pose) {
        let doc = Document::from_character(default_character().expect("bundled"));
        let anatomy = doc.anatomy.as_deref().expect("a body").clone();
        let pose = doc.keys.iter().next().expect("a key").1.clone();
        ((*doc.skeleton).clone(), anatomy, pose)
    }

    fn find<'a>(handles: &'a [IkHandle], label: &str) -> &'a IkHandle {
        handles.iter().find(|h| h.label == label).expect(label)
    }

    #[test]
    fn every_end_effector_and_the_hips_have_a_handle() {
        let (s, a, _) = setup();
        let hs = handles(&s, &a);
        let labels: Vec<&str> = hs.iter().map(|h| h.label).collect();
        assert_eq!(
            labels,
            [
                "left hand",
                "right hand",
                "left foot",
                "right foot",
                "head",
                "hips"
            ]
        );
    }

    #[test]
    fn every_rig_of_the_zoo_gets_handles_that_reach() {
        for (name, s) in inbetween_core::fixtures::zoo::all() {
            let a = Anatomy::analyse(&s).unwrap_or_else(|e| panic!("{name}: {e}"));
            let hs = handles(&s, &a);
            assert!(hs.len() >= 5, "{name}: {} handles", hs.len());
            let pose = Pose {
                root_pos: s.joint(0).offset,
                rot_local: s.rest_rot_local().to_vec(),
            };
            let (before, _) = fk_local_frame(&s, &pose);
            for h in hs.iter() {
                let IkKind::Limb { chain, .. } = h.kind else {
                    continue;
                };
                // A tenth of the way to the shoulder or hip, and a little up: within reach of
                // a limb at rest, straight or not.
                let end = before[h.joint];
                let target = end + (before[chain.upper] - end) * 0.1 + Vec3::new(0.0, 0.02, 0.02);
                let out = solve(&s, h, &pose, target, None, &[]);
                let (after, _) = fk_local_frame(&s, &out);
                assert!(
                    after[h.joint].distance(target) < 1e-3,
                    "{name} {}: {} from the target",
                    h.label,
                    after[h.joint].distance(target)
                );
            }
        }
    }

    #[test]
    fn a_foot_reaches_its_target_and_the_other_foot_stays() {
        let (s, a, pose) = setup();
        let hs = handles(&s, &a);
        let left = find(&hs, "left foot");
        let right = find(&hs, "right foot");
        let (before, _) = fk_local_frame(&s, &pose);
        let target = before[left.joint] + Vec3::new(0.05, 0.1, 0.15);
        let out = solve(&s, left, &pose, target, None, &[]);
        let (after, _) = fk_local_frame(&s, &out);
        assert!(after[left.joint].distance(target) < 1e-4);
        assert!(after[right.joint].distance(before[right.joint]) < 1e-6);
    }

    #[test]
    fn moving_the_hips_keeps_planted_feet_where_they_are() {
        let (s, a, pose) = setup();
        let hs = handles(&s, &a);
        let keep = planted_feet(&s, &hs, &pose);
        assert_eq!(keep.len(), 2, "the bundled character stands on both feet");
        let hips = find(&hs, "hips");
        let (before, _) = fk_local_frame(&s, &pose);
        let target = before[hips.joint] + Vec3::new(0.04, -0.08, 0.03);
        let out = solve(&s, hips, &pose, target, None, &keep);
        let (after, _) = fk_local_frame(&s, &out);
        assert!(after[hips.joint].distance(target) < 1e-5, "the hips moved");
        for (chain, at) in keep {
            assert!(after[chain.end].distance(at) < 1e-4, "a planted foot slid");
        }
        // Non-finite targets leave the pose alone.
        let same = solve(&s, hips, &pose, Vec3::NAN, None, &[]);
        assert_eq!(same, pose);
    }

    #[test]
    fn the_head_pulls_the_spine_toward_its_target() {
        let (s, a, pose) = setup();
        let hs = handles(&s, &a);
        let head = find(&hs, "head");
        let (before, _) = fk_local_frame(&s, &pose);
        let target = before[head.joint] + Vec3::new(0.0, -0.05, 0.12);
        let out = solve(&s, head, &pose, target, None, &[]);
        let (after, _) = fk_local_frame(&s, &out);
        assert!(
            after[head.joint].distance(target) < 5e-3,
            "{}",
            after[head.joint]
        );
        assert!(after.iter().all(|p| p.is_finite()));
    }
}
