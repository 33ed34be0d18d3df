//! The inspector (right panel) and the message strip.

use eframe::egui::{self, Color32};

use crate::command::Command;
use crate::document::{Document, EditCommand};
use crate::points::PointCache;
use crate::view::{View, ViewCommand};

/// The side panel: the character, the selected joint and its pose, the point cloud, the keys.
pub fn inspector_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    points: &PointCache,
    commands: &mut Vec<Command>,
) {
    ui.heading("Character");
    egui::Grid::new("character").num_columns(2).show(ui, |ui| {
        ui.label("Joints");
        ui.label(doc.skeleton().len().to_string());
        ui.end_row();
        ui.label("Keys");
        ui.label(doc.keys().len().to_string());
        ui.end_row();
        ui.label("Length");
        let secs = doc.frames() as f32 / doc.fps();
        ui.label(format!("{} frames · {secs:.2} s", doc.frames()));
        ui.end_row();
        ui.label("Source");
        ui.label(doc.source().map_or("bundled".to_owned(), |p| {
            p.file_name().map_or_else(
                || p.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            )
        }))
        .on_hover_text(doc.source().map_or(
            "the character that comes with the program".to_owned(),
            |p| p.display().to_string(),
        ));
        ui.end_row();
    });
    ui.separator();
    ui.heading("Selection");
    match view.selected_joint() {
        Some(j) => {
            let joint = doc.skeleton().joint(j);
            ui.label(
                egui::RichText::new(&joint.name)
                    .strong()
                    .color(Color32::from_rgb(255, 220, 64)),
            );
            pose_fields_ui(ui, doc, view.playhead(), j, commands);
            if let Some(group) = doc.anatomy().and_then(|a| a.group[j]) {
                ui.label(format!("body group: {group:?}"));
            }
            if ui.button("Clear selection").clicked() {
                commands.push(ViewCommand::SelectJoint(None).into());
            }
        }
        None => {
            ui.weak("Click a joint in the viewport.");
        }
    }
    ui.separator();
    contacts_ui(ui, doc, commands);
    ui.separator();
    crate::points::point_cloud_ui(ui, doc, view, points, commands);
    ui.separator();
    ui.heading("Keys");
    egui::ScrollArea::vertical()
        .max_height(220.0)
        .show(ui, |ui| {
            for (f, _) in doc.keys().iter() {
                let selected = doc.selected_key() == Some(f);
                if ui
                    .selectable_label(selected, format!("Frame {f}"))
                    .clicked()
                {
                    commands.push(EditCommand::SelectKey(Some(f)).into());
                    commands.push(ViewCommand::SetPlayhead(f).into());
                }
            }
        });
}

/// The message strip over the viewport, with its Dismiss button.
pub fn message_ui(ui: &mut egui::Ui, doc: &Document, commands: &mut Vec<Command>) {
    let Some(m) = &doc.message() else {
        return;
    };
    let (fill, text) = if m.is_error {
        (
            Color32::from_rgb(90, 30, 32),
            Color32::from_rgb(255, 200, 196),
        )
    } else {
        (
            Color32::from_rgb(30, 60, 80),
            Color32::from_rgb(210, 235, 255),
        )
    };
    egui::Frame::new()
        .fill(fill)
        .inner_margin(8.0)
        .corner_radius(4.0)
        .show(ui, |ui| {
            // The button first: a long message wraps instead of pushing it out of sight.
            ui.horizontal_top(|ui| {
                if ui.button("Dismiss").clicked() {
                    commands.push(EditCommand::DismissMessage.into());
                }
                ui.add(egui::Label::new(egui::RichText::new(&m.text).color(text)).wrap());
            });
        });
}

