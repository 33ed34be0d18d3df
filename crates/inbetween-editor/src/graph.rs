//! The graph view: the selected joint's channels as curves over the clip (local rotation as
//! Euler angles in a chosen order, or as quaternion components; the root's position), the filled
//! frames as lines and the keys as points on them. Drag a key point up or down to change that
//! channel of the key's pose, sideways to move the key in time; one drag is one undo step.
//!
//! Handles (as Blender's graph editor): the selected key shows, on every curve, a handle either
//! side of its point along the slope the cubic fill passes the key with. Dragging a handle end
//! sets a free tangent of that joint at that key (the same slope both sides: aligned handles),
//! one undo step per drag. The fill works on quaternions, so a handle's slope in one shown
//! channel is mapped back to an angular velocity numerically ([`Channels::velocity_of`]); root
//! position handles are the velocity itself. A right click on a key point opens its handle type
//! (Auto, Auto clamped, Flat, and Free when the joint has a free tangent there) and Reset
//! handles. Only the cubic fill reads tangents: with LERP, hold or PC-MRL between two keys the
//! handles show what cubic would do. The value axis is labelled; the readout names the hovered or
//! dragged key or handle; Frame all (Home over the graph) and Frame selected (the period key)
//! fit the values and the shared frame axis.
//!
//! Drawn with egui's painter rather than `egui_plot`: the view shares the timeline's frame axis
//! (zoom and scroll), and dragging single points of a curve is not something `egui_plot` offers.

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, Vec2};
use glam::{EulerRot, Quat, Vec3};

use crate::command::Command;
use crate::document::{Document, EditCommand, FreeTangent, TangentChannel, TangentMode};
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
/// How long a handle is drawn (points), whatever its slope.
const HANDLE_PT: f32 = 36.0;
/// The step (frames) of the numerical map between channel slopes and angular velocities.
const SLOPE_STEP: f32 = 0.05;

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
            Self::RootPosition => (rot, Vec3::new(v[0], v[1], v[2])),
            _ => (self.rotation_of(&v), root),
        }
    }

    /// The rotation whose channel values ([`Channels::values`]) are `v` (the identity for the
    /// root position's channels).
    fn rotation_of(self, v: &[f32]) -> Quat {
        match self {
            Self::Quaternion => Quat::from_xyzw(v[1], v[2], v[3], v[0]).normalize(),
            Self::RootPosition => Quat::IDENTITY,
            _ => {
                let order = self.euler().unwrap_or(EulerRot::ZYX);
                let [x, y, z] = [v[0], v[1], v[2]].map(f32::to_radians);
                match order {
                    EulerRot::ZYX => Quat::from_euler(order, z, y, x),
                    EulerRot::YXZ => Quat::from_euler(order, y, x, z),
                    _ => Quat::from_euler(order, x, y, z),
                }
            }
        }
    }

    /// The channels' slopes (units per frame) of a joint at `rot` turning with angular velocity
    /// `velocity` (its local frame, radians per frame), or of the root moving with `velocity`
    /// (metres per frame).
    #[must_use]
    pub fn slopes(self, rot: Quat, velocity: Vec3) -> Vec<f32> {
        match self {
            Self::RootPosition => velocity.to_array().to_vec(),
            Self::Quaternion => {
                let t = quat_tangent(rot, velocity);
                vec![t[0], t[1], t[2], t[3]]
            }
            _ => {
                let step = |s: f32| rot * Quat::from_scaled_axis(velocity * (s * SLOPE_STEP));
                let (after, before) = (
                    self.values(step(1.0), Vec3::ZERO),
                    self.values(step(-1.0), Vec3::ZERO),
                );
                after
                    .iter()
                    .zip(&before)
                    .map(|(a, b)| {
                        let d = a - b;
                        (d - (d / 360.0).round() * 360.0) / (2.0 * SLOPE_STEP)
                    })
                    .collect()
            }
        }
    }

    /// The velocity whose channel slopes at `rot` are `slopes` (the inverse of
    /// [`Channels::slopes`]): Euler rates are turned into the angular velocity numerically,
    /// `ω = (log(q⁻¹ q(e + ε ė)) − log(q⁻¹ q(e − ε ė))) / 2ε`; a quaternion rate is projected
    /// onto the rotations (the part along `rot` would change its length, not the rotation).
    #[must_use]
    pub fn velocity_of(self, rot: Quat, slopes: &[f32]) -> Vec3 {
        let s = |i: usize| slopes.get(i).copied().unwrap_or(0.0);
        match self {
            Self::RootPosition => Vec3::new(s(0), s(1), s(2)),
            Self::Quaternion => {
                // ω = 2 · vec(q* ⊗ ṫ), ṫ = (w, x, y, z) rates.
                let (tw, tv) = (s(0), Vec3::new(s(1), s(2), s(3)));
                let qv = Vec3::new(rot.x, rot.y, rot.z);
                2.0 * (rot.w * tv - tw * qv - qv.cross(tv))
            }
            _ => {
                let e: Vec<f32> = self.values(rot, Vec3::ZERO);
                let at = |sign: f32| {
                    let v: Vec<f32> = e
                        .iter()
                        .enumerate()
                        .map(|(i, x)| x + sign * SLOPE_STEP * s(i))
                        .collect();
                    self.rotation_of(&v)
                };
                let q0 = self.rotation_of(&e);
                let log = |q: Quat| (q0.conjugate() * q).to_scaled_axis();
                (log(at(1.0)) - log(at(-1.0))) / (2.0 * SLOPE_STEP)
            }
        }
    }

    /// The unit of the channels' values, as written after a number.
    #[must_use]
    pub const fn unit(self) -> &'static str {
        match self {
            Self::Quaternion => "",
            Self::RootPosition => " m",
            _ => "°",
        }
    }
}

