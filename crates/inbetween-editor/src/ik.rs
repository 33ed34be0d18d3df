//! Posing by IK: a handle on each hand, foot (ankle) and the head, and one on the hips.
//!
//! Dragging a hand or foot solves its limb with two-bone IK ([`inbetween_core::limb_ik`]): a foot
//! slides on the level it stands on (the ground, for a planted foot), a hand moves in the view
//! plane, and the selected limb's world-axis arrows move its end along one axis; the knee or
//! elbow stays in its bend plane, which the pole handle of the selected limb swings. The head pulls the spine along (FABRIK from the hips). The hips move in the view plane
//! and the feet on the ground stay where they are. Each drag is one undo step and keys the
//! playhead, as the rotate gizmo does.
//!
//! [`handles`] and [`solve`] are plain functions of the skeleton and a pose, for tests and the
//! document; [`ik_input`] and [`draw_ik`] are the viewport's part.

use eframe::egui::{self, Color32, Pos2, Rect, Response, Stroke};
use glam::{Quat, Vec3};

use inbetween_core::limb_ik::{LimbChain, current_pole, move_root_keep, solve_chain, solve_limb};

use crate::backend::{Anatomy, Pose, Skeleton, fk_local_frame};
use crate::camera::OrbitCamera;
use crate::command::Command;
use crate::document::{Document, EditCommand, FramePose};
use crate::view::View;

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
    /// One of the selected limb's world-axis arrows (X, Y, Z): the end moves along it.
    Axis(usize),
}

/// The selected limb's arrows, on screen: this long (as the root's: the tips stand out of the
/// rotate rings of a selected hand or foot).
const ARROW_PT: f32 = 110.0;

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
    /// Where the pointer went down, and the arrows' length then (an arrow drag).
    start_pointer: Pos2,
    arrow_m: f32,
    /// A pole drag's swing.
    swing: Option<Swing>,
}

/// What [`ik_input`] found this frame, for [`draw_ik`].
#[derive(Clone, Debug, Default)]
pub struct IkFrame {
    /// An IK drag owns the pointer (no orbit, no gizmo).
    pub owns_pointer: bool,
    hovered: Option<(usize, Part)>,
    /// The selected limb's pole, to draw.
    pole: Pole,
    /// The selected limb's arrows, to draw.
    arrows: Arrows,
    /// This frame's handles (found once, drawn by [`draw_ik`]).
    handles: Vec<IkHandle>,
}

fn screen_of(camera: &OrbitCamera, rect: Rect, p: Vec3) -> Option<Pos2> {
    camera.project(rect, p)
}

/// The pole handle: the `selected` joint's limb (its end, or a joint of it), and where its
/// handle is drawn ([`pole_handle`]).
fn pole_of_selection(
    doc: &Document,
    selected: Option<usize>,
    handles: &[IkHandle],
    key: &Pose,
) -> Option<(usize, Vec3)> {
    let selected = selected?;
    handles.iter().enumerate().find_map(|(i, h)| match h.kind {
        IkKind::Limb { chain, .. } if [chain.upper, chain.lower, chain.end].contains(&selected) => {
            Some((i, pole_handle(doc.skeleton(), key, chain)))
        }
        _ => None,
    })
}

/// Where the pole handle of `chain` is drawn in `pose`: on the knee's or elbow's bend side, as
/// far from it as the limb is long, turned out of the bend plane and toward the limb's end. In
/// the bend plane itself it would lie on the lines that rotate rings seen edge-on draw through
/// the elbow in the front, side and top views (and, seen along the plane, on the limb). A drag
/// swings the bend plane about the limb ([`IkDrag`]), so the handle need not lie in it.
#[must_use]
pub fn pole_handle(skeleton: &Skeleton, pose: &Pose, chain: LimbChain) -> Vec3 {
    let (pos, _) = fk_local_frame(skeleton, pose);
    let (a, b, c) = (pos[chain.upper], pos[chain.lower], pos[chain.end]);
    let pole = current_pole(skeleton, pose, chain);
    let axis = (c - a).normalize_or(Vec3::Y);
    let side = pole - b;
    let len = side.length();
    let side_n = (side - axis * side.dot(axis)).normalize_or(axis.any_orthonormal_vector());
    let out = axis.cross(side_n);
    b + (0.8 * side_n + 0.35 * out + 0.5 * axis).normalize() * len
}