/// Contacts: whether the fill holds planted feet it finds, and when a foot counts as planted.
fn contacts_ui(ui: &mut egui::Ui, doc: &Document, commands: &mut Vec<Command>) {
    use crate::document::ContactThresholds;
    ui.heading("Contacts");
    if doc.anatomy().is_none() {
        ui.weak("Needs a body with hands and feet.");
        return;
    }
    let mut auto = doc.contacts().auto;
    if ui
        .checkbox(&mut auto, "Keep planted feet planted")
        .on_hover_text("After the fill, hold every foot that is near the ground and slow, and every pinned range (the pin rows under the timeline)")
        .changed()
    {
        commands.push(EditCommand::SetContactAuto(auto).into());
    }
    let mut t = doc.contacts().thresholds;
    let mut changed = false;
    egui::Grid::new("contact thresholds")
        .num_columns(2)
        .show(ui, |ui| {
            let label = ui.label("below");
            let (lo, hi) = ContactThresholds::HEIGHT_RANGE;
            changed |= ui
                .add(
                    egui::DragValue::new(&mut t.height_m)
                        .range(lo..=hi)
                        .speed(0.002)
                        .max_decimals(3)
                        .suffix(" m"),
                )
                .labelled_by(label.id)
                .on_hover_text("An ankle lower than this above the ground can be planted")
                .changed();
            ui.end_row();
            let label = ui.label("slower than");
            let (lo, hi) = ContactThresholds::SPEED_RANGE;
            changed |= ui
                .add(
                    egui::DragValue::new(&mut t.speed_m_per_s)
                        .range(lo..=hi)
                        .speed(0.01)
                        .max_decimals(2)
                        .suffix(" m/s"),
                )
                .labelled_by(label.id)
                .changed();
            ui.end_row();
        });
    if changed {
        commands.push(EditCommand::SetContactThresholds(t).into());
    }
    let held = doc.fill().contacts.len();
    ui.weak(format!(
        "{} pinned · {held} held in the fill",
        doc.contacts().pins.len()
    ));
    // Keys inside a pin that put the hand or foot elsewhere: the pin would carry it between
    // them instead of holding it.
    let off = doc.keys_off_pins();
    if !off.is_empty() {
        for o in off.iter().take(3) {
            ui.colored_label(
                Color32::from_rgb(240, 170, 90),
                format!(
                    "The key at {} puts {} {:.1} cm from its pin ({}–{})",
                    o.frame,
                    doc.skeleton().joint(o.pin.joint).name,
                    o.off_m * 100.0,
                    o.pin.start,
                    o.pin.end
                ),
            );
        }
        if ui
            .button("Solve keys to pins")
            .on_hover_text(
                "Move each such key's limb (IK) so that the pin holds its hand or foot still",
            )
            .clicked()
        {
            commands.push(EditCommand::SolveKeysToPins.into());
        }
    }
}

/// Half the last decimal a pose field shows (3 decimals).
const UNCHANGED_WITHIN: f32 = 5e-4;

/// Numeric pose editing of joint `j` at `frame` (the playhead): its local rotation as Z·Y·X
/// Euler angles and, for the root, its position. A change keys the pose there; dragging a value
/// is one undo step.
fn pose_fields_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    frame: usize,
    j: usize,
    commands: &mut Vec<Command>,
) {
    let pose = doc.pose_to_edit(frame);
    let Some(&q) = pose.rot_local.get(j) else {
        return;
    };
    let (z, y, x) = q.to_euler(glam::EulerRot::ZYX);
    let shown_angles = [x, y, z].map(f32::to_degrees);
    let shown_root = pose.root_pos.to_array();
    let mut angles = shown_angles;
    let mut root = shown_root;
    let mut changed = false;
    let mut field = |ui: &mut egui::Ui, value: &mut f32, label: &str, speed: f64, suffix: &str| {
        let name = ui.label(label);
        let response = ui
            .add(
                egui::DragValue::new(value)
                    .speed(speed)
                    .max_decimals(3)
                    .suffix(suffix),
            )
            .labelled_by(name.id);
        if response.drag_started() {
            commands.push(EditCommand::BeginGroup.into());
        }
        changed |= response.changed();
        response.drag_stopped()
    };
    let mut ended = false;
    ui.label(if doc.keys().contains(frame) {
        "Pose at this key"
    } else {
        "Pose here (editing makes a key)"
    });
    // One field a row: the panel keeps its width whatever is selected.
    egui::Grid::new("pose fields")
        .num_columns(4)
        .show(ui, |ui| {
            for (i, axis) in ["rot x", "rot y", "rot z"].iter().enumerate() {
                ended |= field(ui, &mut angles[i], axis, 0.5, "°");
                if j == 0 {
                    let axis = ["pos x", "pos y", "pos z"][i];
                    ended |= field(ui, &mut root[i], axis, 0.005, " m");
                }
                ui.end_row();
            }
        });
    // A value typed back as it was shown (rounded to the field's decimals) is no edit: it must
    // not make a key.
    let differs = |a: &[f32; 3], b: &[f32; 3]| {
        a.iter()
            .zip(b)
            .any(|(a, b)| (a - b).abs() > UNCHANGED_WITHIN)
    };
    if changed && (differs(&angles, &shown_angles) || differs(&root, &shown_root)) {
        let [x, y, z] = angles.map(f32::to_radians);
        commands.push(
            EditCommand::PoseJoint {
                frame,
                joint: j,
                rot_local: glam::Quat::from_euler(glam::EulerRot::ZYX, z, y, x),
                root_pos: (j == 0).then(|| glam::Vec3::from_array(root)),
            }
            .into(),
        );
    }
    if ended {
        commands.push(EditCommand::EndGroup.into());
    }
}
