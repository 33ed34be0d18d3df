//! The 3D viewport: builds the scene of the current frame (ground grid, axes, contact shadow,
//! bones, joints, point cloud) as camera-facing quads for [`super::render`], handles the orbit
//! camera and picks joints by their 2D projection.
//!
//! Reads the document and its view, pushes [`ViewCommand::SelectJoint`] and the gizmo's and IK's
//! pose edits; the camera is view state of its own.

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, Vec2};
use eframe::egui_wgpu;
use glam::Vec3;

use std::sync::Arc;

use super::backend::{
    FillMethod, GlobalMotion, MAX_SKIN_JOINTS, Skeleton, fk_local_frame, rest_globals,
    skinning_matrices,
};
use super::camera::{OrbitCamera, ViewPreset, pick_nearest};
use super::document::{Document, FramePose};
use super::gizmo::{GizmoDrag, GizmoSpace, draw_gizmo, gizmo_input};
use super::ik::{IkDrag, draw_ik, ik_input};
use super::points::ScenePoint;
use super::render::{MeshDraw, Shading, Vertex, ViewportCallback};
use super::view::{CharacterDisplay, CompareWith, View, ViewCommand, group_color};
use crate::command::{Command, Framing};

const BACKGROUND: [f32; 3] = [0.105, 0.115, 0.135];
const PICK_RADIUS_PT: f32 = 14.0;

/// The viewport's own state.
#[derive(Clone, Debug)]
pub struct ViewportState {
    pub camera: OrbitCamera,
    /// What to frame on the next frame (set on open, by F and the View menu).
    pub frame_requested: Option<Framing>,
    /// A gizmo drag in progress.
    pub gizmo: Option<GizmoDrag>,
    /// An IK drag in progress.
    pub ik: Option<IkDrag>,
    /// The rotate rings' frame: kept for every document of the session.
    pub gizmo_space: GizmoSpace,
    /// Keep the character in view: the camera moves with the root over the ground.
    pub follow: bool,
    /// The root position the camera last followed.
    followed_root: Option<Vec3>,
}

impl Default for ViewportState {
    fn default() -> Self {
        Self {
            camera: OrbitCamera::default(),
            frame_requested: Some(Framing::WholeClip),
            gizmo: None,
            ik: None,
            gizmo_space: GizmoSpace::default(),
            follow: false,
            followed_root: None,
        }
    }
}

impl ViewportState {
    /// Fits the camera to what `framing` asks for.
    pub fn frame(&mut self, doc: &Document, view: &View, pose: &FramePose, framing: Framing) {
        let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        let mut grow = |p: &Vec3| {
            min = min.min(*p);
            max = max.max(*p);
        };
        let selected = view
            .selected_joint()
            .filter(|&j| j < pose.pos.len() && framing == Framing::Selection);
        if let Some(j) = selected {
            for k in super::backend::subtree(doc.skeleton(), j) {
                grow(&pose.pos[k]);
            }
            // A joint alone, or a hand: some room around it.
            let pad = Vec3::splat(0.15);
            let (lo, hi) = (min - pad, max + pad);
            self.camera.frame_box(lo, hi);
            self.followed_root = pose.pos.first().copied();
            return;
        }
        let all: &[Vec3] = match framing {
            Framing::WholeClip => doc
                .fill()
                .global
                .as_deref()
                .map_or(&pose.pos, |g: &GlobalMotion| &g.pos),
            Framing::Selection => &pose.pos,
        };
        for p in all.iter().chain(&pose.pos) {
            grow(p);
        }
        // A mesh reaches past the joints (a head above its neck joint): its rest extent, moved
        // with the root.
        if let Some(mesh) = doc.mesh()
            && let Some(&root) = pose.pos.first()
        {
            let rest_root = rest_globals(doc.skeleton()).0[0];
            for p in mesh.primitives.iter().flat_map(|p| &p.positions) {
                let q = *p - rest_root + root;
                min = min.min(q);
                max = max.max(q);
            }
        }
        // Include the ground under the feet, and the head's tip.
        min.y = min.y.min(0.0);
        max.y += 0.2;
        self.camera.frame_box(min, max);
        self.followed_root = pose.pos.first().copied();
    }

