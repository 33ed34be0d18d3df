//! The timeline (bottom panel): transport controls, clip length and frame rate, the interpolator
//! choice and fill status, and a track with the frame ruler, the key/in-between strip, keyframe
//! diamonds and the playhead.
//!
//! Reads the document and pushes [`EditCommand`]s; a key drag is bracketed by
//! `BeginGroup`/`EndGroup` so that it is one undo step.

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, StrokeKind, Vec2};

use super::document::{Document, EditCommand};
use super::view::{View, ViewCommand};
use crate::command::Command;

const PAD_X: f32 = 14.0;
/// The label column at the left of the timeline, the dope sheet and the graph: row names there,
/// frames to its right, at the same x in all three (see [`FrameAxis::of`]).
pub const LABEL_GUTTER: f32 = 120.0;
const RULER_H: f32 = 20.0;
const STRIP_H: f32 = 10.0;
/// Height of the per-frame error strip, and the error drawn fully red.
const ERROR_H: f32 = 6.0;
const ERROR_FULL_M: f32 = 0.15;

/// Green at 0, yellow halfway, red at [`ERROR_FULL_M`] and above.
fn error_color(error_m: f32) -> Color32 {
    let x = (error_m / ERROR_FULL_M).clamp(0.0, 1.0);
    let (r, g) = if x < 0.5 {
        (x * 2.0, 1.0)
    } else {
        (1.0, 2.0 - 2.0 * x)
    };
    Color32::from_rgb((60.0 + 190.0 * r) as u8, (60.0 + 160.0 * g) as u8, 70)
}
const TRACK_H: f32 = 30.0;
const KEY_COLOR: Color32 = Color32::from_rgb(255, 196, 64);
const FILLED_COLOR: Color32 = Color32::from_rgb(64, 150, 170);
const STALE_COLOR: Color32 = Color32::from_rgb(90, 94, 104);
const PLAYHEAD_COLOR: Color32 = Color32::from_rgb(240, 80, 80);

/// The timeline's own state: the key being dragged, the zoom, the last click (for a
/// double-click that does not depend on the drawing rate), frames or timecode.
#[derive(Clone, Debug, Default)]
pub struct TimelineState {
    /// The frame the dragged key is at now.
    dragging_key: Option<usize>,
    /// The first frame at the left edge and the frames in view; `None`: the whole clip.
    zoom: Option<(f32, f32)>,
    /// Where and when the last click on the track was.
    last_click: Option<(usize, std::time::Instant)>,
    /// Label the ruler in seconds and frames (`s:ff`) instead of frame numbers.
    pub timecode: bool,
    /// A pin being drawn: the row's joint and the frame the drag started at.
    pin_drag: Option<(usize, usize)>,
    /// Where the pin rows' context menu was opened: joint and frame.
    pin_menu: Option<(usize, usize)>,
}

/// Two clicks on the same frame within this time are a double-click, however slowly the
/// window is drawn (egui's own test uses the frame times).
const DOUBLE_CLICK_SECS: f32 = 0.5;

impl TimelineState {
    /// The frames in view: the first (fractional) and how many.
    pub(crate) fn visible(&self, frames: usize) -> (f32, f32) {
        let total = frames as f32;
        match self.zoom {
            Some((first, count)) => {
                let count = count.clamp(MIN_VISIBLE_FRAMES.min(total), total);
                (first.clamp(0.0, total - count), count)
            }
            None => (0.0, total),
        }
    }

    /// Zooms by `factor` (more than 1: closer) keeping frame `at` under the pointer.
    fn zoom_about(&mut self, frames: usize, factor: f32, at: f32) {
        let (first, count) = self.visible(frames);
        let total = frames as f32;
        let new_count = (count / factor).clamp(MIN_VISIBLE_FRAMES.min(total), total);
        let share = ((at - first) / count).clamp(0.0, 1.0);
        let new_first = at - share * new_count;
        self.zoom = (new_count < total).then_some((new_first, new_count));
    }

    /// Shows `view` (the first frame and how many) of a clip of `frames` frames, or
    /// (`None`) the whole clip (the graph view's framing).
    pub(crate) fn set_view(&mut self, frames: usize, view: Option<(f32, f32)>) {
        let total = frames as f32;
        self.zoom = view
            .filter(|(first, count)| first.is_finite() && count.is_finite() && *count < total)
            .map(|(first, count)| {
                let count = count.clamp(MIN_VISIBLE_FRAMES.min(total), total);
                (first.clamp(0.0, total - count), count)
            });
    }

    /// Scrolls by `frames_by` frames.
    fn pan(&mut self, frames: usize, frames_by: f32) {
        if let Some((first, count)) = self.zoom {
            let total = frames as f32;
            self.zoom = Some(((first + frames_by).clamp(0.0, total - count), count));
        }
    }

    /// Whether a click on `frame` now completes a double-click.
    fn is_double_click(&mut self, frame: usize) -> bool {
        let now = std::time::Instant::now();
        let double = self.last_click.is_some_and(|(f, at)| {
            f.abs_diff(frame) <= 1 && now.duration_since(at).as_secs_f32() <= DOUBLE_CLICK_SECS
        });
        self.last_click = if double { None } else { Some((frame, now)) };
        double
    }
}

/// The closest the timeline zooms: this many frames across.
const MIN_VISIBLE_FRAMES: f32 = 8.0;

/// Maps frames to x and back inside the track, for the frames in view.
#[derive(Clone, Copy)]
pub(crate) struct FrameAxis {
    left: f32,
    width: f32,
    frames: usize,
    /// The frame at the left edge (fractional) and the frames across.
    pub(crate) first: f32,
    pub(crate) count: f32,
}

