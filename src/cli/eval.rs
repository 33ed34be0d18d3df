//! `inbetween eval`: the evaluation protocol of METHOD §6 on folders of clips, every method on
//! the same windows, printed as a table and optionally written as JSON with the window list.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context as _;
use clap::Args;

use super::{LoadArgs, motion_files, progress_bar};
use inbetween_core::body_map::BodyMap;
use inbetween_core::contacts::WithContacts;
use inbetween_core::eval::{EVAL_FPS, EvalClip, EvalConfig, EvalReport, evaluate_with_progress};
use inbetween_core::interp::{FillMethod, Interpolator};
use inbetween_io::{load_motion, save_motion};
use inbetween_learn::Retargeter;
use inbetween_learn::stage2::familiar::FloorAtCubic;
use inbetween_learn::stage2::{IntervalReport, Pcmrl};

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Folders (searched recursively) or files of clips on one skeleton each.
    #[arg(long, num_args = 1.., required_unless_present = "split")]
    pub clips: Vec<PathBuf>,
    /// Score one part of the benchmark split instead of `--clips`: `validation` (CMU trials that
    /// are not test captures) or `test` (`cmu_daz`), from the folders of `--data` (see
    /// docs/EXPERIMENTS.md, "Validation and test").
    #[arg(long, conflicts_with = "clips")]
    pub split: Option<inbetween_io::split::Split>,
    /// The folder that holds the split's public releases (default: `$INBETWEEN_DATA`).
    #[arg(long, requires = "split")]
    pub data: Option<PathBuf>,
    /// A stage-I model: clips on another skeleton than its target are first moved onto it (how
    /// validation clips of other releases are scored by a model of the Daz skeleton).
    #[arg(long)]
    pub stage1: Option<PathBuf>,
    /// With `--stage1`: also write every clip as scored (moved onto stage I's target where it is
    /// on another skeleton) into this new folder as BVH, numbered in the order scored. `eval
    /// --clips DIR` then scores against the same ground truth and the same windows, whatever
    /// stage I a later model was trained on.
    #[arg(long, requires = "stage1", value_name = "DIR")]
    pub save_moved: Option<PathBuf>,
    /// With `--stage1`: how clips of other skeletons reach its target: `stage1` (through the
    /// model) or `copy` (the role-based copy, `retarget --copy`: no learned model in the ground
    /// truth; beyond the paper).
    #[arg(long, requires = "stage1", value_parser = ["stage1", "copy"], default_value = "stage1")]
    pub moved_by: String,
    /// Gaps between keyframes, in frames at 30 fps.
    #[arg(long, value_delimiter = ',', default_value = "5,15,30")]
    pub gaps: Vec<usize>,
    /// Number of 128-frame windows.
    #[arg(long, default_value_t = 64)]
    pub windows: usize,
    /// Seed of the window draw.
    #[arg(long, default_value_t = 1000)]
    pub seed: u64,
    /// Methods to compare: `lerp`, `cubic`, `hold`, `pcmrl` (every `--model`; added whenever a
    /// model is given).
    #[arg(long, value_delimiter = ',')]
    pub method: Vec<FillMethod>,
    /// A trained stage-II model folder for `pcmrl`, as `DIR` or `NAME=DIR` (repeat to compare
    /// several; each is one row of the table, named NAME or `pcmrl`). `DIR1+DIR2+…` is an
    /// ensemble: the models' predictions averaged.
    #[arg(long)]
    pub model: Vec<String>,
    /// Frame rate of the source files, overriding their headers.
    #[arg(long)]
    pub source_fps: Option<f32>,
    /// Also score each model with this share of the cubic baseline in its in-betweens (a row
    /// `NAME~cubic=SHARE` each; `0.3` at every gap or `5:0.6,15:0.3,30:0.1`, linear between; 0 is
    /// the paper's fill). The `NAME` row has the default recipe's share. Repeat to compare.
    #[arg(long)]
    pub cubic_share: Vec<inbetween_core::blend::GapShares>,
    /// Also score each model with this floor at cubic (a row `NAME~floor=FROM:TO` each, or
    /// `NAME~floor=off`): intervals whose keys are unlike the model's training motion move toward
    /// the cubic fill, none of the way up to unlikeness FROM, all of it from TO (beyond the
    /// paper). The `NAME` row fills with the model folder's floors (its `model.json`'s). With
    /// `--cubic-share`, one row for each pair. Repeat to compare.
    #[arg(long, value_parser = inbetween_learn::stage2::familiar::FloorAtCubic::parse_setting)]
    pub floor_at_cubic: Vec<Option<FloorAtCubic>>,
    /// Also score each model with this floor by doubt (a row `NAME~doubt=FROM:TO` each, or
    /// `NAME~doubt=off`): keys between the first and the last are held out and predicted from
    /// the others (`--held-out`), and an interval whose end keys the model predicts worse than
    /// cubic does (its error ÷ cubic's, the doubt) moves toward the cubic fill, none of the way up
    /// to a doubt of FROM, all of it from TO (beyond the paper; two or three model fills for one).
    /// With the other two, one row for each combination.
    #[arg(long, value_parser = inbetween_learn::stage2::familiar::FloorAtCubic::parse_setting)]
    pub doubt_floor: Vec<Option<FloorAtCubic>>,
    /// Which keys the doubt holds out, for every model: `every-other-key` (one more model fill;
    /// the recipe's) or `every-key` (every other one at a time, two more fills).
    #[arg(long)]
    pub held_out: Option<inbetween_learn::stage2::HeldOut>,
    /// Also score each model with mirror averaging at inference (a second row `NAME+mirror-avg`).
    #[arg(long)]
    pub mirror_average: bool,
    /// Score the in-betweens only (as CITL's eval script does), not all 128 frames.
    #[arg(long)]
    pub in_betweens_only: bool,
    /// Also score every method followed by the contact pass (a row `METHOD+contacts` after each),
    /// feet detected on the fill at the default thresholds.
    #[arg(long)]
    pub contacts: bool,
    /// Write the numbers and the list of windows here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// A body map for the clips of its skeleton (feet for foot skate and the contact pass); clips
    /// of other skeletons are read with the anatomy's guess.
    #[command(flatten)]
    pub body_map: super::body_map::BodyMapArgs,
    #[command(flatten)]
    pub device: super::DeviceArgs,
    #[command(flatten)]
    pub load: LoadArgs,
}

