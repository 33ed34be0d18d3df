//! `inbetween interpolate`: keys from a JSON file, from a clip every N frames, or a project's or
//! the bundled character's own, filled by a baseline or PC-MRL (a method per interval where the
//! keys name one), written as BVH or GLB.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;

use super::LoadArgs;
use inbetween_core::Clip;
use inbetween_core::anatomy::Anatomy;
use inbetween_core::body_map::BodyMap;
use inbetween_core::contacts::{ContactSource, ContactsFile, WithContacts};
use inbetween_core::interp::{
    FillMethod, InterpError, Interpolator, Keyframes, fill_mixed, key_frames_every, methods_needed,
};
use inbetween_core::skeleton::Skeleton;
use inbetween_io::{keys::read_keys, save_motion};

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("source").args(["keys", "every"])))]
pub struct InterpolateArgs {
    /// A BVH or glTF file (its skeleton, and its motion for `--every`), a project
    /// (`.inbetween.json`) or `default` (the bundled character): these two bring their own keys,
    /// used when neither `--keys` nor `--every` is given.
    pub skeleton_or_clip: PathBuf,
    /// Keyframes as JSON (see README, "Formats", and the `inbetween_io::keys` docs). A key may hold only some joints
    /// (`"partial": true`): before filling, each key frame's other joints are completed from those
    /// joints' own keys. A key's `method_to_next` fills the interval to the next key.
    #[arg(long)]
    pub keys: Option<PathBuf>,
    /// Key the file's own motion every N frames (and its last frame).
    #[arg(long)]
    pub every: Option<usize>,
    /// `lerp`, `cubic`, `hold` or `pcmrl` (the model of `--model`, else the one the model stores
    /// hold for the skeleton), for every interval whose key has no `method_to_next` of its own
    /// (those keep theirs). Default: a project's own method, else cubic.
    #[arg(long)]
    pub method: Option<FillMethod>,
    /// Contacts after the fill: `none` (the fill as the method gives it, METHOD's setting),
    /// `auto` (feet detected near the ground and slow on the fill, then held with IK), or a
    /// contacts JSON file of pins (see docs/CONTACTS.md).
    #[arg(long, default_value = "none")]
    pub contacts: ContactsArg,
    /// The stage-II model folder for `--method pcmrl` (default: found in the stores, see
    /// `inbetween models`).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// One PC-MRL pass per window instead of averaging it with the mirrored keys' prediction.
    #[arg(long)]
    pub no_mirror_average: bool,
    /// How far PC-MRL's in-betweens move toward the cubic curve, by interval length: `0.3` at
    /// every gap or `5:1,15:0.1` (linear between; default: the recipe's, see
    /// docs/METHOD.md). `0` is the paper's fill.
    #[arg(long)]
    pub cubic_share: Option<inbetween_core::blend::GapShares>,
    /// PC-MRL's floor at cubic by familiarity: an interval whose keys are unlike the model's
    /// training motion moves toward the cubic fill, none of the way up to unlikeness FROM, all of
    /// it from TO (`FROM:TO` or `off`; default: the model folder's, see docs/METHOD.md).
    #[arg(long, value_parser = inbetween_learn::stage2::familiar::FloorAtCubic::parse_setting)]
    pub floor_at_cubic: Option<Option<inbetween_learn::stage2::familiar::FloorAtCubic>>,
    /// PC-MRL's floor at cubic by doubt: an interval whose end keys, held out, the model
    /// predicts worse than cubic does (its error ÷ cubic's) moves toward the cubic fill, none of
    /// the way up to a doubt of FROM, all of it from TO (`FROM:TO` or `off`; default: the model
    /// folder's, see docs/METHOD.md). `off` with `--floor-at-cubic off --cubic-share 0` is the
    /// paper's fill.
    #[arg(long, value_parser = inbetween_learn::stage2::familiar::FloorAtCubic::parse_setting)]
    pub doubt_floor: Option<Option<inbetween_learn::stage2::familiar::FloorAtCubic>>,
    /// Resample the clip to this frame rate first (e.g. 30, the models' rate).
    #[arg(long)]
    pub resample: Option<f32>,
    /// Use only frames START..START+LEN of the clip (after `--resample`), as `START,LEN`.
    #[arg(long, value_delimiter = ',')]
    pub window: Option<Vec<usize>>,
    /// Length of the output in frames (default: the key file's `frames`, or the clip's length).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Output `.bvh` or `.glb`.
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub body_map: super::body_map::BodyMapArgs,
    #[command(flatten)]
    pub device: super::DeviceArgs,
    #[command(flatten)]
    pub load: LoadArgs,
}

