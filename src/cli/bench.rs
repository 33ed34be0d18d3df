//! `inbetween bench`: the speed targets of the motion core, measured in one run so that
//! figures compare on the same machine state. Medians over repeats; noisy machines welcome.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;
use clap::Args;
use glam::{Quat, Vec3};

use super::{data_dir, motion_files};
use crate::core::anatomy::Anatomy;
use crate::core::eval::{EVAL_FPS, EvalClip, EvalConfig, evaluate};
use crate::core::interp::{Cubic, Interpolator, Lerp};
use crate::core::kinematics::{GlobalMotion, fk_clip, fk_local};
use crate::core::pointcloud::{PointDraws, SIGMA_REFERENCE_M, sample_clip};
use crate::io::{LoadOptions, load_motion};

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// The shared data folder (default: `INBETWEEN_DATA` or `../shared/data`).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Repeats of each measurement (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Stage-II models to time (besides the one found for the default character).
    #[arg(long)]
    pub model: Vec<PathBuf>,
    /// A stage-I model to time retargeting with.
    #[arg(long)]
    pub stage1: Option<PathBuf>,
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs.get(xs.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Runs `f` `repeats` times and returns the median wall time in seconds; the first error ends it.
fn time<T>(repeats: usize, mut f: impl FnMut() -> anyhow::Result<T>) -> anyhow::Result<f64> {
    let mut times = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        std::hint::black_box(f()?);
        times.push(start.elapsed().as_secs_f64());
    }
    Ok(median(times))
}

pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let data = args.data.clone().unwrap_or_else(data_dir);
    if !data.is_dir() {
        anyhow::bail!(
            "no data folder at {} (set INBETWEEN_DATA or --data)",
            data.display()
        );
    }
    println!(
        "inbetween bench on {} (medians of {} runs)",
        data.display(),
        args.repeats
    );

    // 1. Import every BVH file plus FK of every frame.
    let bvh: Vec<PathBuf> = motion_files(std::slice::from_ref(&data))?
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("bvh")))
        .collect();
    let bytes: u64 = bvh
        .iter()
        .filter_map(|p| std::fs::metadata(p).ok())
        .map(|m| m.len())
        .sum();
    let mut frames = 0usize;
    let import_secs = time(args.repeats.min(3), || {
        frames = 0;
        for path in &bvh {
            let m = load_motion(path, &LoadOptions::default())?;
            for c in &m.clips {
                frames += fk_clip(&m.skeleton, &c.clip).frames();
            }
        }
        Ok(())
    })?;
    #[allow(clippy::cast_precision_loss)]
    let mb = bytes as f64 / 1e6;
    println!(
        "import + FK of all BVH:      {:>9.3} s   ({} files, {mb:.0} MB, {frames} frames; target < 3 s)",
        import_secs,
        bvh.len()
    );

    // 2. FK of 128 frames of the 43-joint CMU Daz skeleton, and 3. sampling 1024 points.
    let daz = data.join("cmu_daz/02_01.bvh");
    let motion = load_motion(&daz, &LoadOptions::default())
        .with_context(|| format!("loading {}", daz.display()))?;
    let clip = motion
        .clips
        .first()
        .context("02_01 has motion")?
        .clip
        .window(0, 128)?;
    let s = &motion.skeleton;
    let n = s.len();
    let mut pos = vec![Vec3::ZERO; n];
    let mut rot = vec![Quat::IDENTITY; n];
    let fk_secs = time(args.repeats * 200, || {
        for t in 0..clip.frames() {
            fk_local(
                s,
                clip.root_positions()[t],
                clip.frame_rotations(t),
                None,
                &mut pos,
                &mut rot,
            );
        }
        Ok(pos[n - 1])
    })?;
    println!(
        "FK, 128 frames x {n} joints:  {:>9.3} ms  (target < 0.2 ms)",
        fk_secs * 1e3
    );

    let anatomy = Anatomy::analyse(s)?;
    let global: GlobalMotion = fk_clip(s, &clip);
    let draws = PointDraws::sample(&anatomy, 1024, SIGMA_REFERENCE_M, 7)?;
    let sample_secs = time(args.repeats * 100, || {
        Ok(sample_clip(s, &anatomy, &global, &draws)?)
    })?;
    println!(
        "sample 1024 points x 128 fr: {:>9.3} ms  (target < 1 ms)",
        sample_secs * 1e3
    );

    // 4. The evaluation protocol on cmu_daz: two baselines, 3 gaps, 64 windows (loading included).
    let eval_secs = time(args.repeats.min(3), || eval_daz(&data.join("cmu_daz")))?;
    println!(
        "eval lerp+cubic on cmu_daz:  {:>9.3} s   (3 gaps, 64 windows, loading included; target < 10 s)",
        eval_secs
    );

    // 5. Learned in-betweens: one 128-frame window (keys every 10 frames) against LERP.
    let mut models: Vec<PathBuf> = args.model.clone();
    let default = crate::editor::character::default_character()?;
    if let Some(found) = crate::learn::stage2::store::find_model(
        &default.skeleton,
        &crate::learn::stage2::store::stores(),
    ) {
        models.insert(0, found.dir);
    }
    for dir in &models {
        let model = crate::learn::stage2::Pcmrl::load(dir)?;
        let skeleton = model.target.skeleton.clone();
        let keys = wave_keys(&skeleton, 128, 10)?;
        let lerp_secs = time(args.repeats * 20, || {
            Ok(Lerp.fill(&skeleton, &keys, 128, 30.0)?)
        })?;
        // As the editor runs it (mirror averaging for a model alone, none for an ensemble),
        // then the other way, alternating so that both see the same load.
        let live = model.for_live_fill();
        let other =
            crate::learn::stage2::Pcmrl::load(dir)?.with_mirror_average(!live.mirror_average);
        let (mut live_times, mut other_times) = (Vec::new(), Vec::new());
        for _ in 0..args.repeats {
            live_times.push(time(4, || Ok(live.fill(&skeleton, &keys, 128, 30.0)?))?);
            other_times.push(time(4, || Ok(other.fill(&skeleton, &keys, 128, 30.0)?))?);
        }
        let on_off = |m: &crate::learn::stage2::Pcmrl| if m.mirror_average { "on" } else { "off" };
        println!(
            "PC-MRL fill, 128 frames:     {:>9.3} ms  ({} joints, preset {}, {} model(s), mirror averaging {} as in the editor; {} {:.3} ms; LERP {:.3} ms; target < 30 ms) {}",
            median(live_times) * 1e3,
            skeleton.len(),
            live.config().preset,
            live.members().len() + 1,
            on_off(&live),
            on_off(&other),
            median(other_times) * 1e3,
            lerp_secs * 1e3,
            dir.display()
        );
    }
    // 6. The editor's refresh after a key edit: document change → fill worker → result back,
    // on the bundled character with its default method (PC-MRL when a model is bundled).
    {
        use crate::editor::document::{Document, EditCommand};
        use crate::editor::fill::{FillRequest, FillWorker};
        let worker = FillWorker::spawn(eframe::egui::Context::default());
        let mut doc = Document::from_character(default.clone());
        // The default method (PC-MRL when a model is bundled), then cubic, in the same run.
        let mut methods = vec![doc.interpolator.clone()];
        if doc.interpolator != "cubic" {
            methods.push("cubic".into());
        }
        for method in methods {
            doc.apply(EditCommand::SetInterpolator(method));
            let mut times = Vec::new();
            for i in 0..args.repeats * 4 {
                let key = doc.keys.key_frames()[1];
                let to = if i % 2 == 0 { key + 1 } else { key - 1 };
                let start = Instant::now();
                doc.apply(EditCommand::MoveKey { from: key, to });
                worker.request(FillRequest {
                    revision: doc.revision(),
                    method: doc.interpolator.clone(),
                    skeleton: doc.skeleton.clone(),
                    keys: doc.keys.clone(),
                    fps: doc.fps,
                    learned: doc.model.model().cloned(),
                });
                let result = loop {
                    if let Some(r) = worker.poll() {
                        break r;
                    }
                    std::thread::sleep(std::time::Duration::from_micros(200));
                };
                times.push(start.elapsed().as_secs_f64());
                anyhow::ensure!(
                    result.outcome.is_ok(),
                    "fill failed: {:?}",
                    result.outcome.err()
                );
            }
            println!(
                "editor key edit → new fill: {:>8.3} ms  ({}, {} frames, worker round trip; target < 100 ms)",
                median(times) * 1e3,
                doc.interpolator,
                doc.frames()
            );
        }
    }
    // 7. The editor's CPU work per frame on a 43-joint CMU clip with 4096 points and 6-frame
    // trails (pose, point cloud, scene vertices; egui's own layout and the GPU not included), and
    // the memory of a document on a 10,000-frame clip.
    {
        use crate::editor::document::{EditCommand, PointCloudSettings};
        use crate::editor::fill::run_fill;
        let motion = load_motion(&data.join("cmu_daz/07_05.bvh"), &LoadOptions::default())?;
        let mut doc = crate::editor::document_from_motion(&motion).map_err(anyhow::Error::msg)?;
        let req = crate::editor::fill::FillRequest {
            revision: doc.revision(),
            method: "lerp".into(),
            skeleton: doc.skeleton.clone(),
            keys: doc.keys.clone(),
            fps: doc.fps,
            learned: None,
        };
        doc.apply(EditCommand::FillFinished(Box::new(run_fill(&req))));
        doc.apply(EditCommand::SetPointCloud(PointCloudSettings {
            visible: true,
            num_points: 4096,
            trail_frames: 6,
            ..PointCloudSettings::default()
        }));
        doc.apply(EditCommand::SelectJoint(Some(doc.skeleton.len() / 2)));
        doc.apply(EditCommand::SetPlayhead(60));
        let camera = crate::editor::camera::OrbitCamera::default();
        let mut cache = crate::editor::points::PointCache::default();
        let mut vertices = 0;
        let frame_secs = time(args.repeats * 20, || {
            let pose = crate::editor::viewport::FramePose::of_document(&doc);
            let points = cache.frame_points(&doc, &pose);
            let scene = crate::editor::viewport::build_scene(
                &doc,
                &camera,
                &pose,
                &points,
                crate::editor::viewport::SceneOptions {
                    bones: true,
                    overlays: true,
                },
            );
            vertices = scene.vertices.len();
            Ok(vertices)
        })?;
        println!(
            "editor frame, CPU side:      {:>9.3} ms  ({} joints, 4096 points + 6-frame trails, {vertices} vertices; target < 8 ms)",
            frame_secs * 1e3,
            doc.skeleton.len()
        );
        // The same document in the whole app, headless: every panel's egui layout, the scene,
        // and egui's tessellation (only the GPU's own work is left out), with onion skin of
        // every 5th in-between and the trail on.
        {
            let ctx = eframe::egui::Context::default();
            let mut app = crate::editor::EditorApp::headless(
                &ctx,
                Box::new(crate::editor::ScriptedDialogs::default()),
                true,
            );
            app.recovery = None;
            app.doc = doc.clone();
            app.doc.apply(EditCommand::SetOnionEvery(5));
            let input = || eframe::egui::RawInput {
                screen_rect: Some(eframe::egui::Rect::from_min_size(
                    eframe::egui::Pos2::ZERO,
                    eframe::egui::vec2(1440.0, 900.0),
                )),
                ..Default::default()
            };
            let mut frame = || {
                let out = ctx.run_ui(input(), |ui| app.frame_ui(ui));
                ctx.tessellate(out.shapes, out.pixels_per_point).len()
            };
            for _ in 0..10 {
                frame();
            }
            let mut meshes = 0;
            let full_secs = time(args.repeats * 20, || {
                meshes = frame();
                Ok(meshes)
            })?;
            println!(
                "editor frame, whole UI:      {:>9.3} ms  (headless 1440×900: egui layout + scene + tessellation, {meshes} meshes; target < 8 ms)",
                full_secs * 1e3
            );
        }
        let before = resident_mb();
        let clip = &motion.clips.first().context("07_05 has motion")?.clip;
        let long = crate::core::Clip::from_poses(
            &(0..10_000)
                .map(|t| clip.pose(t % clip.frames()))
                .collect::<Vec<_>>(),
            clip.num_joints(),
            30.0,
        )?;
        let long_motion = crate::io::Motion {
            clips: vec![crate::io::NamedClip {
                name: "long".into(),
                clip: long,
            }],
            ..motion.clone()
        };
        let mut big =
            crate::editor::document_from_motion(&long_motion).map_err(anyhow::Error::msg)?;
        let req = crate::editor::fill::FillRequest {
            revision: big.revision(),
            method: big.interpolator.clone(),
            skeleton: big.skeleton.clone(),
            keys: big.keys.clone(),
            fps: big.fps,
            learned: big.model.model().cloned(),
        };
        big.apply(EditCommand::FillFinished(Box::new(run_fill(&req))));
        let after = resident_mb();
        println!(
            "editor document, 10k frames: {:>9.0} MB  (resident growth, {} joints, ground truth + fill + FK; target < 500 MB)",
            after - before,
            big.skeleton.len()
        );
        drop(big);
    }

    // 8. Stage-I retargeting of 128 frames (the first CMU MotionBuilder-skeleton clip that long).
    if let Some(dir) = &args.stage1 {
        let retargeter = crate::learn::Retargeter::load(dir)?;
        let mut found = None;
        for path in motion_files(&[data.join("cmu_mb")])? {
            let m = load_motion(&path, &LoadOptions::default())?;
            if let Some(c) = m.clips.first().map(|c| c.clip.resampled(30.0))
                && c.frames() >= 128
            {
                found = Some((m.skeleton.clone(), c.window(0, 128)?, path));
                break;
            }
        }
        let (skeleton, c, path) = found.context("no cmu_mb clip of 128 frames at 30 fps")?;
        let secs = time(args.repeats * 2, || Ok(retargeter.retarget(&skeleton, &c)?))?;
        println!(
            "stage-I retarget, 128 frames: {:>8.3} ms  (preset {}; target < 100 ms) {}",
            secs * 1e3,
            retargeter.config.preset,
            path.display()
        );
    }
    Ok(())
}

