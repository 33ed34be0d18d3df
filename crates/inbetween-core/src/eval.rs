//! The evaluation protocol of METHOD §6 as library code, so that one command reproduces it.
//!
//! Clips → [`EvalClip::prepare`] (30 fps, sign-continuous quaternions) → [`draw_windows`] (seeded,
//! the same windows for every gap and method) → [`evaluate`]: keys at `0, N, 2N, …, last` of each
//! window, every [`Interpolator`] fills them, FK, [`metrics`](super::metrics) → [`EvalReport`].

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::anatomy::Anatomy;
use super::clip::ClipError;
use super::contacts::{ContactThresholds, GROUND_Y, contact_mask, foot_joints, lowest_foot_y};
use super::interp::{FillMethod, InterpError, Interpolator, KeyError, Keyframes, key_frames_every};
use super::kinematics::fk_clip;
use super::metrics::{
    FootSkate, Metrics, NPSS_FEATURES_PER_JOINT, Npss, foot_skate, keyframe_centre, l2p, l2q,
    npss_features,
};
use super::{Clip, Skeleton};

/// The protocol's frame rate.
pub const EVAL_FPS: f32 = 30.0;

/// One clip ready for evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalClip {
    /// Where the clip came from (a file name), as the report shows it.
    pub name: String,
    pub skeleton: Skeleton,
    /// The motion at the evaluation frame rate, in metres, quaternions sign-continuous.
    pub clip: Clip,
    /// The factor the loader applied to reach metres; recorded in the report, not applied again.
    pub metres_per_unit: f32,
    /// Source frames per evaluation frame (4.0 for a 120 fps capture at 30 fps), for the report.
    pub frame_step: f32,
    /// The body's roles when the anatomy's guess fails or is wrong (feet for foot skate).
    pub body_map: Option<crate::body_map::BodyMap>,
}

impl EvalClip {
    /// Prepares a loaded clip (already in metres): resamples it from `source_fps` (the file's
    /// own rate when `None`; give it when a file's rate is wrong or missing) to `eval_fps` and makes
    /// every joint's quaternions sign-continuous over time.
    pub fn prepare(
        name: impl Into<String>,
        skeleton: Skeleton,
        clip: &Clip,
        metres_per_unit: f32,
        source_fps: Option<f32>,
        eval_fps: f32,
    ) -> Result<Self, EvalError> {
        let name = name.into();
        if clip.num_joints() != skeleton.len() {
            return Err(EvalError::JointCountMismatch {
                name,
                skeleton: skeleton.len(),
                clip: clip.num_joints(),
            });
        }
        let source = match source_fps {
            Some(fps) => relabelled(clip, fps).map_err(|source| EvalError::Clip {
                name: name.clone(),
                source,
            })?,
            None => clip.clone(),
        };
        if !(eval_fps.is_finite() && eval_fps > 0.0) {
            return Err(EvalError::BadConfig {
                reason: format!("evaluation frame rate must be positive, got {eval_fps}"),
            });
        }
        // 1/120 s headers are written as 0.00833333: report the step a person would (4, not 4.0000014).
        let ratio = source.fps() / eval_fps;
        let frame_step = if (ratio - ratio.round()).abs() < 1e-3 {
            ratio.round()
        } else {
            ratio
        };
        let mut clip = source.resampled(eval_fps).map_err(|e| EvalError::Clip {
            name: name.clone(),
            source: e.into(),
        })?;
        if frame_step.fract() == 0.0 && clip.fps() != eval_fps {
            // Every n-th frame of a header rate a little off (120.0048 fps): the evaluation rate.
            clip = relabelled(&clip, eval_fps).map_err(|e| EvalError::Clip {
                name: name.clone(),
                source: e,
            })?;
        }
        clip.make_sign_continuous();
        Ok(Self {
            name,
            skeleton,
            clip,
            metres_per_unit,
            frame_step,
            body_map: None,
        })
    }

    /// The clip with the body's roles from `map` (checked against its skeleton here).
    pub fn with_body_map(
        mut self,
        map: crate::body_map::BodyMap,
    ) -> Result<Self, crate::body_map::BodyMapError> {
        Anatomy::from_body_map(&self.skeleton, &map)?;
        self.body_map = Some(map);
        Ok(self)
    }
}

/// The same frames with a different frame rate.
fn relabelled(clip: &Clip, fps: f32) -> Result<Clip, ClipError> {
    let out = Clip::new(
        clip.num_joints(),
        fps,
        clip.root_positions().to_vec(),
        clip.rotations().to_vec(),
    )?;
    if clip.has_local_offsets() {
        let offsets = (0..clip.frames())
            .flat_map(|t| clip.frame_offsets(t).unwrap_or_default().iter().copied())
            .collect();
        return out.with_local_offsets(offsets);
    }
    Ok(out)
}