/// A pole drag: the pointer swings the limb's bend plane about the line from its root joint to
/// its end, as a cylinder about that line turns under a hand laid on its near side (a ring
/// turned in its plane when the line points at the viewer). So every view swings it, the side
/// view too, where the bend plane is the view plane and a pole moved in that plane moves
/// nothing.
#[derive(Clone, Debug)]
struct Swing {
    /// The limb's root joint and the line to its end (unit).
    pivot: Vec3,
    axis: Vec3,
    /// The pole at the drag's start.
    pole: Vec3,
    /// The screen direction that turns the near side forward and the screen length of a
    /// radian there; `None`: the line points at the viewer, the turn is the pointer's angle
    /// about `centre`, turning as seen (`toward`: the line points toward the viewer).
    along: Option<(egui::Vec2, f32)>,
    centre: Pos2,
    toward: bool,
}

impl Swing {
    fn start(
        camera: &OrbitCamera,
        rect: Rect,
        skeleton: &Skeleton,
        pose: &Pose,
        chain: LimbChain,
    ) -> Option<Self> {
        let (pos, _) = fk_local_frame(skeleton, pose);
        let (a, c) = (pos[chain.upper], pos[chain.end]);
        let axis = (c - a).try_normalize()?;
        let handle = pole_handle(skeleton, pose, chain);
        let centre_3d = a + axis * (handle - a).dot(axis);
        let radius = (handle - centre_3d).length().max(0.05);
        let centre = camera.project(rect, centre_3d)?;
        let viewer = camera.back();
        let along_view = axis.dot(viewer);
        let along = if along_view.abs() < 0.9 {
            let near = (viewer - axis * along_view).normalize();
            let forward = axis.cross(near);
            let ahead = camera.project(rect, centre_3d + forward * radius)?;
            let step = ahead - centre;
            let px = step.length();
            (px > 1.0).then(|| (step / px, px))
        } else {
            None
        };
        Some(Self {
            pivot: a,
            axis,
            pole: current_pole(skeleton, pose, chain),
            along,
            centre,
            toward: along_view > 0.0,
        })
    }

    /// The pole with the pointer moved from `from` to `to`.
    fn pole(&self, from: Pos2, to: Pos2) -> Vec3 {
        let turn = match self.along {
            Some((dir, px)) => (to - from).dot(dir) / px,
            None => {
                let (u, v) = (from - self.centre, to - self.centre);
                // Screen y points down: an angle that grows on screen turns clockwise as seen.
                let seen = u.x * v.y - u.y * v.x;
                let angle = seen.atan2(u.dot(v));
                if self.toward { -angle } else { angle }
            }
        };
        self.pivot + Quat::from_axis_angle(self.axis, turn) * (self.pole - self.pivot)
    }
}

/// The selected limb's handle index and pole position.
type Pole = Option<(usize, Vec3)>;
/// The selected limb's end and its arrows' length in metres.
type Arrows = Option<(Vec3, f32)>;

