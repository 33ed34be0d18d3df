//! Pose editing in the viewport: a rotate gizmo on the selected joint (three axis rings in the
//! local, parent or world frame, and an outer free ring that turns it like a trackball), and a
//! translate gizmo (three arrows) on the root. A drag turns or moves the joint and keys the pose
//! at the playhead; the whole drag is one undo step (`BeginGroup` … `EndGroup`). Ctrl snaps turns
//! to 15°, Ctrl+Shift to 5°. Drawn with egui's painter over the 3D image, at a constant size on
//! screen, as gizmos are drawn on top in most editors.

use eframe::egui::{self, Color32, Pos2, Rect, Response, Stroke, Vec2};
use glam::{Quat, Vec3};

use super::backend::Pose;
use super::camera::OrbitCamera;
use super::document::{Document, EditCommand, FramePose};
use super::view::View;
use crate::command::Command;

/// How close (points) the pointer must be to a ring or an arrow to take it.
const HIT_PT: f32 = 7.0;
const AXES: [Vec3; 3] = [Vec3::X, Vec3::Y, Vec3::Z];
const AXIS_COLORS: [Color32; 3] = [
    Color32::from_rgb(236, 84, 84),
    Color32::from_rgb(110, 214, 96),
    Color32::from_rgb(92, 150, 250),
];
const FREE_COLOR: Color32 = Color32::from_gray(225);
const RING_SEGMENTS: usize = 64;
/// The X ring's radius on screen, points.
const RING_PT: f32 = 72.0;
/// Each axis ring's radius relative to the X ring: nested, so that no two lie on top of each
/// other however the joint is turned or the camera zoomed (at least 11 points apart).
const RING_SCALE: [f32; 3] = [1.0, 0.84, 0.68];
/// The free ring, outside the axis rings, facing the camera.
const FREE_SCALE: f32 = 1.22;
/// Arrow length on screen, points.
const ARROW_PT: f32 = 110.0;

/// Which frame the rotate rings' axes are in; chosen in the viewport's toolbar and kept for
/// every document of the session.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GizmoSpace {
    /// The joint's own axes.
    Local,
    /// The parent joint's axes (the axes a BVH channel turns about).
    Parent,
    #[default]
    World,
}

impl GizmoSpace {
    pub const ALL: [Self; 3] = [Self::Local, Self::Parent, Self::World];

    #[must_use]
    pub const fn label(self) -> &'static str {
        match self {
            Self::Local => "Local",
            Self::Parent => "Parent",
            Self::World => "World",
        }
    }

    /// The three ring axes in the world.
    fn axes(self, joint_global: Quat, parent_global: Quat) -> [Vec3; 3] {
        let frame = match self {
            Self::Local => joint_global,
            Self::Parent => parent_global,
            Self::World => Quat::IDENTITY,
        };
        AXES.map(|a| (frame * a).normalize_or(a))
    }
}

/// A part of the gizmo.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Handle {
    /// Turn about ring axis 0, 1 or 2 (in the gizmo's space).
    Rotate(usize),
    /// Turn freely: a drag across the screen turns about the screen axis across it.
    Free,
    /// Move the root along world axis 0, 1 or 2.
    Translate(usize),
}

/// Where the gizmo is and how it is turned, for hit tests, drags and drawing.
#[derive(Clone, Copy, Debug)]
struct Geometry {
    centre: Vec3,
    axes: [Vec3; 3],
    /// Metres per screen point at the centre.
    metres_per_pt: f32,
}

impl Geometry {
    fn new(camera: &OrbitCamera, rect: Rect, centre: Vec3, axes: [Vec3; 3]) -> Self {
        Self {
            centre,
            axes,
            metres_per_pt: camera.metres_per_point(centre, rect.height()),
        }
    }

    fn ring_radius_m(&self, i: usize) -> f32 {
        RING_PT * RING_SCALE[i] * self.metres_per_pt
    }

    fn arrow_m(&self) -> f32 {
        ARROW_PT * self.metres_per_pt
    }

    fn ring(&self, camera: &OrbitCamera, rect: Rect, i: usize) -> Vec<Pos2> {
        ring_points(
            camera,
            rect,
            self.centre,
            self.axes[i],
            self.ring_radius_m(i),
        )
    }

    /// The free ring: a circle facing the camera.
    fn free_ring(&self, camera: &OrbitCamera, rect: Rect) -> Vec<Pos2> {
        let r = RING_PT * FREE_SCALE * self.metres_per_pt;
        ring_points(camera, rect, self.centre, camera.back(), r)
    }
}

