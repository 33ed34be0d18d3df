//! The timeline (bottom panel): transport controls, clip length and frame rate, the interpolator
//! choice and fill status, and a track with the frame ruler, the key/in-between strip, keyframe
//! diamonds and the playhead.
//!
//! Reads the document and pushes [`EditCommand`]s; a key drag is bracketed by
//! `BeginGroup`/`EndGroup` so that it is one undo step.

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, StrokeKind, Vec2};

use super::document::{Document, EditCommand};
use super::view::{View, ViewCommand};
use crate::app::Command;

const PAD_X: f32 = 14.0;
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
    /// The axis of `rect` (less the side padding) for the frames `state` shows.
    pub(crate) fn of(rect: Rect, frames: usize, state: &TimelineState) -> Self {
        let (first, count) = state.visible(frames);
        Self {
            first,
            count,
            ..Self::whole(
                rect.left() + PAD_X,
                (rect.width() - 2.0 * PAD_X).max(10.0),
                frames,
            )
        }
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
        ui.separator();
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
        ui.separator();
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
        ui.menu_button("Key…", |ui| {
            if ui.button("Whole pose").clicked() {
                commands.push(
                    EditCommand::KeyJoints {
                        frame: view.playhead(),
                        joints: None,
                    }
                    .into(),
                );
                ui.close();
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
                commands.push(
                    EditCommand::KeyJoints {
                        frame: view.playhead(),
                        joints: Some(vec![j]),
                    }
                    .into(),
                );
                ui.close();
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
                commands.push(
                    EditCommand::KeyJoints {
                        frame: view.playhead(),
                        joints: Some(joints),
                    }
                    .into(),
                );
                ui.close();
            }
        });
        let selected = doc.selected_key();
        if ui
            .add_enabled(selected.is_some(), egui::Button::new("Delete key"))
            .on_hover_text("Delete the selected key (Delete)")
            .clicked()
            && let Some(frame) = selected
        {
            commands.push(EditCommand::DeleteKey { frame }.into());
        }
        ui.separator();
        interpolator_ui(ui, doc, commands);
        fill_status_ui(ui, doc);
    });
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
            format!(
                "filled with {} in {ms:.1} ms",
                doc.fill().method.unwrap_or(doc.interpolator()).label()
            ),
            FILLED_COLOR.gamma_multiply(1.4),
        )
    };
    ui.colored_label(color, text);
    match doc.model() {
        super::document::ModelStatus::Ready { summary, .. } => {
            ui.label(egui::RichText::new("model ready").weak())
                .on_hover_text(summary.as_str());
        }
        super::document::ModelStatus::Loading => {
            ui.weak("looking for a model…");
        }
        super::document::ModelStatus::Missing(why) => {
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
    let left = rect.left() + PAD_X;
    let width = (rect.width() - 2.0 * PAD_X).max(10.0);

    // Zoom (Ctrl+wheel, pinch) about the pointer, scroll with the wheel.
    if let Some(pointer) = response.hover_pos() {
        let (zoom, scroll) = ui.input(|i| (i.zoom_delta(), i.smooth_scroll_delta));
        let (first, count) = state.visible(frames);
        let axis = FrameAxis {
            first,
            count,
            ..FrameAxis::whole(left, width, frames)
        };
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
    let (first, count) = state.visible(frames);
    let axis = FrameAxis {
        first,
        count,
        ..FrameAxis::whole(left, width, frames)
    };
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
    let key_at = |pos: Pos2| -> Option<usize> {
        if !track.expand(4.0).contains(pos) {
            return None;
        }
        doc.keys()
            .iter()
            .map(|(f, _)| (f, (axis.x(f) - pos.x).abs()))
            .filter(|(_, d)| *d <= 8.0_f32.max(axis.frame_width() * 0.5))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(f, _)| f)
    };

    // Interaction.
    if response.drag_started()
        && let Some(pos) = ui
            .input(|i| i.pointer.press_origin())
            .or_else(|| response.interact_pointer_pos())
    {
        if let Some(frame) = key_at(pos) {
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
    if response.clicked()
        && let Some(pos) = response.interact_pointer_pos()
    {
        let key = key_at(pos);
        let frame = key.unwrap_or_else(|| axis.frame_at(pos.x));
        if state.is_double_click(frame) {
            // Double-click: toggle a key there (from the imported motion when there is one).
            commands.push(EditCommand::ToggleKey { frame }.into());
        } else {
            commands.push(EditCommand::SelectKey(key).into());
            commands.push(ViewCommand::SetPlayhead(frame).into());
        }
    }

    // Drawing.
    let painter = ui.painter_at(rect);
    let visuals = ui.visuals();
    painter.rect_filled(rect, 4.0, visuals.extreme_bg_color);
    painter.rect_filled(ruler, 0.0, visuals.faint_bg_color);
    let visible = axis.visible_frames();
    let label_every = nice_step(visible.len().max(1), axis.width / 48.0);
    let tick_every = (label_every / 5).max(1);
    for f in visible.clone().filter(|f| f % tick_every == 0) {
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
                frame_label(f, doc.fps(), state.timecode),
                egui::FontId::monospace(10.0),
                visuals.text_color(),
            );
        }
    }
    // Which frames are keys and which are filled (grey while stale).
    let fill_color = if doc.fill_is_stale() {
        STALE_COLOR
    } else {
        FILLED_COLOR
    };
    let fw = axis.frame_width();
    for f in visible.clone() {
        let x0 = axis.x(f) - fw * 0.5;
        let cell = Rect::from_min_max(
            Pos2::new(x0 + if fw > 3.0 { 0.5 } else { 0.0 }, strip.top()),
            Pos2::new(x0 + fw - if fw > 3.0 { 0.5 } else { 0.0 }, strip.bottom()),
        );
        let c = if doc.keys().contains(f) {
            KEY_COLOR
        } else {
            fill_color
        };
        painter.rect_filled(cell, 0.0, c);
    }
    // The play range: frames outside it shaded, brackets at in and out.
    if view.has_play_range() {
        let (a, b) = view.play_range(doc.frames());
        let shade = Color32::from_black_alpha(130);
        let (xa, xb) = (axis.x(a) - fw * 0.5, axis.x(b) + fw * 0.5);
        let band = ruler.top()..=strip.bottom();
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
                [Pos2::new(x, ruler.top()), Pos2::new(x, strip.bottom())],
                Stroke::new(2.0, range_color),
            );
        }
    }
    // Error against the ground truth, per frame: green (0) to red (ERROR_FULL_M and more).
    if let Some(errors) = errors {
        for f in visible.clone() {
            let x0 = axis.x(f) - fw * 0.5;
            let cell = Rect::from_min_max(
                Pos2::new(x0, error_strip.top()),
                Pos2::new(x0 + fw, error_strip.bottom()),
            );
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
    // Key diamonds, each with an AccessKit node ("Key at frame N").
    for (f, _) in doc.keys().iter().filter(|(f, _)| axis.in_view(*f)) {
        let centre = Pos2::new(axis.x(f), track.center().y);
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
    // Playhead.
    if axis.in_view(view.playhead()) {
        let x = axis.x(view.playhead());
        painter.line_segment(
            [Pos2::new(x, ruler.top()), Pos2::new(x, rect.bottom())],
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
    response.hovered()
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
    let frames = doc.frames();
    let height = PIN_ROW_H * rows.len() as f32 + 4.0;
    let (rect, response) = ui.allocate_exact_size(
        Vec2::new(ui.available_width(), height),
        Sense::click_and_drag(),
    );
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Grid, true, "Pins"));
    let (first, count) = state.visible(frames);
    let axis = FrameAxis {
        first,
        count,
        ..FrameAxis::whole(
            rect.left() + PAD_X,
            (rect.width() - 2.0 * PAD_X).max(10.0),
            frames,
        )
    };
    let row_rect = |i: usize| {
        Rect::from_min_size(
            Pos2::new(rect.left(), rect.top() + 2.0 + i as f32 * PIN_ROW_H),
            Vec2::new(rect.width(), PIN_ROW_H),
        )
    };
    let row_at = |pos: Pos2| (0..rows.len()).find(|&i| row_rect(i).contains(pos));

    // Interaction: drag to draw a pin, right-click for the menu.
    if response.drag_started()
        && let Some(pos) = ui.input(|i| i.pointer.press_origin())
        && let Some(r) = row_at(pos)
    {
        state.pin_drag = Some((rows[r].1, axis.frame_at(pos.x)));
    }
    let dragged_to = response.interact_pointer_pos().map(|p| axis.frame_at(p.x));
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
        && let Some(r) = row_at(pos)
    {
        state.pin_menu = Some((rows[r].1, axis.frame_at(pos.x)));
    }
    if let Some((joint, frame)) = state.pin_menu {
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

    // Drawing.
    let painter = ui.painter_at(rect);
    let visuals = ui.visuals();
    painter.rect_filled(rect, 4.0, visuals.extreme_bg_color);
    let fw = axis.frame_width();
    let span = |r: Rect, a: usize, b: usize| {
        Rect::from_min_max(
            Pos2::new(axis.x(a) - fw * 0.5, r.top() + 2.0),
            Pos2::new(axis.x(b) + fw * 0.5, r.bottom() - 2.0),
        )
    };
    for (i, (label, joint)) in rows.iter().enumerate() {
        let r = row_rect(i);
        if i % 2 == 1 {
            painter.rect_filled(r, 0.0, visuals.faint_bg_color);
        }
        for c in doc.fill().contacts.iter().filter(|c| c.joint == *joint) {
            painter.rect_stroke(
                span(r, c.start, c.end),
                2.0,
                Stroke::new(1.0, CONTACT_COLOR),
                StrokeKind::Inside,
            );
        }
        for p in doc.contacts().pins.iter().filter(|p| p.joint == *joint) {
            painter.rect_filled(span(r, p.start, p.end), 2.0, PIN_COLOR);
        }
        if let Some((j, from)) = state.pin_drag
            && j == *joint
            && let Some(to) = dragged_to
        {
            painter.rect_filled(
                span(r, from.min(to), from.max(to)),
                2.0,
                PIN_COLOR.gamma_multiply(0.5),
            );
        }
        painter.text(
            Pos2::new(rect.left() + 2.0, r.center().y),
            egui::Align2::LEFT_CENTER,
            *label,
            egui::FontId::proportional(9.5),
            visuals.weak_text_color(),
        );
        let pins: Vec<String> = doc
            .contacts()
            .pins
            .iter()
            .filter(|p| p.joint == *joint)
            .map(|p| format!("{}–{}", p.start, p.end))
            .collect();
        ui.interact(r, ui.scope_id().with(("pin row", i)), Sense::hover())
            .widget_info(|| {
                egui::WidgetInfo::labeled(
                    egui::Role::Row,
                    true,
                    format!(
                        "Pins of {label}: {}",
                        if pins.is_empty() {
                            "none".into()
                        } else {
                            pins.join(", ")
                        }
                    ),
                )
            });
    }
    if axis.in_view(view.playhead()) {
        let x = axis.x(view.playhead());
        painter.line_segment(
            [Pos2::new(x, rect.top()), Pos2::new(x, rect.bottom())],
            Stroke::new(2.0, PLAYHEAD_COLOR),
        );
    }
    response.hovered()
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
