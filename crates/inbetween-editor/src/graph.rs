//! The graph view: the selected joint's channels as curves over the clip (local rotation as
//! Euler angles in a chosen order, or as quaternion components; the root's position), the filled
//! frames as lines and the keys as points on them. Drag a key point up or down to change that
//! channel of the key's pose, sideways to move the key in time; one drag is one undo step.
//!
//! Drawn with egui's painter rather than `egui_plot`: the view shares the timeline's frame axis
//! (zoom and scroll), and dragging single points of a curve is not something `egui_plot` offers.

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, Vec2};
use glam::{EulerRot, Quat, Vec3};

use crate::command::Command;
use crate::document::{Document, EditCommand};
use crate::timeline::{FrameAxis, TimelineState};
use crate::view::View;

const CURVE_COLORS: [Color32; 4] = [
    Color32::from_rgb(236, 84, 84),
    Color32::from_rgb(110, 214, 96),
    Color32::from_rgb(92, 150, 250),
    Color32::from_rgb(220, 220, 220),
];
/// How close (points) the pointer must be to a key point to take it.
const HIT_PT: f32 = 7.0;
/// A drag decides between up/down and sideways after this many points.
const AXIS_LOCK_PT: f32 = 4.0;

/// What the curves show.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Channels {
    /// Euler angles (degrees) in this order.
    #[default]
    EulerZyx,
    EulerXyz,
    EulerYxz,
    /// The four quaternion components.
    Quaternion,
    /// The root's position (metres).
    RootPosition,
}

impl Channels {
    pub const ALL: [Self; 5] = [
        Self::EulerZyx,
        Self::EulerXyz,
        Self::EulerYxz,
        Self::Quaternion,
        Self::RootPosition,
    ];

    #[must_use]
    pub const fn label(self) -> &'static str {
        match self {
            Self::EulerZyx => "Euler ZYX",
            Self::EulerXyz => "Euler XYZ",
            Self::EulerYxz => "Euler YXZ",
            Self::Quaternion => "Quaternion",
            Self::RootPosition => "Root position",
        }
    }

    fn names(self) -> &'static [&'static str] {
        match self {
            Self::Quaternion => &["w", "x", "y", "z"],
            _ => &["x", "y", "z"],
        }
    }

    fn euler(self) -> Option<EulerRot> {
        match self {
            Self::EulerZyx => Some(EulerRot::ZYX),
            Self::EulerXyz => Some(EulerRot::XYZ),
            Self::EulerYxz => Some(EulerRot::YXZ),
            Self::Quaternion | Self::RootPosition => None,
        }
    }

    /// The channel values of a rotation and root position, in `names()` order. Euler angles in
    /// degrees, reported as x, y, z whatever the order.
    #[must_use]
    pub fn values(self, rot: Quat, root: Vec3) -> Vec<f32> {
        match self {
            Self::Quaternion => vec![rot.w, rot.x, rot.y, rot.z],
            Self::RootPosition => root.to_array().to_vec(),
            _ => {
                let order = self.euler().unwrap_or(EulerRot::ZYX);
                let (a, b, c) = rot.to_euler(order);
                let xyz = match order {
                    EulerRot::ZYX => [c, b, a],
                    EulerRot::YXZ => [b, a, c],
                    _ => [a, b, c],
                };
                xyz.map(f32::to_degrees).to_vec()
            }
        }
    }

    /// The rotation and root position with channel `channel` set to `value`.
    #[must_use]
    pub fn with_value(self, rot: Quat, root: Vec3, channel: usize, value: f32) -> (Quat, Vec3) {
        let mut v = self.values(rot, root);
        if let Some(c) = v.get_mut(channel) {
            *c = value;
        }
        match self {
            Self::Quaternion => (Quat::from_xyzw(v[1], v[2], v[3], v[0]).normalize(), root),
            Self::RootPosition => (rot, Vec3::new(v[0], v[1], v[2])),
            _ => {
                let order = self.euler().unwrap_or(EulerRot::ZYX);
                let [x, y, z] = [v[0], v[1], v[2]].map(f32::to_radians);
                let q = match order {
                    EulerRot::ZYX => Quat::from_euler(order, z, y, x),
                    EulerRot::YXZ => Quat::from_euler(order, y, x, z),
                    _ => Quat::from_euler(order, x, y, z),
                };
                (q, root)
            }
        }
    }
}

/// Makes angle curves continuous: each value is moved by whole turns to be nearest the one before.
fn unwrap_degrees(values: &mut [f32]) {
    for i in 1..values.len() {
        let d = values[i] - values[i - 1];
        values[i] -= (d / 360.0).round() * 360.0;
    }
}