/// A learned fill that notes what the floors made of each interval it fills (how unlike the
/// training motion, the doubt, the share of cubic), to print them by interval length after the
/// run.
struct Recorded {
    model: Arc<Pcmrl>,
    seen: std::sync::Mutex<Vec<IntervalReport>>,
}

impl Recorded {
    fn new(model: Arc<Pcmrl>) -> Self {
        Self {
            model,
            seen: std::sync::Mutex::new(Vec::new()),
        }
    }

    /// One line per interval length: the median unlikeness and doubt with their 10–90 % ranges,
    /// and the mean share of cubic.
    fn print(&self) {
        let mut seen = self.seen.lock().expect("no fill panicked").clone();
        seen.sort_by_key(|r| r.gap);
        for chunk in seen.chunk_by(|a, b| a.gap == b.gap) {
            let range = |what: &dyn Fn(&IntervalReport) -> Option<f32>, name: &str| {
                let mut values: Vec<f32> = chunk.iter().filter_map(what).collect();
                if values.is_empty() {
                    return String::new();
                }
                values.sort_by(f32::total_cmp);
                let at = |q: f32| values[((values.len() - 1) as f32 * q).round() as usize];
                format!(
                    "{name} median {:.2} (10–90 %: {:.2}–{:.2}); ",
                    at(0.5),
                    at(0.1),
                    at(0.9)
                )
            };
            let share = chunk.iter().map(|r| r.cubic_share).sum::<f32>() / chunk.len() as f32;
            println!(
                "{} at {} frames between keys: {}{}mean share of cubic {:.2}",
                self.model.name(),
                chunk[0].gap,
                range(&|r| r.unlikeness, "unlikeness"),
                range(&|r| r.doubt, "doubt"),
                share,
            );
        }
    }
}

impl Interpolator for Recorded {
    fn name(&self) -> &str {
        self.model.name()
    }

    fn fill(
        &self,
        skeleton: &inbetween_core::Skeleton,
        keys: &inbetween_core::interp::Keyframes,
        frames: usize,
        fps: f32,
    ) -> Result<inbetween_core::Clip, inbetween_core::interp::InterpError> {
        let (clip, reports) = self.model.fill_reported(skeleton, keys, frames, fps)?;
        let mut seen = self.seen.lock().expect("no fill panicked");
        seen.extend(reports.into_iter().filter(|r| r.gap > 1));
        Ok(clip)
    }
}