/// Settings of the protocol; [`Default`] is METHOD §6.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalConfig {
    /// Frames per window (128).
    pub window_len: usize,
    /// Windows drawn (64).
    pub num_windows: usize,
    /// Seed of the window draw (1000).
    pub seed: u64,
    /// Keyframe gaps N (5, 15, 30); evaluated in ascending order.
    pub gaps: Vec<usize>,
    /// Frame rate every clip must have (30).
    pub fps: f32,
    /// Whether L2P and L2Q average over keyframes too (METHOD §6: yes, where the error is 0).
    /// `false` averages over in-between frames only, as the CITL evaluation script does.
    pub include_keyframes: bool,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            window_len: 128,
            num_windows: 64,
            seed: 1000,
            gaps: vec![5, 15, 30],
            fps: EVAL_FPS,
            include_keyframes: true,
        }
    }
}

/// Why an evaluation could not run.
#[derive(Debug, Error, PartialEq)]
pub enum EvalError {
    #[error("bad evaluation settings: {reason}")]
    BadConfig { reason: String },
    #[error("{name}: the skeleton has {skeleton} joints but the clip has {clip}")]
    JointCountMismatch {
        name: String,
        skeleton: usize,
        clip: usize,
    },
    #[error("{name}: the clip is at {fps} fps, the evaluation at {expected} fps")]
    WrongFps {
        name: String,
        fps: f32,
        expected: f32,
    },
    #[error("{name}: {source}")]
    Clip { name: String, source: ClipError },
    #[error("no clip has {window_len} frames at the evaluation frame rate ({clips} clips given)")]
    NoWindows { window_len: usize, clips: usize },
    #[error("no interpolators to evaluate")]
    NoMethods,
    #[error("two interpolators are called `{name}`")]
    DuplicateMethod { name: String },
    #[error("{name} window at frame {start_frame}: {source}")]
    Keys {
        name: String,
        start_frame: usize,
        source: KeyError,
    },
    #[error("{method} on the {name} window at frame {start_frame}: {source}")]
    Fill {
        method: String,
        name: String,
        start_frame: usize,
        source: InterpError,
    },
}

/// A window: clip index and first frame (at the evaluation frame rate).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Window {
    pub clip: usize,
    pub start_frame: usize,
}

/// Draws `count` windows of `window_len` frames from clips of `clip_frames` frames.
///
/// Clips shorter than a window are left out; among the rest each draw picks a clip uniformly
/// (as the CITL evaluation does: short and long clips count alike), then a start frame uniformly
/// in `0..=frames − window_len`; draws are independent, so a window can repeat. A `ChaCha8Rng`
/// seeded with `seed` makes the draw repeat exactly on every machine. Returns no windows when no
/// clip is long enough.
#[must_use]
pub fn draw_windows(
    clip_frames: &[usize],
    window_len: usize,
    count: usize,
    seed: u64,
) -> Vec<Window> {
    let eligible: Vec<usize> = (0..clip_frames.len())
        .filter(|&c| clip_frames[c] >= window_len)
        .collect();
    if eligible.is_empty() {
        return Vec::new();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let clip = eligible[rng.random_range(0..eligible.len())];
            let start_frame = rng.random_range(0..=clip_frames[clip] - window_len);
            Window { clip, start_frame }
        })
        .collect()
}

/// The mean metrics of one method at one gap.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    pub method: String,
    pub gap: usize,
    /// Metres.
    pub l2p: f64,
    pub l2q: f64,
    pub npss: f64,
    /// Mean horizontal speed of the feet (ankles) over the frames where the ground truth's foot
    /// is in contact, cm per frame at 30 fps (0 in reports written before it was measured).
    #[serde(default)]
    pub foot_skate_cm: f64,
    /// Share of frames (0 to 1) with a foot below the ground.
    #[serde(default)]
    pub below_ground: f64,
}

/// One of the metrics, for tables and plots.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Metric {
    L2p,
    L2q,
    Npss,
    FootSkate,
    BelowGround,
}

impl Metric {
    pub const ALL: [Self; 5] = [
        Self::L2p,
        Self::L2q,
        Self::Npss,
        Self::FootSkate,
        Self::BelowGround,
    ];

    /// Column heading, with the unit where there is one.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::L2p => "L2P (m)",
            Self::L2q => "L2Q",
            Self::Npss => "NPSS",
            Self::FootSkate => "foot skate (cm/frame)",
            Self::BelowGround => "below ground (share)",
        }
    }
}

impl EvalRow {
    #[must_use]
    pub fn value(&self, metric: Metric) -> f64 {
        match metric {
            Metric::L2p => self.l2p,
            Metric::L2q => self.l2q,
            Metric::Npss => self.npss,
            Metric::FootSkate => self.foot_skate_cm,
            Metric::BelowGround => self.below_ground,
        }
    }
}

/// Where a window came from, enough to find it again in the source file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowRecord {
    pub file: String,
    /// First frame at the evaluation frame rate (`start_frame · frame_step` in the source file).
    pub start_frame: usize,
    pub frame_step: f32,
    pub metres_per_unit: f32,
    /// This window's scores, one per method × gap (method-major), for a breakdown by file or
    /// category (empty in reports written before they were kept).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scores: Vec<WindowScore>,
}