    /// Following: moves the camera by the root's move over the ground since last time. The
    /// first frame of a follow centres the root (the character may be at the view's edge when
    /// Follow is turned on); a pan while following is kept.
    fn follow_root(&mut self, pose: &FramePose) {
        let Some(&root) = pose.pos.first() else {
            return;
        };
        if self.follow && self.followed_root.is_none() {
            let off = root - self.camera.target;
            self.camera.follow(Vec3::new(off.x, 0.0, off.z));
        } else if self.follow
            && let Some(last) = self.followed_root
        {
            let moved = root - last;
            self.camera.follow(Vec3::new(moved.x, 0.0, moved.z));
        }
        self.followed_root = Some(root);
    }

    /// Switches to a standard view.
    pub fn set_view(&mut self, preset: ViewPreset) {
        self.camera.set_preset(preset);
    }
}

/// The viewport's toolbar (top left): the standard views, the rotate rings' frame, follow.
fn toolbar_ui(ui: &mut egui::Ui, rect: Rect, state: &mut ViewportState) {
    let area = Rect::from_min_size(
        rect.left_top() + Vec2::new(8.0, 6.0),
        Vec2::new(520.0, 24.0),
    );
    let mut toolbar = ui.new_child(egui::UiBuilder::new().max_rect(area));
    toolbar.horizontal(|ui| {
        ui.spacing_mut().item_spacing.x = 2.0;
        for preset in ViewPreset::ALL {
            if ui
                .selectable_label(state.camera.preset == preset, preset.label())
                .on_hover_text(match preset {
                    ViewPreset::Perspective => "Perspective view (5)",
                    ViewPreset::Front => "Front view, orthographic (1)",
                    ViewPreset::Side => "Side view, orthographic (3)",
                    ViewPreset::Top => "Top view, orthographic (7)",
                })
                .clicked()
            {
                state.set_view(preset);
            }
        }
        ui.separator();
        ui.label(egui::RichText::new("Rings").weak());
        for space in GizmoSpace::ALL {
            if ui
                .selectable_label(state.gizmo_space == space, space.label())
                .on_hover_text("The axes the rotate rings turn about")
                .clicked()
            {
                state.gizmo_space = space;
            }
        }
        ui.separator();
        if ui
            .toggle_value(&mut state.follow, "Follow")
            .on_hover_text(
                "Keep the character in the middle of the view as it moves over the ground",
            )
            .changed()
            && state.follow
        {
            // Centre it now, not only from the next move on.
            state.followed_root = None;
        }
    });
}

/// Appends camera-facing quads to a vertex list.
struct SceneBuilder {
    vertices: Vec<Vertex>,
    eye: Vec3,
    right: Vec3,
    up: Vec3,
}

impl SceneBuilder {
    fn quad(&mut self, corners: [Vec3; 4], shading: Shading, color: [f32; 4], uvs: [[f32; 2]; 4]) {
        for i in [0, 1, 2, 0, 2, 3] {
            self.vertices.push(Vertex {
                pos_in_world: corners[i].to_array(),
                shading: shading as u32,
                color,
                uv: uvs[i],
            });
        }
    }

    /// A band from `a` to `b`, `half_width_a` wide at `a` and `half_width_b` at `b`, turned
    /// towards the camera.
    fn segment(
        &mut self,
        a: Vec3,
        b: Vec3,
        half_width: (f32, f32),
        shading: Shading,
        color: [f32; 4],
    ) {
        let to_eye = self.eye - 0.5 * (a + b);
        let side = (b - a).cross(to_eye).normalize_or_zero();
        if side == Vec3::ZERO {
            return;
        }
        let (wa, wb) = half_width;
        self.quad(
            [a - side * wa, b - side * wb, b + side * wb, a + side * wa],
            shading,
            color,
            [[-1.0, 0.0], [-1.0, 1.0], [1.0, 1.0], [1.0, 0.0]],
        );
    }