/// A variant row: a cubic share, a floor at cubic and a floor by doubt (`None` where the
/// option was not given).
type Variant<'a> = (
    Option<&'a inbetween_core::blend::GapShares>,
    Option<&'a Option<FloorAtCubic>>,
    Option<&'a Option<FloorAtCubic>>,
);

/// Every combination of the cubic shares, floors and floors by doubt asked for (`None` on a side
/// where none was; nothing when none was asked for at all).
fn variants<'a>(
    shares: &'a [inbetween_core::blend::GapShares],
    floors: &'a [Option<FloorAtCubic>],
    doubts: &'a [Option<FloorAtCubic>],
) -> Vec<Variant<'a>> {
    fn some_or_none<T>(items: &[T]) -> Vec<Option<&T>> {
        if items.is_empty() {
            vec![None]
        } else {
            items.iter().map(Some).collect()
        }
    }
    if shares.is_empty() && floors.is_empty() && doubts.is_empty() {
        return Vec::new();
    }
    let mut out = Vec::new();
    for s in some_or_none(shares) {
        for f in some_or_none(floors) {
            for d in some_or_none(doubts) {
                out.push((s, f, d));
            }
        }
    }
    out
}

/// The files of a part of the benchmark split, with those left out said once.
fn split_files(args: &EvalArgs, split: inbetween_io::split::Split) -> anyhow::Result<Vec<PathBuf>> {
    let data = args
        .data
        .clone()
        .or_else(|| std::env::var_os("INBETWEEN_DATA").map(PathBuf::from))
        .context(
            "--split needs --data DIR (or INBETWEEN_DATA): the folder of the public releases",
        )?;
    let part = inbetween_io::split::split_files(&data, split)?;
    for (file, why) in &part.left_out {
        eprintln!("{split}: leaving out {} ({why})", file.display());
    }
    anyhow::ensure!(
        !part.files.is_empty(),
        "{}: the {split} folders hold no motion files",
        data.display()
    );
    Ok(part.files)
}

/// Writes the `index`-th clip scored into `dir`: stage I's output where the clip was moved, else
/// the clip as loaded (its units and channels kept). The number keeps the order, and so the
/// window draw, of the run that wrote it.
fn save_scored(
    dir: &std::path::Path,
    index: usize,
    file: &std::path::Path,
    named: &inbetween_io::NamedClip,
    motion: &inbetween_io::Motion,
    moved: Option<&(inbetween_core::Skeleton, inbetween_core::Clip)>,
) -> anyhow::Result<()> {
    let stem = file
        .file_stem()
        .map_or_else(|| "clip".to_owned(), |s| s.to_string_lossy().into_owned());
    let suffix = if motion.clips.len() == 1 {
        String::new()
    } else {
        let safe: String = named
            .name
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        format!("-{safe}")
    };
    let path = dir.join(format!("{index:04}-{stem}{suffix}.bvh"));
    let result = match moved {
        Some((skeleton, clip)) => save_motion(&path, skeleton, clip, &named.name, None),
        None => save_motion(
            &path,
            &motion.skeleton,
            &named.clip,
            &named.name,
            Some(motion),
        ),
    };
    result.with_context(|| format!("writing {}", path.display()))
}

pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let (methods, recorders) = methods_to_score(args)?;
    let body_map = args.body_map.read()?;
    let methods = if args.contacts {
        with_contacts(methods, body_map.as_ref())
    } else {
        methods
    };
    let files = match args.split {
        None => motion_files(&args.clips)?,
        Some(split) => split_files(args, split)?,
    };
    let retargeter = args
        .stage1
        .as_deref()
        .map(|dir| {
            inbetween_learn::Retargeter::load_on(dir, &args.device.device()?)
                .with_context(|| format!("loading the stage-I model in {}", dir.display()))
        })
        .transpose()?;
    if let Some(dir) = &args.save_moved {
        empty_folder_for_moved(dir)?;
    }
    let clips = load_clips(args, &files, retargeter.as_ref(), body_map.as_ref())?;
    if let (Some(map), Some(path)) = (&body_map, &args.body_map.body_map) {
        anyhow::ensure!(
            clips.iter().any(|c| c.body_map.is_some()),
            "the body map {} was made for skeleton {}, and none of the clips has it",
            path.display(),
            map.fingerprint
        );
    }
    let config = EvalConfig {
        num_windows: args.windows,
        seed: args.seed,
        gaps: args.gaps.clone(),
        include_keyframes: !args.in_betweens_only,
        ..EvalConfig::default()
    };
    let refs: Vec<&dyn Interpolator> = methods.iter().map(AsRef::as_ref).collect();
    let bar = progress_bar(0, "windows");
    let report = evaluate_with_progress(&clips, &refs, &config, &mut |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    print_report(&report, clips.len(), files.len(), &recorders);
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        inbetween_io::write_atomic(path, text.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// One method scored, shared between the windows it fills.
type Method = Arc<dyn Interpolator>;

/// The methods `--method` and `--model` name, in that order, and the recorders of the models
/// that say how familiar each window is.
fn methods_to_score(args: &EvalArgs) -> anyhow::Result<(Vec<Method>, Vec<Arc<Recorded>>)> {
    let mut names = args.method.clone();
    if names.is_empty() {
        names = FillMethod::BASELINES.to_vec();
    }
    // A model given is a model to score, whatever `--method` lists.
    if !args.model.is_empty() && !names.contains(&FillMethod::Pcmrl) {
        names.push(FillMethod::Pcmrl);
    }
    let mut methods: Vec<Box<dyn Interpolator>> = Vec::new();
    let mut recorders: Vec<Arc<Recorded>> = Vec::new();
    for &m in &names {
        if let Some(baseline) = m.baseline() {
            methods.push(baseline);
        } else {
            anyhow::ensure!(!args.model.is_empty(), "--method pcmrl needs --model DIR");
            for spec in &args.model {
                push_model(args, m, spec, &mut methods, &mut recorders)?;
            }
        }
    }
    let methods = methods
        .into_iter()
        .map(|m| -> Method { Arc::from(m) })
        .collect();
    Ok((methods, recorders))
}

/// The model of one `--model` spec (`NAME=DIR`, or `DIR`; `DIR+DIR…` for an ensemble), then its
/// variants: each `--cubic-share` and `--floor-at-cubic`, and with `--mirror-average` the mirror
/// average.
fn push_model(
    args: &EvalArgs,
    m: FillMethod,
    spec: &str,
    methods: &mut Vec<Box<dyn Interpolator>>,
    recorders: &mut Vec<Arc<Recorded>>,
) -> anyhow::Result<()> {
    let (name, dir) = match spec.split_once('=') {
        Some((n, d)) => (n.to_string(), d),
        None if args.model.len() == 1 => (m.name().to_string(), spec),
        None => (format!("{m}:{spec}"), spec),
    };
    let load = || -> anyhow::Result<Pcmrl> {
        let device = args.device.device()?;
        let mut models = dir.split('+').map(|d| {
            Pcmrl::load_on(std::path::Path::new(d), &device)
                .map(|m| match args.held_out {
                    Some(held_out) => m.with_held_out(held_out),
                    None => m,
                })
                .with_context(|| format!("loading the model in {d}"))
        });
        let first = models.next().expect("split gives one part")?;
        let rest = models.collect::<anyhow::Result<Vec<_>>>()?;
        Ok(first.with_members(rest)?)
    };
    let mut push = |model: Pcmrl| {
        recorders.push(Arc::new(Recorded::new(Arc::new(model))));
        methods.push(Box::new(Arc::clone(recorders.last().expect("pushed"))));
    };
    push(load()?.named(name.clone()));
    for (share, floor, doubt) in
        variants(&args.cubic_share, &args.floor_at_cubic, &args.doubt_floor)
    {
        let mut model = load()?;
        let mut label = name.clone();
        if let Some(share) = share {
            model = model.with_cubic_share(share.clone());
            label.push_str(&format!("~cubic={share}"));
        }
        if let Some(floor) = floor {
            model = model.with_floor(*floor);
            let floor = floor.map_or_else(|| "off".to_owned(), |f| f.to_string());
            label.push_str(&format!("~floor={floor}"));
        }
        if let Some(doubt) = doubt {
            model = model.with_doubt_floor(*doubt);
            let doubt = doubt.map_or_else(|| "off".to_owned(), |f| f.to_string());
            label.push_str(&format!("~doubt={doubt}"));
        }
        push(model.named(label));
    }
    if args.mirror_average {
        push(
            load()?
                .with_mirror_average(true)
                .named(format!("{name}+mirror-avg")),
        );
    }
    Ok(())
}

/// Each method, then the same method with the contact pass (`--contacts`).
fn with_contacts(methods: Vec<Method>, body_map: Option<&BodyMap>) -> Vec<Method> {
    methods
        .into_iter()
        .flat_map(|m| {
            let with: Method =
                Arc::new(WithContacts::new(Arc::clone(&m)).with_body_map(body_map.cloned()));
            [m, with]
        })
        .collect()
}

/// `--save-moved`'s folder, made; one that holds files is refused, since earlier clips in it
/// would be scored with these.
fn empty_folder_for_moved(dir: &std::path::Path) -> anyhow::Result<()> {
    let holds_files = std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some());
    anyhow::ensure!(
        !holds_files,
        "--save-moved {}: the folder is not empty; give a new one",
        dir.display()
    );
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))
}