/// One method's score on one window at one gap.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowScore {
    pub method: String,
    pub gap: usize,
    /// Metres, as [`EvalRow::l2p`].
    pub l2p: f64,
    /// How far the fill departs from the `cubic` method's fill of the same keys: L2P between
    /// the two (metres); `None` when `cubic` is not among the methods.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_cubic: Option<f64>,
}

/// The result of [`evaluate`]: rows in method order, then ascending gap.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    pub methods: Vec<String>,
    pub gaps: Vec<usize>,
    pub rows: Vec<EvalRow>,
    pub windows: Vec<WindowRecord>,
    pub seed: u64,
    pub window_len: usize,
    pub fps: f32,
    pub include_keyframes: bool,
    /// Things a reader should know: clips skipped as too short, animated offsets ignored.
    pub notes: Vec<String>,
}

/// Runs the protocol: every method on the same windows and keys, mean metrics per (method, gap).
pub fn evaluate(
    clips: &[EvalClip],
    methods: &[&dyn Interpolator],
    config: &EvalConfig,
) -> Result<EvalReport, EvalError> {
    evaluate_with_progress(clips, methods, config, &mut |_, _| {})
}

/// [`evaluate`], calling `progress(windows_done, windows_total)` after each window.
pub fn evaluate_with_progress(
    clips: &[EvalClip],
    methods: &[&dyn Interpolator],
    config: &EvalConfig,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<EvalReport, EvalError> {
    let gaps = checked_config(config)?;
    check_methods(methods)?;
    let mut notes = check_clips(clips, config)?;
    let windows = draw_clip_windows(clips, config)?;
    let anatomies = clip_anatomies(clips, &mut notes);
    let scorer = WindowScorer {
        methods,
        gaps: &gaps,
        config,
        npss: Npss::new(config.window_len),
        thresholds: ContactThresholds::default(),
    };
    let mut totals = Totals::new(methods.len() * gaps.len());
    let mut scores = Vec::with_capacity(windows.len());
    for (done, w) in windows.iter().enumerate() {
        scores.push(scorer.score_window(
            &clips[w.clip],
            w,
            anatomies[w.clip].as_ref(),
            &mut totals,
        )?);
        progress(done + 1, windows.len());
    }
    let rows = report_rows(methods, &gaps, &totals, windows.len());
    Ok(EvalReport {
        methods: methods.iter().map(|m| m.name().to_string()).collect(),
        gaps,
        rows,
        windows: window_records(clips, &windows, scores),
        seed: config.seed,
        window_len: config.window_len,
        fps: config.fps,
        include_keyframes: config.include_keyframes,
        notes,
    })
}

/// Checks every clip against the configuration; returns the notes on clips skipped or
/// simplified.
fn check_clips(clips: &[EvalClip], config: &EvalConfig) -> Result<Vec<String>, EvalError> {
    let mut notes = Vec::new();
    for c in clips {
        if c.clip.num_joints() != c.skeleton.len() {
            return Err(EvalError::JointCountMismatch {
                name: c.name.clone(),
                skeleton: c.skeleton.len(),
                clip: c.clip.num_joints(),
            });
        }
        if (c.clip.fps() - config.fps).abs() > 1e-3 {
            return Err(EvalError::WrongFps {
                name: c.name.clone(),
                fps: c.clip.fps(),
                expected: config.fps,
            });
        }
        if c.clip.frames() < config.window_len {
            notes.push(format!(
                "skipped {}: {} frames, shorter than a {}-frame window",
                c.name,
                c.clip.frames(),
                config.window_len
            ));
        }
        if c.clip.has_local_offsets() {
            notes.push(format!(
                "{}: animated joint offsets ignored, rest offsets used for both sides",
                c.name
            ));
        }
    }
    Ok(notes)
}

/// The configuration's windows drawn from the clips; an error when no clip is long enough.
fn draw_clip_windows(clips: &[EvalClip], config: &EvalConfig) -> Result<Vec<Window>, EvalError> {
    let clip_frames: Vec<usize> = clips.iter().map(|c| c.clip.frames()).collect();
    let windows = draw_windows(
        &clip_frames,
        config.window_len,
        config.num_windows,
        config.seed,
    );
    if windows.is_empty() {
        return Err(EvalError::NoWindows {
            window_len: config.window_len,
            clips: clips.len(),
        });
    }
    Ok(windows)
}

/// Feet for foot skate, one per clip; a skeleton the anatomy cannot read is scored without it
/// (and noted).
fn clip_anatomies(clips: &[EvalClip], notes: &mut Vec<String>) -> Vec<Option<Anatomy>> {
    let anatomies: Vec<Option<Anatomy>> = clips
        .iter()
        .map(|c| match &c.body_map {
            Some(map) => Anatomy::from_body_map(&c.skeleton, map).ok(),
            None => Anatomy::analyse(&c.skeleton).ok(),
        })
        .collect();
    for (c, a) in clips.iter().zip(&anatomies) {
        if a.is_none() {
            notes.push(format!("{}: no feet found, no foot skate measured", c.name));
        }
    }
    anatomies
}

/// Metric sums over windows, one per method × gap (method-major).
struct Totals {
    sums: Vec<Metrics>,
    skates: Vec<FootSkate>,
}

impl Totals {
    fn new(cells: usize) -> Self {
        Self {
            sums: vec![Metrics::default(); cells],
            skates: vec![FootSkate::default(); cells],
        }
    }
}

/// What scoring a window needs besides the window itself.
struct WindowScorer<'a> {
    methods: &'a [&'a dyn Interpolator],
    gaps: &'a [usize],
    config: &'a EvalConfig,
    npss: Npss,
    thresholds: ContactThresholds,
}

