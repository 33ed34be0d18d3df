//! Pose editing in the viewport: a rotate gizmo (three rings about the world axes) on the
//! selected joint, and a translate gizmo (three arrows) on the root. A drag turns or moves the
//! joint and keys the pose at the playhead; the whole drag is one undo step (`BeginGroup` …
//! `EndGroup`). Drawn with egui's painter over the 3D image, as gizmos are drawn on top in most
//! editors.

use eframe::egui::{self, Color32, Pos2, Rect, Response, Stroke, Vec2};
use glam::{Quat, Vec3};

use super::backend::Pose;
use super::camera::OrbitCamera;
use super::document::{Document, EditCommand};
use super::viewport::FramePose;

/// How close (points) the pointer must be to a ring or an arrow to take it.
const HIT_PT: f32 = 8.0;
const AXES: [Vec3; 3] = [Vec3::X, Vec3::Y, Vec3::Z];
const AXIS_COLORS: [Color32; 3] = [
    Color32::from_rgb(236, 84, 84),
    Color32::from_rgb(110, 214, 96),
    Color32::from_rgb(92, 150, 250),
];
const RING_SEGMENTS: usize = 48;

/// A part of the gizmo.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Handle {
    /// Turn about world axis 0 (X), 1 (Y) or 2 (Z).
    Rotate(usize),
    /// Move the root along world axis 0, 1 or 2.
    Translate(usize),
}

/// A drag in progress: what it started from.
#[derive(Clone, Debug)]
pub struct GizmoDrag {
    pub handle: Handle,
    pub joint: usize,
    start_pointer: Pos2,
    centre: Vec3,
    start_local: Quat,
    parent_global: Quat,
    start_root: Vec3,
}

impl GizmoDrag {
    /// A drag of `handle` on `joint` from `pointer`, from the key pose `key` whose joint's
    /// parent is turned by `parent_global`.
    fn start(
        handle: Handle,
        joint: usize,
        pointer: Pos2,
        centre: Vec3,
        key: &Pose,
        parent_global: Quat,
    ) -> Self {
        Self {
            handle,
            joint,
            start_pointer: pointer,
            centre,
            start_local: key.rot_local[joint],
            parent_global,
            start_root: key.root_pos,
        }
    }
}

/// Ring radius and arrow length in metres: a constant size on screen.
fn sizes(camera: &OrbitCamera) -> (f32, f32) {
    (camera.distance_m * 0.09, camera.distance_m * 0.14)
}

/// Two unit vectors spanning the plane normal to `axis`.
fn plane_of(axis: Vec3) -> (Vec3, Vec3) {
    let u = axis.any_orthonormal_vector();
    (u, axis.cross(u))
}

fn ring_points(camera: &OrbitCamera, rect: Rect, centre: Vec3, axis: Vec3, r: f32) -> Vec<Pos2> {
    let (u, v) = plane_of(axis);
    (0..=RING_SEGMENTS)
        .filter_map(|i| {
            let t = i as f32 / RING_SEGMENTS as f32 * std::f32::consts::TAU;
            camera.project(rect, centre + r * (u * t.cos() + v * t.sin()))
        })
        .collect()
}

fn distance_to_segment(p: Pos2, a: Pos2, b: Pos2) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_sq().max(1e-6)).clamp(0.0, 1.0);
    (a + ab * t).distance(p)
}

fn distance_to_polyline(p: Pos2, line: &[Pos2]) -> f32 {
    line.windows(2)
        .map(|w| distance_to_segment(p, w[0], w[1]))
        .fold(f32::INFINITY, f32::min)
}

/// The handle under `pointer`, arrows first.
fn hit(
    camera: &OrbitCamera,
    rect: Rect,
    centre: Vec3,
    is_root: bool,
    pointer: Pos2,
) -> Option<Handle> {
    let (r, len) = sizes(camera);
    let c = camera.project(rect, centre)?;
    if is_root {
        for (i, a) in AXES.iter().enumerate() {
            if let Some(tip) = camera.project(rect, centre + *a * len)
                && distance_to_segment(pointer, c, tip) < HIT_PT
                && pointer.distance(c) > HIT_PT
            {
                return Some(Handle::Translate(i));
            }
        }
    }
    AXES.iter()
        .enumerate()
        .map(|(i, a)| {
            (
                i,
                distance_to_polyline(pointer, &ring_points(camera, rect, centre, *a, r)),
            )
        })
        .filter(|(_, d)| *d < HIT_PT)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| Handle::Rotate(i))
}

/// Screen angle of `p` around `c`, counter-clockwise with y up.
fn screen_angle(c: Pos2, p: Pos2) -> f32 {
    (-(p.y - c.y)).atan2(p.x - c.x)
}

