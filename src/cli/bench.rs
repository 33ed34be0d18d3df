//! `inbetween bench`: the speed targets of the motion core, measured in one run so that
//! figures compare on the same machine state. Medians over repeats; noisy machines welcome.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use clap::Args;
use glam::{Quat, Vec3};

use super::{data_dir, motion_files};
use inbetween_core::anatomy::Anatomy;
use inbetween_core::eval::{EVAL_FPS, EvalClip, EvalConfig, evaluate};
use inbetween_core::interp::{Cubic, Interpolator, Lerp};
use inbetween_core::kinematics::{GlobalMotion, fk_clip, fk_local};
use inbetween_core::pointcloud::{PointDraws, SIGMA_REFERENCE_M, sample_clip};
use inbetween_editor::bench::{median, time};
use inbetween_io::{LoadOptions, load_motion};
use inbetween_learn::stage2::HeldOut;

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
    /// Time only the IK drag and the contact pass (on 128 frames of `cmu_daz/07_05.bvh` at 30 fps).
    #[arg(long)]
    pub contacts_only: bool,
    /// Time only PC-MRL's fill (the bundled model and every `--model`).
    #[arg(long)]
    pub fill_only: bool,
    /// A stage-I model to time retargeting with.
    #[arg(long)]
    pub stage1: Option<PathBuf>,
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

    if args.contacts_only {
        let daz = data.join("cmu_daz/07_05.bvh");
        let motion = load_motion(&daz, &LoadOptions::default())
            .with_context(|| format!("loading {}", daz.display()))?;
        let clip = motion
            .clips
            .first()
            .context("07_05 has motion")?
            .clip
            .resampled(EVAL_FPS)?;
        let clip = clip.window(0, 128.min(clip.frames()))?;
        let anatomy = Anatomy::analyse(&motion.skeleton)?;
        return bench_contacts(&motion.skeleton, &anatomy, &clip, args.repeats);
    }
    if args.fill_only {
        let default = inbetween_io::character::default_character()?.skeleton;
        return bench_models(args, &default);
    }
    bench_import(&data, args.repeats)?;
    bench_core(&data, args.repeats)?;
    // 4. The evaluation protocol on cmu_daz: two baselines, 3 gaps, 64 windows (loading included).
    let eval_secs = time(args.repeats.min(3), || eval_daz(&data.join("cmu_daz")))?;
    println!(
        "eval lerp+cubic on cmu_daz:  {:>9.3} s   (3 gaps, 64 windows, loading included; target < 10 s)",
        eval_secs
    );
    // 5. Learned in-betweens: one 128-frame window (keys every 10 frames) against LERP.
    let default = inbetween_io::character::default_character()?;
    bench_models(args, &default.skeleton)?;
    bench_editor(&data, &default, args.repeats)?;
    // 8. Stage-I retargeting of 128 frames (the first CMU MotionBuilder-skeleton clip that long).
    if let Some(dir) = &args.stage1 {
        bench_retarget(dir, &data, args.repeats)?;
    }
    Ok(())
}

/// Import of every BVH file plus FK of every frame (section 1).
fn bench_import(data: &Path, repeats: usize) -> anyhow::Result<()> {
    let bvh: Vec<PathBuf> = motion_files(&[data.to_path_buf()])?
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("bvh")))
        .collect();
    let bytes: u64 = bvh
        .iter()
        .filter_map(|p| std::fs::metadata(p).ok())
        .map(|m| m.len())
        .sum();
    let mut frames = 0usize;
    let import_secs = time(repeats.min(3), || {
        frames = 0;
        for path in &bvh {
            let m = load_motion(path, &LoadOptions::default())?;
            for c in &m.clips {
                frames += fk_clip(&m.skeleton, &c.clip).frames();
            }
        }
        Ok(())
    })?;
    let mb = bytes as f64 / 1e6;
    println!(
        "import + FK of all BVH:      {:>9.3} s   ({} files, {mb:.0} MB, {frames} frames; target < 3 s)",
        import_secs,
        bvh.len()
    );

    Ok(())
}

