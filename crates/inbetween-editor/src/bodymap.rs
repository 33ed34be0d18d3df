//! The Body map panel: the anatomy's roles (hips, spine, neck, head, and per side clavicle, upper
//! arm, forearm, hand, thigh, shin, foot, toe) by joint, for when the guess from the joint names
//! fails or is wrong. Select a joint (viewport or outliner) and press a role's Set to give it that
//! role; the panel checks the body is complete and reads the skeleton with the map on Apply. The
//! map is kept per skeleton in the user's model store, where the editor finds it next time.

use eframe::egui::{self, Color32, RichText};

use crate::command::Command;
use crate::document::{BodyMap, Document};
use crate::view::{View, ViewCommand};
use inbetween_core::Anatomy;
use inbetween_core::body_map::BodySide;

/// A role of one side of the body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SideRole {
    Clavicle,
    UpperArm,
    Forearm,
    Hand,
    Thigh,
    Shin,
    Foot,
    Toe,
}

impl SideRole {
    pub const ALL: [Self; 8] = [
        Self::Clavicle,
        Self::UpperArm,
        Self::Forearm,
        Self::Hand,
        Self::Thigh,
        Self::Shin,
        Self::Foot,
        Self::Toe,
    ];

    #[must_use]
    pub const fn label(self) -> &'static str {
        match self {
            Self::Clavicle => "clavicle",
            Self::UpperArm => "upper arm",
            Self::Forearm => "forearm",
            Self::Hand => "hand",
            Self::Thigh => "thigh",
            Self::Shin => "shin",
            Self::Foot => "foot",
            Self::Toe => "toe",
        }
    }

    fn slot(self, side: &mut BodySide) -> &mut Option<String> {
        match self {
            Self::Clavicle => &mut side.clavicle,
            Self::UpperArm => &mut side.upper_arm,
            Self::Forearm => &mut side.forearm,
            Self::Hand => &mut side.hand,
            Self::Thigh => &mut side.thigh,
            Self::Shin => &mut side.shin,
            Self::Foot => &mut side.foot,
            Self::Toe => &mut side.toe,
        }
    }
}

/// One role of the map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Hips,
    Neck,
    Head,
    Left(SideRole),
    Right(SideRole),
}

impl Role {
    fn slot(self, map: &mut BodyMap) -> &mut Option<String> {
        match self {
            Self::Hips => &mut map.hips,
            Self::Neck => &mut map.neck,
            Self::Head => &mut map.head,
            Self::Left(r) => r.slot(&mut map.left),
            Self::Right(r) => r.slot(&mut map.right),
        }
    }

    #[must_use]
    pub fn label(self) -> String {
        match self {
            Self::Hips => "hips".into(),
            Self::Neck => "neck".into(),
            Self::Head => "head".into(),
            Self::Left(r) => format!("left {}", r.label()),
            Self::Right(r) => format!("right {}", r.label()),
        }
    }
}

/// What the user asked the panel for.
#[derive(Clone, Debug, PartialEq)]
pub enum BodyMapAction {
    /// Read the skeleton with this map (and keep it).
    Apply(Box<BodyMap>),
    /// Forget the map: the guess from the names again.
    UseGuess,
}

/// The panel's state: the map being edited.
#[derive(Clone, Debug, Default)]
pub struct BodyMapPanel {
    pub open: bool,
    pub map: BodyMap,
}

impl BodyMapPanel {
    /// Opens the panel on `doc`'s map: the one in use, else the guess, else an empty map.
    pub fn open_for(&mut self, doc: &Document) {
        self.map = doc
            .body_map()
            .cloned()
            .unwrap_or_else(|| match doc.anatomy() {
                Some(a) => BodyMap::from_anatomy(doc.skeleton(), a),
                None => BodyMap {
                    fingerprint: doc.skeleton().fingerprint(),
                    ..BodyMap::default()
                },
            });
        self.open = true;
    }

    /// Gives `role` the joint `name` (or clears it).
    pub fn assign(&mut self, role: Role, name: Option<String>) {
        *role.slot(&mut self.map) = name;
    }

    /// The window; returns what the user asked for.
    pub fn ui(
        &mut self,
        ctx: &egui::Context,
        doc: &Document,
        view: &View,
        commands: &mut Vec<Command>,
    ) -> Option<BodyMapAction> {
        if !self.open {
            return None;
        }
        let mut open = true;
        let mut action = None;
        let selected = view
            .selected_joint()
            .filter(|&j| j < doc.skeleton().len())
            .map(|j| doc.skeleton().joint(j).name.clone());
        egui::Window::new("Body map")
            .open(&mut open)
            .default_width(360.0)
            .show(ctx, |ui| {
                header(ui, doc, selected.as_deref());
                ui.separator();
                egui::ScrollArea::vertical()
                    .max_height(420.0)
                    .show(ui, |ui| {
                        self.roles_grid(ui, doc, selected.as_deref(), commands);
                    });
                ui.separator();
                action = self.check_and_actions(ui, doc);
            });
        self.open &= open;
        action
    }