    /// A disc of `radius` facing the camera, nudged towards it so that it sits on its bones.
    /// Every bone of `skeleton` posed at global positions `pos`, as flat lines (ghosts).
    fn skeleton_lines(
        &mut self,
        skeleton: &Skeleton,
        pos: &[Vec3],
        widths: (f32, f32),
        color: [f32; 4],
    ) {
        for j in 1..skeleton.len().min(pos.len()) {
            if let Some(parent) = skeleton.parent(j) {
                self.segment(pos[parent], pos[j], widths, Shading::Flat, color);
            }
        }
    }

    fn disc(&mut self, centre: Vec3, radius: f32, color: [f32; 4]) {
        let c = centre + (self.eye - centre).normalize_or_zero() * radius;
        let (r, u) = (self.right * radius, self.up * radius);
        self.quad(
            [c - r - u, c + r - u, c + r + u, c - r + u],
            Shading::Disc,
            color,
            [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]],
        );
    }

    /// A flat disc lying on the ground (the contact shadow).
    fn ground_disc(&mut self, centre: Vec3, radius: Vec2, color: [f32; 4]) {
        let c = Vec3::new(centre.x, 0.001, centre.z);
        let (x, z) = (Vec3::X * radius.x, Vec3::Z * radius.y);
        self.quad(
            [c - x - z, c + x - z, c + x + z, c - x + z],
            Shading::SoftDisc,
            color,
            [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]],
        );
    }
}

/// Onion-skin ghosts of the previous (warm) and next (cool) key.
const ONION_BEFORE: [f32; 4] = [1.0, 0.62, 0.35, 0.30];
const ONION_AFTER: [f32; 4] = [0.45, 0.85, 1.0, 0.30];

/// The selected joint's motion trail, and its keys on it.
const TRAIL_COLOR: [f32; 4] = [1.0, 0.86, 0.25, 0.55];
const TRAIL_KEY_COLOR: [f32; 4] = [1.0, 0.72, 0.2, 0.95];

/// The A/B overlay of LERP.
const LERP_COLOR: [f32; 4] = [0.78, 0.45, 1.0, 0.55];

/// The ground-truth ghost: a pale, see-through grey-blue.
const GHOST_COLOR: [f32; 4] = [0.78, 0.86, 1.0, 0.38];

fn rgba([r, g, b]: [f32; 3], a: f32) -> [f32; 4] {
    [r, g, b, a]
}

/// What one viewport pane draws besides the ground.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SceneOptions {
    /// Bones and joints of the pose.
    pub bones: bool,
    /// Onion skin, trail, LERP overlay, ground-truth ghost.
    pub overlays: bool,
}

/// The vertices of one pane: the first `ground_vertices` (grid, axes, contact shadow) go under
/// the mesh, the rest over it.
pub struct Scene {
    pub vertices: Vec<Vertex>,
    pub ground_vertices: usize,
}

/// Builds the scene of the frame on screen.
#[must_use]
pub fn build_scene(
    doc: &Document,
    view: &View,
    camera: &OrbitCamera,
    pose: &FramePose,
    points: &[ScenePoint],
    options: SceneOptions,
) -> Scene {
    let (right, up) = camera.right_up();
    let mut s = SceneBuilder {
        vertices: Vec::with_capacity(4096 + points.len() * 6),
        eye: camera.eye(),
        right,
        up,
    };
    let line_w = 0.0045 * camera.distance_m.clamp(1.0, 20.0) / 3.0;
    s.ground_grid(line_w);
    s.ground_axes(line_w);

    let n = doc.skeleton().len();
    if pose.pos.len() != n {
        let ground_vertices = s.vertices.len();
        return Scene {
            vertices: s.vertices,
            ground_vertices,
        };
    }
    // Contact shadow under the root.
    let root = pose.pos[0];
    let height = root.y.max(0.3);
    s.ground_disc(
        root,
        Vec2::new(0.45, 0.38) * height.min(1.5),
        [0.0, 0.0, 0.0, 0.45],
    );
    let ground_vertices = s.vertices.len();

    let size = FigureSize::of_height(height);
    if options.bones {
        s.bones(doc, pose, size);
    }
    if options.overlays {
        if view.onion_skin() {
            s.onion_skin(doc, view, size);
        }
        s.motion_trail(doc, view, size);
        s.lerp_overlay(doc, view, size);
        s.ground_truth_ghost(doc, view, size);
    }
    // Trails first (fainter, smaller), so the current points draw over them.
    for (x, color, alpha) in points.iter().rev() {
        let r = if *alpha < 1.0 { 0.005 } else { 0.0075 } * size.scale;
        s.disc(*x, r, rgba(*color, *alpha));
    }
    s.joints(view, pose, options.bones, size);
    Scene {
        vertices: s.vertices,
        ground_vertices,
    }
}