impl FrameAxis {
    /// The axis of `rect` (less the label column and the side padding) for the frames `state`
    /// shows.
    pub(crate) fn of(rect: Rect, frames: usize, state: &TimelineState) -> Self {
        let (first, count) = state.visible(frames);
        Self {
            first,
            count,
            ..Self::whole(
                rect.left() + LABEL_GUTTER + PAD_X,
                (rect.width() - LABEL_GUTTER - 2.0 * PAD_X).max(10.0),
                frames,
            )
        }
    }

    /// The part of `rect` right of the label column: where frames are drawn.
    pub(crate) fn frames_rect(rect: Rect) -> Rect {
        rect.with_min_x((rect.left() + LABEL_GUTTER).min(rect.right()))
    }

    /// The label column of `rect`.
    pub(crate) fn labels_rect(rect: Rect) -> Rect {
        rect.with_max_x((rect.left() + LABEL_GUTTER - 4.0).min(rect.right()))
    }

    fn whole(left: f32, width: f32, frames: usize) -> Self {
        Self {
            left,
            width,
            frames,
            first: 0.0,
            count: frames as f32,
        }
    }

    pub(crate) fn x(self, frame: usize) -> f32 {
        self.left + (frame as f32 + 0.5 - self.first) * self.width / self.count
    }

    pub(crate) fn frame_f(self, x: f32) -> f32 {
        self.first + (x - self.left) / self.width * self.count
    }

    #[allow(
        clippy::cast_precision_loss,
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss
    )]
    pub(crate) fn frame_at(self, x: f32) -> usize {
        let f = self.frame_f(x).floor();
        (f.max(0.0) as usize).min(self.frames - 1)
    }

    pub(crate) fn frame_width(self) -> f32 {
        self.width / self.count
    }

    /// The frames at least partly in view.
    pub(crate) fn visible_frames(self) -> std::ops::Range<usize> {
        let first = self.first.floor().max(0.0) as usize;
        let end = ((self.first + self.count).ceil() as usize).min(self.frames);
        first..end
    }

    pub(crate) fn in_view(self, frame: usize) -> bool {
        self.visible_frames().contains(&frame)
    }
}

/// A ruler label: the frame number, or `s:ff` at the clip's rate.
fn frame_label(frame: usize, fps: f32, timecode: bool) -> String {
    if timecode {
        let per_sec = fps.round().max(1.0) as usize;
        format!("{}:{:02}", frame / per_sec, frame % per_sec)
    } else {
        frame.to_string()
    }
}

/// Transport, settings and status above the track.
pub fn controls_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    state: &mut TimelineState,
    commands: &mut Vec<Command>,
) {
    // Wrapped: a row wider than the window would widen the panel and shift the track's frames.
    ui.horizontal_wrapped(|ui| {
        transport_ui(ui, doc, view, commands);
        ui.separator();
        playhead_ui(ui, doc, view, state, commands);
        clip_settings_ui(ui, doc, commands);
        ui.separator();
        key_buttons_ui(ui, doc, view, commands);
        ui.separator();
        interpolator_ui(ui, doc, commands);
        fill_status_ui(ui, doc);
    });
}

/// First, previous, play / pause, next and last frame; loop and speed.
fn transport_ui(ui: &mut egui::Ui, doc: &Document, view: &View, commands: &mut Vec<Command>) {
    if ui
        .button("|<")
        .on_hover_text("First frame (Home)")
        .clicked()
    {
        commands.push(ViewCommand::SetPlayhead(0).into());
    }
    if ui
        .button("<")
        .on_hover_text("Previous frame (Left)")
        .clicked()
    {
        commands.push(ViewCommand::Step(-1).into());
    }
    let play_label = if view.playing() { "Pause" } else { "Play" };
    if ui
        .button(play_label)
        .on_hover_text("Play / pause (Space)")
        .clicked()
    {
        commands.push(ViewCommand::SetPlaying(!view.playing()).into());
    }
    if ui.button(">").on_hover_text("Next frame (Right)").clicked() {
        commands.push(ViewCommand::Step(1).into());
    }
    if ui.button(">|").on_hover_text("Last frame (End)").clicked() {
        commands.push(ViewCommand::SetPlayhead(doc.frames() - 1).into());
    }
    let mut looping = view.looping();
    if ui.checkbox(&mut looping, "Loop").changed() {
        commands.push(ViewCommand::SetLooping(looping).into());
    }
    let label = ui.label("Speed");
    let mut speed = view.speed();
    if ui
        .add(
            egui::DragValue::new(&mut speed)
                .range(0.05..=8.0)
                .speed(0.01)
                .suffix("×"),
        )
        .labelled_by(label.id)
        .changed()
    {
        commands.push(ViewCommand::SetSpeed(speed).into());
    }
}

/// The playhead's frame, the ruler's labels (frames or `s:ff`), and the play range's clear.
fn playhead_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    state: &mut TimelineState,
    commands: &mut Vec<Command>,
) {
    let label = ui.label("Frame");
    let mut frame = view.playhead();
    if ui
        .add(egui::DragValue::new(&mut frame).range(0..=doc.frames() - 1))
        .labelled_by(label.id)
        .changed()
    {
        commands.push(ViewCommand::SetPlayhead(frame).into());
    }
    ui.toggle_value(&mut state.timecode, "s:ff")
        .on_hover_text("Label the ruler in seconds:frames instead of frame numbers");
    if view.has_play_range() {
        let (a, b) = view.play_range(doc.frames());
        if ui
            .button(format!("Range {a}–{b}: clear"))
            .on_hover_text("Play the whole clip again (I / O set the range)")
            .clicked()
        {
            commands.push(ViewCommand::SetPlayRange(None).into());
        }
    }
}