/// Every clip of `files`, moved onto stage I's target where one is given, prepared for scoring
/// (with the body map where it fits), and saved as scored with `--save-moved`.
fn load_clips(
    args: &EvalArgs,
    files: &[PathBuf],
    retargeter: Option<&Retargeter>,
    body_map: Option<&BodyMap>,
) -> anyhow::Result<Vec<EvalClip>> {
    let opts = args.load.to_options()?;
    let bar = progress_bar(files.len() as u64, "loading");
    let mut clips = Vec::new();
    for file in files {
        let motion = load_motion(file, &opts)?;
        for named in &motion.clips {
            let name = if motion.clips.len() == 1 {
                file.display().to_string()
            } else {
                format!("{}#{}", file.display(), named.name)
            };
            let moved = match retargeter {
                Some(r) if r.target.skeleton.fingerprint() != motion.skeleton.fingerprint() => {
                    let clip = moved_onto_target(args, r, &motion, &named.clip, &name)?;
                    Some((r.target.skeleton.clone(), clip))
                }
                _ => None,
            };
            if let Some(dir) = &args.save_moved {
                save_scored(dir, clips.len(), file, named, &motion, moved.as_ref())?;
            }
            let prepared = match moved {
                // Stage I's output: metres, 30 fps.
                Some((skeleton, clip)) => {
                    EvalClip::prepare(name, skeleton, &clip, 1.0, None, EVAL_FPS)
                }
                None => EvalClip::prepare(
                    name,
                    motion.skeleton.clone(),
                    &named.clip,
                    motion.info.metres_per_unit,
                    args.source_fps,
                    EVAL_FPS,
                ),
            };
            let mut prepared = prepared.with_context(|| format!("preparing {}", file.display()))?;
            if let Some(map) = body_map.filter(|m| m.fingerprint == prepared.skeleton.fingerprint())
            {
                prepared = prepared
                    .with_body_map(map.clone())
                    .with_context(|| format!("{}: the body map does not fit", file.display()))?;
            }
            clips.push(prepared);
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(clips)
}

/// `clip` (called `name`) on stage I's target: copied pose by pose with `--moved-by copy`, else
/// retargeted by stage I.
fn moved_onto_target(
    args: &EvalArgs,
    r: &Retargeter,
    motion: &inbetween_io::Motion,
    clip: &inbetween_core::Clip,
    name: &str,
) -> anyhow::Result<inbetween_core::Clip> {
    if args.moved_by == "copy" {
        let anatomy = inbetween_core::Anatomy::analyse(&motion.skeleton)
            .with_context(|| format!("copying {name} onto stage I's target"))?;
        inbetween_learn::copied_pose::copy_clip(
            &motion.skeleton,
            &anatomy,
            clip,
            &r.target.skeleton,
            &r.target.anatomy,
        )
        .with_context(|| format!("copying {name} onto stage I's target"))
    } else {
        r.retarget(&motion.skeleton, clip)
            .with_context(|| format!("moving {name} onto stage I's target"))
    }
}

/// The table on stdout, what the floors did in each model's fills, and the first notes on stderr.
fn print_report(report: &EvalReport, clips: usize, files: usize, recorders: &[Arc<Recorded>]) {
    println!(
        "{} clips from {} files, {} windows of {} frames at {} fps, seed {}",
        clips,
        files,
        report.windows.len(),
        report.window_len,
        report.fps,
        report.seed
    );
    println!("{}", report.table().trim_end());
    for recorder in recorders {
        recorder.print();
    }
    // Skipped short clips can be many: the JSON report lists them all.
    for note in report.notes.iter().take(3) {
        eprintln!("note: {note}");
    }
    if report.notes.len() > 3 {
        eprintln!(
            "note: … and {} more notes (all of them are in the --json report)",
            report.notes.len() - 3
        );
    }
}