/// Half the ground grid's side, in metres.
const GRID_HALF_M: f32 = 5.0;

/// How large the character is drawn: with the root's height over the ground.
#[derive(Clone, Copy)]
struct FigureSize {
    scale: f32,
    /// A bone's half-width at its head and at its tail.
    head: f32,
    tail: f32,
}

impl FigureSize {
    fn of_height(height: f32) -> Self {
        let scale = (height / 0.95).clamp(0.2, 5.0);
        Self {
            scale,
            head: 0.024 * scale,
            tail: 0.011 * scale,
        }
    }
}

/// The parts of the scene, in the order they are drawn.
impl SceneBuilder {
    /// Ground grid: 10 m, a line every 0.5 m, fading out with distance from the origin.
    fn ground_grid(&mut self, line_w: f32) {
        let half = GRID_HALF_M;
        let steps = 20;
        for i in 0..=steps {
            let t = -half + i as f32 * (2.0 * half / steps as f32);
            let major = i % 2 == 0;
            let alpha = if major { 0.55 } else { 0.28 } * (1.0 - (t.abs() / half) * 0.6);
            let col = rgba([0.42, 0.45, 0.52], alpha);
            let w = if major { line_w * 1.3 } else { line_w };
            // The lines through the origin, fainter, only on the negative side: the axes draw
            // the other.
            let (t, end, col) = if t.abs() > 1e-4 {
                (t, half, col)
            } else {
                (0.0, 0.0, rgba([0.42, 0.45, 0.52], 0.3))
            };
            self.segment(
                Vec3::new(t, 0.0, -half),
                Vec3::new(t, 0.0, end),
                (w, w),
                Shading::Flat,
                col,
            );
            self.segment(
                Vec3::new(-half, 0.0, t),
                Vec3::new(end, 0.0, t),
                (w, w),
                Shading::Flat,
                col,
            );
        }
    }

    /// Axes: X red, Y green, Z blue, half a metre.
    fn ground_axes(&mut self, line_w: f32) {
        let aw = line_w * 2.2;
        let axes = [
            (Vec3::X, [0.93, 0.30, 0.30]),
            (Vec3::Y, [0.40, 0.85, 0.35]),
            (Vec3::Z, [0.35, 0.55, 0.98]),
        ];
        for (dir, col) in axes {
            let end = if dir == Vec3::Y { 0.25 } else { GRID_HALF_M };
            let a = Vec3::new(0.0, 0.002, 0.0);
            self.segment(a, a + dir * end, (aw, aw), Shading::Flat, rgba(col, 0.9));
        }
    }

    /// The bones in their body groups' colours, then the end sites.
    fn bones(&mut self, doc: &Document, pose: &FramePose, size: FigureSize) {
        let n = doc.skeleton().len();
        let group_of = |j: usize| {
            doc.anatomy()
                .and_then(|a| a.group.get(j).copied().flatten())
        };
        for j in 1..n {
            let Some(parent) = doc.skeleton().parent(j) else {
                continue;
            };
            let col = group_color(group_of(j));
            self.segment(
                pose.pos[parent],
                pose.pos[j],
                (size.head, size.tail),
                Shading::Bone,
                rgba(col, 1.0),
            );
        }
        for j in 0..n {
            if let Some(end) = doc.skeleton().joint(j).end_site {
                let tip = pose.pos[j] + pose.rot[j] * end;
                let col = group_color(group_of(j));
                self.segment(
                    pose.pos[j],
                    tip,
                    (size.head * 0.9, size.tail * 0.6),
                    Shading::Bone,
                    rgba(col, 1.0),
                );
            }
        }
    }