/// The clip's length and frame rate.
fn clip_settings_ui(ui: &mut egui::Ui, doc: &Document, commands: &mut Vec<Command>) {
    let label = ui.label("Length");
    let mut frames = doc.frames();
    if ui
        .add(
            egui::DragValue::new(&mut frames)
                .range(2..=100_000)
                .suffix(" f"),
        )
        .labelled_by(label.id)
        .changed()
    {
        commands.push(EditCommand::SetFrames(frames).into());
    }
    let label = ui.label("FPS");
    let mut fps = doc.fps();
    if ui
        .add(egui::DragValue::new(&mut fps).range(1.0..=240.0).speed(0.1))
        .labelled_by(label.id)
        .changed()
    {
        commands.push(EditCommand::SetFps(fps).into());
    }
}

/// Add key, the Key… menu and Delete key.
fn key_buttons_ui(ui: &mut egui::Ui, doc: &Document, view: &View, commands: &mut Vec<Command>) {
    if ui
        .button("Add key")
        .on_hover_text("Key the pose at the playhead (K)")
        .clicked()
    {
        commands.push(
            EditCommand::AddKey {
                frame: view.playhead(),
            }
            .into(),
        );
    }
    ui.menu_button("Key…", |ui| key_menu_ui(ui, doc, view, commands));
    let selected = doc.selected_key();
    if ui
        .add_enabled(selected.is_some(), egui::Button::new("Delete key"))
        .on_hover_text("Delete the selected key (Delete)")
        .clicked()
        && let Some(frame) = selected
    {
        commands.push(EditCommand::DeleteKey { frame }.into());
    }
}

/// The Key… menu: key the whole pose, the selected joint, or its body group at the playhead.
fn key_menu_ui(ui: &mut egui::Ui, doc: &Document, view: &View, commands: &mut Vec<Command>) {
    let mut key_joints = |ui: &mut egui::Ui, joints: Option<Vec<usize>>| {
        commands.push(
            EditCommand::KeyJoints {
                frame: view.playhead(),
                joints,
            }
            .into(),
        );
        ui.close();
    };
    if ui.button("Whole pose").clicked() {
        key_joints(ui, None);
    }
    let selected = view.selected_joint().filter(|&j| j < doc.skeleton().len());
    let name = selected.map(|j| doc.skeleton().joint(j).name.clone());
    if ui
        .add_enabled(
            selected.is_some(),
            egui::Button::new(format!(
                "Selected joint{}",
                name.as_ref().map_or(String::new(), |n| format!(" ({n})"))
            )),
        )
        .clicked()
        && let Some(j) = selected
    {
        key_joints(ui, Some(vec![j]));
    }
    let group = selected.and_then(|j| doc.anatomy().and_then(|a| a.group[j]));
    if ui
        .add_enabled(
            group.is_some(),
            egui::Button::new(format!(
                "Body group{}",
                group.map_or(String::new(), |g| format!(" ({g:?})"))
            )),
        )
        .on_hover_text("Every joint of the selected joint's body group")
        .clicked()
        && let (Some(g), Some(a)) = (group, doc.anatomy())
    {
        let joints: Vec<usize> = (0..doc.skeleton().len())
            .filter(|&j| a.group[j] == Some(g))
            .collect();
        key_joints(ui, Some(joints));
    }
}

/// The interpolator menu.
pub fn interpolator_ui(ui: &mut egui::Ui, doc: &Document, commands: &mut Vec<Command>) {
    let label = ui.label("Fill");
    egui::ComboBox::from_id_salt("interpolator")
        .selected_text(doc.interpolator().label())
        .show_ui(ui, |ui| {
            for method in doc.methods() {
                if ui
                    .selectable_label(doc.interpolator() == method, method.label())
                    .clicked()
                {
                    commands.push(EditCommand::SetInterpolator(method).into());
                }
            }
        })
        .response
        .labelled_by(label.id);
}

/// The methods the fill used, the clip's first then those intervals name ("Cubic + Hold").
fn methods_used(doc: &Document) -> String {
    let clip = doc.fill().method.unwrap_or(doc.interpolator());
    let mut used = vec![clip];
    for m in doc.keys().interval_methods(clip) {
        if !used.contains(&m) {
            used.push(m);
        }
    }
    // The clip's method counts only when some interval uses it.
    if !doc.keys().interval_methods(clip).contains(&clip) && used.len() > 1 {
        used.remove(0);
    }
    used.iter()
        .map(|m| m.label())
        .collect::<Vec<_>>()
        .join(" + ")
}