/// The pose edit that a drag from `drag`'s start to `pointer` makes.
fn edit_for(
    drag: &GizmoDrag,
    camera: &OrbitCamera,
    rect: Rect,
    pointer: Pos2,
) -> Option<EditCommand> {
    let c = camera.project(rect, drag.centre)?;
    match drag.handle {
        Handle::Rotate(i) => {
            let axis = AXES[i];
            let mut angle = screen_angle(c, pointer) - screen_angle(c, drag.start_pointer);
            // Seen from behind the axis, screen counter-clockwise is a negative turn.
            if axis.dot(camera.eye() - drag.centre) < 0.0 {
                angle = -angle;
            }
            let turn = Quat::from_axis_angle(axis, angle);
            let rot_local =
                drag.parent_global.inverse() * turn * drag.parent_global * drag.start_local;
            Some(EditCommand::PoseJoint {
                joint: drag.joint,
                rot_local,
                root_pos: None,
            })
        }
        Handle::Translate(i) => {
            let axis = AXES[i];
            let (_, len) = sizes(camera);
            let tip = camera.project(rect, drag.centre + axis * len)?;
            let per_metre = (tip - c) / len;
            let moved = (pointer - drag.start_pointer).dot(per_metre) / per_metre.length_sq();
            if !moved.is_finite() {
                return None;
            }
            Some(EditCommand::PoseJoint {
                joint: drag.joint,
                rot_local: drag.start_local,
                root_pos: Some(drag.start_root + axis * moved),
            })
        }
    }
}

/// What [`gizmo_input`] found this frame, for [`draw_gizmo`].
#[derive(Clone, Copy, Debug)]
pub struct GizmoFrame {
    /// The gizmo owns the pointer (the camera must not orbit).
    pub owns_pointer: bool,
    centre: Vec3,
    is_root: bool,
    highlighted: Option<Handle>,
}

/// Runs the drags of the selected joint's gizmo; `None` when no joint is selected.
#[allow(clippy::too_many_arguments)]
pub fn gizmo_input(
    ui: &egui::Ui,
    response: &Response,
    rect: Rect,
    camera: &OrbitCamera,
    doc: &Document,
    pose: &FramePose,
    drag: &mut Option<GizmoDrag>,
    commands: &mut Vec<EditCommand>,
) -> Option<GizmoFrame> {
    let Some(joint) = doc.view.selected_joint.filter(|&j| j < pose.pos.len()) else {
        if drag.take().is_some() {
            commands.push(EditCommand::EndGroup);
        }
        return None;
    };
    let centre = pose.pos[joint];
    let is_root = joint == 0;

    if response.drag_started()
        && let Some(start) = ui.input(|i| i.pointer.press_origin())
        && let Some(handle) = hit(camera, rect, centre, is_root, start)
    {
        let key = doc.pose_at(doc.view.playhead);
        let key = doc.keys.get(doc.view.playhead).unwrap_or(&key);
        let parent_global = doc
            .skeleton
            .parent(joint)
            .map_or(Quat::IDENTITY, |p| pose.rot[p]);
        *drag = Some(GizmoDrag::start(
            handle,
            joint,
            start,
            centre,
            key,
            parent_global,
        ));
        commands.push(EditCommand::BeginGroup);
    }
    let mut active = None;
    if let Some(d) = drag.as_ref() {
        active = Some(d.handle);
        if let Some(pointer) = response.interact_pointer_pos()
            && response.dragged()
            && let Some(edit) = edit_for(d, camera, rect, pointer)
        {
            commands.push(edit);
        }
        if response.drag_stopped() || !ui.input(|i| i.pointer.any_down()) {
            *drag = None;
            commands.push(EditCommand::EndGroup);
        }
    }
    let highlighted = active.or_else(|| {
        response
            .hover_pos()
            .and_then(|p| hit(camera, rect, centre, is_root, p))
    });
    Some(GizmoFrame {
        owns_pointer: drag.is_some(),
        centre,
        is_root,
        highlighted,
    })
}