    /// Onion skin: the keys before and after the playhead, warm behind and cool ahead, and
    /// every Nth in-between of this gap, its colour going from the one key's to the other's.
    fn onion_skin(&mut self, doc: &Document, view: &View, size: FigureSize) {
        let t = view.playhead();
        let before = doc.keys().iter().filter(|(f, _)| *f < t).last();
        let after = doc.keys().iter().find(|(f, _)| *f > t);
        if view.onion_every() > 0
            && let Some(global) = doc.fill().global.as_deref()
            && global.num_joints == doc.skeleton().len()
        {
            let from = before.map_or(0, |(f, _)| f);
            let to = after.map_or(global.frames().saturating_sub(1), |(f, _)| f);
            let span = (to - from).max(1) as f32;
            for f in (from + view.onion_every()..to.min(global.frames()))
                .step_by(view.onion_every())
                .filter(|&f| f != t)
            {
                let a = (f - from) as f32 / span;
                let mut color: [f32; 4] =
                    std::array::from_fn(|c| ONION_BEFORE[c] * (1.0 - a) + ONION_AFTER[c] * a);
                color[3] = 0.22;
                self.skeleton_lines(
                    doc.skeleton(),
                    global.frame_pos(f),
                    (size.tail * 0.6, size.tail * 0.45),
                    color,
                );
            }
        }
        for (key, color) in [(before, ONION_BEFORE), (after, ONION_AFTER)] {
            let Some((_, pose)) = key else { continue };
            let (p, _) = fk_local_frame(doc.skeleton(), pose);
            self.skeleton_lines(
                doc.skeleton(),
                &p,
                (size.tail * 0.8, size.tail * 0.6),
                color,
            );
        }
    }

    /// The selected joint's path over the clip, with a dot at every key.
    fn motion_trail(&mut self, doc: &Document, view: &View, size: FigureSize) {
        let n = doc.skeleton().len();
        let (Some(joint), Some(global)) = (view.selected_joint(), doc.fill().global.as_deref())
        else {
            return;
        };
        if !view.motion_trail() || global.num_joints != n || joint >= n {
            return;
        }
        let w = size.tail * 0.35;
        for t in 1..global.frames() {
            self.segment(
                global.frame_pos(t - 1)[joint],
                global.frame_pos(t)[joint],
                (w, w),
                Shading::Flat,
                TRAIL_COLOR,
            );
        }
        for (t, _) in doc.keys().iter() {
            if t < global.frames() {
                self.disc(
                    global.frame_pos(t)[joint],
                    0.012 * size.scale,
                    TRAIL_KEY_COLOR,
                );
            }
        }
    }

    /// A/B: LERP of the same keys, overlaid in violet.
    fn lerp_overlay(&mut self, doc: &Document, view: &View, size: FigureSize) {
        if view.compare_lerp()
            && let Some(lerp) = doc.fill().lerp_global.as_deref()
            && lerp.num_joints == doc.skeleton().len()
            && view.playhead() < lerp.frames()
        {
            self.skeleton_lines(
                doc.skeleton(),
                lerp.frame_pos(view.playhead()),
                (size.tail, size.tail * 0.8),
                LERP_COLOR,
            );
        }
    }

    /// The ground truth (the imported motion) as a pale ghost.
    fn ground_truth_ghost(&mut self, doc: &Document, view: &View, size: FigureSize) {
        if view.show_ground_truth()
            && let Some(truth) = doc.ground_truth()
            && truth.num_joints == doc.skeleton().len()
            && view.playhead() < truth.frames()
        {
            let p = truth.frame_pos(view.playhead());
            self.skeleton_lines(
                doc.skeleton(),
                p,
                (size.tail * 0.9, size.tail * 0.7),
                GHOST_COLOR,
            );
            for x in p {
                self.disc(*x, 0.012 * size.scale, GHOST_COLOR);
            }
        }
    }