/// FK of 128 frames of the 43-joint CMU Daz skeleton, the IK drag and the contact pass, sampling
/// 1024 points, and the anatomy of a 100-joint production rig (sections 2 and 3).
fn bench_core(data: &Path, repeats: usize) -> anyhow::Result<()> {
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
    let fk_secs = time(repeats * 200, || {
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
    bench_contacts(s, &anatomy, &clip, repeats)?;
    let global: GlobalMotion = fk_clip(s, &clip);
    let draws = PointDraws::sample(&anatomy, 1024, SIGMA_REFERENCE_M, 7)?;
    let sample_secs = time(repeats * 100, || {
        Ok(sample_clip(s, &anatomy, &global, &draws)?)
    })?;
    println!(
        "sample 1024 points x 128 fr: {:>9.3} ms  (target < 1 ms)",
        sample_secs * 1e3
    );

    // Anatomy of the 100-joint CC_Base fixture (a production rig: twist, share, face bones).
    let cc = inbetween_core::fixtures::zoo::cc_base(true);
    let anatomy_secs = time(repeats * 100, || Ok(Anatomy::analyse(&cc)?))?;
    println!(
        "anatomy of CC_Base ({} j):  {:>9.3} ms  (target < 1 ms)",
        cc.len(),
        anatomy_secs * 1e3
    );

    Ok(())
}

/// The editor's refresh after a key edit (its default method, then cubic), its CPU work per
/// frame on a 43-joint CMU clip and a 10,000-frame document, and the dope sheet and graph
/// (sections 6 and 7).
fn bench_editor(
    data: &Path,
    default: &inbetween_io::character::Character,
    repeats: usize,
) -> anyhow::Result<()> {
    for edit in inbetween_editor::bench::key_edit_refresh(default, repeats * 4)? {
        println!(
            "editor key edit → new fill: {:>8.3} ms  ({}, {} frames, worker round trip; target < 100 ms)",
            edit.median_secs * 1e3,
            edit.method,
            edit.frames
        );
    }
    // 7. The editor's CPU work per frame on a 43-joint CMU clip, and a 10,000-frame document.
    let motion = load_motion(&data.join("cmu_daz/07_05.bvh"), &LoadOptions::default())?;
    let frame = inbetween_editor::bench::frame_work(&motion, repeats * 20)?;
    println!(
        "editor frame, CPU side:      {:>9.3} ms  ({} joints, 4096 points + 6-frame trails, {} vertices; target < 8 ms)",
        frame.scene_secs * 1e3,
        frame.joints,
        frame.vertices
    );
    println!(
        "editor frame, whole UI:      {:>9.3} ms  (headless 1440×900: egui layout + scene + tessellation, {} meshes; target < 8 ms)",
        frame.whole_ui_secs * 1e3,
        frame.meshes
    );
    println!(
        "editor document, 10k frames: {:>9.0} MB  (resident growth, {} joints, ground truth + fill + FK; target < 500 MB)",
        frame.long_document_mb, frame.joints
    );

    let sheets = inbetween_editor::bench::sheet_work(&motion, 500, repeats * 4)?;
    println!(
        "dope sheet layout:           {:>9.3} ms  ({} joints, {} keys, every group open; target < 2 ms)",
        sheets.dope_sheet_secs * 1e3,
        sheets.joints,
        sheets.keys
    );
    println!(
        "dope sheet after an edit:    {:>9.3} ms  (the key marks made again)",
        sheets.dope_sheet_edit_secs * 1e3
    );
    println!(
        "graph view layout:           {:>9.3} ms  (one joint, {} frames; target < 2 ms)",
        sheets.graph_secs * 1e3,
        sheets.graph_frames
    );

    Ok(())
}

/// The threads of the pool the fill runs on.
fn rayon_threads() -> usize {
    inbetween_learn::parallel::default_threads()
}

/// PC-MRL's fill of one window, for the model found for the bundled character and every
/// `--model`: as the editor runs it, unoptimised, with the other mirror setting and without the
/// floor by doubt (where the model has one), alternately.
fn bench_models(
    args: &BenchArgs,
    default_skeleton: &inbetween_core::Skeleton,
) -> anyhow::Result<()> {
    let mut models: Vec<PathBuf> = args.model.clone();
    if let Some(found) = inbetween_learn::stage2::store::find_model(
        default_skeleton,
        &inbetween_learn::stage2::store::stores(),
    ) {
        models.insert(0, found.dir);
    }
    for dir in &models {
        let model = inbetween_learn::stage2::Pcmrl::load(dir)?;
        let skeleton = model.target.skeleton.clone();
        let keys = wave_keys(&skeleton, 128, 10)?;
        let lerp_secs = time(args.repeats * 20, || {
            Ok(Lerp.fill(&skeleton, &keys, 128, 30.0)?)
        })?;
        // As the editor runs it (no mirror averaging); the same unoptimised (one thread, the
        // encoder over every frame: as before 2026-12-17); and with mirror averaging. Alternating,
        // so that all see the same load.
        let live = model.for_live_fill();
        let mut serial = inbetween_learn::stage2::Pcmrl::load(dir)?.for_live_fill();
        serial.unoptimised = true;
        let other =
            inbetween_learn::stage2::Pcmrl::load(dir)?.with_mirror_average(!live.mirror_average);
        // The floor by doubt costs one or two more fills of the model: the same without it, and
        // holding out the other keys.
        let undoubted = live.doubt_floor.is_some().then(|| {
            inbetween_learn::stage2::Pcmrl::load(dir)
                .map(|m| m.for_live_fill().with_doubt_floor(None))
        });
        let undoubted = undoubted.transpose()?;
        let other_held_out = match live.held_out {
            HeldOut::EveryKey => HeldOut::EveryOtherKey,
            HeldOut::EveryOtherKey => HeldOut::EveryKey,
        };
        let other_keys = live.doubt_floor.is_some().then(|| {
            inbetween_learn::stage2::Pcmrl::load(dir)
                .map(|m| m.for_live_fill().with_held_out(other_held_out))
        });
        let other_keys = other_keys.transpose()?;
        let (mut live_times, mut serial_times, mut other_times, mut undoubted_times) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut other_keys_times = Vec::new();
        for _ in 0..args.repeats {
            live_times.push(time(4, || Ok(live.fill(&skeleton, &keys, 128, 30.0)?))?);
            serial_times.push(time(4, || Ok(serial.fill(&skeleton, &keys, 128, 30.0)?))?);
            other_times.push(time(4, || Ok(other.fill(&skeleton, &keys, 128, 30.0)?))?);
            if let Some(m) = &undoubted {
                undoubted_times.push(time(4, || Ok(m.fill(&skeleton, &keys, 128, 30.0)?))?);
            }
            if let Some(m) = &other_keys {
                other_keys_times.push(time(4, || Ok(m.fill(&skeleton, &keys, 128, 30.0)?))?);
            }
        }
        let doubt = live.doubt_floor.map_or_else(
            || "no floor by doubt".to_owned(),
            |floor| {
                format!(
                    "floor by doubt {floor} holding out {}, {:.3} ms without it, {:.3} ms holding out {other_held_out}",
                    live.held_out,
                    median(undoubted_times) * 1e3,
                    median(other_keys_times) * 1e3
                )
            },
        );
        let (a, b) = (
            live.fill(&skeleton, &keys, 128, 30.0)?,
            serial.fill(&skeleton, &keys, 128, 30.0)?,
        );
        let apart = a
            .rotations()
            .iter()
            .zip(b.rotations())
            .map(|(p, q)| (*p - *q).length())
            .chain(
                a.root_positions()
                    .iter()
                    .zip(b.root_positions())
                    .map(|(p, q)| p.distance(*q)),
            )
            .fold(0.0_f32, f32::max);
        let on_off =
            |m: &inbetween_learn::stage2::Pcmrl| if m.mirror_average { "on" } else { "off" };
        let (live_ms, serial_ms) = (median(live_times) * 1e3, median(serial_times) * 1e3);
        println!(
            "PC-MRL fill, 128 frames:     {live_ms:>9.3} ms  ({} joints, preset {}, {} model(s), mirror averaging {} as in the editor, {doubt}, {} threads; unoptimised {serial_ms:.3} ms = {:.2}×, largest difference {apart:.1e}; mirror averaging {} {:.3} ms; LERP {:.3} ms; target < 30 ms) {}",
            skeleton.len(),
            live.config().preset,
            live.members().len() + 1,
            on_off(&live),
            rayon_threads(),
            serial_ms / live_ms,
            on_off(&other),
            median(other_times) * 1e3,
            lerp_secs * 1e3,
            dir.display()
        );
    }
    Ok(())
}

/// An IK drag of a foot (one two-bone solve and FK of the pose) and the contact pass (detection
/// included) on a 128-frame cubic fill keyed every 15 frames.
fn bench_contacts(
    s: &inbetween_core::Skeleton,
    anatomy: &Anatomy,
    clip: &inbetween_core::Clip,
    repeats: usize,
) -> anyhow::Result<()> {
    use inbetween_core::contacts::WithContacts;
    use inbetween_core::limb_ik::{LimbChain, solve_limb};
    let n = s.len();
    let foot = anatomy.end_effectors.left_ankle;
    let chain = LimbChain::find(s, foot).context("the left leg")?;
    let pose = clip.pose(40);
    let (mut pos, mut rot) = (vec![Vec3::ZERO; n], vec![Quat::IDENTITY; n]);
    fk_local(s, pose.root_pos, &pose.rot_local, None, &mut pos, &mut rot);
    let start = pos[foot];
    let mut step = 0usize;
    let ik_secs = time(repeats * 200, || {
        step += 1;
        let mut p = pose.clone();
        let target = start + Vec3::new(0.002 * (step % 50) as f32, 0.05, 0.03);
        solve_limb(s, &mut p, chain, target, None);
        fk_local(s, p.root_pos, &p.rot_local, None, &mut pos, &mut rot);
        Ok(pos[foot])
    })?;
    println!(
        "IK drag of a foot ({n} joints): {:>7.4} ms  (two-bone solve + FK of the pose; target < 2 ms)",
        ik_secs * 1e3
    );
    let keys = inbetween_core::interp::Keyframes::from_clip_every(clip, 15)?;
    let filled = Cubic.fill(s, &keys, clip.frames(), clip.fps())?;
    let pass = WithContacts::new(std::sync::Arc::new(Cubic));
    let ranges = pass.ranges(s, anatomy, &filled, Some(&keys));
    let pass_secs = time(repeats * 20, || {
        let mut c = filled.clone();
        let ranges = pass.ranges(s, anatomy, &c, Some(&keys));
        inbetween_core::contacts::apply_contacts(
            s,
            anatomy,
            &mut c,
            &ranges,
            Some(&keys),
            inbetween_core::contacts::DEFAULT_BLEND_FRAMES,
        )?;
        Ok(c)
    })?;
    println!(
        "contact pass, 128 frames:    {:>9.3} ms  (detection + pass on a cubic fill, {} ranges; target < 3 ms)",
        pass_secs * 1e3,
        ranges.len()
    );
    Ok(())
}

/// Stage-I retargeting of 128 frames of the first `cmu_mb` clip that long.
fn bench_retarget(dir: &Path, data: &Path, repeats: usize) -> anyhow::Result<()> {
    let retargeter = inbetween_learn::Retargeter::load(dir)?;
    let mut found = None;
    for path in motion_files(&[data.join("cmu_mb")])? {
        let m = load_motion(&path, &LoadOptions::default())?;
        if let Some(c) = m.clips.first().and_then(|c| c.clip.resampled(30.0).ok())
            && c.frames() >= 128
        {
            found = Some((m.skeleton.clone(), c.window(0, 128)?, path));
            break;
        }
    }
    let (skeleton, c, path) = found.context("no cmu_mb clip of 128 frames at 30 fps")?;
    let secs = time(repeats * 2, || Ok(retargeter.retarget(&skeleton, &c)?))?;
    println!(
        "stage-I retarget, 128 frames: {:>8.3} ms  (preset {}; target < 100 ms) {}",
        secs * 1e3,
        retargeter.config.preset,
        path.display()
    );
    Ok(())
}

/// Keys every `gap` frames (and the last) of a slow wave of every joint of `skeleton`.
fn wave_keys(
    skeleton: &inbetween_core::Skeleton,
    frames: usize,
    gap: usize,
) -> anyhow::Result<inbetween_core::interp::Keyframes> {
    let n = skeleton.len();
    let mut root = Vec::with_capacity(frames);
    let mut rot = Vec::with_capacity(frames * n);
    for t in 0..frames {
        let s = t as f32 / 15.0;
        root.push(skeleton.joints()[0].offset + Vec3::new(0.0, 0.0, 0.03 * t as f32));
        for j in 0..n {
            let phase = j as f32 * 0.7;
            rot.push(skeleton.rest_rot_local()[j] * Quat::from_rotation_x(0.3 * (s + phase).sin()));
        }
    }
    let clip = inbetween_core::Clip::new(n, 30.0, root, rot)?;
    Ok(inbetween_core::interp::Keyframes::from_clip_every(
        &clip, gap,
    )?)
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
