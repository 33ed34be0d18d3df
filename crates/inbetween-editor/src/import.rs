//! The import panel: what was detected in a file (format, units, axes, frame rate, joints, the
//! animations of a glTF) and the user's choices before the document is made: units and frame
//! rate overrides, which animation, and whether the motion becomes keys (every N frames, kept as
//! ground truth) or only the skeleton is used.

use std::path::{Path, PathBuf};

use eframe::egui;

use super::backend::{FloorPlacement, LoadOptions, Motion, Pose, load_motion};
use super::document::{Document, EditCommand, Message};
use crate::error::EditorError;
use inbetween_core::skeleton::KNOWN_UNITS;

/// How an opened file becomes a document.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportChoice {
    /// Which clip (glTF animation) to use.
    pub clip: usize,
    /// Key the motion every N frames; 0 = skeleton only (a rest-pose key).
    pub key_every: usize,
}

impl Default for ImportChoice {
    fn default() -> Self {
        Self {
            clip: 0,
            key_every: 10,
        }
    }
}

/// The open panel for one file.
pub struct ImportPanel {
    pub path: PathBuf,
    pub motion: Motion,
    /// Metres per unit chosen by the user (`None`: as detected).
    pub units: Option<f32>,
    /// Frame rate override (`None`: the file's).
    pub fps: Option<f32>,
    pub choice: ImportChoice,
    /// Where the ground goes: found from the feet (and how high above it the feet's lowest
    /// point ends), or the file's own heights.
    pub floor: FloorPlacement,
    pub floor_offset_m: f32,
    /// The last reload's error, shown in the panel.
    pub error: Option<String>,
}

/// What the panel asks the app to do.
#[derive(Debug, PartialEq, Eq)]
pub enum ImportAction {
    None,
    Import,
    Cancel,
}

impl ImportPanel {
    /// Loads `path` with the detected settings.
    pub fn open(path: &Path) -> Result<Self, EditorError> {
        let motion =
            load_motion(path, &LoadOptions::default()).map_err(|source| EditorError::Open {
                path: path.to_path_buf(),
                source: Box::new(source),
            })?;
        Ok(Self {
            path: path.to_path_buf(),
            motion,
            units: None,
            fps: None,
            choice: ImportChoice::default(),
            floor: FloorPlacement::default(),
            floor_offset_m: 0.0,
            error: None,
        })
    }