/// What a graph's curves are made of: document, its revision, the fill's revision, the joint,
/// the channels.
type CurveKey = (u64, u64, u64, usize, Channels);
/// Per channel, a value per frame.
type Curves = std::sync::Arc<Vec<Vec<f32>>>;

/// The graph view's own state.
#[derive(Clone, Debug, Default)]
pub struct GraphState {
    pub channels: Channels,
    drag: Option<GraphDrag>,
    /// The curves last drawn and what they were made of (document, its revision, the fill's
    /// revision, the joint, the channels): made again only when one changes.
    cache: Option<(CurveKey, Curves)>,
}

impl GraphState {
    fn curves(&mut self, doc: &Document, joint: usize) -> Curves {
        let key = (
            doc.id(),
            doc.revision(),
            doc.fill().revision,
            joint,
            self.channels,
        );
        match &self.cache {
            Some((k, c)) if *k == key => c.clone(),
            _ => {
                let c = std::sync::Arc::new(curves(doc, joint, self.channels));
                self.cache = Some((key, c.clone()));
                c
            }
        }
    }
}

#[derive(Clone, Debug)]
struct GraphDrag {
    frame: usize,
    channel: usize,
    start: Pos2,
    /// Locked to up/down (`Some(false)`) or sideways (`Some(true)`) once the pointer moved.
    sideways: Option<bool>,
    start_value: f32,
    units_per_pt: f32,
}

/// The curves of `joint` over every frame: per channel, the values of the fill (keys where the
/// fill is stale or missing), read straight from the clip without copying poses.
fn curves(doc: &Document, joint: usize, channels: Channels) -> Vec<Vec<f32>> {
    let n = channels.names().len();
    let frames = doc.frames();
    let mut out = vec![Vec::with_capacity(frames); n];
    let clip = doc
        .fill()
        .clip
        .as_deref()
        .filter(|c| c.frames() == frames && c.num_joints() == doc.skeleton().len());
    for f in 0..frames {
        let (rot, root) = match (doc.keys().get(f), clip) {
            (Some(key), _) => (key.rot_local[joint], key.root_pos),
            (None, Some(c)) => (c.frame_rotations(f)[joint], c.root_positions()[f]),
            (None, None) => {
                let pose = doc.pose_at(f);
                (pose.rot_local[joint], pose.root_pos)
            }
        };
        for (c, v) in channels.values(rot, root).into_iter().enumerate() {
            out[c].push(v);
        }
    }
    if channels.euler().is_some() {
        for c in &mut out {
            unwrap_degrees(c);
        }
    }
    out
}

/// The values the plot spans over `frames`: every curve's, padded by 8 % (a flat curve ± 1).
fn value_range(curves: &[Vec<f32>], frames: std::ops::Range<usize>) -> (f32, f32) {
    let (lo, hi) = curves
        .iter()
        .flat_map(|c| c[frames.clone()].iter().copied())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo.is_finite() && hi > lo + 1e-6 {
        let pad = (hi - lo) * 0.08;
        (lo - pad, hi + pad)
    } else {
        (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0)
    }
}

/// The graph of the selected joint. Returns whether the pointer is over it.
pub fn graph_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    timeline: &TimelineState,
    state: &mut GraphState,
    commands: &mut Vec<Command>,
) -> bool {
    let Some(joint) = view.selected_joint().filter(|&j| j < doc.skeleton().len()) else {
        ui.weak("Select a joint to see its curves.");
        return false;
    };
    channels_bar_ui(ui, doc, joint, state);
    if state.channels == Channels::RootPosition && joint != 0 {
        state.channels = Channels::default();
    }
    let curves = state.curves(doc, joint);
    let (rect, response) = ui.allocate_exact_size(
        Vec2::new(ui.available_width(), ui.available_height().max(80.0)),
        Sense::click_and_drag(),
    );
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "Curves"));
    let plot = Plot::new(rect, FrameAxis::of(rect, doc.frames(), timeline), &curves);
    let key_frames: Vec<usize> = doc.keys().key_frames();
    drag_key_point(ui, &plot, doc, joint, &response, state, commands);
    paint_plot(ui, &plot, doc, view, &key_frames);
    response.hovered()
}

/// The line above the plot: whose curves, the channel choice, each curve's colour.
fn channels_bar_ui(ui: &mut egui::Ui, doc: &Document, joint: usize, state: &mut GraphState) {
    ui.horizontal(|ui| {
        ui.label(
            egui::RichText::new(format!("Curves of {}", doc.skeleton().joint(joint).name)).strong(),
        );
        for c in Channels::ALL {
            if c == Channels::RootPosition && joint != 0 {
                continue;
            }
            if ui
                .selectable_label(state.channels == c, c.label())
                .clicked()
            {
                state.channels = c;
            }
        }
        for (i, name) in state.channels.names().iter().enumerate() {
            ui.colored_label(CURVE_COLORS[i], *name);
        }
    });
}