fn fill_status_ui(ui: &mut egui::Ui, doc: &Document) {
    let (text, color) = if let Some(err) = &doc.fill().error {
        (
            format!("fill failed: {err}"),
            Color32::from_rgb(240, 110, 100),
        )
    } else if doc.fill_is_stale() {
        (
            "in-betweens stale: filling…".to_owned(),
            STALE_COLOR.gamma_multiply(1.8),
        )
    } else {
        let ms = doc.fill().last_fill_secs.unwrap_or(0.0) * 1000.0;
        (
            format!("filled with {} in {ms:.1} ms", methods_used(doc)),
            FILLED_COLOR.gamma_multiply(1.4),
        )
    };
    ui.colored_label(color, text);
    let floor = match (doc.fill().floor, &doc.fill().error, doc.fill_is_stale()) {
        (Some(floor), None, false) => Some(floor),
        _ => None,
    };
    let summary = match doc.model() {
        crate::fill::ModelStatus::Ready { summary, .. } => Some(summary.as_str()),
        _ => None,
    };
    if let Some(floor) = floor {
        let mut label = format!("confidence {:.0} %", 100.0 * floor.confidence);
        if floor.confidence < 0.005 {
            // Say what the fill then is, not only how unsure the model was.
            label.push_str(" · cubic throughout");
        }
        let mut hover = format!(
            "{} of {} learned intervals moved toward cubic: the model predicts the keys at their \
             ends, held out, worse than cubic does, or their keys are unlike its training \
             motion (the floors at cubic)",
            floor.moved, floor.intervals
        );
        if let Some(summary) = summary {
            hover.push_str("\n\n");
            hover.push_str(summary);
        }
        if floor.moved == 0 {
            ui.label(egui::RichText::new(label).weak())
                .on_hover_text(hover);
        } else {
            ui.colored_label(ui.visuals().warn_fg_color, label)
                .on_hover_text(hover);
        }
    }
    match doc.model() {
        crate::fill::ModelStatus::Ready {
            summary, warning, ..
        } => match warning {
            // A confidence shown says the model filled; "model ready" would only lengthen the
            // line past the window's width.
            None if floor.is_some() => {}
            None => {
                ui.label(egui::RichText::new("model ready").weak())
                    .on_hover_text(summary.as_str());
            }
            Some(warning) => {
                ui.colored_label(ui.visuals().warn_fg_color, "model ready · on the CPU")
                    .on_hover_text(format!("{warning}\n\n{summary}"));
            }
        },
        crate::fill::ModelStatus::Loading => {
            ui.weak("looking for a model…");
        }
        crate::fill::ModelStatus::Missing(why) => {
            ui.label(egui::RichText::new("no learned model · cubic").weak())
                .on_hover_text(why.as_str());
        }
    }
}

/// What the track does, for the status line.
pub const TRACK_HINT: &str = "Click or drag: move the playhead · drag a key: move it · double-click: add or remove a key · Ctrl+wheel: zoom · wheel: scroll · I / O: play range in / out";

/// The track: ruler (with the play range), key/in-between strip, error strip, diamonds and the
/// playhead. Returns whether the pointer is over it (for the status line's hint).
pub fn track_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    state: &mut TimelineState,
    commands: &mut Vec<Command>,
) -> bool {
    let errors = doc
        .fill()
        .frame_errors_m
        .as_deref()
        .filter(|e| e.len() == doc.frames() && !doc.fill_is_stale());
    let error_h = if errors.is_some() { ERROR_H + 2.0 } else { 0.0 };
    let height = RULER_H + STRIP_H + error_h + TRACK_H + 6.0;
    let (rect, response) = ui.allocate_exact_size(
        Vec2::new(ui.available_width(), height),
        Sense::click_and_drag(),
    );
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Slider, true, "Timeline"));
    let frames = doc.frames();
    if let Some(pointer) = response.hover_pos() {
        zoom_and_scroll(ui, FrameAxis::of(rect, frames, state), pointer, state);
    }
    let track = Track::new(rect, FrameAxis::of(rect, frames, state), error_h);
    drag_on_track(ui, &track, doc, &response, state, commands);
    click_on_track(&track, doc, &response, state, commands);

    let labels = ui.painter_at(rect);
    labels.rect_filled(rect, 4.0, ui.visuals().extreme_bg_color);
    paint_track_labels(ui, &labels, &track, errors.is_some(), state.timecode);
    let painter = labels.with_clip_rect(FrameAxis::frames_rect(rect));
    paint_ruler(ui, &painter, &track, doc, state.timecode);
    paint_key_strip(&painter, &track, doc);
    if view.has_play_range() {
        paint_play_range(&painter, &track, view.play_range(frames));
    }
    if let Some(errors) = errors {
        error_strip_ui(ui, &painter, &track, &response, errors);
    }
    key_diamonds_ui(ui, &painter, &track, doc);
    if track.axis.in_view(view.playhead()) {
        paint_playhead(&painter, &track, view.playhead());
    }
    response.hovered()
}

/// Where the parts of the track lie, top to bottom, and its frames left to right.
struct Track {
    rect: Rect,
    axis: FrameAxis,
    ruler: Rect,
    /// Key or in-between, per frame.
    strip: Rect,
    /// The error per frame (when there is one, else of no height under `track`).
    error_strip: Rect,
    /// The key diamonds.
    track: Rect,
}

impl Track {
    /// The parts of `rect`, with an error strip `error_h` high (0: none).
    fn new(rect: Rect, axis: FrameAxis, error_h: f32) -> Self {
        let ruler = Rect::from_min_size(rect.min, Vec2::new(rect.width(), RULER_H));
        let strip = Rect::from_min_size(
            Pos2::new(rect.left(), ruler.bottom() + 2.0),
            Vec2::new(rect.width(), STRIP_H),
        );
        let error_strip = Rect::from_min_size(
            Pos2::new(rect.left(), strip.bottom() + 2.0),
            Vec2::new(rect.width(), ERROR_H),
        );
        let track = Rect::from_min_size(
            Pos2::new(rect.left(), strip.bottom() + 2.0 + error_h),
            Vec2::new(rect.width(), TRACK_H),
        );
        Self {
            rect,
            axis,
            ruler,
            strip,
            error_strip,
            track,
        }
    }