/// Draws the gizmo (over the 3D image: call after it).
pub fn draw_gizmo(painter: &egui::Painter, rect: Rect, camera: &OrbitCamera, frame: GizmoFrame) {
    let GizmoFrame {
        centre,
        is_root,
        highlighted: hovered,
        ..
    } = frame;
    let (r, len) = sizes(camera);
    let width = |h: Handle| if hovered == Some(h) { 3.5 } else { 2.0 };
    for (i, axis) in AXES.iter().enumerate() {
        let points = ring_points(camera, rect, centre, *axis, r);
        painter.add(egui::Shape::line(
            points,
            Stroke::new(width(Handle::Rotate(i)), AXIS_COLORS[i]),
        ));
    }
    if is_root && let Some(c) = camera.project(rect, centre) {
        for (i, axis) in AXES.iter().enumerate() {
            if let Some(tip) = camera.project(rect, centre + *axis * len) {
                let stroke = Stroke::new(width(Handle::Translate(i)) + 0.5, AXIS_COLORS[i]);
                painter.line_segment([c, tip], stroke);
                let dir = (tip - c).normalized();
                let side = Vec2::new(-dir.y, dir.x) * 5.0;
                painter.add(egui::Shape::convex_polygon(
                    vec![tip + dir * 9.0, tip + side, tip - side],
                    AXIS_COLORS[i],
                    Stroke::NONE,
                ));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_io::character::default_character;

    fn setup() -> (Document, OrbitCamera, Rect, FramePose) {
        let mut doc = Document::from_character(default_character().expect("bundled"));
        doc.apply(EditCommand::SetPlayhead(0));
        let pose = FramePose::of_document(&doc);
        let mut camera = OrbitCamera::default();
        let (lo, hi) = pose.pos.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        camera.frame_box(lo, hi);
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(800.0, 600.0));
        (doc, camera, rect, pose)
    }

    #[test]
    fn dragging_a_ring_turns_the_joint_about_that_axis() {
        let (doc, camera, rect, pose) = setup();
        let joint = doc.skeleton.find("LeftForeArm").expect("joint");
        let centre = pose.pos[joint];
        let (r, _) = sizes(&camera);
        // A point on the Y ring, found by the hit test.
        let ring = ring_points(&camera, rect, centre, Vec3::Y, r);
        let start = ring[RING_SEGMENTS / 8];
        assert_eq!(
            hit(&camera, rect, centre, false, start),
            Some(Handle::Rotate(1))
        );
        let key = doc.keys.get(0).expect("key at 0");
        let parent_global = pose.rot[doc.skeleton.parent(joint).expect("parent")];
        let drag = GizmoDrag::start(Handle::Rotate(1), joint, start, centre, key, parent_global);
        // A quarter turn around the centre on screen.
        let c = camera.project(rect, centre).unwrap();
        let v = start - c;
        let quarter = c + Vec2::new(-v.y, v.x);
        let Some(EditCommand::PoseJoint { rot_local, .. }) =
            edit_for(&drag, &camera, rect, quarter)
        else {
            panic!("a pose edit");
        };
        // The joint's global rotation changed by a turn about world Y only.
        let before = parent_global * key.rot_local[joint];
        let after = parent_global * rot_local;
        let (axis, angle) = (after * before.inverse()).to_axis_angle();
        assert!(angle > 0.3, "turned by {angle}");
        assert!(axis.abs().dot(Vec3::Y) > 0.999, "about {axis}");
    }

    #[test]
    fn dragging_an_arrow_moves_the_root_along_it() {
        let (doc, camera, rect, pose) = setup();
        let centre = pose.pos[0];
        let (_, len) = sizes(&camera);
        let c = camera.project(rect, centre).unwrap();
        let tip = camera.project(rect, centre + Vec3::X * len).unwrap();
        let on_arrow = c + (tip - c) * 0.7;
        assert_eq!(
            hit(&camera, rect, centre, true, on_arrow),
            Some(Handle::Translate(0))
        );
        let key = doc.keys.get(0).expect("key");
        let drag = GizmoDrag::start(
            Handle::Translate(0),
            0,
            on_arrow,
            centre,
            key,
            Quat::IDENTITY,
        );
        // Dragging by the arrow's own screen length moves the root by its length in metres.
        let Some(EditCommand::PoseJoint { root_pos, .. }) =
            edit_for(&drag, &camera, rect, on_arrow + (tip - c))
        else {
            panic!("a pose edit");
        };
        let moved = root_pos.expect("root moves") - key.root_pos;
        assert!((moved.x - len).abs() < 1e-3 * len.max(1.0), "{moved}");
        assert!(moved.y.abs() < 1e-5 && moved.z.abs() < 1e-5);
    }

    #[test]
    fn a_pose_edit_keys_the_playhead_and_undoes_in_one_step() {
        let (mut doc, ..) = setup();
        doc.apply(EditCommand::SetPlayhead(5));
        assert!(!doc.keys.contains(5));
        let joint = doc.skeleton.find("LeftArm").expect("joint");
        doc.apply(EditCommand::BeginGroup);
        for a in [0.1f32, 0.2, 0.3] {
            doc.apply(EditCommand::PoseJoint {
                joint,
                rot_local: Quat::from_rotation_z(a),
                root_pos: None,
            });
        }
        doc.apply(EditCommand::EndGroup);
        let key = doc.keys.get(5).expect("a new key at the playhead");
        assert!(key.rot_local[joint].angle_between(Quat::from_rotation_z(0.3)) < 1e-5);
        // The pose on screen is the edited key even before the fill catches up.
        let shown = FramePose::of_document(&doc);
        let expected = crate::backend::fk_local_frame(&doc.skeleton, key);
        assert!(shown.pos[joint + 1].distance(expected.0[joint + 1]) < 1e-6);
        doc.apply(EditCommand::Undo);
        assert!(!doc.keys.contains(5), "one undo removes the whole drag");
        // Bad input is a message, not a panic.
        doc.apply(EditCommand::PoseJoint {
            joint: 999,
            rot_local: Quat::IDENTITY,
            root_pos: None,
        });
        assert!(doc.message.as_ref().is_some_and(|m| m.is_error));
    }
}