/// The plot: its frames across (the timeline's) and its values up, and the curves in it.
struct Plot<'a> {
    rect: Rect,
    /// `rect` less a margin above and below: where the values go.
    area: Rect,
    axis: FrameAxis,
    /// The values at the bottom and the top of `area`.
    lo: f32,
    hi: f32,
    curves: &'a [Vec<f32>],
}

impl<'a> Plot<'a> {
    fn new(rect: Rect, axis: FrameAxis, curves: &'a [Vec<f32>]) -> Self {
        let (lo, hi) = value_range(curves, axis.visible_frames());
        Self {
            rect,
            area: rect.shrink2(Vec2::new(0.0, 6.0)),
            axis,
            lo,
            hi,
            curves,
        }
    }

    fn y_of(&self, v: f32) -> f32 {
        self.area.bottom() - (v - self.lo) / (self.hi - self.lo) * self.area.height()
    }

    /// Curve `c` at frame `f`.
    fn point(&self, f: usize, c: usize) -> Pos2 {
        Pos2::new(self.axis.x(f), self.y_of(self.curves[c][f]))
    }

    /// The key point (frame, channel) nearest `p`, when it is close enough.
    fn hit(&self, key_frames: &[usize], p: Pos2) -> Option<(usize, usize)> {
        key_frames
            .iter()
            .filter(|f| self.axis.in_view(**f))
            .flat_map(|&f| (0..self.curves.len()).map(move |c| (f, c)))
            .map(|(f, c)| ((f, c), self.point(f, c).distance(p)))
            .filter(|(_, d)| *d < HIT_PT)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(k, _)| k)
    }
}

/// Dragging a key point: up and down sets its value, sideways moves the key; one undo step.
fn drag_key_point(
    ui: &egui::Ui,
    plot: &Plot,
    doc: &Document,
    joint: usize,
    response: &egui::Response,
    state: &mut GraphState,
    commands: &mut Vec<Command>,
) {
    if response.drag_started()
        && let Some(start) = ui.input(|i| i.pointer.press_origin())
        && let Some((frame, channel)) = plot.hit(&doc.keys().key_frames(), start)
    {
        state.drag = Some(GraphDrag {
            frame,
            channel,
            start,
            sideways: None,
            start_value: plot.curves[channel][frame],
            units_per_pt: (plot.hi - plot.lo) / plot.area.height().max(1.0),
        });
        commands.push(EditCommand::BeginGroup.into());
        commands.push(EditCommand::SelectKey(Some(frame)).into());
    }
    let channels = state.channels;
    if let Some(d) = state.drag.as_mut()
        && let Some(pointer) = response.interact_pointer_pos()
        && response.dragged()
    {
        drag_to(d, pointer, plot, doc, (joint, channels), commands);
    }
    if state.drag.is_some() && (response.drag_stopped() || !ui.input(|i| i.pointer.any_down())) {
        state.drag = None;
        commands.push(EditCommand::EndGroup.into());
    }
}

/// The drag `d` at `pointer`: once locked to an axis, the key's move or its new value on the
/// channel of `joint`'s `channels`.
fn drag_to(
    d: &mut GraphDrag,
    pointer: Pos2,
    plot: &Plot,
    doc: &Document,
    (joint, channels): (usize, Channels),
    commands: &mut Vec<Command>,
) {
    let moved = pointer - d.start;
    if d.sideways.is_none() && moved.length() > AXIS_LOCK_PT {
        d.sideways = Some(moved.x.abs() > moved.y.abs());
    }
    match d.sideways {
        Some(true) => {
            let to = plot.axis.frame_at(pointer.x);
            if to != d.frame && !doc.keys().contains(to) {
                commands.push(EditCommand::MoveKey { from: d.frame, to }.into());
                d.frame = to;
            }
        }
        Some(false) => {
            if let Some(key) = doc.keys().get(d.frame) {
                let value = d.start_value - moved.y * d.units_per_pt;
                let rot = key.rot_local.get(joint).copied().unwrap_or(Quat::IDENTITY);
                let (rot, root) = channels.with_value(rot, key.root_pos, d.channel, value);
                commands.push(
                    EditCommand::SetKeyJoint {
                        frame: d.frame,
                        joint,
                        rot_local: rot,
                        root_pos: (channels == Channels::RootPosition).then_some(root),
                    }
                    .into(),
                );
            }
        }
        None => {}
    }
}