pub fn run(args: &InterpolateArgs) -> anyhow::Result<()> {
    let input = super::input::load_input(&args.skeleton_or_clip, &args.load.to_options()?)?;
    let motion = &input.motion;
    super::input::print_warnings(motion);
    // The feet of the contact pass come from the map when one is given.
    let body_map = args.body_map.read()?;
    if let Some(map) = &body_map {
        Anatomy::from_body_map(&motion.skeleton, map).with_context(|| {
            format!(
                "{}: the body map does not fit",
                args.skeleton_or_clip.display()
            )
        })?;
    }
    let chosen = args
        .method
        .or(input.keys.as_ref().map(|k| k.method))
        .unwrap_or(FillMethod::Cubic);
    let (keys, fps, name) = run_keys(args, &input)?;
    let frames = args.frames.unwrap_or(keys.frames());
    let needed = methods_needed(&keys, chosen);
    let learned = if needed.contains(&FillMethod::Pcmrl) {
        Some(load_learned(args, &motion.skeleton)?)
    } else {
        None
    };
    let learned = learned.map(|model| std::sync::Arc::new(Reported::new(model)));
    let mixed = Mixed::new(chosen, learned.clone(), &needed);
    let method = args
        .contacts
        .wrap(Box::new(mixed), &motion.skeleton, body_map, frames)?;
    let clip = method.fill(&motion.skeleton, &keys, frames, fps)?;
    if let Some(learned) = &learned {
        print_floor(learned);
    }
    save_motion(&args.output, &motion.skeleton, &clip, &name, Some(motion))?;
    eprintln!(
        "{} keys, {} frames at {} fps filled by {} → {}",
        keys.len(),
        clip.frames(),
        inbetween_core::clip::fmt_fps(fps),
        method.name(),
        args.output.display()
    );
    Ok(())
}

/// The PC-MRL model: `--model`'s, else the first store's for this skeleton, with the
/// arguments' mirror averaging, cubic share and floor.
fn load_learned(
    args: &InterpolateArgs,
    skeleton: &Skeleton,
) -> anyhow::Result<inbetween_learn::stage2::Pcmrl> {
    let dir = match &args.model {
        Some(dir) => dir.clone(),
        None => {
            let stores = inbetween_learn::stage2::store::stores();
            inbetween_learn::stage2::store::find_model(skeleton, &stores)
                .with_context(|| {
                    format!(
                        "pcmrl (--method or a key's method_to_next): no model for this skeleton in {stores:?} \
                         (give --model DIR, or train one with `inbetween train all`)"
                    )
                })?
                .dir
        }
    };
    let model = inbetween_learn::stage2::Pcmrl::load_on(&dir, &args.device.device()?)?
        .with_mirror_average(!args.no_mirror_average)
        .with_cubic_share(
            args.cubic_share
                .clone()
                .unwrap_or_else(inbetween_learn::recipe::cubic_share),
        );
    // The model folder's floors unless others are given.
    let model = match args.floor_at_cubic {
        Some(floor) => model.with_floor(floor),
        None => model,
    };
    Ok(match args.doubt_floor {
        Some(floor) => model.with_doubt_floor(floor),
        None => model,
    })
}

/// The keys to fill, their frame rate and the output's name: from `--keys`, else the input's
/// own, else the input's clip keyed `--every` N frames.
fn run_keys(
    args: &InterpolateArgs,
    input: &super::input::Input,
) -> anyhow::Result<(Keyframes, f32, String)> {
    let motion = &input.motion;
    if let Some(path) = &args.keys {
        let file = read_keys(path, &motion.skeleton)?;
        return Ok((file.keys, file.fps, "interpolated".to_string()));
    }
    if let (None, Some(own)) = (args.every, &input.keys) {
        return Ok((own.keys.clone(), own.fps, "interpolated".to_string()));
    }
    let every = args.every.with_context(|| {
        format!(
            "{} has no keys of its own: give --keys FILE or --every N",
            args.skeleton_or_clip.display()
        )
    })?;
    let named = motion
        .selected_clip(args.load.animation.as_deref())
        .with_context(|| {
            format!(
                "--every needs motion in {}",
                args.skeleton_or_clip.display()
            )
        })?;
    let mut clip = named.clip.clone();
    if let Some(fps) = args.resample {
        anyhow::ensure!(
            fps.is_finite() && fps > 0.0,
            "--resample {fps}: expected > 0"
        );
        clip = clip.resampled(fps)?;
    }
    if let Some(w) = &args.window {
        anyhow::ensure!(w.len() == 2, "--window: expected START,LEN");
        clip = clip
            .window(w[0], w[1])
            .with_context(|| format!("--window {},{}", w[0], w[1]))?;
    }
    let frames = key_frames_every(every, clip.frames())?;
    Ok((
        Keyframes::from_clip(&clip, &frames)?,
        clip.fps(),
        format!("{} (keyed every {every})", named.name),
    ))
}

/// The learned model as [`fill_mixed`] runs it, keeping its report on each interval of the fill
/// it made, so that the floors' line needs no second fill.
struct Reported {
    model: inbetween_learn::stage2::Pcmrl,
    reports: std::sync::Mutex<Vec<inbetween_learn::stage2::IntervalReport>>,
}

impl Reported {
    fn new(model: inbetween_learn::stage2::Pcmrl) -> Self {
        Self {
            model,
            reports: std::sync::Mutex::default(),
        }
    }
}

impl Interpolator for Reported {
    fn name(&self) -> &str {
        self.model.name()
    }

