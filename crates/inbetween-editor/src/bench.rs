//! The editor's benchmarks, run by `inbetween bench`: the refresh after a key edit (document →
//! fill worker → result) and the CPU work of one UI frame. They drive the editor's own types, so
//! they live here rather than in the CLI, which only prints them.

use std::time::{Duration, Instant};

use anyhow::Context as _;
use eframe::egui;
use inbetween_core::Clip;
use inbetween_core::interp::FillMethod;
use inbetween_io::character::Character;
use inbetween_io::{Motion, NamedClip};

use crate::document::{Document, EditCommand};
use crate::fill::{FillRequest, FillWorker, ModelStatus, run_fill};
use crate::view::{PointCloudSettings, View, ViewCommand};

/// The median of `xs` (NaN when empty).
#[must_use]
pub fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs.get(xs.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Runs `f` `repeats` times and returns the median wall time in seconds; the first error ends it.
pub fn time<T>(repeats: usize, mut f: impl FnMut() -> anyhow::Result<T>) -> anyhow::Result<f64> {
    let mut times = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        std::hint::black_box(f()?);
        times.push(start.elapsed().as_secs_f64());
    }
    Ok(median(times))
}

/// One fill method's key-edit refresh.
#[derive(Clone, Debug)]
pub struct KeyEditTiming {
    pub method: inbetween_core::interp::FillMethod,
    pub frames: usize,
    pub median_secs: f64,
}

/// The refresh after moving a key by one frame, `repeats` times, on `character` with its
/// default method (PC-MRL when a model is bundled) and then cubic, in the same run.
pub fn key_edit_refresh(
    character: &Character,
    repeats: usize,
) -> anyhow::Result<Vec<KeyEditTiming>> {
    let worker = FillWorker::spawn(egui::Context::default());
    let mut doc = Document::from_character(character.clone());
    doc.set_model(ModelStatus::find(&character.skeleton));
    let mut methods = vec![doc.interpolator()];
    if doc.interpolator() != FillMethod::Cubic {
        methods.push(FillMethod::Cubic);
    }
    let mut timings = Vec::new();
    for method in methods {
        doc.apply(EditCommand::SetInterpolator(method));
        let mut times = Vec::new();
        for i in 0..repeats.max(1) {
            let key = *doc
                .keys()
                .key_frames()
                .get(1)
                .context("the character has two keys")?;
            let to = if i % 2 == 0 { key + 1 } else { key - 1 };
            let start = Instant::now();
            doc.apply(EditCommand::MoveKey { from: key, to });
            worker.request(fill_request(&doc));
            let result = loop {
                if let Some(r) = worker.poll() {
                    break r;
                }
                std::thread::sleep(Duration::from_micros(200));
            };
            times.push(start.elapsed().as_secs_f64());
            if let Err(e) = &result.outcome {
                anyhow::bail!("fill failed: {e}");
            }
        }
        timings.push(KeyEditTiming {
            method: doc.interpolator(),
            frames: doc.frames(),
            median_secs: median(times),
        });
    }
    Ok(timings)
}

/// What one UI frame costs on the CPU, and what a long document holds.
#[derive(Clone, Debug)]
pub struct FrameWork {
    pub joints: usize,
    /// Pose, point cloud (4096 points, 6-frame trails) and scene vertices.
    pub scene_secs: f64,
    pub vertices: usize,
    /// The whole app headless at 1440×900: every panel's egui layout, the scene and egui's
    /// tessellation (only the GPU's own work is left out), onion skin of every 5th in-between.
    pub whole_ui_secs: f64,
    pub meshes: usize,
    /// Resident growth for a document on a 10,000-frame clip (ground truth + fill + FK).
    pub long_document_mb: f64,
}

/// The request the app would send the fill worker for `doc`.
fn fill_request(doc: &Document) -> FillRequest {
    FillRequest {
        revision: doc.revision(),
        method: doc.interpolator(),
        skeleton: doc.skeleton().clone(),
        keys: doc.keys().clone(),
        fps: doc.fps(),
        learned: doc.model().model().cloned(),
        contacts: doc.contact_pass(),
    }
}