/// Resident memory of this process, MB (Linux `/proc/self/statm`; 0 elsewhere).
fn resident_mb() -> f64 {
    let pages: f64 = std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1).and_then(|p| p.parse().ok()))
        .unwrap_or(0.0);
    pages * 4096.0 / 1e6
}

/// Keys every `gap` frames (and the last) of a slow wave of every joint of `skeleton`.
fn wave_keys(
    skeleton: &crate::core::Skeleton,
    frames: usize,
    gap: usize,
) -> anyhow::Result<crate::core::interp::Keyframes> {
    let n = skeleton.len();
    let mut root = Vec::with_capacity(frames);
    let mut rot = Vec::with_capacity(frames * n);
    for t in 0..frames {
        #[allow(clippy::cast_precision_loss)]
        let s = t as f32 / 15.0;
        root.push(skeleton.joints()[0].offset + Vec3::new(0.0, 0.0, 0.03 * t as f32));
        for j in 0..n {
            #[allow(clippy::cast_precision_loss)]
            let phase = j as f32 * 0.7;
            rot.push(skeleton.rest_rot_local()[j] * Quat::from_rotation_x(0.3 * (s + phase).sin()));
        }
    }
    let clip = crate::core::Clip::new(n, 30.0, root, rot)?;
    Ok(crate::core::interp::Keyframes::from_clip_every(&clip, gap)?)
}

fn eval_daz(dir: &Path) -> anyhow::Result<()> {
    let mut clips = Vec::new();
    for path in motion_files(&[dir.to_path_buf()])? {
        let m = load_motion(&path, &LoadOptions::default())?;
        for c in &m.clips {
            clips.push(EvalClip::prepare(
                path.display().to_string(),
                m.skeleton.clone(),
                &c.clip,
                m.info.metres_per_unit,
                None,
                EVAL_FPS,
            )?);
        }
    }
    let methods: [&dyn Interpolator; 2] = [&Lerp, &Cubic];
    evaluate(&clips, &methods, &EvalConfig::default())?;
    Ok(())
}