impl WindowScorer<'_> {
    /// Fills one window with every method at every gap, adds the scores to `totals` and returns
    /// the window's own (method-major).
    fn score_window(
        &self,
        c: &EvalClip,
        w: &Window,
        anatomy: Option<&Anatomy>,
        totals: &mut Totals,
    ) -> Result<Vec<WindowScore>, EvalError> {
        let config = self.config;
        let len = config.window_len;
        let gt_clip = ground_truth_window(c, w.start_frame, len)?;
        let gt = fk_clip(&c.skeleton, &gt_clip);
        let dims = gt.num_joints * NPSS_FEATURES_PER_JOINT;
        let feet = anatomy.map(|a| {
            let joints = foot_joints(a);
            let contact: Vec<Vec<bool>> = joints
                .iter()
                .map(|&j| contact_mask(&gt, config.fps, j, &self.thresholds))
                .collect();
            (a, joints, contact)
        });
        let gaps = self.gaps;
        let cubic = self
            .methods
            .iter()
            .position(|m| m.name() == FillMethod::Cubic.name());
        let mut scores = vec![None; self.methods.len() * gaps.len()];
        for (g, &gap) in gaps.iter().enumerate() {
            let key_error = |source| EvalError::Keys {
                name: c.name.clone(),
                start_frame: w.start_frame,
                source,
            };
            let key_frames = key_frames_every(gap, len).map_err(key_error)?;
            let keys = Keyframes::from_clip(&gt_clip, &key_frames).map_err(key_error)?;
            let scored: Vec<usize> = (0..len)
                .filter(|t| config.include_keyframes || key_frames.binary_search(t).is_err())
                .collect();
            let centre = keyframe_centre(&gt, &key_frames);
            let reference = self.npss.reference(&npss_features(&gt, centre), dims);
            let mut preds = Vec::with_capacity(self.methods.len());
            for (m, method) in self.methods.iter().enumerate() {
                let pred_clip = method
                    .fill(&c.skeleton, &keys, len, gt_clip.fps())
                    .map_err(|source| EvalError::Fill {
                        method: method.name().to_string(),
                        name: c.name.clone(),
                        start_frame: w.start_frame,
                        source,
                    })?;
                let pred = fk_clip(&c.skeleton, &pred_clip);
                let window_l2p = l2p(&pred, &gt, &scored);
                scores[m * gaps.len() + g] = Some(WindowScore {
                    method: method.name().to_string(),
                    gap,
                    l2p: window_l2p,
                    from_cubic: None,
                });
                let sum = &mut totals.sums[m * gaps.len() + g];
                sum.l2p += window_l2p;
                sum.l2q += l2q(&pred, &gt, &scored);
                sum.npss += self.npss.score(&reference, &npss_features(&pred, centre));
                if let Some((anatomy, joints, contact)) = &feet {
                    let lowest = lowest_foot_y(&pred, anatomy);
                    totals.skates[m * gaps.len() + g].add(&foot_skate(
                        &pred, config.fps, joints, contact, &lowest, GROUND_Y,
                    ));
                }
                preds.push(pred);
            }
            if let Some(k) = cubic {
                for (m, pred) in preds.iter().enumerate() {
                    if let Some(score) = &mut scores[m * gaps.len() + g] {
                        score.from_cubic = Some(l2p(pred, &preds[k], &scored));
                    }
                }
            }
        }
        Ok(scores.into_iter().flatten().collect())
    }
}

/// One row per method × gap: the sums averaged over `windows` windows.
fn report_rows(
    methods: &[&dyn Interpolator],
    gaps: &[usize],
    totals: &Totals,
    windows: usize,
) -> Vec<EvalRow> {
    let count = windows as f64;
    let mut rows = Vec::with_capacity(totals.sums.len());
    for (m, method) in methods.iter().enumerate() {
        for (g, &gap) in gaps.iter().enumerate() {
            let s = totals.sums[m * gaps.len() + g];
            let skate = totals.skates[m * gaps.len() + g];
            rows.push(EvalRow {
                method: method.name().to_string(),
                gap,
                l2p: s.l2p / count,
                l2q: s.l2q / count,
                npss: s.npss / count,
                foot_skate_cm: skate.cm_per_frame(),
                below_ground: skate.below_ground_share(),
            });
        }
    }
    rows
}