/// Times one UI frame on `motion` (`repeats` runs of each part) and measures the memory of a
/// 10,000-frame document made of its first clip.
pub fn frame_work(motion: &Motion, repeats: usize) -> anyhow::Result<FrameWork> {
    let mut doc = crate::document_from_motion(motion)?;
    let req = FillRequest {
        method: FillMethod::Lerp,
        learned: None,
        ..fill_request(&doc)
    };
    doc.accept_fill(run_fill(&req));
    let mut view = View::default();
    for change in [
        ViewCommand::SetPointCloud(PointCloudSettings {
            visible: true,
            num_points: 4096,
            trail_frames: 6,
            ..PointCloudSettings::default()
        }),
        ViewCommand::SelectJoint(Some(doc.skeleton().len() / 2)),
        ViewCommand::SetPlayhead(60),
    ] {
        view.apply(change, &doc).map_err(anyhow::Error::msg)?;
    }
    let camera = crate::camera::OrbitCamera::default();
    let mut cache = crate::points::PointCache::default();
    let mut vertices = 0;
    let scene_secs = time(repeats, || {
        let pose = crate::document::FramePose::at(&doc, view.playhead());
        let points = cache.frame_points(&doc, &view, &pose);
        let scene = crate::viewport::build_scene(
            &doc,
            &view,
            &camera,
            &pose,
            &points,
            crate::viewport::SceneOptions {
                bones: true,
                overlays: true,
            },
        );
        vertices = scene.vertices.len();
        Ok(vertices)
    })?;

    let ctx = egui::Context::default();
    let mut app =
        crate::EditorApp::headless(&ctx, Box::new(crate::ScriptedDialogs::default()), true);
    app.recovery = None;
    view.apply(ViewCommand::SetOnionSkin(true), &doc)
        .map_err(anyhow::Error::msg)?;
    view.apply(ViewCommand::SetOnionEvery(5), &doc)
        .map_err(anyhow::Error::msg)?;
    app.show_for_bench(doc.clone(), view);
    let input = || egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(1440.0, 900.0),
        )),
        ..Default::default()
    };
    let mut frame = || {
        let mut out = ctx.run_ui(input(), |ui| app.frame_ui(ui));
        // No renderer takes the font textures here (epaint panics on unapplied deltas).
        out.textures_delta.clear();
        ctx.tessellate(out.shapes, out.pixels_per_point).len()
    };
    for _ in 0..10 {
        frame();
    }
    let mut meshes = 0;
    let whole_ui_secs = time(repeats, || {
        meshes = frame();
        Ok(meshes)
    })?;

    let before = resident_mb();
    let clip = &motion.clips.first().context("the motion has a clip")?.clip;
    let long = Clip::from_poses(
        &(0..10_000)
            .map(|t| clip.pose(t % clip.frames()))
            .collect::<Vec<_>>(),
        clip.num_joints(),
        30.0,
    )?;
    let long_motion = Motion {
        clips: vec![NamedClip {
            name: "long".into(),
            clip: long,
        }],
        ..motion.clone()
    };
    let mut big = crate::document_from_motion(&long_motion)?;
    let req = fill_request(&big);
    big.accept_fill(run_fill(&req));
    let long_document_mb = resident_mb() - before;
    drop(big);
    Ok(FrameWork {
        joints: doc.skeleton().len(),
        scene_secs,
        vertices,
        whole_ui_secs,
        meshes,
        long_document_mb,
    })
}

/// Resident memory of this process, MB (Linux `/proc/self/statm`; 0 elsewhere).
fn resident_mb() -> f64 {
    let pages: f64 = std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1).and_then(|p| p.parse().ok()))
        .unwrap_or(0.0);
    pages * 4096.0 / 1e6
}