/// The radius in metres of rotate ring `ring` (0 X, 1 Y, 2 Z) of a gizmo at `centre` (for tests
/// that drag a ring through the UI).
#[must_use]
pub fn ring_radius_m(camera: &OrbitCamera, rect: Rect, centre: Vec3, ring: usize) -> f32 {
    Geometry::new(camera, rect, centre, AXES).ring_radius_m(ring.min(2))
}

/// A drag in progress: what it started from.
#[derive(Clone, Debug)]
pub struct GizmoDrag {
    pub handle: Handle,
    pub joint: usize,
    start_pointer: Pos2,
    geometry: Geometry,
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
        geometry: Geometry,
        key: &Pose,
        parent_global: Quat,
    ) -> Self {
        Self {
            handle,
            joint,
            start_pointer: pointer,
            geometry,
            start_local: key.rot_local[joint],
            parent_global,
            start_root: key.root_pos,
        }
    }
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

/// The handle under `pointer`: arrows first, then the nearest ring.
fn hit(
    camera: &OrbitCamera,
    rect: Rect,
    geometry: &Geometry,
    is_root: bool,
    pointer: Pos2,
) -> Option<Handle> {
    if is_root
        && let Some(i) = arrow_under(
            camera,
            rect,
            geometry.centre,
            geometry.arrow_m(),
            RING_PT * RING_SCALE[2] * 0.5,
            pointer,
        )
    {
        return Some(Handle::Translate(i));
    }
    let rings = (0..3).map(|i| {
        (
            Handle::Rotate(i),
            distance_to_polyline(pointer, &geometry.ring(camera, rect, i)),
        )
    });
    let free = (
        Handle::Free,
        distance_to_polyline(pointer, &geometry.free_ring(camera, rect)),
    );
    rings
        .chain(std::iter::once(free))
        .filter(|(_, d)| *d < HIT_PT)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(h, _)| h)
}

/// Three world-axis arrows from `centre`, `len_m` long: the one under `pointer` (closer than
/// [`HIT_PT`] to it, and further than `min_pt` from the centre, where other handles sit).
pub(crate) fn arrow_under(
    camera: &OrbitCamera,
    rect: Rect,
    centre: Vec3,
    len_m: f32,
    min_pt: f32,
    pointer: Pos2,
) -> Option<usize> {
    let c = camera.project(rect, centre)?;
    AXES.iter().position(|a| {
        camera
            .project(rect, centre + *a * len_m)
            .is_some_and(|tip| {
                distance_to_segment(pointer, c, tip) < HIT_PT && pointer.distance(c) > min_pt
            })
    })
}

/// How far (metres) a drag of arrow `axis` from `start` to `pointer` moves along it.
pub(crate) fn moved_along_arrow(
    camera: &OrbitCamera,
    rect: Rect,
    centre: Vec3,
    (axis, len_m): (usize, f32),
    start: Pos2,
    pointer: Pos2,
) -> Option<f32> {
    let c = camera.project(rect, centre)?;
    let tip = camera.project(rect, centre + AXES[axis] * len_m)?;
    let per_metre = (tip - c) / len_m;
    let moved = (pointer - start).dot(per_metre) / per_metre.length_sq();
    moved.is_finite().then_some(moved)
}

/// The world axis of arrow `axis`.
pub(crate) fn arrow_axis(axis: usize) -> Vec3 {
    AXES[axis]
}

