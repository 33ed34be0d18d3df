//! The outliner: the skeleton as a tree of joint names (each with its body group's colour),
//! searchable, for picking joints the viewport cannot separate (the CMU hands are clusters of
//! finger joints). The selection is the view's, shared with the viewport.

use eframe::egui::{self, Color32, RichText};

use crate::command::Command;
use crate::document::Document;
use crate::view::group_color;
use crate::view::{View, ViewCommand};

/// What the outliner keeps between frames.
#[derive(Clone, Debug, Default)]
pub struct OutlinerState {
    /// Show only joints whose name contains this (any case); empty: the whole tree.
    pub filter: String,
}

fn color_of(doc: &Document, joint: usize) -> Color32 {
    let group = doc.anatomy().and_then(|a| a.group[joint]);
    let [r, g, b] = group_color(group).map(|c| (c * 255.0).round() as u8);
    Color32::from_rgb(r, g, b)
}

/// One joint's row: a dot in its group's colour and its name, selected like in the viewport.
fn joint_row(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    joint: usize,
    commands: &mut Vec<Command>,
) {
    let selected = view.selected_joint() == Some(joint);
    let name = &doc.skeleton().joint(joint).name;
    let color = color_of(doc, joint);
    let response = ui
        .horizontal(|ui| {
            let (dot, _) = ui.allocate_exact_size(egui::vec2(8.0, 8.0), egui::Sense::hover());
            ui.painter().circle_filled(dot.center(), 4.0, color);
            ui.selectable_label(selected, RichText::new(name).color(color))
        })
        .inner;
    if response.clicked() {
        commands.push(ViewCommand::SelectJoint((!selected).then_some(joint)).into());
    }
}

fn subtree_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    joint: usize,
    commands: &mut Vec<Command>,
) {
    let children = doc.skeleton().children(joint);
    if children.is_empty() {
        joint_row(ui, doc, view, joint, commands);
        return;
    }
    let id = ui.make_persistent_id(("outliner", joint));
    egui::collapsing_header::CollapsingState::load_with_default_open(ui.ctx(), id, true)
        .show_header(ui, |ui| joint_row(ui, doc, view, joint, commands))
        .body(|ui| {
            for &child in children {
                subtree_ui(ui, doc, view, child, commands);
            }
        });
}

/// The outliner panel's contents.
pub fn outliner_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    state: &mut OutlinerState,
    commands: &mut Vec<Command>,
) {
    ui.heading("Outliner");
    ui.horizontal(|ui| {
        let label = ui.label("Find");
        ui.add(
            egui::TextEdit::singleline(&mut state.filter)
                .hint_text("joint name")
                .desired_width(f32::INFINITY),
        )
        .labelled_by(label.id);
    });
    ui.add_space(4.0);
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show(ui, |ui| {
            let filter = state.filter.trim().to_lowercase();
            if filter.is_empty() {
                for root in
                    (0..doc.skeleton().len()).filter(|&j| doc.skeleton().parent(j).is_none())
                {
                    subtree_ui(ui, doc, view, root, commands);
                }
                return;
            }
            let mut any = false;
            for joint in 0..doc.skeleton().len() {
                if doc
                    .skeleton()
                    .joint(joint)
                    .name
                    .to_lowercase()
                    .contains(&filter)
                {
                    joint_row(ui, doc, view, joint, commands);
                    any = true;
                }
            }
            if !any {
                ui.weak("No joint has that in its name.");
            }
        });
}