    /// A row per role, the spine's among them.
    fn roles_grid(
        &mut self,
        ui: &mut egui::Ui,
        doc: &Document,
        selected: Option<&str>,
        commands: &mut Vec<Command>,
    ) {
        egui::Grid::new("body map roles")
            .num_columns(3)
            .striped(true)
            .show(ui, |ui| {
                for role in [Role::Hips, Role::Neck, Role::Head] {
                    self.role_row(ui, doc, role, selected, commands);
                }
                self.spine_row(ui, selected);
                for r in SideRole::ALL {
                    for role in [Role::Left(r), Role::Right(r)] {
                        self.role_row(ui, doc, role, selected, commands);
                    }
                }
            });
    }

    /// The spine, hips up: add the selected joint, or clear it.
    fn spine_row(&mut self, ui: &mut egui::Ui, selected: Option<&str>) {
        ui.label("spine");
        ui.label(if self.map.spine.is_empty() {
            "—".to_string()
        } else {
            self.map.spine.join(" > ")
        });
        ui.horizontal(|ui| {
            if ui
                .add_enabled(selected.is_some(), row_button("Add"))
                .on_hover_text("Add the selected joint to the spine (hips up)")
                .clicked()
                && let Some(name) = selected
            {
                self.map.spine.push(name.to_string());
            }
            if ui
                .button("Clear")
                .on_hover_text("Clear the spine")
                .clicked()
            {
                self.map.spine.clear();
            }
        });
        ui.end_row();
    }

    /// Whether the map reads the skeleton, then Apply, Use the guess and Reset; returns what was
    /// asked for.
    fn check_and_actions(&mut self, ui: &mut egui::Ui, doc: &Document) -> Option<BodyMapAction> {
        let mut action = None;
        let check = Anatomy::from_body_map(doc.skeleton(), &self.map);
        let missing = self.map.missing_roles();
        if !missing.is_empty() {
            ui.colored_label(
                Color32::from_rgb(240, 170, 90),
                format!("Missing: {}", missing.join(", ")),
            );
        } else if let Err(e) = &check {
            ui.colored_label(Color32::from_rgb(240, 110, 100), e.to_string());
        } else {
            ui.colored_label(
                Color32::from_rgb(120, 210, 130),
                "Complete: a spine, two arms, two legs.",
            );
        }
        ui.horizontal(|ui| {
            if ui
                .add_enabled(check.is_ok(), egui::Button::new("Apply"))
                .on_hover_text("Read the skeleton with this map and keep it for this skeleton")
                .clicked()
            {
                action = Some(BodyMapAction::Apply(Box::new(self.map.clone())));
            }
            if ui
                .add_enabled(doc.body_map().is_some(), egui::Button::new("Use the guess"))
                .on_hover_text("Forget the map and read the roles from the joint names")
                .clicked()
            {
                action = Some(BodyMapAction::UseGuess);
            }
            if ui
                .button("Reset")
                .on_hover_text("Back to the map in use")
                .clicked()
            {
                self.open_for(doc);
            }
        });
        action
    }

    fn role_row(
        &mut self,
        ui: &mut egui::Ui,
        doc: &Document,
        role: Role,
        selected: Option<&str>,
        commands: &mut Vec<Command>,
    ) {
        ui.label(role.label());
        let current = role.slot(&mut self.map).clone();
        match &current {
            Some(name) => {
                let color = doc
                    .skeleton()
                    .find(name)
                    .and_then(|j| doc.anatomy().and_then(|a| a.group[j]))
                    .map_or(Color32::from_gray(200), |g| {
                        let [r, gg, b] =
                            crate::view::group_color(Some(g)).map(|c| (c * 255.0) as u8);
                        Color32::from_rgb(r, gg, b)
                    });
                if ui
                    .link(RichText::new(name).color(color))
                    .on_hover_text("Select this joint")
                    .clicked()
                {
                    commands.push(ViewCommand::SelectJoint(doc.skeleton().find(name)).into());
                }
            }
            None => {
                ui.weak("—");
            }
        }
        ui.horizontal(|ui| {
            if ui
                .add_enabled(selected.is_some(), row_button("Set"))
                .on_hover_text(format!("The selected joint is the {}", role.label()))
                .clicked()
            {
                self.assign(role, selected.map(str::to_string));
            }
            if ui
                .add_enabled(current.is_some(), egui::Button::new("Clear"))
                .on_hover_text("Clear this role")
                .clicked()
            {
                self.assign(role, None);
            }
        });
        ui.end_row();
    }
}

/// The first button of a role row ("Set", or the spine's "Add"), one width for both, so that the
/// rows' Clear buttons line up.
fn row_button(text: &str) -> egui::Button<'_> {
    egui::Button::new(text).min_size(egui::vec2(40.0, 0.0))
}

/// How the skeleton is read now, and what the selection is for.
fn header(ui: &mut egui::Ui, doc: &Document, selected: Option<&str>) {
    ui.label(match (doc.body_map(), doc.anatomy()) {
        (Some(_), _) => "The skeleton is read with your body map.",
        (None, Some(_)) => "The roles are guessed from the joint names.",
        (None, None) => "The guess could not find a body: give the roles below, then Apply.",
    });
    ui.weak(match selected {
        Some(name) => format!("Selected: {name} · Set gives it the role"),
        None => {
            "Select a joint in the viewport or the outliner, then press Set on a role.".to_string()
        }
    });
}