/// Draws the three arrows, `hot` one wider.
pub(crate) fn draw_arrows(
    painter: &egui::Painter,
    camera: &OrbitCamera,
    rect: Rect,
    centre: Vec3,
    len_m: f32,
    hot: Option<usize>,
) {
    let Some(c) = camera.project(rect, centre) else {
        return;
    };
    for (i, axis) in AXES.iter().enumerate() {
        if let Some(tip) = camera.project(rect, centre + *axis * len_m) {
            let width = if hot == Some(i) { 4.0 } else { 2.5 };
            painter.line_segment([c, tip], Stroke::new(width, AXIS_COLORS[i]));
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

/// Screen angle of `p` around `c`, counter-clockwise with y up.
fn screen_angle(c: Pos2, p: Pos2) -> f32 {
    (-(p.y - c.y)).atan2(p.x - c.x)
}

/// The step turns snap to: Ctrl 15°, Ctrl+Shift 5°, none without Ctrl.
#[must_use]
pub fn snap_step_rad(modifiers: egui::Modifiers) -> Option<f32> {
    match (modifiers.command || modifiers.ctrl, modifiers.shift) {
        (true, false) => Some(15_f32.to_radians()),
        (true, true) => Some(5_f32.to_radians()),
        (false, _) => None,
    }
}

fn snapped(angle: f32, step: Option<f32>) -> f32 {
    match step {
        Some(step) if step > 0.0 => (angle / step).round() * step,
        _ => angle,
    }
}

/// The pose edit at `frame` that a drag from `drag`'s start to `pointer` makes, turns snapped
/// to `snap`.
fn edit_for(
    drag: &GizmoDrag,
    frame: usize,
    camera: &OrbitCamera,
    rect: Rect,
    pointer: Pos2,
    snap: Option<f32>,
) -> Option<EditCommand> {
    let g = &drag.geometry;
    let c = camera.project(rect, g.centre)?;
    let turned = |turn: Quat| EditCommand::PoseJoint {
        frame,
        joint: drag.joint,
        rot_local: (drag.parent_global.inverse() * turn * drag.parent_global * drag.start_local)
            .normalize(),
        root_pos: None,
    };
    match drag.handle {
        Handle::Rotate(i) => {
            let axis = g.axes[i];
            let mut angle = screen_angle(c, pointer) - screen_angle(c, drag.start_pointer);
            // Seen from behind the axis, screen counter-clockwise is a negative turn.
            if axis.dot(camera.eye() - g.centre) < 0.0 {
                angle = -angle;
            }
            let angle = snapped(angle, snap);
            angle
                .is_finite()
                .then(|| turned(Quat::from_axis_angle(axis, angle)))
        }
        Handle::Free => {
            let moved = pointer - drag.start_pointer;
            if moved.length() < 1e-3 {
                return Some(turned(Quat::IDENTITY));
            }
            let (right, up) = camera.right_up();
            // Right turns about screen up, down about screen right (the near side follows).
            let axis = (up * moved.x + right * moved.y).normalize_or_zero();
            let angle = snapped(moved.length() / (RING_PT * FREE_SCALE), snap);
            (axis != Vec3::ZERO && angle.is_finite())
                .then(|| turned(Quat::from_axis_angle(axis, angle)))
        }
        Handle::Translate(i) => {
            let along = (i, g.arrow_m());
            let moved =
                moved_along_arrow(camera, rect, g.centre, along, drag.start_pointer, pointer)?;
            Some(EditCommand::PoseJoint {
                frame,
                joint: drag.joint,
                rot_local: drag.start_local,
                root_pos: Some(drag.start_root + AXES[i] * moved),
            })
        }
    }
}

/// What [`gizmo_input`] found this frame, for [`draw_gizmo`].
#[derive(Clone, Copy, Debug)]
pub struct GizmoFrame {
    /// The gizmo owns the pointer (the camera must not orbit).
    pub owns_pointer: bool,
    geometry: Geometry,
    is_root: bool,
    highlighted: Option<Handle>,
}

fn geometry_of(
    camera: &OrbitCamera,
    rect: Rect,
    doc: &Document,
    pose: &FramePose,
    joint: usize,
    space: GizmoSpace,
) -> (Geometry, Quat) {
    let parent_global = doc
        .skeleton()
        .parent(joint)
        .map_or(Quat::IDENTITY, |p| pose.rot[p]);
    let axes = space.axes(pose.rot[joint], parent_global);
    (
        Geometry::new(camera, rect, pose.pos[joint], axes),
        parent_global,
    )
}

/// Runs the drags of the selected joint's gizmo; `None` when no joint is selected.
#[allow(clippy::too_many_arguments)]
pub fn gizmo_input(
    ui: &egui::Ui,
    response: &Response,
    rect: Rect,
    camera: &OrbitCamera,
    space: GizmoSpace,
    doc: &Document,
    view: &View,
    pose: &FramePose,
    drag: &mut Option<GizmoDrag>,
    may_start: bool,
    commands: &mut Vec<Command>,
) -> Option<GizmoFrame> {
    let Some(joint) = view.selected_joint().filter(|&j| j < pose.pos.len()) else {
        if drag.take().is_some() {
            commands.push(EditCommand::EndGroup.into());
        }
        return None;
    };
    let is_root = joint == 0;
    let (geometry, parent_global) = geometry_of(camera, rect, doc, pose, joint, space);

    if may_start
        && response.drag_started()
        && let Some(start) = ui.input(|i| i.pointer.press_origin())
        && let Some(handle) = hit(camera, rect, &geometry, is_root, start)
    {
        let key = doc.pose_to_edit(view.playhead());
        *drag = Some(GizmoDrag::start(
            handle,
            joint,
            start,
            geometry,
            &key,
            parent_global,
        ));
        commands.push(EditCommand::BeginGroup.into());
    }
    let mut active = None;
    if let Some(d) = drag.as_ref() {
        active = Some(d.handle);
        let snap = snap_step_rad(ui.input(|i| i.modifiers));
        if let Some(pointer) = response.interact_pointer_pos()
            && response.dragged()
            && let Some(edit) = edit_for(d, view.playhead(), camera, rect, pointer, snap)
        {
            commands.push(edit.into());
        }
        if response.drag_stopped() || !ui.input(|i| i.pointer.any_down()) {
            *drag = None;
            commands.push(EditCommand::EndGroup.into());
        }
    }
    let highlighted = active.or_else(|| {
        response
            .hover_pos()
            .and_then(|p| hit(camera, rect, &geometry, is_root, p))
    });
    Some(GizmoFrame {
        owns_pointer: drag.is_some(),
        geometry,
        is_root,
        highlighted,
    })
}

/// Draws the gizmo (over the 3D image: call after it).
pub fn draw_gizmo(painter: &egui::Painter, rect: Rect, camera: &OrbitCamera, frame: GizmoFrame) {
    let GizmoFrame {
        geometry,
        is_root,
        highlighted: hovered,
        ..
    } = frame;
    let width = |h: Handle| if hovered == Some(h) { 3.5 } else { 2.0 };
    painter.add(egui::Shape::line(
        geometry.free_ring(camera, rect),
        Stroke::new(width(Handle::Free) - 0.5, FREE_COLOR),
    ));
    for (i, color) in AXIS_COLORS.iter().enumerate() {
        painter.add(egui::Shape::line(
            geometry.ring(camera, rect, i),
            Stroke::new(width(Handle::Rotate(i)), *color),
        ));
    }
    if is_root {
        let hot = match hovered {
            Some(Handle::Translate(i)) => Some(i),
            _ => None,
        };
        draw_arrows(
            painter,
            camera,
            rect,
            geometry.centre,
            geometry.arrow_m(),
            hot,
        );
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::camera::ViewPreset;
    use inbetween_io::character::default_character;

    /// The bundled character at frame 0, framed by a camera in an 800 × 600 viewport.
    pub(crate) fn setup() -> (Document, OrbitCamera, Rect, FramePose) {
        let doc = Document::from_character(default_character().expect("bundled"));
        let pose = FramePose::at(&doc, 0);
        let mut camera = OrbitCamera::default();
        let (lo, hi) = pose.pos.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        camera.frame_box(lo, hi);
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(800.0, 600.0));
        (doc, camera, rect, pose)
    }

    fn world_geometry(camera: &OrbitCamera, rect: Rect, centre: Vec3) -> Geometry {
        Geometry::new(camera, rect, centre, AXES)
    }

    /// A quarter turn around the gizmo's centre on screen from `start`.
    fn quarter_turn(camera: &OrbitCamera, rect: Rect, centre: Vec3, start: Pos2) -> Pos2 {
        let c = camera.project(rect, centre).unwrap();
        let v = start - c;
        c + Vec2::new(-v.y, v.x)
    }

    fn turned_by(edit: Option<EditCommand>, parent_global: Quat, before_local: Quat) -> Quat {
        let Some(EditCommand::PoseJoint { rot_local, .. }) = edit else {
            panic!("a pose edit");
        };
        let before = parent_global * before_local;
        let after = parent_global * rot_local;
        after * before.inverse()
    }

    #[test]
    fn dragging_a_ring_turns_the_joint_about_that_axis() {
        let (doc, camera, rect, pose) = setup();
        let joint = doc.skeleton().find("LeftForeArm").expect("joint");
        let centre = pose.pos[joint];
        let geometry = world_geometry(&camera, rect, centre);
        // A point on the Y ring, found by the hit test.
        let start = geometry.ring(&camera, rect, 1)[RING_SEGMENTS / 8];
        assert_eq!(
            hit(&camera, rect, &geometry, false, start),
            Some(Handle::Rotate(1))
        );
        let key = doc.keys().get(0).expect("key at 0");
        let parent_global = pose.rot[doc.skeleton().parent(joint).expect("parent")];
        let drag = GizmoDrag::start(
            Handle::Rotate(1),
            joint,
            start,
            geometry,
            key,
            parent_global,
        );
        let to = quarter_turn(&camera, rect, centre, start);
        let turn = turned_by(
            edit_for(&drag, 0, &camera, rect, to, None),
            parent_global,
            key.rot_local[joint],
        );
        // The joint's global rotation changed by a turn about world Y only.
        let (axis, angle) = turn.to_axis_angle();
        assert!(angle > 0.3, "turned by {angle}");
        assert!(axis.abs().dot(Vec3::Y) > 0.999, "about {axis}");
    }

    #[test]
    fn local_and_parent_rings_turn_about_those_frames_axes() {
        let (doc, camera, rect, pose) = setup();
        let joint = doc.skeleton().find("LeftForeArm").expect("joint");
        let parent = doc.skeleton().parent(joint).expect("parent");
        let key = doc.keys().get(0).expect("key at 0");
        for (space, frame) in [
            (GizmoSpace::Local, pose.rot[joint]),
            (GizmoSpace::Parent, pose.rot[parent]),
        ] {
            let (geometry, parent_global) = geometry_of(&camera, rect, &doc, &pose, joint, space);
            for (axis, world) in geometry.axes.iter().zip(AXES) {
                assert!(axis.distance(frame * world) < 1e-5);
            }
            // Take the ring at a point found by the hit test (whichever axis shows best).
            let (i, start) = (0..3)
                .flat_map(|i| {
                    let ring = geometry.ring(&camera, rect, i);
                    (0..ring.len()).step_by(4).map(move |k| (i, ring[k]))
                })
                .find(|(i, p)| hit(&camera, rect, &geometry, false, *p) == Some(Handle::Rotate(*i)))
                .expect("a ring point that hits its ring");
            let drag = GizmoDrag::start(
                Handle::Rotate(i),
                joint,
                start,
                geometry,
                key,
                parent_global,
            );
            let to = quarter_turn(&camera, rect, pose.pos[joint], start);
            let turn = turned_by(
                edit_for(&drag, 0, &camera, rect, to, None),
                parent_global,
                key.rot_local[joint],
            );
            let (axis, angle) = turn.to_axis_angle();
            assert!(angle > 0.1, "{space:?}: turned by {angle}");
            assert!(
                axis.dot(geometry.axes[i]).abs() > 0.999,
                "{space:?}: about {axis}, ring axis {}",
                geometry.axes[i]
            );
        }
    }

    #[test]
    fn ctrl_snaps_turns_to_15_and_ctrl_shift_to_5_degrees() {
        let (doc, camera, rect, pose) = setup();
        let joint = doc.skeleton().find("LeftArm").expect("joint");
        let geometry = world_geometry(&camera, rect, pose.pos[joint]);
        let key = doc.keys().get(0).expect("key at 0");
        let parent_global = pose.rot[doc.skeleton().parent(joint).expect("parent")];
        let start = geometry.free_ring(&camera, rect)[3];
        let drag = GizmoDrag::start(Handle::Free, joint, start, geometry, key, parent_global);
        let ctrl = egui::Modifiers::COMMAND;
        for (modifiers, step_deg) in [(ctrl, 15.0_f32), (ctrl | egui::Modifiers::SHIFT, 5.0)] {
            let snap = snap_step_rad(modifiers);
            let to = start + Vec2::new(37.0, 11.0);
            let turn = turned_by(
                edit_for(&drag, 0, &camera, rect, to, snap),
                parent_global,
                key.rot_local[joint],
            );
            let degrees = turn.to_axis_angle().1.to_degrees();
            let steps = degrees / step_deg;
            assert!(
                (steps - steps.round()).abs() < 1e-3 && steps.round() >= 1.0,
                "{degrees}° is not a multiple of {step_deg}°"
            );
        }
        assert_eq!(snap_step_rad(egui::Modifiers::NONE), None);
    }

    #[test]
    fn the_free_ring_turns_about_the_screen_axis_across_the_drag() {
        let (doc, camera, rect, pose) = setup();
        let joint = doc.skeleton().find("LeftArm").expect("joint");
        let geometry = world_geometry(&camera, rect, pose.pos[joint]);
        let free = geometry.free_ring(&camera, rect);
        let start = free[RING_SEGMENTS / 4];
        assert_eq!(
            hit(&camera, rect, &geometry, false, start),
            Some(Handle::Free)
        );
        let key = doc.keys().get(0).expect("key at 0");
        let parent_global = pose.rot[doc.skeleton().parent(joint).expect("parent")];
        let drag = GizmoDrag::start(Handle::Free, joint, start, geometry, key, parent_global);
        let turn = turned_by(
            edit_for(&drag, 0, &camera, rect, start + Vec2::new(40.0, 0.0), None),
            parent_global,
            key.rot_local[joint],
        );
        let (axis, angle) = turn.to_axis_angle();
        let (_, up) = camera.right_up();
        assert!(angle > 0.2 && axis.dot(up) > 0.999, "{axis} by {angle}");
    }

    #[test]
    fn rings_keep_their_screen_size_and_never_lie_on_each_other() {
        let (doc, mut camera, rect, pose) = setup();
        let joint = doc.skeleton().find("LeftForeArm").expect("joint");
        let centre = pose.pos[joint];
        camera.target = centre;
        for distance in [0.5_f32, 3.6, 40.0] {
            for preset in [ViewPreset::Perspective, ViewPreset::Front] {
                camera.distance_m = distance;
                camera.set_preset(preset);
                // Face-on: the rings are circles; their radii on screen.
                let geometry = Geometry::new(&camera, rect, centre, [camera.back(); 3]);
                let c = camera.project(rect, centre).unwrap();
                let radii: Vec<f32> = (0..3)
                    .map(|i| geometry.ring(&camera, rect, i)[0].distance(c))
                    .collect();
                assert!(
                    (radii[0] - RING_PT).abs() < 1.5,
                    "{preset:?} at {distance} m: {radii:?}"
                );
                assert!(radii.windows(2).all(|w| w[0] - w[1] > 2.0 * HIT_PT - 3.0));
            }
        }
    }

    #[test]
    fn dragging_an_arrow_moves_the_root_along_it() {
        let (doc, camera, rect, pose) = setup();
        let centre = pose.pos[0];
        let geometry = world_geometry(&camera, rect, centre);
        let len = geometry.arrow_m();
        let c = camera.project(rect, centre).unwrap();
        let tip = camera.project(rect, centre + Vec3::X * len).unwrap();
        let on_arrow = c + (tip - c) * 0.9;
        assert_eq!(
            hit(&camera, rect, &geometry, true, on_arrow),
            Some(Handle::Translate(0))
        );
        let key = doc.keys().get(0).expect("key");
        let drag = GizmoDrag::start(
            Handle::Translate(0),
            0,
            on_arrow,
            geometry,
            key,
            Quat::IDENTITY,
        );
        // Dragging by the arrow's own screen length moves the root by its length in metres.
        let Some(EditCommand::PoseJoint { root_pos, .. }) =
            edit_for(&drag, 0, &camera, rect, on_arrow + (tip - c), None)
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
        assert!(!doc.keys().contains(5));
        let joint = doc.skeleton().find("LeftArm").expect("joint");
        doc.apply(EditCommand::BeginGroup);
        for a in [0.1f32, 0.2, 0.3] {
            doc.apply(EditCommand::PoseJoint {
                frame: 5,
                joint,
                rot_local: Quat::from_rotation_z(a),
                root_pos: None,
            });
        }
        doc.apply(EditCommand::EndGroup);
        let key = doc.keys().get(5).expect("a new key at the playhead");
        assert!(key.rot_local[joint].angle_between(Quat::from_rotation_z(0.3)) < 1e-5);
        // The pose on screen is the edited key even before the fill catches up.
        let shown = FramePose::at(&doc, 5);
        let expected = crate::backend::fk_local_frame(doc.skeleton(), key);
        assert!(shown.pos[joint + 1].distance(expected.0[joint + 1]) < 1e-6);
        doc.apply(EditCommand::Undo);
        assert!(!doc.keys().contains(5), "one undo removes the whole drag");
        // Bad input is a message, not a panic.
        doc.apply(EditCommand::PoseJoint {
            frame: 5,
            joint: 999,
            rot_local: Quat::IDENTITY,
            root_pos: None,
        });
        assert!(doc.message().is_some_and(|m| m.is_error));
    }
}