/// Draws the plot: the zero line, the range's labels, each curve with its key points, the
/// playhead.
fn paint_plot(ui: &egui::Ui, plot: &Plot, doc: &Document, view: &View, key_frames: &[usize]) {
    let rect = plot.rect;
    let (lo, hi) = (plot.lo, plot.hi);
    let painter = ui.painter_at(rect);
    let visuals = ui.visuals();
    painter.rect_filled(rect, 4.0, visuals.extreme_bg_color);
    if lo < 0.0 && hi > 0.0 {
        painter.line_segment(
            [
                Pos2::new(rect.left(), plot.y_of(0.0)),
                Pos2::new(rect.right(), plot.y_of(0.0)),
            ],
            Stroke::new(1.0, visuals.faint_bg_color.gamma_multiply(2.0)),
        );
    }
    painter.text(
        rect.left_top() + Vec2::new(4.0, 2.0),
        egui::Align2::LEFT_TOP,
        format!("{hi:.2}"),
        egui::FontId::monospace(9.5),
        visuals.weak_text_color(),
    );
    painter.text(
        rect.left_bottom() + Vec2::new(4.0, -2.0),
        egui::Align2::LEFT_BOTTOM,
        format!("{lo:.2}"),
        egui::FontId::monospace(9.5),
        visuals.weak_text_color(),
    );
    let painter = painter.with_clip_rect(FrameAxis::frames_rect(rect));
    for (c, curve) in plot.curves.iter().enumerate() {
        painter.add(egui::Shape::line(
            curve_line(plot, curve),
            Stroke::new(1.5, CURVE_COLORS[c]),
        ));
        for &f in key_frames.iter().filter(|f| plot.axis.in_view(**f)) {
            let selected = doc.selected_key() == Some(f);
            painter.circle(
                plot.point(f, c),
                if selected { 4.5 } else { 3.5 },
                if selected {
                    Color32::WHITE
                } else {
                    CURVE_COLORS[c]
                },
                Stroke::new(1.0, Color32::from_gray(20)),
            );
        }
    }
    if plot.axis.in_view(view.playhead()) {
        let x = plot.axis.x(view.playhead());
        painter.line_segment(
            [Pos2::new(x, rect.top()), Pos2::new(x, rect.bottom())],
            Stroke::new(1.5, Color32::from_rgb(240, 80, 80)),
        );
    }
}

/// The points of `curve`'s line over the frames in view: at most about two a pixel column, the
/// lowest and highest value there.
fn curve_line(plot: &Plot, curve: &[f32]) -> Vec<Pos2> {
    let (axis, visible) = (plot.axis, plot.axis.visible_frames());
    let per_column = (visible.len() as f32 / plot.rect.width().max(1.0))
        .floor()
        .max(1.0) as usize;
    if per_column <= 1 {
        return visible
            .map(|f| Pos2::new(axis.x(f), plot.y_of(curve[f])))
            .collect();
    }
    visible
        .clone()
        .step_by(per_column)
        .flat_map(|f| {
            let end = (f + per_column).min(visible.end);
            let (lo, hi) = curve[f..end]
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(*v), hi.max(*v))
                });
            let x = axis.x(f);
            [Pos2::new(x, plot.y_of(lo)), Pos2::new(x, plot.y_of(hi))]
        })
        .collect()
}

/// A key point's place on screen in the graph of `rect` (for tests that drag one).
#[must_use]
pub fn key_point(
    doc: &Document,
    view: &View,
    timeline: &TimelineState,
    channels: Channels,
    rect: Rect,
    frame: usize,
    channel: usize,
) -> Option<Pos2> {
    let joint = view.selected_joint()?;
    let curves = curves(doc, joint, channels);
    let plot = Plot::new(rect, FrameAxis::of(rect, doc.frames(), timeline), &curves);
    let v = *curves.get(channel)?.get(frame)?;
    Some(Pos2::new(plot.axis.x(frame), plot.y_of(v)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channel_values_round_trip_for_every_order() {
        let q = Quat::from_euler(EulerRot::ZYX, 0.4, -0.3, 0.9);
        let root = Vec3::new(0.1, 0.9, -0.2);
        for c in Channels::ALL {
            let v = c.values(q, root);
            for (i, &value) in v.iter().enumerate() {
                let (q2, r2) = c.with_value(q, root, i, value);
                assert!(q2.angle_between(q) < 1e-4, "{c:?} channel {i}");
                assert!(r2.distance(root) < 1e-6);
            }
        }
        // Setting Euler x (ZYX order) to 30° gives that angle back.
        let (q2, _) = Channels::EulerZyx.with_value(q, root, 0, 30.0);
        assert!((Channels::EulerZyx.values(q2, root)[0] - 30.0).abs() < 1e-3);
    }

    #[test]
    fn angles_unwrap_into_continuous_curves() {
        let mut v = vec![170.0, 179.0, -178.0, -170.0];
        unwrap_degrees(&mut v);
        assert_eq!(v, vec![170.0, 179.0, 182.0, 190.0]);
    }
}