    /// The joints as discs (with `bones`; else only the selected one), the selected one larger.
    fn joints(&mut self, view: &View, pose: &FramePose, bones: bool, size: FigureSize) {
        for (j, &p) in pose.pos.iter().enumerate() {
            let selected = view.selected_joint() == Some(j);
            if !bones && !selected {
                continue;
            }
            let (r, col) = if selected {
                (0.03 * size.scale, [1.0, 0.86, 0.25])
            } else {
                (0.017 * size.scale, [0.95, 0.96, 0.98])
            };
            self.disc(p, r, rgba(col, 1.0));
        }
    }
}

/// The skinned mesh of `pose`, when the document has one and the display shows it.
#[must_use]
pub fn mesh_draw(doc: &Document, view: &View, pose: &FramePose) -> Option<MeshDraw> {
    let mesh = doc.mesh()?;
    let n = doc.skeleton().len();
    if view.display() == CharacterDisplay::Bones || n > MAX_SKIN_JOINTS || pose.pos.len() != n {
        return None;
    }
    let (rest_pos, rest_rot) = rest_globals(doc.skeleton());
    Some(MeshDraw {
        mesh: Arc::clone(mesh),
        joint_matrices: skinning_matrices(&rest_pos, &rest_rot, &pose.pos, &pose.rot),
        xray: view.display() == CharacterDisplay::Both,
    })
}

/// The pose the right half of the A/B view shows at `frame`, or why there is none.
fn compare_pose(
    doc: &Document,
    with: CompareWith,
    frame: usize,
) -> Result<FramePose, &'static str> {
    let motion = match with {
        CompareWith::Lerp => doc
            .fill()
            .lerp_global
            .as_deref()
            // The fill is LERP itself.
            .or(doc
                .fill()
                .global
                .as_deref()
                .filter(|_| doc.fill().method == Some(FillMethod::Lerp))),
        CompareWith::GroundTruth => doc.ground_truth(),
    }
    .ok_or(match with {
        CompareWith::Lerp => "LERP not filled yet",
        CompareWith::GroundTruth => "no ground truth",
    })?;
    if motion.num_joints != doc.skeleton().len() || frame >= motion.frames() {
        return Err("not available at this frame");
    }
    Ok(FramePose {
        pos: motion.frame_pos(frame).to_vec(),
        rot: motion.frame_rot(frame).to_vec(),
    })
}

/// What the viewport does, for the status line (out of the picture).
pub const VIEWPORT_HINT: &str = "Drag: orbit · Shift/right drag: pan · wheel: zoom to the cursor · click: select · drag a ring: turn (Ctrl: snap) · drag a square: reach with a hand, foot or the head · drag the hips: move the body, planted feet stay · F: frame";