/// Where each window came from, for the report.
fn window_records(
    clips: &[EvalClip],
    windows: &[Window],
    scores: Vec<Vec<WindowScore>>,
) -> Vec<WindowRecord> {
    windows
        .iter()
        .zip(scores)
        .map(|(w, scores)| {
            let c = &clips[w.clip];
            WindowRecord {
                file: c.name.clone(),
                start_frame: w.start_frame,
                frame_step: c.frame_step,
                metres_per_unit: c.metres_per_unit,
                scores,
            }
        })
        .collect()
}

/// Sorted, deduplicated gaps of a valid configuration.
fn checked_config(config: &EvalConfig) -> Result<Vec<usize>, EvalError> {
    let bad = |reason: String| Err(EvalError::BadConfig { reason });
    if config.window_len < 2 {
        return bad(format!(
            "windows need at least 2 frames, got {}",
            config.window_len
        ));
    }
    if config.num_windows == 0 {
        return bad("at least one window is needed".into());
    }
    if !(config.fps.is_finite() && config.fps > 0.0) {
        return bad(format!("frame rate must be positive, got {}", config.fps));
    }
    let mut gaps = config.gaps.clone();
    gaps.sort_unstable();
    gaps.dedup();
    if gaps.is_empty() || gaps[0] == 0 {
        return bad(format!(
            "gaps must be at least 1 frame, got {:?}",
            config.gaps
        ));
    }
    Ok(gaps)
}

fn check_methods(methods: &[&dyn Interpolator]) -> Result<(), EvalError> {
    if methods.is_empty() {
        return Err(EvalError::NoMethods);
    }
    let mut names: Vec<&str> = methods.iter().map(|m| m.name()).collect();
    names.sort_unstable();
    if let Some(pair) = names.windows(2).find(|p| p[0] == p[1]) {
        return Err(EvalError::DuplicateMethod {
            name: pair[0].to_string(),
        });
    }
    Ok(())
}

/// The window's frames with rest offsets (interpolators output rotations only, so animated
/// offsets would count as error even at keys) and sign-continuous quaternions.
fn ground_truth_window(c: &EvalClip, start_frame: usize, len: usize) -> Result<Clip, EvalError> {
    let clip_error = |source| EvalError::Clip {
        name: c.name.clone(),
        source,
    };
    let w = c.clip.window(start_frame, len).map_err(clip_error)?;
    let mut gt = Clip::new(
        w.num_joints(),
        w.fps(),
        w.root_positions().to_vec(),
        w.rotations().to_vec(),
    )
    .map_err(clip_error)?;
    gt.make_sign_continuous();
    Ok(gt)
}

impl EvalReport {
    /// The row of one method at one gap.
    #[must_use]
    pub fn row(&self, method: &str, gap: usize) -> Option<&EvalRow> {
        self.rows
            .iter()
            .find(|r| r.method == method && r.gap == gap)
    }