    /// The key whose diamond is under `pos`.
    fn key_at(&self, doc: &Document, pos: Pos2) -> Option<usize> {
        if !self.track.expand(4.0).contains(pos) {
            return None;
        }
        let axis = self.axis;
        doc.keys()
            .iter()
            .map(|(f, _)| (f, (axis.x(f) - pos.x).abs()))
            .filter(|(_, d)| *d <= 8.0_f32.max(axis.frame_width() * 0.5))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(f, _)| f)
    }

    /// The rect of frame `f` between `top` and `bottom`, less `inset` on each side.
    fn frame_cell(&self, f: usize, top: f32, bottom: f32, inset: f32) -> Rect {
        let fw = self.axis.frame_width();
        let x0 = self.axis.x(f) - fw * 0.5;
        Rect::from_min_max(
            Pos2::new(x0 + inset, top),
            Pos2::new(x0 + fw - inset, bottom),
        )
    }
}

/// Zoom (Ctrl+wheel, pinch) about the pointer, scroll with the wheel.
fn zoom_and_scroll(ui: &egui::Ui, axis: FrameAxis, pointer: Pos2, state: &mut TimelineState) {
    let frames = axis.frames;
    let (zoom, scroll) = ui.input(|i| (i.zoom_delta(), i.smooth_scroll_delta));
    if (zoom - 1.0).abs() > 1e-4 {
        state.zoom_about(frames, zoom, axis.frame_f(pointer.x));
    } else if scroll != Vec2::ZERO {
        let by = if scroll.x.abs() > scroll.y.abs() {
            scroll.x
        } else {
            scroll.y
        };
        state.pan(frames, -by / axis.frame_width());
    }
}

/// A drag from a key moves it (one undo step), from elsewhere scrubs the playhead.
fn drag_on_track(
    ui: &egui::Ui,
    track: &Track,
    doc: &Document,
    response: &egui::Response,
    state: &mut TimelineState,
    commands: &mut Vec<Command>,
) {
    let axis = track.axis;
    if response.drag_started()
        && let Some(pos) = ui
            .input(|i| i.pointer.press_origin())
            .or_else(|| response.interact_pointer_pos())
    {
        if let Some(frame) = track.key_at(doc, pos) {
            commands.push(EditCommand::BeginGroup.into());
            commands.push(EditCommand::SelectKey(Some(frame)).into());
            state.dragging_key = Some(frame);
        } else {
            commands.push(ViewCommand::SetPlayhead(axis.frame_at(pos.x)).into());
        }
    } else if response.dragged()
        && let Some(pos) = response.interact_pointer_pos()
    {
        let target = axis.frame_at(pos.x);
        match state.dragging_key {
            Some(current) => {
                if target != current && !doc.keys().contains(target) {
                    commands.push(
                        EditCommand::MoveKey {
                            from: current,
                            to: target,
                        }
                        .into(),
                    );
                    state.dragging_key = Some(target);
                }
            }
            None => commands.push(ViewCommand::SetPlayhead(target).into()),
        }
    }
    if response.drag_stopped() && state.dragging_key.take().is_some() {
        commands.push(EditCommand::EndGroup.into());
    }
}

/// A click selects the key there (or none) and moves the playhead; a double-click toggles a
/// key (from the imported motion when there is one).
fn click_on_track(
    track: &Track,
    doc: &Document,
    response: &egui::Response,
    state: &mut TimelineState,
    commands: &mut Vec<Command>,
) {
    if response.clicked()
        && let Some(pos) = response.interact_pointer_pos()
    {
        let key = track.key_at(doc, pos);
        let frame = key.unwrap_or_else(|| track.axis.frame_at(pos.x));
        if state.is_double_click(frame) {
            commands.push(EditCommand::ToggleKey { frame }.into());
        } else {
            commands.push(EditCommand::SelectKey(key).into());
            commands.push(ViewCommand::SetPlayhead(frame).into());
        }
    }
}

/// The names of the track's rows, in the label column.
fn paint_track_labels(
    ui: &egui::Ui,
    painter: &egui::Painter,
    track: &Track,
    errors: bool,
    timecode: bool,
) {
    let visuals = ui.visuals();
    let column = FrameAxis::labels_rect(track.rect);
    // The error strip is too thin for a line of its own: it shares the fill strip's.
    let (strip, strip_label) = if errors {
        (track.strip.union(track.error_strip), "Key / fill, error")
    } else {
        (track.strip, "Key / fill")
    };
    let rows = [
        (track.ruler, if timecode { "Time (s:ff)" } else { "Frame" }),
        (strip, strip_label),
        (track.track, "Keys"),
    ];
    for (r, label) in rows {
        painter.text(
            Pos2::new(column.left() + 4.0, r.center().y),
            egui::Align2::LEFT_CENTER,
            label,
            egui::FontId::proportional(10.5),
            visuals.weak_text_color(),
        );
    }
}

/// The ruler: ticks, and labels at a step that leaves room for them.
fn paint_ruler(
    ui: &egui::Ui,
    painter: &egui::Painter,
    track: &Track,
    doc: &Document,
    timecode: bool,
) {
    let (axis, ruler) = (track.axis, track.ruler);
    let visuals = ui.visuals();
    painter.rect_filled(ruler, 0.0, visuals.faint_bg_color);
    let visible = axis.visible_frames();
    let label_every = nice_step(visible.len().max(1), axis.width / 48.0);
    let tick_every = (label_every / 5).max(1);
    for f in visible.filter(|f| f % tick_every == 0) {
        let x = axis.x(f);
        let major = f % label_every == 0;
        let h = if major { 8.0 } else { 4.0 };
        painter.line_segment(
            [
                Pos2::new(x, ruler.bottom() - h),
                Pos2::new(x, ruler.bottom()),
            ],
            Stroke::new(1.0, visuals.weak_text_color()),
        );
        if major {
            painter.text(
                Pos2::new(x + 2.0, ruler.top() + 1.0),
                egui::Align2::LEFT_TOP,
                frame_label(f, doc.fps(), timecode),
                egui::FontId::monospace(10.0),
                visuals.text_color(),
            );
        }
    }
}