/// Draws the viewport into the remaining space of `ui`; returns whether the pointer is over it.
#[allow(clippy::too_many_arguments)]
pub fn viewport_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    state: &mut ViewportState,
    gpu: bool,
    pose: &FramePose,
    points: &[ScenePoint],
    commands: &mut Vec<Command>,
) -> bool {
    let rect = ui.available_rect_before_wrap();
    let response = ui.allocate_rect(rect, Sense::click_and_drag());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "3D viewport"));
    if let Some(framing) = state.frame_requested.take() {
        state.frame(doc, view, pose, framing);
    }
    state.follow_root(pose);

    // One pane, or two side by side (A: the fill, B: what it is compared with) under one camera.
    let (pane_a, pane_b) = match view.side_by_side() {
        Some(with) => {
            let (a, b) = rect.split_left_right_at_fraction(0.5);
            (a, Some((b, with)))
        }
        None => (rect, None),
    };
    // IK handles first, then the gizmo of the selected joint: each takes drags that start on it.
    let ik = ik_input(
        ui,
        &response,
        pane_a,
        &state.camera,
        doc,
        view,
        pose,
        &mut state.ik,
        commands,
    );
    let gizmo = gizmo_input(
        ui,
        &response,
        pane_a,
        &state.camera,
        state.gizmo_space,
        doc,
        view,
        pose,
        &mut state.gizmo,
        !ik.owns_pointer,
        commands,
    );
    let gizmo_owns = ik.owns_pointer || gizmo.is_some_and(|g| g.owns_pointer);
    camera_input(ui, &response, pane_a, &mut state.camera, gizmo_owns);
    let camera = state.camera;
    let screen: Vec<Option<Pos2>> = pose
        .pos
        .iter()
        .map(|p| camera.project(pane_a, *p))
        .collect();
    if response.clicked()
        && let Some(pointer) = response.interact_pointer_pos()
        && pane_a.contains(pointer)
    {
        commands
            .push(ViewCommand::SelectJoint(pick_nearest(&screen, pointer, PICK_RADIUS_PT)).into());
    }

    let painter = ui.painter_at(rect);
    let panes = Panes {
        ui,
        doc,
        view,
        camera,
        gpu,
        bones: doc.mesh().is_none() || view.display().draws_bones(),
    };
    panes.draw(pane_a, 0, pose, points, true);
    if let Some((pane, with)) = pane_b {
        panes.compare(&painter, pane_a, pane, with);
    }
    draw_ik(&ui.painter_at(pane_a), pane_a, &camera, pose, &ik);
    if let Some(g) = gizmo {
        draw_gizmo(&ui.painter_at(pane_a), pane_a, &camera, g);
    }
    toolbar_ui(ui, rect, state);
    paint_readouts(&painter, rect, doc, view, &screen);
    response.hovered()
}

/// The camera: drag to orbit (Shift, right or middle button: pan) unless a handle owns the
/// drag; the wheel zooms to the pointer.
fn camera_input(
    ui: &egui::Ui,
    response: &egui::Response,
    pane_a: Rect,
    camera: &mut OrbitCamera,
    handle_owns: bool,
) {
    let pan = ui.input(|i| i.modifiers.shift)
        || response.dragged_by(egui::PointerButton::Secondary)
        || response.dragged_by(egui::PointerButton::Middle);
    if response.dragged() && !handle_owns {
        if pan {
            camera.pan(response.drag_delta(), response.rect.height());
        } else {
            camera.orbit(response.drag_delta());
        }
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y + (i.zoom_delta() - 1.0) * 400.0);
        if scroll != 0.0 {
            match response.hover_pos() {
                Some(pointer) => camera.zoom_at(scroll, pane_a, pointer),
                None => camera.zoom(scroll),
            }
        }
    }
}

/// What every pane is drawn with: one camera, the GPU or the flat fallback.
struct Panes<'a> {
    ui: &'a egui::Ui,
    doc: &'a Document,
    view: &'a View,
    camera: OrbitCamera,
    gpu: bool,
    bones: bool,
}

impl Panes<'_> {
    /// Draws `pose` into `pane` (render slot `slot`), with `points` and perhaps the overlays.
    fn draw(&self, pane: Rect, slot: u32, pose: &FramePose, points: &[ScenePoint], overlays: bool) {
        let (ui, doc, view, camera) = (self.ui, self.doc, self.view, &self.camera);
        let painter = ui.painter_at(pane);
        if self.gpu {
            let ppp = ui.ctx().pixels_per_point();
            let size_px = [
                (pane.width() * ppp).round().max(1.0) as u32,
                (pane.height() * ppp).round().max(1.0) as u32,
            ];
            let options = SceneOptions {
                bones: self.bones,
                overlays,
            };
            let scene = build_scene(doc, view, camera, pose, points, options);
            let callback = ViewportCallback {
                slot,
                clip_from_world: camera.clip_from_world(pane.aspect_ratio()),
                eye: camera.eye(),
                vertices: scene.vertices,
                ground_vertices: scene.ground_vertices,
                mesh: mesh_draw(doc, view, pose),
                size_px,
                background: BACKGROUND,
            };
            painter.add(egui_wgpu::Callback::new_paint_callback(pane, callback));
        } else {
            let screen: Vec<Option<Pos2>> =
                pose.pos.iter().map(|p| camera.project(pane, *p)).collect();
            draw_flat(&painter, pane, doc, &screen);
        }
    }

    /// The B pane: what the fill is compared with (or why there is none), both panes labelled,
    /// a line between them (with `painter`, the whole viewport's).
    fn compare(&self, painter: &egui::Painter, pane_a: Rect, pane: Rect, with: CompareWith) {
        let (ui, doc) = (self.ui, self.doc);
        match compare_pose(doc, with, self.view.playhead()) {
            Ok(b) => self.draw(pane, 1, &b, &[], false),
            Err(why) => {
                ui.painter_at(pane)
                    .rect_filled(pane, 0.0, Color32::from_rgb(27, 29, 34));
                pane_label(
                    &ui.painter_at(pane),
                    pane.translate(Vec2::new(0.0, 24.0)),
                    why,
                );
            }
        }
        let method = doc.fill().method.unwrap_or(doc.interpolator());
        pane_label(
            &ui.painter_at(pane_a),
            pane_a,
            &format!("A · {}", method.label()),
        );
        pane_label(&ui.painter_at(pane), pane, &format!("B · {}", with.label()));
        painter.line_segment(
            [pane.left_top(), pane.left_bottom()],
            Stroke::new(1.0, Color32::from_gray(70)),
        );
    }
}