    fn fill(
        &self,
        skeleton: &Skeleton,
        keys: &Keyframes,
        frames: usize,
        fps: f32,
    ) -> Result<Clip, InterpError> {
        let (clip, reports) = self.model.fill_reported(skeleton, keys, frames, fps)?;
        *self
            .reports
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner) = reports;
        Ok(clip)
    }
}

/// How much of the learned fill the floors at cubic (by familiarity and by doubt) moved toward
/// cubic, said once, from the model's report on the fill it made.
fn print_floor(learned: &Reported) {
    let model = &learned.model;
    if !model.has_floor() {
        if model.floor.is_some() {
            eprintln!(
                "{}: the model keeps no sample of its training motion, so no interval moves toward cubic for it (`train all --resume` with the model's sources adds one)",
                model.dir.display()
            );
        }
        return;
    }
    let reports = learned
        .reports
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let moved = reports.iter().filter(|r| r.floor_share > 0.0).count();
    let most = |of: fn(&inbetween_learn::stage2::IntervalReport) -> Option<f32>| {
        reports
            .iter()
            .filter_map(of)
            .fold(None, |m: Option<f32>, x| Some(m.map_or(x, |m| m.max(x))))
    };
    let mut why = Vec::new();
    if let (Some(floor), Some(u)) = (model.floor, most(|r| r.unlikeness)) {
        why.push(format!(
            "keys unlike the training motion: unlikeness up to {u:.2}, the floor {floor}"
        ));
    }
    if let (Some(floor), Some(d)) = (model.doubt_floor, most(|r| r.doubt)) {
        why.push(format!(
            "the keys at their ends, held out, predicted worse than cubic predicts them: doubt up to {d:.2}, the floor {floor}"
        ));
    }
    eprintln!(
        "PC-MRL's floors at cubic: {moved} of {} intervals moved toward cubic ({})",
        reports.len(),
        why.join("; ")
    );
}

/// `--contacts`: none, auto, or a contacts file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ContactsArg {
    None,
    Auto,
    File(PathBuf),
}

impl std::str::FromStr for ContactsArg {
    type Err = std::convert::Infallible;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s.trim() {
            t if t.eq_ignore_ascii_case("none") => Self::None,
            t if t.eq_ignore_ascii_case("auto") => Self::Auto,
            t => Self::File(PathBuf::from(t)),
        })
    }
}

impl ContactsArg {
    /// `method`, followed by the contact pass unless `none`. A file is read and checked here
    /// (its skeleton, joints and frame ranges) so that a bad one fails before any filling.
    pub fn wrap(
        &self,
        method: Box<dyn Interpolator>,
        skeleton: &Skeleton,
        body_map: Option<BodyMap>,
        frames: usize,
    ) -> anyhow::Result<Box<dyn Interpolator>> {
        match self {
            Self::None => Ok(method),
            Self::Auto => Ok(Box::new(
                WithContacts::new(method.into()).with_body_map(body_map),
            )),
            Self::File(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("reading the contacts file {}", path.display()))?;
                let file: ContactsFile = serde_json::from_str(&text)
                    .with_context(|| format!("{} is not a contacts file", path.display()))?;
                let anatomy = match &body_map {
                    Some(map) => Anatomy::from_body_map(skeleton, map)?,
                    None => Anatomy::analyse(skeleton)?,
                };
                let ranges = file
                    .ranges(skeleton, &anatomy, frames)
                    .with_context(|| format!("the contacts in {}", path.display()))?;
                Ok(Box::new(
                    WithContacts::new(method.into())
                        .with_body_map(body_map)
                        .with_source(ContactSource::Pins(ranges))?
                        .with_blend_frames(file.blend_frames),
                ))
            }
        }
    }
}

/// The fill of `keys` with a method per interval ([`fill_mixed`]): the chosen method where a key
/// names none, the learned model where one is asked for.
struct Mixed {
    chosen: FillMethod,
    learned: Option<std::sync::Arc<Reported>>,
    name: String,
}

impl Mixed {
    /// The fill by `chosen` and `learned`, named after the `needed` methods (the model by its
    /// own name).
    fn new(
        chosen: FillMethod,
        learned: Option<std::sync::Arc<Reported>>,
        needed: &[FillMethod],
    ) -> Self {
        let names: Vec<String> = needed
            .iter()
            .map(|&m| match (m, &learned) {
                (FillMethod::Pcmrl, Some(model)) => model.name().to_string(),
                _ => m.name().to_string(),
            })
            .collect();
        Self {
            chosen,
            learned,
            name: names.join(" + "),
        }
    }
}

impl Interpolator for Mixed {
    fn name(&self) -> &str {
        &self.name
    }

    fn fill(
        &self,
        skeleton: &Skeleton,
        keys: &Keyframes,
        frames: usize,
        fps: f32,
    ) -> Result<Clip, InterpError> {
        let learned = self.learned.as_deref().map(|m| m as &dyn Interpolator);
        fill_mixed(skeleton, keys, frames, fps, self.chosen, |m| {
            m.interpolator().or(learned.filter(|_| m.is_learned()))
        })
    }
}