    /// Reads the file again with the current overrides (units and frame rate change the motion).
    fn reload(&mut self) {
        let opts = LoadOptions {
            metres_per_unit: self.units,
            fps: self.fps,
            floor: self.floor,
            floor_offset_m: self.floor_offset_m,
            ..LoadOptions::default()
        };
        match load_motion(&self.path, &opts) {
            Ok(m) => {
                self.motion = m;
                self.choice.clip = self
                    .choice
                    .clip
                    .min(self.motion.clips.len().saturating_sub(1));
                self.error = None;
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// The window; returns what the user chose this frame.
    pub fn ui(&mut self, ctx: &egui::Context) -> ImportAction {
        let mut action = ImportAction::None;
        let mut reload = false;
        egui::Window::new("Import")
            .collapsible(false)
            .default_width(420.0)
            .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
            .show(ctx, |ui| {
                self.file_label(ui);
                reload |= self.info_grid(ui);
                for w in &self.motion.info.warnings {
                    ui.colored_label(egui::Color32::from_rgb(230, 190, 90), w);
                }
                ui.separator();
                self.keys_choice(ui);
                if let Some(e) = &self.error {
                    ui.colored_label(egui::Color32::from_rgb(240, 110, 100), e);
                }
                import_buttons(ui, &mut action);
            });
        if reload {
            self.reload();
        }
        action
    }

    /// The file's name, its full path on hover.
    fn file_label(&self, ui: &mut egui::Ui) {
        let name = self.path.file_name().map_or_else(
            || self.path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        ui.label(egui::RichText::new(name).monospace())
            .on_hover_text(self.path.display().to_string());
    }

    /// What was detected and the overrides; returns whether a choice needs the file read again.
    fn info_grid(&mut self, ui: &mut egui::Ui) -> bool {
        let mut reload = false;
        let m = &self.motion;
        let info = &m.info;
        egui::Grid::new("import info")
            .num_columns(2)
            .show(ui, |ui| {
                ui.label("Format");
                ui.label(info.format);
                ui.end_row();
                ui.label("Joints");
                ui.label(m.skeleton.len().to_string());
                ui.end_row();
                ui.label("Axes");
                ui.label(&info.axes);
                ui.end_row();
                ui.label("Standing height");
                ui.label(format!("{:.2} m", info.standing_height_m));
                ui.end_row();
                reload |= floor_row(ui, &mut self.floor, &mut self.floor_offset_m, info.floor);
                reload |= units_row(ui, info, &mut self.units);
                let file_fps = m.clips.get(self.choice.clip).map_or(30.0, |c| c.clip.fps());
                reload |= fps_row(ui, file_fps, &mut self.fps);
                if m.clips.len() > 1 {
                    animation_row(ui, &m.clips, &mut self.choice.clip);
                }
                if let Some(c) = m.clips.get(self.choice.clip) {
                    ui.label("Motion");
                    ui.label(format!(
                        "{} frames at {} fps",
                        c.clip.frames(),
                        inbetween_core::clip::fmt_fps(c.clip.fps())
                    ));
                    ui.end_row();
                }
            });
        reload
    }

    /// Whether the motion becomes keys, and every how many frames.
    fn keys_choice(&mut self, ui: &mut egui::Ui) {
        if self.motion.clips.is_empty() {
            ui.label("No motion in this file: the skeleton is opened in its rest pose.");
            self.choice.key_every = 0;
        } else {
            let mut use_motion = self.choice.key_every > 0;
            ui.checkbox(
                &mut use_motion,
                "Use the motion as keys (kept as ground truth)",
            );
            if use_motion && self.choice.key_every == 0 {
                self.choice.key_every = 10;
            } else if !use_motion {
                self.choice.key_every = 0;
            }
            if use_motion {
                ui.horizontal(|ui| {
                    let label = ui.label("Key every");
                    ui.add(
                        egui::DragValue::new(&mut self.choice.key_every)
                            .range(1..=1000)
                            .suffix(" frames"),
                    )
                    .labelled_by(label.id);
                });
            }
        }
    }
}

/// The units row of the info grid: as detected or a known unit; returns whether it changed.
fn units_row(ui: &mut egui::Ui, info: &inbetween_io::ImportInfo, units: &mut Option<f32>) -> bool {
    let mut reload = false;
    let label = ui.label("Units");
    let detected = format!(
        "{} ({} m per unit{})",
        info.units,
        info.metres_per_unit,
        if info.units_guessed { ", guessed" } else { "" }
    );
    let current = units.map_or_else(
        || format!("as detected: {detected}"),
        |u| {
            KNOWN_UNITS
                .iter()
                .find(|(_, f)| (f - u).abs() < 1e-9)
                .map_or_else(|| format!("{u} m"), |(n, _)| (*n).to_string())
        },
    );
    egui::ComboBox::from_id_salt("units")
        .selected_text(current)
        .show_ui(ui, |ui| {
            if ui
                .selectable_label(units.is_none(), "as detected")
                .clicked()
            {
                *units = None;
                reload = true;
            }
            for (name, factor) in KNOWN_UNITS {
                if ui.selectable_label(*units == Some(factor), name).clicked() {
                    *units = Some(factor);
                    reload = true;
                }
            }
        })
        .response
        .labelled_by(label.id);
    ui.end_row();
    reload
}

/// The frame rate row of the info grid (the file's until overridden); returns whether an edit
/// was finished.
fn fps_row(ui: &mut egui::Ui, file_fps: f32, fps_override: &mut Option<f32>) -> bool {
    let mut reload = false;
    let label = ui.label("Frame rate");
    let mut fps = fps_override.unwrap_or(file_fps);
    let response = ui
        .add(
            egui::DragValue::new(&mut fps)
                .range(1.0..=480.0)
                .suffix(" fps"),
        )
        .labelled_by(label.id);
    if response.changed() {
        *fps_override = Some(fps);
    }
    if response.lost_focus() || response.drag_stopped() {
        reload = true;
    }
    ui.end_row();
    reload
}

/// The animation row of the info grid, for a file with several.
fn animation_row(ui: &mut egui::Ui, clips: &[inbetween_io::NamedClip], chosen: &mut usize) {
    let label = ui.label("Animation");
    let name = clips
        .get(*chosen)
        .map_or("", |c| c.name.as_str())
        .to_owned();
    egui::ComboBox::from_id_salt("animation")
        .selected_text(name)
        .show_ui(ui, |ui| {
            for (i, c) in clips.iter().enumerate() {
                ui.selectable_value(chosen, i, &c.name);
            }
        })
        .response
        .labelled_by(label.id);
    ui.end_row();
}

/// Import and Cancel.
fn import_buttons(ui: &mut egui::Ui, action: &mut ImportAction) {
    ui.horizontal(|ui| {
        if ui.button("Import").clicked() {
            *action = ImportAction::Import;
        }
        if ui.button("Cancel").clicked() {
            *action = ImportAction::Cancel;
        }
    });
}

/// `clip` at the rate the editor works at: resampled to [`EDIT_FPS`] when faster (and whether
/// it was).
fn edit_rate(clip: &crate::backend::Clip) -> Result<(crate::backend::Clip, bool), EditorError> {
    if clip.fps() > EDIT_FPS + 0.5 {
        Ok((clip.resampled(EDIT_FPS)?, true))
    } else {
        Ok((clip.clone(), false))
    }
}

impl ImportPanel {
    /// How this panel reads the file, for reading it so again (a project's ground truth).
    #[must_use]
    pub fn truth_source(&self) -> inbetween_io::project::GroundTruthSource {
        inbetween_io::project::GroundTruthSource {
            metres_per_unit: self.units,
            fps: self.fps,
            floor_as_in_file: self.floor == FloorPlacement::AsInFile,
            floor_offset_m: self.floor_offset_m,
            clip: self.choice.clip,
        }
    }
}

/// The ground truth (and a glTF's mesh) read again from `path` as `how` says, for a document
/// of `skeleton` and `frames` frames: what a reopened project shows, as its import did.
pub fn ground_truth_from(
    path: &Path,
    how: &inbetween_io::project::GroundTruthSource,
    skeleton: &crate::backend::Skeleton,
    frames: usize,
) -> Result<
    (
        std::sync::Arc<crate::backend::GlobalMotion>,
        Option<std::sync::Arc<crate::backend::CharacterMesh>>,
    ),
    EditorError,
> {
    let motion = load_motion(path, &how.load_options()).map_err(|source| EditorError::Open {
        path: path.to_path_buf(),
        source: Box::new(source),
    })?;
    if motion.skeleton.fingerprint() != skeleton.fingerprint() {
        return Err(EditorError::OtherSkeleton {
            path: path.to_path_buf(),
        });
    }
    let clip = motion.clips.get(how.clip).ok_or(EditorError::NoClip {
        path: path.to_path_buf(),
        clip: how.clip,
    })?;
    let (clip, _) = edit_rate(&clip.clip)?;
    let truth = crate::backend::fk_clip(skeleton, &clip);
    if truth.frames() != frames {
        return Err(EditorError::TruthLength {
            path: path.to_path_buf(),
            found: truth.frames(),
            frames,
        });
    }
    let mesh = match &motion.origin {
        crate::backend::Origin::Gltf(file) if !file.mesh.is_empty() => {
            Some(std::sync::Arc::new(file.mesh.clone()))
        }
        _ => None,
    };
    Ok((std::sync::Arc::new(truth), mesh))
}

/// A document for an imported file with the default choices: its first clip keyed every 10
/// frames (see [`document_from_import`]).
pub fn document_from_motion(motion: &Motion) -> Result<Document, EditorError> {
    document_from_import(motion, &ImportChoice::default())
}

/// A document for an imported file: the chosen clip (resampled to 30 fps when faster, the rate
/// the learned in-betweener works at) keyed every N frames with the clip kept as ground truth,
/// or the rest pose when N is 0 or the file has no motion.
pub fn document_from_import(
    motion: &Motion,
    choice: &ImportChoice,
) -> Result<Document, EditorError> {
    let skeleton = motion.skeleton.clone();
    let n = skeleton.len();
    let name = motion
        .source
        .file_name()
        .map_or("imported".to_owned(), |f| f.to_string_lossy().into_owned());
    let mut truth = None;
    let mut note = None;
    let chosen = motion
        .clips
        .get(choice.clip)
        .filter(|_| choice.key_every > 0);
    let (keys, fps) = if let Some(first) = chosen {
        let (clip, resampled) = edit_rate(&first.clip)?;
        if resampled {
            note = Some(format!(
                "{name}: resampled from {} to {} fps",
                inbetween_core::clip::fmt_fps(first.clip.fps()),
                inbetween_core::clip::fmt_fps(EDIT_FPS)
            ));
        }
        let clip = &clip;
        truth = Some(std::sync::Arc::new(crate::backend::fk_clip(
            &skeleton, clip,
        )));
        let frames = clip.frames().max(2);
        let mut at: Vec<usize> = (0..clip.frames()).step_by(choice.key_every).collect();
        if clip.frames() > 1 && at.last() != Some(&(clip.frames() - 1)) {
            at.push(clip.frames() - 1);
        }
        let keys = at
            .into_iter()
            .map(|f| {
                (
                    f,
                    Pose {
                        root_pos: clip.root_positions()[f],
                        rot_local: clip.frame_rotations(f).to_vec(),
                    },
                )
            })
            .collect();
        (crate::backend::Keyframes::new(frames, n, keys)?, clip.fps())
    } else {
        let pose = Pose {
            root_pos: skeleton.joint(0).offset,
            rot_local: skeleton.rest_rot_local().to_vec(),
        };
        (
            crate::backend::Keyframes::new(60, n, vec![(0, pose)])?,
            30.0,
        )
    };
    let mut doc = Document::new(name, skeleton, keys, fps).with_source(motion.source.clone());
    if let crate::backend::Origin::Gltf(file) = &motion.origin
        && !file.mesh.is_empty()
    {
        doc = doc.with_mesh(std::sync::Arc::new(file.mesh.clone()));
    }
    if let Some(truth) = truth {
        doc = doc.with_ground_truth(truth);
    }
    if let Some(text) = note {
        doc.apply(EditCommand::ShowMessage(Message {
            is_error: false,
            text,
        }));
    }
    Ok(doc)
}

/// Frame rate imported clips faster than this are resampled to.
pub const EDIT_FPS: f32 = 30.0;

/// The "Ground" row: where the floor was found and how far the motion moved, the height the
/// feet's lowest point ends at, and the choice of the file's own heights. True when a
/// setting changed (the file is read again).
fn floor_row(
    ui: &mut egui::Ui,
    floor: &mut FloorPlacement,
    floor_offset_m: &mut f32,
    found: Option<inbetween_io::FloorInfo>,
) -> bool {
    let mut changed = false;
    let label = ui.label("Ground");
    ui.vertical(|ui| {
        ui.label(match (*floor, found) {
            (FloorPlacement::AsInFile, _) => {
                "the file's heights (y = 0 as the file has it)".to_string()
            }
            (FloorPlacement::FromFeet, Some(f)) if f.raised_by_m == 0.0 => format!(
                "found from the feet at {:+.3} m in the file: kept (the file's own ground)",
                f.found.height_m
            ),
            (FloorPlacement::FromFeet, Some(f)) => format!(
                "found from the feet at {:+.3} m in the file: moved {:+.3} m",
                f.found.height_m, f.raised_by_m
            ),
            (FloorPlacement::FromFeet, None) => {
                "no feet to find it from: the file's heights".to_string()
            }
        });
        ui.horizontal(|ui| {
            let mut from_feet = *floor == FloorPlacement::FromFeet;
            if ui
                .checkbox(&mut from_feet, "Feet on the ground, lowest at")
                .labelled_by(label.id)
                .changed()
            {
                *floor = if from_feet {
                    FloorPlacement::FromFeet
                } else {
                    FloorPlacement::AsInFile
                };
                changed = true;
            }
            let response = ui.add_enabled(
                from_feet,
                egui::DragValue::new(&mut *floor_offset_m)
                    .range(-2.0..=2.0)
                    .speed(0.005)
                    .fixed_decimals(3)
                    .suffix(" m"),
            );
            changed |= response.lost_focus() || response.drag_stopped();
        });
    });
    ui.end_row();
    changed
}
