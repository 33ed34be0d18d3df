//! The point cloud overlay (METHOD §3): the points of the frame on screen, drawn once per
//! settings change with `core::pointcloud` and moved with the bones every frame, so each point
//! stays glued to its bone while the clip plays. Also the inspector's controls for σ, the
//! number of points and the seed.

use eframe::egui;
use glam::Vec3;

use super::backend::{BodyGroup, PointCloudError, PointDraws, sample_frame};
use super::document::{Document, FramePose};
use super::view::{PointCloudSettings, View, ViewCommand, group_color};
use crate::command::Command;

/// A point to draw: world position, colour (gamma RGB) and opacity.
pub type ScenePoint = (Vec3, [f32; 3], f32);

/// A colour per joint: hues spread by the golden angle, so neighbours differ.
#[must_use]
pub fn joint_color(joint: usize) -> [f32; 3] {
    let h = (joint as f32 * 0.618_034).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    // Pastel, like the group colours.
    [0.35 + 0.6 * r, 0.35 + 0.6 * g, 0.35 + 0.6 * b]
}

/// Draws kept until the settings or the skeleton change.
#[derive(Default)]
pub struct PointCache {
    key: Option<(PointCloudSettings, usize)>,
    draws: Option<Result<PointDraws, PointCloudError>>,
}

impl PointCache {
    /// World positions, groups and opacities of the cloud in this frame, then of its trail (the
    /// same points in the previous `trail_frames` frames of the fill, fading); empty when hidden.
    pub fn frame_points(
        &mut self,
        doc: &Document,
        view: &View,
        pose: &FramePose,
    ) -> Vec<ScenePoint> {
        let settings = view.point_cloud();
        let Some(anatomy) = doc.anatomy() else {
            return Vec::new();
        };
        if !settings.visible {
            return Vec::new();
        }
        let key = (settings, std::sync::Arc::as_ptr(anatomy) as usize);
        if self.key != Some(key) {
            self.key = Some(key);
            self.draws = Some(PointDraws::sample(
                anatomy,
                settings.num_points,
                settings.sigma_m,
                settings.seed,
            ));
        }
        let Some(Ok(draws)) = &self.draws else {
            return Vec::new();
        };
        let mut out = vec![Vec3::ZERO; draws.len()];
        if sample_frame(&pose.pos, &pose.rot, anatomy, draws, &mut out).is_err() {
            return Vec::new();
        }
        let colors: Vec<[f32; 3]> = if settings.by_joint {
            draws.joint.iter().map(|&j| joint_color(j)).collect()
        } else {
            draws.group.iter().map(|&g| group_color(Some(g))).collect()
        };
        let mut points: Vec<ScenePoint> = out
            .iter()
            .zip(&colors)
            .map(|(&p, &c)| (p, c, 1.0))
            .collect();
        // The trail: where the same points were in the frames before (they stick to their bones).
        let frame = view.playhead();
        if let Some(global) = doc.fill().global.as_deref()
            && global.num_joints == doc.skeleton().len()
            && frame < global.frames()
        {
            let back = settings.trail_frames.min(frame);
            for age in 1..=back {
                let f = frame - age;
                if sample_frame(
                    global.frame_pos(f),
                    global.frame_rot(f),
                    anatomy,
                    draws,
                    &mut out,
                )
                .is_ok()
                {
                    let alpha = 0.55 * (1.0 - age as f32 / (back + 1) as f32);
                    points.extend(out.iter().zip(&colors).map(|(&p, &c)| (p, c, alpha)));
                }
            }
        }
        points
    }

    /// Each point's distance from its bone (|σ offset|), metres, for the histogram.
    #[must_use]
    pub fn distances_m(&self) -> Vec<f32> {
        match &self.draws {
            Some(Ok(d)) => d.offset_m.iter().map(|e| e.length()).collect(),
            _ => Vec::new(),
        }
    }

    fn error(&self) -> Option<&PointCloudError> {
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
    view: &View,
    cache: &PointCache,
    commands: &mut Vec<Command>,
) {
    ui.heading("Point cloud");
    if doc.anatomy().is_none() {
        ui.weak("This skeleton could not be read as a human body, so it has no point cloud.");
        return;
    }
    let mut s = view.point_cloud();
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
            let label = ui.label("Trail");
            ui.add(
                egui::DragValue::new(&mut s.trail_frames)
                    .range(0..=30)
                    .suffix(" frames"),
            )
            .labelled_by(label.id);
            ui.end_row();
        });
    ui.horizontal(|ui| {
        ui.label("Colour by");
        ui.radio_value(&mut s.by_joint, false, "body group");
        ui.radio_value(&mut s.by_joint, true, "joint");
    });
    if s != before {
        commands.push(ViewCommand::SetPointCloud(s).into());
    }
    ui.horizontal_wrapped(|ui| {
        for g in BodyGroup::ALL.iter().copied().filter(|_| !s.by_joint) {
            let [r, gg, b] = group_color(Some(g));
            let c =
                egui::Color32::from_rgb((r * 255.0) as u8, (gg * 255.0) as u8, (b * 255.0) as u8);
            ui.colored_label(c, format!("{g:?}"));
        }
    });
    if s.visible {
        distance_histogram(ui, &cache.distances_m(), s.sigma_m);
    }
    if let Some(e) = cache.error() {
        ui.colored_label(egui::Color32::from_rgb(240, 110, 100), e.to_string());
    }
}

/// A small histogram of the points' distances from their bones (0 to 3σ, 15 bins).
fn distance_histogram(ui: &mut egui::Ui, distances: &[f32], sigma_m: f32) {
    if distances.is_empty() {
        return;
    }
    const BINS: usize = 15;
    let top = (3.0 * sigma_m).max(1e-4);
    let mut counts = [0usize; BINS];
    for &d in distances {
        let b = ((d / top) * BINS as f32) as usize;
        counts[b.min(BINS - 1)] += 1;
    }
    let most = counts.iter().copied().max().unwrap_or(1).max(1);
    let mean = distances.iter().sum::<f32>() / distances.len() as f32;
    let summary = format!(
        "Distance to bone: mean {:.1} cm (σ = {:.1} cm)",
        mean * 100.0,
        sigma_m * 100.0
    );
    ui.label(egui::RichText::new(&summary).small());
    let (rect, response) =
        ui.allocate_exact_size(egui::vec2(ui.available_width(), 42.0), egui::Sense::hover());
    response.widget_info(|| {
        egui::WidgetInfo::labeled(egui::Role::Image, true, "Point distance histogram")
    });
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, ui.visuals().extreme_bg_color);
    let w = rect.width() / BINS as f32;
    for (i, &c) in counts.iter().enumerate() {
        let h = (rect.height() - 4.0) * c as f32 / most as f32;
        let x = rect.left() + i as f32 * w;
        painter.rect_filled(
            egui::Rect::from_min_max(
                egui::pos2(x + 1.0, rect.bottom() - 2.0 - h),
                egui::pos2(x + w - 1.0, rect.bottom() - 2.0),
            ),
            1.0,
            egui::Color32::from_rgb(120, 170, 230),
        );
    }
    painter.text(
        rect.right_top() + egui::vec2(-4.0, 2.0),
        egui::Align2::RIGHT_TOP,
        format!("0 to {:.0} cm", top * 100.0),
        egui::FontId::proportional(10.0),
        ui.visuals().weak_text_color(),
    );
}