/// Which frames are keys and which are filled (grey while stale).
fn paint_key_strip(painter: &egui::Painter, track: &Track, doc: &Document) {
    let fill_color = if doc.fill_is_stale() {
        STALE_COLOR
    } else {
        FILLED_COLOR
    };
    let inset = if track.axis.frame_width() > 3.0 {
        0.5
    } else {
        0.0
    };
    for f in track.axis.visible_frames() {
        let cell = track.frame_cell(f, track.strip.top(), track.strip.bottom(), inset);
        let c = if doc.keys().contains(f) {
            KEY_COLOR
        } else {
            fill_color
        };
        painter.rect_filled(cell, 0.0, c);
    }
}

/// The play range from `a` to `b`: frames outside it shaded, brackets at in and out.
fn paint_play_range(painter: &egui::Painter, track: &Track, (a, b): (usize, usize)) {
    let (rect, axis) = (track.rect, track.axis);
    let fw = axis.frame_width();
    let shade = Color32::from_black_alpha(130);
    let (xa, xb) = (axis.x(a) - fw * 0.5, axis.x(b) + fw * 0.5);
    let band = track.ruler.top()..=track.strip.bottom();
    painter.rect_filled(
        Rect::from_x_y_ranges(rect.left()..=xa.max(rect.left()), band.clone()),
        0.0,
        shade,
    );
    painter.rect_filled(
        Rect::from_x_y_ranges(xb.min(rect.right())..=rect.right(), band),
        0.0,
        shade,
    );
    let range_color = Color32::from_rgb(120, 200, 255);
    for x in [xa, xb] {
        painter.line_segment(
            [
                Pos2::new(x, track.ruler.top()),
                Pos2::new(x, track.strip.bottom()),
            ],
            Stroke::new(2.0, range_color),
        );
    }
}

/// Error against the ground truth, per frame: green (0) to red (ERROR_FULL_M and more); its
/// mean and worst as an AccessKit node, and per frame under the pointer.
fn error_strip_ui(
    ui: &egui::Ui,
    painter: &egui::Painter,
    track: &Track,
    response: &egui::Response,
    errors: &[f32],
) {
    let (axis, error_strip) = (track.axis, track.error_strip);
    for f in axis.visible_frames() {
        let cell = track.frame_cell(f, error_strip.top(), error_strip.bottom(), 0.0);
        painter.rect_filled(cell, 0.0, error_color(errors[f]));
    }
    let mean = errors.iter().sum::<f32>() / errors.len().max(1) as f32;
    let worst = errors.iter().copied().fold(0.0_f32, f32::max);
    let summary = format!(
        "Error against the ground truth: mean {:.1} cm, worst {:.1} cm",
        mean * 100.0,
        worst * 100.0
    );
    // An AccessKit node for the summary; the readout itself hangs off the track, which is
    // the widget the pointer hovers.
    ui.interact(
        error_strip,
        ui.scope_id().with("error strip"),
        Sense::hover(),
    )
    .widget_info(|| egui::WidgetInfo::labeled(egui::Role::Label, true, &summary));
    if let Some(pos) = response.hover_pos()
        && error_strip.expand2(Vec2::new(0.0, 1.0)).contains(pos)
    {
        let f = axis.frame_at(pos.x);
        response.clone().on_hover_ui_at_pointer(|ui| {
            ui.label(&summary);
            ui.label(format!("frame {f}: {:.1} cm", errors[f] * 100.0));
        });
    }
}

/// Key diamonds, each with an AccessKit node ("Key at frame N").
fn key_diamonds_ui(ui: &egui::Ui, painter: &egui::Painter, track: &Track, doc: &Document) {
    let axis = track.axis;
    for (f, _) in doc.keys().iter().filter(|(f, _)| axis.in_view(*f)) {
        let centre = Pos2::new(axis.x(f), track.track.center().y);
        let selected = doc.selected_key() == Some(f);
        let r = if selected { 8.5 } else { 7.0 };
        let pts = vec![
            centre + Vec2::new(0.0, -r),
            centre + Vec2::new(r, 0.0),
            centre + Vec2::new(0.0, r),
            centre + Vec2::new(-r, 0.0),
        ];
        let fill = if selected { Color32::WHITE } else { KEY_COLOR };
        painter.add(egui::Shape::convex_polygon(
            pts,
            fill,
            Stroke::new(1.5, Color32::from_rgb(60, 40, 10)),
        ));
        let key_rect = Rect::from_center_size(centre, Vec2::splat(2.0 * r));
        let key_response = ui.interact(key_rect, ui.scope_id().with(("key", f)), Sense::hover());
        key_response.widget_info(|| {
            egui::WidgetInfo::selected(
                egui::Role::ListItem,
                true,
                selected,
                format!("Key at frame {f}"),
            )
        });
    }
}

/// The playhead at `frame`: a line from the ruler down, a handle on the ruler.
fn paint_playhead(painter: &egui::Painter, track: &Track, frame: usize) {
    let x = track.axis.x(frame);
    let ruler = track.ruler;
    painter.line_segment(
        [Pos2::new(x, ruler.top()), Pos2::new(x, track.rect.bottom())],
        Stroke::new(2.0, PLAYHEAD_COLOR),
    );
    painter.rect(
        Rect::from_center_size(Pos2::new(x, ruler.top() + 5.0), Vec2::new(10.0, 10.0)),
        2.0,
        PLAYHEAD_COLOR,
        Stroke::NONE,
        StrokeKind::Inside,
    );
}