    /// A plain-text table: one block per metric, methods down, gaps across, aligned columns.
    #[must_use]
    pub fn table(&self) -> String {
        let frames = if self.include_keyframes {
            "all frames"
        } else {
            "in-between frames"
        };
        let mut out = format!(
            "{} windows of {} frames at {} fps, seed {}, L2P/L2Q over {frames}\n",
            self.windows.len(),
            self.window_len,
            self.fps,
            self.seed
        );
        let name_width = self
            .methods
            .iter()
            .map(String::len)
            .chain(Metric::ALL.iter().map(|m| m.label().len()))
            .max()
            .unwrap_or(0);
        let headers: Vec<String> = self.gaps.iter().map(|g| format!("gap {g}")).collect();
        let col_width = headers.iter().map(String::len).max().unwrap_or(0).max(8);
        for metric in Metric::ALL {
            out.push('\n');
            out.push_str(&format!("{:<name_width$}", metric.label()));
            for h in &headers {
                out.push_str(&format!("  {h:>col_width$}"));
            }
            out.push('\n');
            for method in &self.methods {
                out.push_str(&format!("{method:<name_width$}"));
                for &gap in &self.gaps {
                    let cell = self
                        .row(method, gap)
                        .map_or_else(|| "-".to_string(), |r| format!("{:.4}", r.value(metric)));
                    out.push_str(&format!("  {cell:>col_width$}"));
                }
                out.push('\n');
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use glam::{Quat, Vec3};

    use super::*;
    use crate::Pose;
    use crate::fixtures::test_humanoid;
    use crate::interp::{Cubic, Lerp};

    fn f(x: usize) -> f32 {
        x as f32
    }

    /// Motion that LERP reproduces exactly: linear root, every joint turning at a constant rate
    /// about its own fixed axis.
    fn linear_clip(frames: usize, fps: f32) -> Clip {
        let n = test_humanoid().len();
        let poses: Vec<Pose> = (0..frames)
            .map(|t| Pose {
                root_pos: Vec3::new(0.01 * f(t), 0.9, -0.02 * f(t)),
                rot_local: (0..n)
                    .map(|j| {
                        Quat::from_axis_angle(
                            Vec3::new(1.0, f(j), 2.0).normalize(),
                            0.01 * f(t) * (1.0 + f(j) * 0.1),
                        )
                    })
                    .collect(),
            })
            .collect();
        Clip::from_poses(&poses, n, fps).unwrap()
    }

    /// Motion that no interpolator gets right.
    fn wiggly_clip(frames: usize, phase: f32) -> Clip {
        let n = test_humanoid().len();
        let poses: Vec<Pose> = (0..frames)
            .map(|t| {
                let x = f(t) / 30.0 + phase;
                Pose {
                    root_pos: Vec3::new((x * 2.0).sin(), 0.9 + 0.1 * (x * 7.0).cos(), x),
                    rot_local: (0..n)
                        .map(|j| {
                            Quat::from_euler(
                                glam::EulerRot::ZXY,
                                (x * 3.0 + f(j)).sin(),
                                (x * 5.0).cos() * 0.5,
                                x * 0.2,
                            )
                        })
                        .collect(),
                }
            })
            .collect();
        Clip::from_poses(&poses, n, EVAL_FPS).unwrap()
    }

    fn eval_clip(name: &str, clip: Clip) -> EvalClip {
        EvalClip::prepare(name, test_humanoid(), &clip, 1.0, None, EVAL_FPS).unwrap()
    }

    #[test]
    fn windows_are_seeded_in_range_and_skip_short_clips() {
        let frames = [100, 300, 128, 1000];
        let a = draw_windows(&frames, 128, 64, 1000);
        assert_eq!(
            a,
            draw_windows(&frames, 128, 64, 1000),
            "same seed, same windows"
        );
        assert_ne!(a, draw_windows(&frames, 128, 64, 1001));
        assert_eq!(a.len(), 64);
        for w in &a {
            assert_ne!(w.clip, 0, "a 100-frame clip cannot hold a window");
            assert!(w.start_frame + 128 <= frames[w.clip], "{w:?}");
        }
        assert!(
            a.iter().any(|w| w.clip == 2 && w.start_frame == 0),
            "an exact-length clip is used"
        );
        assert!(draw_windows(&[10, 20], 128, 64, 1000).is_empty());
    }

    #[test]
    fn prepare_resamples_and_makes_signs_continuous() {
        let mut clip = linear_clip(9, 120.0);
        let mut flipped = clip.pose(4);
        flipped.rot_local[3] = -flipped.rot_local[3];
        clip.set_pose(4, &flipped).unwrap();
        let e = EvalClip::prepare("a.bvh", test_humanoid(), &clip, 0.01, None, EVAL_FPS).unwrap();
        assert_eq!(
            (e.clip.frames(), e.clip.fps(), e.frame_step),
            (3, 30.0, 4.0)
        );
        assert!(
            e.clip.frame_rotations(1)[3].dot(e.clip.frame_rotations(0)[3]) > 0.0,
            "sign flip undone"
        );

        // A file that claims 30 fps but was captured at 60: the override wins.
        let e = EvalClip::prepare(
            "b.bvh",
            test_humanoid(),
            &linear_clip(9, 30.0),
            1.0,
            Some(60.0),
            EVAL_FPS,
        )
        .unwrap();
        assert_eq!((e.clip.frames(), e.frame_step), (5, 2.0));
        assert_eq!(
            e.clip.root_positions()[1],
            linear_clip(9, 30.0).root_positions()[2]
        );

        // A header rate a little off (a frame time of 0.0083331 s): every 4th frame, at 30 fps.
        let e = EvalClip::prepare(
            "d.bvh",
            test_humanoid(),
            &linear_clip(9, 120.0048),
            1.0,
            None,
            EVAL_FPS,
        )
        .unwrap();
        assert_eq!(
            (e.clip.frames(), e.clip.fps(), e.frame_step),
            (3, 30.0, 4.0)
        );

        let wrong = Clip::new(2, 30.0, vec![Vec3::ZERO], vec![Quat::IDENTITY; 2]).unwrap();
        assert!(matches!(
            EvalClip::prepare("c.bvh", test_humanoid(), &wrong, 1.0, None, EVAL_FPS),
            Err(EvalError::JointCountMismatch { .. })
        ));
    }

    #[test]
    fn lerp_is_exact_on_linear_motion_and_keys_score_zero() {
        let clips = vec![eval_clip("line", linear_clip(300, EVAL_FPS))];
        let config = EvalConfig {
            num_windows: 8,
            ..EvalConfig::default()
        };
        let report = evaluate(&clips, &[&Lerp, &Cubic], &config).unwrap();
        assert_eq!(report.rows.len(), 6);
        for row in &report.rows {
            // SLERP follows a constant-rate turn exactly, the cubic to within its O(h⁴) error.
            let tol = 1e-4;
            assert!(row.l2p < tol && row.l2q < tol && row.npss < tol, "{row:?}");
        }

        // A gap as long as the window keys only frames 0 and 127, which then score exactly 0.
        let clips = vec![eval_clip("wiggle", wiggly_clip(400, 0.0))];
        let all = EvalConfig {
            num_windows: 4,
            gaps: vec![127],
            ..EvalConfig::default()
        };
        let between = EvalConfig {
            include_keyframes: false,
            ..all.clone()
        };
        let (a, b) = (
            evaluate(&clips, &[&Lerp], &all).unwrap(),
            evaluate(&clips, &[&Lerp], &between).unwrap(),
        );
        let (a, b) = (&a.rows[0], &b.rows[0]);
        assert!(a.l2p > 0.01, "{a:?}");
        assert!(
            (a.l2p - b.l2p * 126.0 / 128.0).abs() < 1e-9,
            "{a:?} vs {b:?}"
        );
        assert!(
            (a.l2q - b.l2q * 126.0 / 128.0).abs() < 1e-9,
            "{a:?} vs {b:?}"
        );
        assert_eq!(a.npss, b.npss, "NPSS always spans the whole window");
    }

    #[test]
    fn errors_grow_with_the_gap_and_the_report_round_trips() {
        let clips = vec![
            eval_clip("short.bvh", wiggly_clip(100, 0.0)),
            eval_clip("a.bvh", wiggly_clip(400, 0.3)),
            eval_clip("b.bvh", wiggly_clip(250, 1.1)),
        ];
        let config = EvalConfig {
            num_windows: 16,
            gaps: vec![30, 5, 15, 5],
            ..EvalConfig::default()
        };
        let mut calls = Vec::new();
        let report = evaluate_with_progress(&clips, &[&Lerp, &Cubic], &config, &mut |d, t| {
            calls.push((d, t))
        })
        .unwrap();
        assert_eq!(calls.len(), 16);
        assert_eq!(calls.last(), Some(&(16, 16)));
        assert_eq!(report.gaps, vec![5, 15, 30], "gaps sorted and deduplicated");
        assert_eq!(report.methods, vec!["lerp", "cubic"]);
        assert!(
            report.notes.iter().any(|n| n.contains("short.bvh")),
            "{:?}",
            report.notes
        );
        assert!(report.windows.iter().all(|w| w.file != "short.bvh"));
        for method in ["lerp", "cubic"] {
            let l2p: Vec<f64> = report
                .gaps
                .iter()
                .map(|&g| report.row(method, g).unwrap().l2p)
                .collect();
            assert!(l2p[0] < l2p[1] && l2p[1] < l2p[2], "{method}: {l2p:?}");
        }
        // Each window keeps its own scores: they average to the rows, and the departure from
        // cubic is cubic's own zero.
        for row in &report.rows {
            let own: Vec<&WindowScore> = report
                .windows
                .iter()
                .flat_map(|w| &w.scores)
                .filter(|s| s.method == row.method && s.gap == row.gap)
                .collect();
            assert_eq!(own.len(), 16);
            let mean = own.iter().map(|s| s.l2p).sum::<f64>() / 16.0;
            assert!((mean - row.l2p).abs() < 1e-9 * row.l2p.max(1.0), "{row:?}");
            let apart = own.iter().map(|s| s.from_cubic.unwrap()).sum::<f64>();
            assert_eq!(apart == 0.0, row.method == "cubic", "{row:?}: {apart}");
        }
        let json = serde_json::to_string(&report).unwrap();
        assert_eq!(serde_json::from_str::<EvalReport>(&json).unwrap(), report);

        let table = report.table();
        assert!(
            table.contains("L2P (m)") && table.contains("gap 30") && table.contains("cubic"),
            "{table}"
        );
        for block in table.split("\n\n").skip(1) {
            let widths: Vec<usize> = block.lines().map(|l| l.chars().count()).collect();
            assert!(
                widths.windows(2).all(|w| w[0] == w[1]),
                "unaligned block:\n{block}"
            );
        }
    }

    #[test]
    fn foot_skate_is_scored_and_older_reports_still_load() {
        // A body standing on planted feet, then walking off without moving its legs (the feet
        // skate 2 cm per frame in the ground truth too): LERP keyed every 5 frames reproduces the
        // linear root exactly, so its skate is the ground truth's own.
        let s = test_humanoid();
        let n = s.len();
        let mut root = Vec::new();
        for t in 0..128 {
            let z = if t < 64 { 0.0 } else { 0.02 * (t - 63) as f32 };
            root.push(Vec3::new(0.0, 0.93, z));
        }
        let rot = (0..128).flat_map(|_| s.rest_rot_local().to_vec()).collect();
        let clip = Clip::new(n, 30.0, root, rot).unwrap();
        let clips = vec![eval_clip("walk", clip)];
        let config = EvalConfig {
            num_windows: 1,
            gaps: vec![1],
            ..EvalConfig::default()
        };
        /// LERP with the whole body pushed 1 cm further along x every frame, and 1 m down.
        struct Slide;
        impl Interpolator for Slide {
            fn name(&self) -> &str {
                "slide"
            }
            fn fill(
                &self,
                skeleton: &Skeleton,
                keys: &Keyframes,
                frames: usize,
                fps: f32,
            ) -> Result<Clip, InterpError> {
                let c = Lerp.fill(skeleton, keys, frames, fps)?;
                let root = (0..frames)
                    .map(|t| c.root_positions()[t] + Vec3::new(0.01 * t as f32, -1.0, 0.0))
                    .collect();
                Ok(Clip::new(
                    c.num_joints(),
                    fps,
                    root,
                    c.rotations().to_vec(),
                )?)
            }
        }
        let report = evaluate(&clips, &[&Lerp, &Slide], &config).unwrap();
        let row = report.row("lerp", 1).unwrap();
        // The ground truth is in contact (ankle at 0.06 m, toe tip at 0.02 m, slow) only while standing: no skate.
        assert!(row.foot_skate_cm.abs() < 1e-6, "{row:?}");
        assert_eq!(row.below_ground, 0.0);
        let slide = report.row("slide", 1).unwrap();
        assert!((slide.foot_skate_cm - 1.0).abs() < 1e-3, "{slide:?}");
        assert_eq!(slide.below_ground, 1.0);
        let table = report.table();
        assert!(table.contains("foot skate (cm/frame)"), "{table}");
        assert!(table.contains("below ground (share)"), "{table}");
        // A report written before foot skate was measured.
        let old = r#"{"method":"cubic","gap":15,"l2p":0.3,"l2q":0.5,"npss":0.3}"#;
        let row: EvalRow = serde_json::from_str(old).unwrap();
        assert_eq!((row.foot_skate_cm, row.below_ground), (0.0, 0.0));
    }

    #[test]
    fn bad_setups_are_refused() {
        let clips = vec![eval_clip("a", wiggly_clip(200, 0.0))];
        assert_eq!(
            evaluate(&clips, &[], &EvalConfig::default()),
            Err(EvalError::NoMethods)
        );
        assert_eq!(
            evaluate(&clips, &[&Lerp, &Lerp], &EvalConfig::default()),
            Err(EvalError::DuplicateMethod {
                name: "lerp".into()
            })
        );
        let config = EvalConfig {
            gaps: vec![0, 5],
            ..EvalConfig::default()
        };
        assert!(matches!(
            evaluate(&clips, &[&Lerp], &config),
            Err(EvalError::BadConfig { .. })
        ));
        let short = vec![eval_clip("s", wiggly_clip(50, 0.0))];
        assert_eq!(
            evaluate(&short, &[&Lerp], &EvalConfig::default()),
            Err(EvalError::NoWindows {
                window_len: 128,
                clips: 1
            })
        );
        let mut at_60 = clips[0].clone();
        at_60.clip = wiggly_clip(200, 0.0).resampled(60.0).unwrap();
        assert!(matches!(
            evaluate(&[at_60], &[&Lerp], &EvalConfig::default()),
            Err(EvalError::WrongFps { .. })
        ));
    }

    /// Speed of the full protocol on 43-joint motion; run with
    /// `cargo test --release eval_speed -- --ignored --nocapture`.
    #[test]
    #[ignore = "timing, not a check"]
    fn eval_speed() {
        use crate::Joint;
        // Root, then five chains (spine + head, two arms, two legs) making 43 joints.
        let mut joints = vec![Joint {
            name: "Hips".into(),
            parent: None,
            offset: Vec3::new(0.0, 0.9, 0.0),
            end_site: None,
        }];
        let chains = [
            (Vec3::Y, 12),
            (Vec3::X, 7),
            (-Vec3::X, 7),
            (-Vec3::Y + 0.1 * Vec3::X, 8),
            (-Vec3::Y - 0.1 * Vec3::X, 8),
        ];
        for (c, (dir, len)) in chains.iter().enumerate() {
            let mut parent = 0;
            for k in 0..*len {
                joints.push(Joint {
                    name: format!("c{c}j{k}"),
                    parent: Some(parent),
                    offset: *dir * 0.08,
                    end_site: None,
                });
                parent = joints.len() - 1;
            }
        }
        let skeleton = Skeleton::new(joints).unwrap();
        let n = skeleton.len();
        assert_eq!(n, 43);
        let clips: Vec<EvalClip> = (0..8_u8)
            .map(|c| {
                let phase = f32::from(c);
                let poses: Vec<Pose> = (0..600)
                    .map(|t| {
                        let x = f(t) / 30.0 + phase;
                        Pose {
                            root_pos: Vec3::new(x.sin(), 0.9, x),
                            rot_local: (0..n)
                                .map(|j| {
                                    Quat::from_euler(
                                        glam::EulerRot::ZXY,
                                        (x * 2.0 + f(j)).sin(),
                                        x.cos() * 0.4,
                                        0.1 * x,
                                    )
                                })
                                .collect(),
                        }
                    })
                    .collect();
                let clip = Clip::from_poses(&poses, n, EVAL_FPS).unwrap();
                EvalClip::prepare(
                    format!("clip{c}"),
                    skeleton.clone(),
                    &clip,
                    1.0,
                    None,
                    EVAL_FPS,
                )
                .unwrap()
            })
            .collect();
        let start = std::time::Instant::now();
        let report = evaluate(&clips, &[&Lerp, &Cubic], &EvalConfig::default()).unwrap();
        let secs = start.elapsed().as_secs_f64();
        println!("{}", report.table());
        println!("eval of 2 methods × 3 gaps × 64 windows × 43 joints: {secs:.3} s");
    }
}