/// What laying out the dope sheet and the graph view costs.
#[derive(Clone, Debug)]
pub struct SheetWork {
    pub joints: usize,
    pub keys: usize,
    /// The dope sheet with every body group open (a row per joint), one layout when nothing
    /// changed (its key marks are kept between frames).
    pub dope_sheet_secs: f64,
    /// The same after an edit: the key marks made again.
    pub dope_sheet_edit_secs: f64,
    pub graph_frames: usize,
    /// The graph view of one joint over the whole clip, one layout.
    pub graph_secs: f64,
}

/// Times one layout of the dope sheet (`keys` keys, every group open) and of the graph view
/// (one joint over a 10,000-frame clip) on `motion`'s skeleton: the CPU work of egui's layout
/// and painting commands, without tessellation.
pub fn sheet_work(motion: &Motion, keys: usize, repeats: usize) -> anyhow::Result<SheetWork> {
    use crate::dopesheet::{DopeSheetState, dope_sheet_ui};
    use crate::graph::{GraphState, graph_ui};
    use crate::timeline::TimelineState;
    let clip = &motion.clips.first().context("the motion has a clip")?.clip;
    let frames = 10_000;
    let long = Clip::from_poses(
        &(0..frames)
            .map(|t| clip.pose(t % clip.frames()))
            .collect::<Vec<_>>(),
        clip.num_joints(),
        30.0,
    )?;
    let every = (frames / keys.max(1)).max(1);
    let key_frames: Vec<usize> = (0..frames).step_by(every).collect();
    let keyframes = inbetween_core::interp::Keyframes::from_clip(&long, &key_frames)?;
    let mut doc = Document::new("bench".into(), motion.skeleton.clone(), keyframes, 30.0);
    let req = fill_request(&doc);
    doc.accept_fill(run_fill(&req));
    let mut view = View::default();
    view.apply(
        ViewCommand::SelectJoint(Some(doc.skeleton().len() / 2)),
        &doc,
    )
    .map_err(anyhow::Error::msg)?;
    let ctx = egui::Context::default();
    let input = || egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(1440.0, 900.0),
        )),
        ..Default::default()
    };
    let timeline = TimelineState::default();
    let mut sheet = DopeSheetState::default();
    sheet.expanded.extend(
        inbetween_core::BodyGroup::ALL
            .iter()
            .copied()
            .map(Some)
            .chain([None]),
    );
    let mut graph = GraphState::default();
    let mut layout = |which: u8| {
        if which == 2 {
            sheet.forget_marks();
        }
        let mut commands = Vec::new();
        let mut out = ctx.run_ui(input(), |ui| {
            egui::CentralPanel::default().show(ui, |ui| match which {
                0 | 2 => dope_sheet_ui(ui, &doc, &view, &timeline, &mut sheet, &mut commands),
                _ => graph_ui(ui, &doc, &view, &timeline, &mut graph, &mut commands),
            });
        });
        // No renderer takes the font textures here.
        out.textures_delta.clear();
        out.shapes.len()
    };
    for _ in 0..3 {
        layout(0);
        layout(1);
    }
    let dope_sheet_secs = time(repeats, || Ok(layout(0)))?;
    let dope_sheet_edit_secs = time(repeats, || Ok(layout(2)))?;
    let graph_secs = time(repeats, || Ok(layout(1)))?;
    Ok(SheetWork {
        joints: doc.skeleton().len(),
        keys: doc.keys().len(),
        dope_sheet_secs,
        dope_sheet_edit_secs,
        graph_frames: frames,
        graph_secs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The benchmarks run to the end (`inbetween bench` once panicked on egui's unapplied
    /// texture deltas), here on the bundled character's keys filled with cubic.
    #[test]
    fn the_ui_benchmarks_run() {
        let c = inbetween_io::character::default_character().expect("bundled character");
        let motion = Motion::from_keys("default".into(), "default", c.skeleton, &c.keys, c.fps)
            .expect("clip");
        let frame = frame_work(&motion, 1).expect("frame work");
        assert!(frame.meshes > 0 && frame.whole_ui_secs > 0.0);
        let sheets = sheet_work(&motion, 20, 1).expect("sheet work");
        assert!(sheets.keys > 1 && sheets.dope_sheet_secs > 0.0);
    }
}