/// The quaternion derivative `½ q ⊗ (0, ω)` as `[w, x, y, z]`.
fn quat_tangent(q: Quat, omega: Vec3) -> [f32; 4] {
    let h = omega * 0.5;
    let qv = Vec3::new(q.x, q.y, q.z);
    let v = q.w * h + qv.cross(h);
    [-qv.dot(h), v.x, v.y, v.z]
}

/// The tangent channel the curves of `joint` in `channels` show.
fn tangent_channel(channels: Channels, joint: usize) -> TangentChannel {
    match channels {
        Channels::RootPosition => TangentChannel::RootPosition,
        _ => TangentChannel::Rotation(joint),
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

/// What the handles are made of: document, its revision, the selected key, the joint, the
/// channels.
type HandleKey = (u64, u64, Option<usize>, usize, Channels);

/// Which way a framing button or key fits the view.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Framing {
    /// Every frame, the values following the frames in view.
    All,
    /// The selected key and the keys either side.
    Selected,
}

/// A handle of a key: before it or after it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HandleSide {
    Left,
    Right,
}

impl HandleSide {
    fn sign(self) -> f32 {
        match self {
            Self::Left => -1.0,
            Self::Right => 1.0,
        }
    }
}

/// The graph view's own state.
#[derive(Clone, Debug, Default)]
pub struct GraphState {
    pub channels: Channels,
    drag: Option<GraphDrag>,
    /// The curves last drawn and what they were made of (document, its revision, the fill's
    /// revision, the joint, the channels): made again only when one changes.
    cache: Option<(CurveKey, Curves)>,
    /// The values at the bottom and top, set by Frame selected; `None`: fit the frames in view.
    range: Option<(f32, f32)>,
    /// The handles last drawn and what they were made of (document, its revision, the
    /// selected key, the joint, the channels): a partial key set is completed to find them.
    handles: Option<(HandleKey, Option<Handles>)>,
    /// The key whose handle menu is open.
    menu: Option<usize>,
    /// Whether the pointer was over the plot last frame (for Home and the period key).
    hovered: bool,
    framing: Option<Framing>,
    /// The frame axis' view a framing asks for, for the app to give the timeline: the first
    /// frame and how many (`None`: the whole clip).
    zoom_request: Option<Option<(f32, f32)>>,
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