/// The handle, pole or arrow under `pointer`.
fn hit(
    camera: &OrbitCamera,
    rect: Rect,
    handles: &[IkHandle],
    pose: &FramePose,
    (pole, arrows): (Pole, Arrows),
    pointer: Pos2,
) -> Option<(usize, Part)> {
    if let Some((i, p)) = pole
        && screen_of(camera, rect, p).is_some_and(|s| s.distance(pointer) < HIT_PT)
    {
        return Some((i, Part::Pole));
    }
    if let (Some((i, _)), Some((at, len))) = (pole, arrows)
        && let Some(a) = crate::gizmo::arrow_under(camera, rect, at, len, HIT_PT + 3.0, pointer)
    {
        return Some((i, Part::Axis(a)));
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
        .map(|(i, _)| (i, Part::Handle))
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
    view: &View,
    pose: &FramePose,
    drag: &mut Option<IkDrag>,
    commands: &mut Vec<Command>,
) -> IkFrame {
    let Some(anatomy) = doc.anatomy() else {
        if drag.take().is_some() {
            commands.push(EditCommand::EndGroup.into());
        }
        return IkFrame::default();
    };
    let handles = handles(doc.skeleton(), anatomy);
    let frame = view.playhead();
    let key = doc.pose_to_edit(frame);
    let pole = pole_of_selection(doc, view.selected_joint(), &handles, &key);
    let arrows = pole.and_then(|(i, _)| {
        let at = *pose.pos.get(handles[i].joint)?;
        Some((at, ARROW_PT * camera.metres_per_point(at, rect.height())))
    });

    if response.drag_started()
        && let Some(start) = ui.input(|i| i.pointer.press_origin())
        && let Some((i, part)) = hit(camera, rect, &handles, pose, (pole, arrows), start)
    {
        let handle = &handles[i];
        let at = match part {
            Part::Pole => pole.map_or(Vec3::ZERO, |(_, p)| p),
            Part::Handle | Part::Axis(_) => pose.pos[handle.joint],
        };
        // A foot slides over the level it stands on, unless the view looks along it.
        let level = matches!(handle.kind, IkKind::Limb { foot: true, .. }) && part == Part::Handle;
        let normal = if level && camera.back().y.abs() > 0.15 {
            Vec3::Y
        } else {
            camera.back()
        };
        let under = camera
            .pointer_on_plane(rect, start, at, normal)
            .unwrap_or(at);
        let keep = match handle.kind {
            IkKind::Hips => planted_feet(doc.skeleton(), &handles, &key),
            _ => Vec::new(),
        };
        let swing = match (part, &handle.kind) {
            (Part::Pole, IkKind::Limb { chain, .. }) => {
                Swing::start(camera, rect, doc.skeleton(), &key, *chain)
            }
            _ => None,
        };
        *drag = Some(IkDrag {
            handle: i,
            part,
            plane_point: at,
            plane_normal: normal,
            grab_offset: at - under,
            start_pose: key.clone(),
            end_at_start: pose.pos[handle.joint],
            keep,
            start_pointer: start,
            arrow_m: arrows.map_or(0.0, |a| a.1),
            swing,
        });
        commands.push(EditCommand::BeginGroup.into());
    }
    if let Some(d) = drag.as_ref() {
        if let Some(pointer) = response.interact_pointer_pos()
            && response.dragged()
            && let Some(h) = handles.get(d.handle)
            && let Some(solved) = drag_pose(camera, rect, d, h, doc.skeleton(), pointer)
        {
            commands.push(
                EditCommand::SetPose {
                    label: "IK",
                    frame,
                    pose: solved,
                }
                .into(),
            );
        }
        if response.drag_stopped() || !ui.input(|i| i.pointer.any_down()) {
            *drag = None;
            commands.push(EditCommand::EndGroup.into());
        }
    }
    let hovered = drag.as_ref().map(|d| (d.handle, d.part)).or_else(|| {
        response
            .hover_pos()
            .and_then(|p| hit(camera, rect, &handles, pose, (pole, arrows), p))
    });
    IkFrame {
        owns_pointer: drag.is_some(),
        hovered,
        pole,
        arrows,
        handles,
    }
}

/// The pose a drag in progress makes with the pointer at `pointer`.
fn drag_pose(
    camera: &OrbitCamera,
    rect: Rect,
    d: &IkDrag,
    h: &IkHandle,
    skeleton: &Skeleton,
    pointer: Pos2,
) -> Option<Pose> {
    let on_plane = || {
        camera
            .pointer_on_plane(rect, pointer, d.plane_point, d.plane_normal)
            .map(|under| under + d.grab_offset)
    };
    Some(match d.part {
        Part::Handle => solve(skeleton, h, &d.start_pose, on_plane()?, None, &d.keep),
        Part::Pole => solve(
            skeleton,
            h,
            &d.start_pose,
            d.end_at_start,
            Some(d.swing.as_ref()?.pole(d.start_pointer, pointer)),
            &[],
        ),
        Part::Axis(a) => {
            let along = (a, d.arrow_m);
            let moved = crate::gizmo::moved_along_arrow(
                camera,
                rect,
                d.end_at_start,
                along,
                d.start_pointer,
                pointer,
            )?;
            let target = d.end_at_start + crate::gizmo::arrow_axis(a) * moved;
            solve(skeleton, h, &d.start_pose, target, None, &d.keep)
        }
    })
}

/// Draws the handles (squares), the selected limb's arrows and its pole (a ring, joined to its
/// knee or elbow by a dashed line).
pub fn draw_ik(
    painter: &egui::Painter,
    rect: Rect,
    camera: &OrbitCamera,
    pose: &FramePose,
    frame: &IkFrame,
) {
    if let Some((at, len)) = frame.arrows {
        let hot = match frame.hovered {
            Some((_, Part::Axis(a))) => Some(a),
            _ => None,
        };
        crate::gizmo::draw_arrows(painter, camera, rect, at, len, hot);
    }
    for (i, h) in frame.handles.iter().enumerate() {
        let Some(s) = pose
            .pos
            .get(h.joint)
            .and_then(|p| screen_of(camera, rect, *p))
        else {
            continue;
        };
        let hot = frame.hovered == Some((i, Part::Handle));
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
            let hot = frame.hovered == Some((i, Part::Pole));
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
        let anatomy = Anatomy::clone(doc.anatomy().expect("a body"));
        let pose = doc.keys().iter().next().expect("a key").1.clone();
        (Skeleton::clone(doc.skeleton()), anatomy, pose)
    }

    fn find<'a>(handles: &'a [IkHandle], label: &str) -> &'a IkHandle {
        handles.iter().find(|h| h.label == label).expect(label)
    }

    #[test]
    fn a_selected_hand_gets_arrows_and_dragging_one_moves_the_hand_along_its_axis() {
        let (doc, camera, rect, pose) = crate::gizmo::tests::setup();
        let anatomy = doc.anatomy().expect("a body").clone();
        let hs = handles(doc.skeleton(), &anatomy);
        let i = hs
            .iter()
            .position(|h| h.label == "left hand")
            .expect("hand");
        let hand = hs[i].joint;
        let key = doc.keys().get(0).expect("key").clone();
        let pole = pole_of_selection(&doc, Some(hand), &hs, &key);
        assert_eq!(pole.map(|p| p.0), Some(i), "the selected hand's limb");
        let at = pose.pos[hand];
        let len = ARROW_PT * camera.metres_per_point(at, rect.height());
        // The pointer on the up arrow, near its tip, takes it.
        let c = camera.project(rect, at).expect("on screen");
        let tip = camera.project(rect, at + Vec3::Y * len).expect("on screen");
        let on_arrow = c + (tip - c) * 0.85;
        let arrows = Some((at, len));
        assert_eq!(
            hit(&camera, rect, &hs, &pose, (pole, arrows), on_arrow),
            Some((i, Part::Axis(1)))
        );
        // Dragged by a third of its screen length: the hand goes up a third of the arrow's
        // length, the other hand stays.
        let drag = IkDrag {
            handle: i,
            part: Part::Axis(1),
            plane_point: at,
            plane_normal: camera.back(),
            grab_offset: Vec3::ZERO,
            start_pose: key.clone(),
            end_at_start: at,
            keep: Vec::new(),
            start_pointer: on_arrow,
            arrow_m: len,
            swing: None,
        };
        let to = on_arrow + (tip - c) / 3.0;
        let solved = drag_pose(&camera, rect, &drag, &hs[i], doc.skeleton(), to).expect("a pose");
        let (moved, _) = fk_local_frame(doc.skeleton(), &solved);
        let (before, _) = fk_local_frame(doc.skeleton(), &key);
        let want = before[hand] + Vec3::Y * len / 3.0;
        assert!(
            moved[hand].distance(want) < 1e-3,
            "{} vs {want}",
            moved[hand]
        );
        let other = hs
            .iter()
            .find(|h| h.label == "right hand")
            .expect("hand")
            .joint;
        assert!(moved[other].distance(before[other]) < 1e-5);
    }

    #[test]
    fn a_pole_swing_turns_about_the_limb_by_the_pointers_way_round_it() {
        // The limb points away from the viewer (seen from above, down the arm): a quarter turn
        // of the pointer about its centre is a quarter turn of the pole about the limb.
        let swing = Swing {
            pivot: Vec3::ZERO,
            axis: -Vec3::Y,
            pole: Vec3::new(0.0, -0.3, -0.5),
            along: None,
            centre: Pos2::new(100.0, 100.0),
            toward: false,
        };
        let pole = swing.pole(Pos2::new(150.0, 100.0), Pos2::new(100.0, 150.0));
        let (a, b) = (swing.pole.with_y(0.0), pole.with_y(0.0));
        assert!((a.angle_between(b).to_degrees() - 90.0).abs() < 1e-3);
        assert!((pole.y + 0.3).abs() < 1e-6, "about the limb's line");
        // Across the limb: a radian's screen length along the turning direction is a radian.
        let across = Swing {
            along: Some((egui::vec2(1.0, 0.0), 80.0)),
            ..swing
        };
        let pole = across.pole(Pos2::new(0.0, 0.0), Pos2::new(80.0, 30.0));
        let (a, b) = (across.pole.with_y(0.0), pole.with_y(0.0));
        assert!((a.angle_between(b) - 1.0).abs() < 1e-4);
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