/// Height of one pin row.
const PIN_ROW_H: f32 = 14.0;
const PIN_COLOR: Color32 = Color32::from_rgb(240, 170, 60);
const CONTACT_COLOR: Color32 = Color32::from_rgb(120, 190, 230);

/// What the pin rows do, for the status line.
pub const PINS_HINT: &str = "Drag along a row: pin that hand or foot over those frames · right-click: remove a pin, or pin a detected contact · outlined: contacts found on the fill";

/// The pin rows under the track: one per hand and foot, pins drawn solid, the contacts the fill
/// found outlined. Drag to pin, right-click to remove. Returns whether the pointer is over them.
pub fn pins_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    state: &mut TimelineState,
    commands: &mut Vec<Command>,
) -> bool {
    let Some(anatomy) = doc.anatomy() else {
        return false;
    };
    let e = anatomy.end_effectors;
    let rows = [
        ("L foot", e.left_ankle),
        ("R foot", e.right_ankle),
        ("L hand", e.left_hand),
        ("R hand", e.right_hand),
    ];
    let height = PIN_ROW_H * rows.len() as f32 + 4.0;
    let (rect, response) = ui.allocate_exact_size(
        Vec2::new(ui.available_width(), height),
        Sense::click_and_drag(),
    );
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Grid, true, "Pins"));
    let pins = PinRows {
        rect,
        axis: FrameAxis::of(rect, doc.frames(), state),
        rows,
    };
    pin_drag_and_menu(ui, &pins, &response, state, commands);
    if let Some((joint, frame)) = state.pin_menu {
        pin_menu(doc, &response, joint, frame, commands);
    }

    let labels = ui.painter_at(rect);
    labels.rect_filled(rect, 4.0, ui.visuals().extreme_bg_color);
    let painter = labels.with_clip_rect(FrameAxis::frames_rect(rect));
    let drawing = state.pin_drag.zip(
        response
            .interact_pointer_pos()
            .map(|p| pins.axis.frame_at(p.x)),
    );
    pin_rows_ui(ui, &labels, &painter, &pins, doc, drawing);
    if pins.axis.in_view(view.playhead()) {
        let x = pins.axis.x(view.playhead());
        painter.line_segment(
            [Pos2::new(x, rect.top()), Pos2::new(x, rect.bottom())],
            Stroke::new(2.0, PLAYHEAD_COLOR),
        );
    }
    response.hovered()
}