    fn handles(&mut self, doc: &Document, joint: usize) -> Option<Handles> {
        let key = (
            doc.id(),
            doc.revision(),
            doc.selected_key(),
            joint,
            self.channels,
        );
        match &self.handles {
            Some((k, h)) if *k == key => h.clone(),
            _ => {
                let h = handles(doc, joint, self.channels);
                self.handles = Some((key, h.clone()));
                h
            }
        }
    }

    /// Home (frame all) and the period key (frame selected) while the pointer is over the
    /// graph: taken before the app's own shortcuts (Home also moves the playhead to 0).
    pub fn take_framing_keys(&mut self, ctx: &egui::Context) {
        if !self.hovered || ctx.egui_wants_keyboard_input() {
            return;
        }
        ctx.input_mut(|i| {
            if i.consume_key(egui::Modifiers::NONE, egui::Key::Home) {
                self.framing = Some(Framing::All);
            }
            if i.consume_key(egui::Modifiers::NONE, egui::Key::Period) {
                self.framing = Some(Framing::Selected);
            }
        });
    }

    /// The frame axis' view a framing asked for, once: `Some(None)` the whole clip,
    /// `Some(Some((first, count)))` those frames.
    pub fn take_zoom_request(&mut self) -> Option<Option<(f32, f32)>> {
        self.zoom_request.take()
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
    /// The values at the bottom and top when the drag started: kept while it lasts.
    range: (f32, f32),
    /// Dragging a handle of the key rather than its point.
    handle: Option<HandleDrag>,
}

#[derive(Clone, Debug)]
struct HandleDrag {
    side: HandleSide,
    /// The handles when the drag started (the other channels keep their slopes).
    handles: Handles,
}

/// The handles of the selected key on the curves shown: the slope (units per frame) of each
/// curve at the key, from the velocity the cubic fill passes it with.
#[derive(Clone, Debug)]
struct Handles {
    frame: usize,
    channel: TangentChannel,
    rot: Quat,
    slopes: Vec<f32>,
    /// Whether the joint has a free tangent at the key.
    free: bool,
}

/// The selected key's handles for `joint`'s curves in `channels`, when the key holds the joint.
fn handles(doc: &Document, joint: usize, channels: Channels) -> Option<Handles> {
    let frame = doc.selected_key()?;
    let meta = doc.keys().meta(frame)?;
    if !meta.holds(joint) {
        return None;
    }
    let channel = tangent_channel(channels, joint);
    let velocity = doc
        .keys()
        .cubic_velocity(frame, channel, doc.interpolator())?;
    let rot = *doc.keys().get(frame)?.rot_local.get(joint)?;
    Some(Handles {
        frame,
        channel,
        rot,
        slopes: channels.slopes(rot, velocity),
        free: meta.free_tangent(channel).is_some(),
    })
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
        state.hovered = false;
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
    let axis = FrameAxis::of(rect, doc.frames(), timeline);
    if let Some(framing) = state.framing.take() {
        frame_view(framing, doc, &curves, state);
    }
    let range = state.drag.as_ref().map(|d| d.range).or(state.range);
    let plot = Plot::new(rect, axis, &curves, range);
    let key_frames: Vec<usize> = doc.keys().key_frames();
    let handles = state.handles(doc, joint);
    drag_point(
        ui,
        &plot,
        doc,
        joint,
        handles.as_ref(),
        &response,
        state,
        commands,
    );
    handle_menu(&plot, doc, joint, &response, state, commands);
    paint_plot(ui, &plot, (doc, view), &key_frames, state.channels.unit());
    if let Some(h) = &handles {
        paint_handles(ui, &plot, h);
    }
    paint_readout(ui, &plot, doc, handles.as_ref(), &response, state);
    state.hovered = response.hovered();
    response.hovered()
}

/// Fits the view: every frame and the values in view, or the selected key with the keys either
/// side (the values over those frames fixed until the next framing).
fn frame_view(framing: Framing, doc: &Document, curves: &[Vec<f32>], state: &mut GraphState) {
    let selected = doc.selected_key().filter(|f| doc.keys().contains(*f));
    match (framing, selected) {
        (Framing::Selected, Some(f)) => {
            let key_frames = doc.keys().key_frames();
            let before = key_frames
                .iter()
                .rev()
                .find(|&&g| g < f)
                .copied()
                .unwrap_or(f);
            let after = key_frames.iter().find(|&&g| g > f).copied().unwrap_or(f);
            let (first, last) = (before.saturating_sub(1), (after + 2).min(doc.frames()));
            state.range = Some(value_range(curves, first..last));
            let count = (last - first) as f32;
            state.zoom_request =
                Some((count < doc.frames() as f32).then_some((first as f32, count.max(1.0))));
        }
        _ => {
            state.range = None;
            state.zoom_request = Some(None);
        }
    }
}

/// The line above the plot: whose curves, the channel choice, each curve's colour, framing.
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
        if ui
            .small_button("Frame all")
            .on_hover_text("Fit every frame (Home over the graph)")
            .clicked()
        {
            state.framing = Some(Framing::All);
        }
        if ui
            .small_button("Frame selected")
            .on_hover_text("Fit the selected key and its neighbours (.)")
            .clicked()
        {
            state.framing = Some(Framing::Selected);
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
    /// The plot of `curves` over `rect`: values from `range`, else fitted to the frames in view.
    fn new(rect: Rect, axis: FrameAxis, curves: &'a [Vec<f32>], range: Option<(f32, f32)>) -> Self {
        let (lo, hi) = range
            .filter(|(lo, hi)| lo.is_finite() && hi.is_finite() && hi > lo)
            .unwrap_or_else(|| value_range(curves, axis.visible_frames()));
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

    fn pt_per_unit(&self) -> f32 {
        self.area.height().max(1.0) / (self.hi - self.lo)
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

    /// The end of the handle on `side` of curve `c`'s point at the key of `h`.
    fn handle_end(&self, h: &Handles, c: usize, side: HandleSide) -> Pos2 {
        let slope = h.slopes.get(c).copied().unwrap_or(0.0);
        let d = Vec2::new(self.axis.frame_width(), -slope * self.pt_per_unit());
        let d = if d.length() > 0.0 && d.is_finite() {
            d.normalized()
        } else {
            Vec2::X
        };
        self.point(h.frame, c) + d * (HANDLE_PT * side.sign())
    }

    /// The handle end (channel, side) nearest `p`, when it is close enough.
    fn hit_handle(&self, h: &Handles, p: Pos2) -> Option<(usize, HandleSide)> {
        if !self.axis.in_view(h.frame) {
            return None;
        }
        (0..self.curves.len())
            .flat_map(|c| [(c, HandleSide::Left), (c, HandleSide::Right)])
            .map(|(c, side)| ((c, side), self.handle_end(h, c, side).distance(p)))
            .filter(|(_, d)| *d < HIT_PT)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(k, _)| k)
    }

    /// The slope (units per frame) of a handle of curve `c` at `frame` dragged to `p` on `side`
    /// (never past the key: at least 2 points to its side).
    fn slope_to(&self, frame: usize, c: usize, p: Pos2, side: HandleSide) -> f32 {
        let key = self.point(frame, c);
        let dx = ((p.x - key.x) * side.sign()).max(2.0) * side.sign();
        let frames = dx / self.axis.frame_width();
        let value = (key.y - p.y) / self.pt_per_unit();
        value / frames
    }
}

/// Dragging a key point (up and down sets its value, sideways moves the key) or a handle end
/// of the selected key (sets the joint's free tangent there); one undo step each.
#[allow(clippy::too_many_arguments)]
fn drag_point(
    ui: &egui::Ui,
    plot: &Plot,
    doc: &Document,
    joint: usize,
    handles: Option<&Handles>,
    response: &egui::Response,
    state: &mut GraphState,
    commands: &mut Vec<Command>,
) {
    if response.drag_started()
        && let Some(start) = ui.input(|i| i.pointer.press_origin())
    {
        let units_per_pt = (plot.hi - plot.lo) / plot.area.height().max(1.0);
        if let Some(h) = handles
            && let Some((channel, side)) = plot.hit_handle(h, start)
        {
            state.drag = Some(GraphDrag {
                frame: h.frame,
                channel,
                start,
                sideways: None,
                start_value: plot.curves[channel][h.frame],
                units_per_pt,
                range: (plot.lo, plot.hi),
                handle: Some(HandleDrag {
                    side,
                    handles: h.clone(),
                }),
            });
            commands.push(EditCommand::BeginGroup.into());
        } else if let Some((frame, channel)) = plot.hit(&doc.keys().key_frames(), start) {
            state.drag = Some(GraphDrag {
                frame,
                channel,
                start,
                sideways: None,
                start_value: plot.curves[channel][frame],
                units_per_pt,
                range: (plot.lo, plot.hi),
                handle: None,
            });
            commands.push(EditCommand::BeginGroup.into());
            commands.push(EditCommand::SelectKey(Some(frame)).into());
        }
    }
    let channels = state.channels;
    if let Some(d) = state.drag.as_mut()
        && let Some(pointer) = response.interact_pointer_pos()
        && response.dragged()
    {
        if let Some(hd) = &d.handle {
            drag_handle_to(d.channel, hd, pointer, plot, channels, commands);
        } else {
            drag_to(d, pointer, plot, doc, (joint, channels), commands);
        }
    }
    if state.drag.is_some() && (response.drag_stopped() || !ui.input(|i| i.pointer.any_down())) {
        state.drag = None;
        commands.push(EditCommand::EndGroup.into());
    }
}

/// A handle of curve `channel` dragged to `pointer`: that curve's slope from the pointer, the
/// other curves' as they were, as the joint's free tangent at the key.
fn drag_handle_to(
    channel: usize,
    hd: &HandleDrag,
    pointer: Pos2,
    plot: &Plot,
    channels: Channels,
    commands: &mut Vec<Command>,
) {
    let h = &hd.handles;
    let mut slopes = h.slopes.clone();
    if let Some(s) = slopes.get_mut(channel) {
        *s = plot.slope_to(h.frame, channel, pointer, hd.side);
    }
    let velocity = channels.velocity_of(h.rot, &slopes);
    if velocity.is_finite() {
        commands.push(
            EditCommand::SetFreeTangent {
                frame: h.frame,
                tangent: FreeTangent {
                    channel: h.channel,
                    velocity,
                },
            }
            .into(),
        );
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

/// The right-click menu of a key point: the key's handle type, and Reset handles (the joint's
/// free tangent there).
fn handle_menu(
    plot: &Plot,
    doc: &Document,
    joint: usize,
    response: &egui::Response,
    state: &mut GraphState,
    commands: &mut Vec<Command>,
) {
    if response.secondary_clicked() {
        state.menu = response
            .interact_pointer_pos()
            .and_then(|p| plot.hit(&doc.keys().key_frames(), p))
            .map(|(f, _)| f);
        if let Some(f) = state.menu {
            commands.push(EditCommand::SelectKey(Some(f)).into());
        }
    }
    let Some(frame) = state.menu.filter(|f| doc.keys().contains(*f)) else {
        return;
    };
    let channel = tangent_channel(state.channels, joint);
    let Some(meta) = doc.keys().meta(frame) else {
        return;
    };
    let free = meta.free_tangent(channel).is_some();
    let mode = meta.tangent;
    response.context_menu(|ui| {
        ui.label(egui::RichText::new(format!("Handles of the key at frame {frame}")).weak());
        for m in TangentMode::ALL {
            if ui.radio(!free && mode == m, m.label()).clicked() {
                commands.push(
                    EditCommand::SetTangentMode {
                        frame,
                        mode: m,
                        channel: Some(channel),
                    }
                    .into(),
                );
                ui.close();
            }
        }
        if free {
            let _ = ui
                .radio(true, "Free")
                .on_hover_text("Set by dragging a handle");
        }
        ui.separator();
        if ui
            .add_enabled(free, egui::Button::new("Reset handles"))
            .clicked()
        {
            commands.push(
                EditCommand::ResetHandles {
                    frame,
                    channel: Some(channel),
                }
                .into(),
            );
            ui.close();
        }
    });
}

/// A step between value labels of about `span / 5`: 1, 2 or 5 times a power of ten.
fn nice_step(span: f32) -> f32 {
    let raw = (span / 5.0).max(1e-6);
    let power = 10f32.powf(raw.log10().floor());
    let m = raw / power;
    power
        * if m < 1.5 {
            1.0
        } else if m < 3.5 {
            2.0
        } else if m < 7.5 {
            5.0
        } else {
            10.0
        }
}

/// The value axis: a line and a label at every step in the label column.
fn paint_value_axis(ui: &egui::Ui, plot: &Plot, unit: &str) {
    let painter = ui.painter_at(plot.rect);
    let visuals = ui.visuals();
    let step = nice_step(plot.hi - plot.lo);
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let labels = FrameAxis::labels_rect(plot.rect);
    let first = (plot.lo / step).ceil() as i64;
    let last = (plot.hi / step).floor() as i64;
    for i in first..=last.min(first + 40) {
        let v = i as f32 * step;
        let y = plot.y_of(v);
        painter.line_segment(
            [
                Pos2::new(labels.right(), y),
                Pos2::new(plot.rect.right(), y),
            ],
            Stroke::new(
                1.0,
                visuals
                    .faint_bg_color
                    .gamma_multiply(if i == 0 { 2.0 } else { 1.2 }),
            ),
        );
        painter.text(
            Pos2::new(labels.right() - 2.0, y),
            egui::Align2::RIGHT_CENTER,
            format!("{v:.decimals$}{unit}"),
            egui::FontId::monospace(9.5),
            visuals.weak_text_color(),
        );
    }
}

/// Draws the plot: the value axis, each curve with its key points, the playhead.
fn paint_plot(
    ui: &egui::Ui,
    plot: &Plot,
    (doc, view): (&Document, &View),
    key_frames: &[usize],
    unit: &str,
) {
    let rect = plot.rect;
    let painter = ui.painter_at(rect);
    let visuals = ui.visuals();
    painter.rect_filled(rect, 4.0, visuals.extreme_bg_color);
    paint_value_axis(ui, plot, unit);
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

/// The selected key's handles: a line either side of each curve's point, the ends as dots
/// (filled where the joint has a free tangent there).
fn paint_handles(ui: &egui::Ui, plot: &Plot, h: &Handles) {
    if !plot.axis.in_view(h.frame) {
        return;
    }
    let painter = ui
        .painter_at(plot.rect)
        .with_clip_rect(FrameAxis::frames_rect(plot.rect));
    for (c, base) in CURVE_COLORS.iter().enumerate().take(plot.curves.len()) {
        let key = plot.point(h.frame, c);
        let color = base.gamma_multiply(0.8);
        for side in [HandleSide::Left, HandleSide::Right] {
            let end = plot.handle_end(h, c, side);
            painter.line_segment([key, end], Stroke::new(1.0, color));
            if h.free {
                painter.circle_filled(end, 3.0, color);
            } else {
                painter.circle_stroke(end, 3.0, Stroke::new(1.2, color));
            }
        }
    }
}

/// The value readout: the dragged or hovered key point or handle, its frame and value (a
/// handle: its slope), top right.
fn paint_readout(
    ui: &egui::Ui,
    plot: &Plot,
    doc: &Document,
    handles: Option<&Handles>,
    response: &egui::Response,
    state: &GraphState,
) {
    let channels = state.channels;
    let names = channels.names();
    let unit = channels.unit();
    let (point, handle) = match &state.drag {
        Some(d) => (
            Some((d.frame, d.channel)),
            d.handle.as_ref().map(|_| d.channel),
        ),
        None => match response.hover_pos() {
            Some(p) => match handles.and_then(|h| plot.hit_handle(h, p).map(|(c, _)| (h, c))) {
                Some((h, c)) => (Some((h.frame, c)), Some(c)),
                None => (plot.hit(&doc.keys().key_frames(), p), None),
            },
            None => (None, None),
        },
    };
    let Some((frame, c)) = point.filter(|(f, c)| *c < plot.curves.len() && *f < doc.frames())
    else {
        return;
    };
    let name = names.get(c).copied().unwrap_or("");
    let text = match (handle, handles) {
        (Some(_), Some(h)) => {
            let slope = h.slopes.get(c).copied().unwrap_or(0.0);
            format!("frame {frame}  {name} slope {slope:.3}{unit}/frame")
        }
        _ => format!("frame {frame}  {name} {:.3}{unit}", plot.curves[c][frame]),
    };
    ui.painter_at(plot.rect).text(
        plot.rect.right_top() + Vec2::new(-6.0, 4.0),
        egui::Align2::RIGHT_TOP,
        text,
        egui::FontId::monospace(11.0),
        ui.visuals().text_color(),
    );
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

/// `at` with the selected joint and the graph of `rect` as the editor draws it, values fitted to
/// the frames in view (for the tests' points below); `None` without a selected joint.
fn on_test_plot<R>(
    doc: &Document,
    view: &View,
    timeline: &TimelineState,
    channels: Channels,
    rect: Rect,
    at: impl FnOnce(usize, &Plot<'_>) -> Option<R>,
) -> Option<R> {
    let joint = view.selected_joint()?;
    let curves = curves(doc, joint, channels);
    let axis = FrameAxis::of(rect, doc.frames(), timeline);
    at(joint, &Plot::new(rect, axis, &curves, None))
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
    on_test_plot(doc, view, timeline, channels, rect, |_, plot| {
        let v = *plot.curves.get(channel)?.get(frame)?;
        Some(Pos2::new(plot.axis.x(frame), plot.y_of(v)))
    })
}

/// The end of a handle of the selected key on curve `channel` in the graph of `rect`, the
/// values fitted to the frames in view (for tests that drag one).
#[must_use]
pub fn handle_point(
    doc: &Document,
    view: &View,
    timeline: &TimelineState,
    channels: Channels,
    rect: Rect,
    channel: usize,
    side: HandleSide,
) -> Option<Pos2> {
    on_test_plot(doc, view, timeline, channels, rect, |joint, plot| {
        let h = handles(doc, joint, channels)?;
        (channel < plot.curves.len()).then(|| plot.handle_end(&h, channel, side))
    })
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
    fn slopes_and_velocities_map_both_ways() {
        let q = Quat::from_euler(EulerRot::ZYX, 0.4, -0.3, 0.9);
        let omega = Vec3::new(0.03, -0.02, 0.05);
        for c in [
            Channels::EulerZyx,
            Channels::EulerXyz,
            Channels::EulerYxz,
            Channels::Quaternion,
            Channels::RootPosition,
        ] {
            let slopes = c.slopes(q, omega);
            let back = c.velocity_of(q, &slopes);
            assert!((back - omega).length() < 2e-4, "{c:?}: {back} vs {omega}");
        }
        // One Euler rate changed: the others stay (the map is the curve's own).
        let mut slopes = Channels::EulerZyx.slopes(q, omega);
        slopes[1] += 1.5;
        let w = Channels::EulerZyx.velocity_of(q, &slopes);
        let again = Channels::EulerZyx.slopes(q, w);
        for (a, b) in again.iter().zip(&slopes) {
            assert!((a - b).abs() < 1e-2, "{again:?} vs {slopes:?}");
        }
    }

    #[test]
    fn value_steps_are_round() {
        assert!((nice_step(100.0) - 20.0).abs() < 1e-4);
        assert!((nice_step(1.0) - 0.2).abs() < 1e-6);
        assert!((nice_step(37.0) - 5.0).abs() < 1e-4);
    }

    #[test]
    fn angles_unwrap_into_continuous_curves() {
        let mut v = vec![170.0, 179.0, -178.0, -170.0];
        unwrap_degrees(&mut v);
        assert_eq!(v, vec![170.0, 179.0, 182.0, 190.0]);
    }
}
