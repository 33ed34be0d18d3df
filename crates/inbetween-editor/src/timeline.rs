//! The timeline (bottom panel): transport controls, clip length and frame rate, the interpolator
//! choice and fill status, and a track with the frame ruler, the key/in-between strip, keyframe
//! diamonds and the playhead.
//!
//! Reads the document and pushes [`EditCommand`]s; a key drag is bracketed by
//! `BeginGroup`/`EndGroup` so that it is one undo step.

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, StrokeKind, Vec2};

use super::document::{Document, EditCommand};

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

/// The timeline's own state: the key being dragged.
#[derive(Clone, Debug, Default)]
pub struct TimelineState {
    /// The frame the dragged key is at now.
    dragging_key: Option<usize>,
}

/// Maps frames to x and back inside the track.
#[derive(Clone, Copy)]
struct FrameAxis {
    left: f32,
    width: f32,
    frames: usize,
}

impl FrameAxis {
    fn x(self, frame: usize) -> f32 {
        self.left + (frame as f32 + 0.5) * self.width / self.frames as f32
    }

    #[allow(
        clippy::cast_precision_loss,
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss
    )]
    fn frame_at(self, x: f32) -> usize {
        let f = ((x - self.left) / self.width * self.frames as f32).floor();
        (f.max(0.0) as usize).min(self.frames - 1)
    }

    fn frame_width(self) -> f32 {
        self.width / self.frames as f32
    }
}

/// Transport, settings and status above the track.
pub fn controls_ui(ui: &mut egui::Ui, doc: &Document, commands: &mut Vec<EditCommand>) {
    ui.horizontal(|ui| {
        if ui
            .button("|<")
            .on_hover_text("First frame (Home)")
            .clicked()
        {
            commands.push(EditCommand::SetPlayhead(0));
        }
        if ui
            .button("<")
            .on_hover_text("Previous frame (Left)")
            .clicked()
        {
            commands.push(EditCommand::Step(-1));
        }
        let play_label = if doc.view.playing { "Pause" } else { "Play" };
        if ui
            .button(play_label)
            .on_hover_text("Play / pause (Space)")
            .clicked()
        {
            commands.push(EditCommand::SetPlaying(!doc.view.playing));
        }
        if ui.button(">").on_hover_text("Next frame (Right)").clicked() {
            commands.push(EditCommand::Step(1));
        }
        if ui.button(">|").on_hover_text("Last frame (End)").clicked() {
            commands.push(EditCommand::SetPlayhead(doc.frames() - 1));
        }
        let mut looping = doc.view.looping;
        if ui.checkbox(&mut looping, "Loop").changed() {
            commands.push(EditCommand::SetLooping(looping));
        }
        let label = ui.label("Speed");
        let mut speed = doc.view.speed;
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
            commands.push(EditCommand::SetSpeed(speed));
        }
        ui.separator();
        let label = ui.label("Frame");
        let mut frame = doc.view.playhead;
        if ui
            .add(egui::DragValue::new(&mut frame).range(0..=doc.frames() - 1))
            .labelled_by(label.id)
            .changed()
        {
            commands.push(EditCommand::SetPlayhead(frame));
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
            commands.push(EditCommand::SetFrames(frames));
        }
        let label = ui.label("FPS");
        let mut fps = doc.fps;
        if ui
            .add(egui::DragValue::new(&mut fps).range(1.0..=240.0).speed(0.1))
            .labelled_by(label.id)
            .changed()
        {
            commands.push(EditCommand::SetFps(fps));
        }
        ui.separator();
        if ui
            .button("Add key")
            .on_hover_text("Key the pose at the playhead (K)")
            .clicked()
        {
            commands.push(EditCommand::AddKeyAtPlayhead);
        }
        let selected = doc.view.selected_key;
        if ui
            .add_enabled(selected.is_some(), egui::Button::new("Delete key"))
            .on_hover_text("Delete the selected key (Delete)")
            .clicked()
            && let Some(frame) = selected
        {
            commands.push(EditCommand::DeleteKey { frame });
        }
        ui.separator();
        interpolator_ui(ui, doc, commands);
        fill_status_ui(ui, doc);
    });
}

/// The interpolator menu.
pub fn interpolator_ui(ui: &mut egui::Ui, doc: &Document, commands: &mut Vec<EditCommand>) {
    let label = ui.label("Fill");
    egui::ComboBox::from_id_salt("interpolator")
        .selected_text(doc.interpolator.label())
        .show_ui(ui, |ui| {
            for method in doc.methods() {
                if ui
                    .selectable_label(doc.interpolator == method, method.label())
                    .clicked()
                {
                    commands.push(EditCommand::SetInterpolator(method));
                }
            }
        })
        .response
        .labelled_by(label.id);
}

