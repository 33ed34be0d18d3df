//! The point cloud overlay (METHOD §3): the points of the frame on screen, drawn once per
//! settings change with `core::pointcloud` and moved with the bones every frame, so each point
//! stays glued to its bone while the clip plays. Also the inspector's controls for σ, the
//! number of points and the seed.

use eframe::egui;
use glam::Vec3;

use super::backend::{BodyGroup, PointDraws, sample_frame};
use super::document::{Document, EditCommand, PointCloudSettings};
use super::viewport::{FramePose, group_color};

/// Draws kept until the settings or the skeleton change.
#[derive(Default)]
pub struct PointCache {
    key: Option<(PointCloudSettings, usize)>,
    draws: Option<Result<PointDraws, String>>,
}

impl PointCache {
    /// World positions and groups of the cloud in this frame (empty when hidden).
    pub fn frame_points(&mut self, doc: &Document, pose: &FramePose) -> Vec<(Vec3, BodyGroup)> {
        let settings = doc.view.point_cloud;
        let Some(anatomy) = doc.anatomy.as_deref() else {
            return Vec::new();
        };
        if !settings.visible {
            return Vec::new();
        }
        let key = (settings, std::ptr::from_ref(anatomy) as usize);
        if self.key != Some(key) {
            self.key = Some(key);
            self.draws = Some(
                PointDraws::sample(
                    anatomy,
                    settings.num_points,
                    settings.sigma_m,
                    settings.seed,
                )
                .map_err(|e| e.to_string()),
            );
        }
        let Some(Ok(draws)) = &self.draws else {
            return Vec::new();
        };
        let mut out = vec![Vec3::ZERO; draws.len()];
        if sample_frame(&pose.pos, &pose.rot, anatomy, draws, &mut out).is_err() {
            return Vec::new();
        }
        out.into_iter().zip(draws.group.iter().copied()).collect()
    }

    fn error(&self) -> Option<&str> {
        match &self.draws {
            Some(Err(e)) => Some(e),
            _ => None,
        }
    }
}

/// The inspector section.
pub fn point_cloud_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    cache: &PointCache,
    commands: &mut Vec<EditCommand>,
) {
    ui.heading("Point cloud");
    if doc.anatomy.is_none() {
        ui.weak("This skeleton could not be read as a human body, so it has no point cloud.");
        return;
    }
    let mut s = doc.view.point_cloud;
    let before = s;
    ui.checkbox(&mut s.visible, "Show point cloud");
    egui::Grid::new("point cloud")
        .num_columns(2)
        .show(ui, |ui| {
            let label = ui.label("σ");
            ui.add(
                egui::Slider::new(&mut s.sigma_m, 0.0..=0.2)
                    .suffix(" m")
                    .fixed_decimals(3),
            )
            .labelled_by(label.id);
            ui.end_row();
            let label = ui.label("Points");
            ui.add(
                egui::DragValue::new(&mut s.num_points)
                    .range(1..=16_384)
                    .speed(8),
            )
            .labelled_by(label.id);
            ui.end_row();
            let label = ui.label("Seed");
            ui.add(egui::DragValue::new(&mut s.seed))
                .labelled_by(label.id);
            ui.end_row();
        });
    if s != before {
        commands.push(EditCommand::SetPointCloud(s));
    }
    ui.horizontal_wrapped(|ui| {
        for g in BodyGroup::ALL {
            let [r, gg, b] = group_color(Some(g));
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let c =
                egui::Color32::from_rgb((r * 255.0) as u8, (gg * 255.0) as u8, (b * 255.0) as u8);
            ui.colored_label(c, format!("{g:?}"));
        }
    });
    if let Some(e) = cache.error() {
        ui.colored_label(egui::Color32::from_rgb(240, 110, 100), e);
    }
}