/// The pin rows' area: a row per end effector (its label and joint), the frames across.
struct PinRows {
    rect: Rect,
    axis: FrameAxis,
    rows: [(&'static str, usize); 4],
}

impl PinRows {
    fn row_rect(&self, i: usize) -> Rect {
        Rect::from_min_size(
            Pos2::new(
                self.rect.left(),
                self.rect.top() + 2.0 + i as f32 * PIN_ROW_H,
            ),
            Vec2::new(self.rect.width(), PIN_ROW_H),
        )
    }

    /// The joint of the row under `pos`.
    fn joint_at(&self, pos: Pos2) -> Option<usize> {
        (0..self.rows.len())
            .find(|&i| self.row_rect(i).contains(pos))
            .map(|i| self.rows[i].1)
    }

    /// Frames `a` to `b` in row rect `r`.
    fn span(&self, r: Rect, a: usize, b: usize) -> Rect {
        let fw = self.axis.frame_width();
        Rect::from_min_max(
            Pos2::new(self.axis.x(a) - fw * 0.5, r.top() + 2.0),
            Pos2::new(self.axis.x(b) + fw * 0.5, r.bottom() - 2.0),
        )
    }
}

/// A drag along a row draws a pin (added when it ends); a right-click opens the menu there.
fn pin_drag_and_menu(
    ui: &egui::Ui,
    pins: &PinRows,
    response: &egui::Response,
    state: &mut TimelineState,
    commands: &mut Vec<Command>,
) {
    if response.drag_started()
        && let Some(pos) = ui.input(|i| i.pointer.press_origin())
        && let Some(joint) = pins.joint_at(pos)
    {
        state.pin_drag = Some((joint, pins.axis.frame_at(pos.x)));
    }
    let dragged_to = response
        .interact_pointer_pos()
        .map(|p| pins.axis.frame_at(p.x));
    if response.drag_stopped()
        && let Some((joint, from)) = state.pin_drag.take()
        && let Some(to) = dragged_to
    {
        commands.push(
            EditCommand::AddPin(inbetween_core::contacts::ContactRange {
                joint,
                start: from.min(to),
                end: from.max(to),
            })
            .into(),
        );
    }
    if response.secondary_clicked()
        && let Some(pos) = response.interact_pointer_pos()
        && let Some(joint) = pins.joint_at(pos)
    {
        state.pin_menu = Some((joint, pins.axis.frame_at(pos.x)));
    }
}

/// The menu at `joint`'s row and `frame`: remove the pin there, pin the detected contact there,
/// or pin the frame.
fn pin_menu(
    doc: &Document,
    response: &egui::Response,
    joint: usize,
    frame: usize,
    commands: &mut Vec<Command>,
) {
    let pinned = doc
        .contacts()
        .pins
        .iter()
        .any(|p| p.joint == joint && p.contains(frame));
    let detected = doc
        .fill()
        .contacts
        .iter()
        .find(|c| c.joint == joint && c.contains(frame))
        .copied();
    response.context_menu(|ui| {
        if pinned && ui.button("Remove pin").clicked() {
            commands.push(EditCommand::RemovePin { joint, frame }.into());
            ui.close();
        }
        if let Some(c) = detected.filter(|_| !pinned)
            && ui
                .button(format!("Pin this contact ({}–{})", c.start, c.end))
                .clicked()
        {
            commands.push(EditCommand::AddPin(c).into());
            ui.close();
        }
        if ui.button(format!("Pin frame {frame}")).clicked() {
            commands.push(
                EditCommand::AddPin(inbetween_core::contacts::ContactRange {
                    joint,
                    start: frame,
                    end: frame,
                })
                .into(),
            );
            ui.close();
        }
    });
}

/// Each row: its stripe, the detected contacts outlined, the pins solid, the pin being drawn
/// (`drawing`: its joint and frames from and to), the label, and an AccessKit node listing
/// the pins.
fn pin_rows_ui(
    ui: &egui::Ui,
    labels: &egui::Painter,
    painter: &egui::Painter,
    pins: &PinRows,
    doc: &Document,
    drawing: Option<((usize, usize), usize)>,
) {
    let visuals = ui.visuals();
    for (i, &(label, joint)) in pins.rows.iter().enumerate() {
        let r = pins.row_rect(i);
        if i % 2 == 1 {
            labels.rect_filled(r, 0.0, visuals.faint_bg_color);
        }
        for c in doc.fill().contacts.iter().filter(|c| c.joint == joint) {
            painter.rect_stroke(
                pins.span(r, c.start, c.end),
                2.0,
                Stroke::new(1.0, CONTACT_COLOR),
                StrokeKind::Inside,
            );
        }
        let own: Vec<_> = doc
            .contacts()
            .pins
            .iter()
            .filter(|p| p.joint == joint)
            .collect();
        for p in &own {
            painter.rect_filled(pins.span(r, p.start, p.end), 2.0, PIN_COLOR);
        }
        if let Some(((j, from), to)) = drawing
            && j == joint
        {
            painter.rect_filled(
                pins.span(r, from.min(to), from.max(to)),
                2.0,
                PIN_COLOR.gamma_multiply(0.5),
            );
        }
        labels.text(
            Pos2::new(pins.rect.left() + 4.0, r.center().y),
            egui::Align2::LEFT_CENTER,
            label,
            egui::FontId::proportional(10.5),
            visuals.weak_text_color(),
        );
        let listed: Vec<String> = own
            .iter()
            .map(|p| format!("{}–{}", p.start, p.end))
            .collect();
        ui.interact(r, ui.scope_id().with(("pin row", i)), Sense::hover())
            .widget_info(|| {
                egui::WidgetInfo::labeled(
                    egui::Role::Row,
                    true,
                    format!(
                        "Pins of {label}: {}",
                        if listed.is_empty() {
                            "none".into()
                        } else {
                            listed.join(", ")
                        }
                    ),
                )
            });
    }
}

/// A ruler label step (1, 2, 5, 10, …) with labels at least `min_px_per_label` apart.
fn nice_step(frames: usize, labels_that_fit: f32) -> usize {
    let raw = frames as f32 / labels_that_fit.max(1.0);
    let mut step = 1;
    for s in [
        1, 2, 5, 10, 20, 25, 50, 100, 200, 250, 500, 1000, 2000, 5000, 10_000,
    ] {
        step = s;
        if s as f32 >= raw {
            break;
        }
    }
    step
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_axis_round_trips() {
        let a = FrameAxis::whole(10.0, 720.0, 72);
        for f in [0, 1, 35, 71] {
            assert_eq!(a.frame_at(a.x(f)), f);
        }
        assert_eq!(a.frame_at(-100.0), 0);
        assert_eq!(a.frame_at(1e6), 71);
        let zoomed = FrameAxis {
            first: 20.0,
            count: 10.0,
            ..a
        };
        assert_eq!(zoomed.frame_at(zoomed.x(25)), 25);
        assert_eq!(zoomed.visible_frames(), 20..30);
    }

    #[test]
    fn zooming_keeps_the_frame_under_the_pointer_and_stays_in_the_clip() {
        let mut state = TimelineState::default();
        assert_eq!(state.visible(100), (0.0, 100.0));
        state.zoom_about(100, 4.0, 80.0);
        let (first, count) = state.visible(100);
        assert!((count - 25.0).abs() < 1e-4);
        assert!((first + 0.8 * count - 80.0).abs() < 1e-3, "{first}");
        state.pan(100, 1000.0);
        assert_eq!(state.visible(100), (75.0, 25.0));
        state.zoom_about(100, 0.01, 50.0);
        assert_eq!(state.zoom, None, "zoomed all the way out: the whole clip");
    }

    #[test]
    fn two_clicks_on_a_frame_soon_after_each_other_are_a_double_click() {
        let mut state = TimelineState::default();
        assert!(!state.is_double_click(10));
        assert!(state.is_double_click(10));
        assert!(!state.is_double_click(10), "a third click starts again");
        assert!(!state.is_double_click(30));
        assert!(
            !state.is_double_click(10),
            "another frame is not a double-click"
        );
        assert_eq!(frame_label(75, 30.0, true), "2:15");
        assert_eq!(frame_label(75, 30.0, false), "75");
    }

    #[test]
    fn ruler_steps_are_round() {
        assert_eq!(nice_step(72, 20.0), 5);
        assert_eq!(nice_step(10_000, 20.0), 500);
        assert_eq!(nice_step(10, 50.0), 1);
    }
}