fn fill_status_ui(ui: &mut egui::Ui, doc: &Document) {
    let (text, color) = if let Some(err) = &doc.fill.error {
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
        let ms = doc.fill.last_fill_secs.unwrap_or(0.0) * 1000.0;
        (
            format!(
                "filled with {} in {ms:.1} ms",
                doc.fill.method.unwrap_or(doc.interpolator).label()
            ),
            FILLED_COLOR.gamma_multiply(1.4),
        )
    };
    ui.colored_label(color, text);
    match &doc.model {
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

/// The track: ruler, key/in-between strip, diamonds and the playhead.
pub fn track_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    state: &mut TimelineState,
    commands: &mut Vec<EditCommand>,
) {
    let errors = doc
        .fill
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
    let response = response.on_hover_text(
        "Click or drag: move the playhead · drag a key: move it · double-click: add or remove a key",
    );
    let frames = doc.frames();
    let axis = FrameAxis {
        left: rect.left() + PAD_X,
        width: (rect.width() - 2.0 * PAD_X).max(10.0),
        frames,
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
        doc.keys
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
            commands.push(EditCommand::BeginGroup);
            commands.push(EditCommand::SelectKey(Some(frame)));
            state.dragging_key = Some(frame);
        } else {
            commands.push(EditCommand::SetPlayhead(axis.frame_at(pos.x)));
        }
    } else if response.dragged()
        && let Some(pos) = response.interact_pointer_pos()
    {
        let target = axis.frame_at(pos.x);
        match state.dragging_key {
            Some(current) => {
                if target != current && !doc.keys.contains(target) {
                    commands.push(EditCommand::MoveKey {
                        from: current,
                        to: target,
                    });
                    state.dragging_key = Some(target);
                }
            }
            None => commands.push(EditCommand::SetPlayhead(target)),
        }
    }
    if response.drag_stopped() && state.dragging_key.take().is_some() {
        commands.push(EditCommand::EndGroup);
    }
    if response.double_clicked()
        && let Some(pos) = response.interact_pointer_pos()
    {
        // Double-click: toggle a key there (from the imported motion when there is one).
        let frame = key_at(pos).unwrap_or_else(|| axis.frame_at(pos.x));
        commands.push(EditCommand::ToggleKey { frame });
    } else if response.clicked()
        && let Some(pos) = response.interact_pointer_pos()
    {
        let key = key_at(pos);
        commands.push(EditCommand::SelectKey(key));
        commands.push(EditCommand::SetPlayhead(
            key.unwrap_or_else(|| axis.frame_at(pos.x)),
        ));
    }

    // Drawing.
    let painter = ui.painter_at(rect);
    let visuals = ui.visuals();
    painter.rect_filled(rect, 4.0, visuals.extreme_bg_color);
    painter.rect_filled(ruler, 0.0, visuals.faint_bg_color);
    let label_every = nice_step(frames, axis.width / 48.0);
    let tick_every = (label_every / 5).max(1);
    for f in (0..frames).step_by(tick_every) {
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
                f.to_string(),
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
    for f in 0..frames {
        let x0 = axis.x(f) - fw * 0.5;
        let cell = Rect::from_min_max(
            Pos2::new(x0 + if fw > 3.0 { 0.5 } else { 0.0 }, strip.top()),
            Pos2::new(x0 + fw - if fw > 3.0 { 0.5 } else { 0.0 }, strip.bottom()),
        );
        let c = if doc.keys.contains(f) {
            KEY_COLOR
        } else {
            fill_color
        };
        painter.rect_filled(cell, 0.0, c);
    }
    // Error against the ground truth, per frame: green (0) to red (ERROR_FULL_M and more).
    if let Some(errors) = errors {
        for (f, &e) in errors.iter().enumerate() {
            let x0 = axis.x(f) - fw * 0.5;
            let cell = Rect::from_min_max(
                Pos2::new(x0, error_strip.top()),
                Pos2::new(x0 + fw, error_strip.bottom()),
            );
            painter.rect_filled(cell, 0.0, error_color(e));
        }
        let strip_response = ui.interact(
            error_strip,
            ui.scope_id().with("error strip"),
            Sense::hover(),
        );
        let mean = errors.iter().sum::<f32>() / errors.len().max(1) as f32;
        let worst = errors.iter().copied().fold(0.0_f32, f32::max);
        let summary = format!(
            "Error against the ground truth: mean {:.1} cm, worst {:.1} cm",
            mean * 100.0,
            worst * 100.0
        );
        strip_response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Label, true, &summary));
        strip_response.on_hover_ui_at_pointer(|ui| {
            ui.label(&summary);
            if let Some(pos) = ui.ctx().pointer_latest_pos() {
                let f = axis.frame_at(pos.x);
                if let Some(e) = errors.get(f) {
                    ui.label(format!("frame {f}: {:.1} cm", e * 100.0));
                }
            }
        });
    }
    // Key diamonds, each with an AccessKit node ("Key at frame N").
    for (f, _) in doc.keys.iter() {
        let centre = Pos2::new(axis.x(f), track.center().y);
        let selected = doc.view.selected_key == Some(f);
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
    let x = axis.x(doc.view.playhead);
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
        let a = FrameAxis {
            left: 10.0,
            width: 720.0,
            frames: 72,
        };
        for f in [0, 1, 35, 71] {
            assert_eq!(a.frame_at(a.x(f)), f);
        }
        assert_eq!(a.frame_at(-100.0), 0);
        assert_eq!(a.frame_at(1e6), 71);
    }

    #[test]
    fn ruler_steps_are_round() {
        assert_eq!(nice_step(72, 20.0), 5);
        assert_eq!(nice_step(10_000, 20.0), 500);
        assert_eq!(nice_step(10, 50.0), 1);
    }
}