/// A pane's label, under the toolbar.
fn pane_label(painter: &egui::Painter, pane: Rect, text: &str) {
    painter.text(
        pane.left_top() + Vec2::new(10.0, 38.0),
        egui::Align2::LEFT_TOP,
        text,
        egui::FontId::proportional(14.0),
        Color32::from_gray(215),
    );
}

/// Overlays drawn with the 2D painter: the selected joint's name (at its place on `screen`),
/// the frame counter.
fn paint_readouts(
    painter: &egui::Painter,
    rect: Rect,
    doc: &Document,
    view: &View,
    screen: &[Option<Pos2>],
) {
    if let Some(j) = view.selected_joint()
        && let Some(Some(p)) = screen.get(j)
    {
        painter.text(
            *p + Vec2::new(12.0, -12.0),
            egui::Align2::LEFT_BOTTOM,
            &doc.skeleton().joint(j).name,
            egui::FontId::proportional(14.0),
            Color32::from_rgb(255, 220, 64),
        );
    }
    let key_or_fill = if doc.keys().contains(view.playhead()) {
        "key"
    } else {
        "in-between"
    };
    painter.text(
        rect.left_bottom() + Vec2::new(10.0, -8.0),
        egui::Align2::LEFT_BOTTOM,
        format!(
            "frame {} / {} · {key_or_fill}",
            view.playhead(),
            doc.frames() - 1
        ),
        egui::FontId::monospace(13.0),
        Color32::from_gray(170),
    );
}

/// Without wgpu (tests that do not render): lines with egui's painter.
fn draw_flat(painter: &egui::Painter, rect: Rect, doc: &Document, screen: &[Option<Pos2>]) {
    painter.rect_filled(rect, 0.0, Color32::from_rgb(27, 29, 34));
    for j in 1..screen.len() {
        if let Some(p) = doc.skeleton().parent(j)
            && let (Some(a), Some(b)) = (screen[p], screen[j])
        {
            painter.line_segment([a, b], Stroke::new(3.0, Color32::from_gray(220)));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_io::character::default_character;

    #[test]
    fn scene_has_the_grid_and_every_bone_and_joint() {
        let doc = Document::from_character(default_character().expect("bundled"));
        let cam = OrbitCamera::default();
        let view = View::default();
        let pose = FramePose::at(&doc, view.playhead());
        let all = SceneOptions {
            bones: true,
            overlays: true,
        };
        let empty = build_scene(&doc, &view, &cam, &pose, &[], all).vertices;
        assert_eq!(empty.len() % 6, 0, "whole quads");
        let with_points =
            build_scene(&doc, &view, &cam, &pose, &[(Vec3::ONE, [1.0; 3], 1.0)], all).vertices;
        assert_eq!(with_points.len(), empty.len() + 6);
        assert!(
            empty
                .iter()
                .all(|v| v.pos_in_world.iter().all(|c| c.is_finite()))
        );
    }
}
