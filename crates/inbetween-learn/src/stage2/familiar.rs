//! How familiar a keyed interval is to a model's training motion, and the floor at cubic that
//! follows from it (beyond the paper).
//!
//! A learned fill is only as good as its training motion is like the keys it is given: on motion
//! unlike it (a dance after locomotion) it can be worse than the cubic spline. Each model keeps a
//! sample of the intervals it was trained on as feature vectors ([`FAMILIAR_FILE`]). At inference
//! each interval between two keys gets an **unlikeness**: the mean distance of its features to
//! their `k` nearest training intervals, divided by the median of the same distance for training
//! intervals held out of the sample (so about 1 on motion like the training motion, whatever the
//! skeleton's size). [`FloorAtCubic`] turns it into a share of the cubic fill: none up to
//! `from`, all of it from `to`, linear between.
//!
//! An interval's features, in the frame of its first key (the root at the origin, turned about
//! +Y so that the first valid joint faces +Z), in metres: every valid joint's position relative
//! to the root at both keys, the root's move from the first key to the second, the root's height
//! at both, the facing at the second key (half a metre long), and a quarter metre per doubling of
//! the interval's length.

use std::path::Path;

use glam::{Quat, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::window::TargetMotionSet;
pub use crate::checkpoint::FamiliarError;
use crate::geometry::Rig;
use inbetween_core::kinematics::GlobalMotion;

/// The file in a stage-II model folder that holds its training intervals' features.
pub const FAMILIAR_FILE: &str = "familiar.bin";
/// The first bytes of [`FAMILIAR_FILE`] (the format's version).
const MAGIC: &[u8; 8] = b"IBFAM01\0";
/// Training intervals kept with a model.
pub const REFERENCE_INTERVALS: usize = 2048;
/// Training intervals held out to scale the distances.
const HELD_OUT_INTERVALS: usize = 512;
/// Neighbours averaged.
const NEIGHBOURS: usize = 8;
/// The most intervals a file may hold (a hostile file is refused before it is read whole).
const MAX_INTERVALS: usize = 1 << 20;

/// Feature width for a rig of `valid` joints.
#[must_use]
pub fn feature_width(valid: usize) -> usize {
    6 * valid + 8
}

/// The features of the interval between keys at frames `a < b` of `global` (motion of the rig's
/// skeleton), as the module doc describes.
#[must_use]
pub fn interval_features(rig: &Rig, global: &GlobalMotion, a: usize, b: usize) -> Vec<f32> {
    let n = global.num_joints;
    let first = rig.valid.first().copied().unwrap_or(0);
    let root = |t: usize| global.pos[t * n];
    let facing = |t: usize| global.rot[t * n + first] * Vec3::Z;
    let forward = facing(a);
    let heading = Quat::from_rotation_y(-forward.x.atan2(forward.z));
    let mut out = Vec::with_capacity(feature_width(rig.valid.len()));
    for t in [a, b] {
        for &j in &rig.valid {
            out.extend((heading * (global.pos[t * n + j] - root(t))).to_array());
        }
    }
    out.extend((heading * (root(b) - root(a))).to_array());
    out.extend([root(a).y, root(b).y]);
    let later = heading * facing(b);
    let flat = Vec3::new(later.x, 0.0, later.z).normalize_or_zero() * 0.5;
    out.extend([flat.x, flat.z]);
    out.push(0.25 * ((b - a).max(1) as f32).log2());
    out
}

/// A sample of a model's training intervals and the scale of their distances.
#[derive(Clone, Debug, PartialEq)]
pub struct Familiarity {
    dims: usize,
    neighbours: usize,
    /// Median distance of held-out training intervals to their neighbours in `refs`.
    scale: f32,
    /// `count × dims`.
    refs: Vec<f32>,
}

impl Familiarity {
    /// Samples intervals from the training motion as training draws them (a random window, its
    /// keys by `keys`, one interval between two of them), keeps [`REFERENCE_INTERVALS`] and
    /// scales by [`HELD_OUT_INTERVALS`] more. `keys` draws a window's key mask of `frames`
    /// frames (stage II's own key draw).
    pub fn build(
        set: &TargetMotionSet,
        rig: &Rig,
        frames: usize,
        seed: u64,
        mut keys: impl FnMut(usize, &mut ChaCha8Rng) -> Vec<bool>,
    ) -> Result<Self, FamiliarError> {
        let dims = feature_width(rig.valid.len());
        let starts = |c: &GlobalMotion| (c.frames() + 1).saturating_sub(frames);
        let total: usize = set.clips.iter().map(|c| starts(&c.1)).sum();
        if total == 0 || frames < 2 {
            return Err(FamiliarError::Empty("the training motion".into()));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut sample = |rng: &mut ChaCha8Rng| {
            let mut r = rng.random_range(0..total);
            let (clip, start) = set
                .clips
                .iter()
                .find_map(|c| {
                    let s = starts(&c.1);
                    if r < s {
                        Some((&c.1, r))
                    } else {
                        r -= s;
                        None
                    }
                })
                .expect("r < total");
            let mask = keys(frames, rng);
            let key_frames: Vec<usize> = (0..frames).filter(|&t| mask[t]).collect();
            let i = rng.random_range(0..key_frames.len().saturating_sub(1).max(1));
            let (a, b) = (key_frames[i], key_frames[(i + 1).min(key_frames.len() - 1)]);
            let b = if b > a { b } else { (a + 1).min(frames - 1) };
            interval_features(rig, clip, start + a, start + b)
        };
        let refs: Vec<f32> = (0..REFERENCE_INTERVALS)
            .flat_map(|_| sample(&mut rng))
            .collect();
        let mut family = Self {
            dims,
            neighbours: NEIGHBOURS,
            scale: 1.0,
            refs,
        };
        let mut held: Vec<f32> = (0..HELD_OUT_INTERVALS)
            .map(|_| family.distance(&sample(&mut rng)))
            .collect();
        held.sort_by(f32::total_cmp);
        family.scale = held[held.len() / 2].max(1e-6);
        Ok(family)
    }

    /// Mean distance of `features` to their nearest training intervals (unscaled).
    fn distance(&self, features: &[f32]) -> f32 {
        let k = self.neighbours.min(self.count()).max(1);
        let mut best = vec![f32::INFINITY; k];
        for r in self.refs.chunks_exact(self.dims) {
            let d: f32 = r.iter().zip(features).map(|(x, y)| (x - y) * (x - y)).sum();
            if d < best[k - 1] {
                let at = best.partition_point(|&b| b <= d);
                best.insert(at, d);
                best.pop();
            }
        }
        best.iter().map(|d| d.sqrt()).sum::<f32>() / k as f32
    }

    /// How unlike the training motion an interval's features are: about 1 for training motion,
    /// more the further away.
    #[must_use]
    pub fn unlikeness(&self, features: &[f32]) -> f32 {
        self.distance(features) / self.scale
    }

    #[must_use]
    pub fn count(&self) -> usize {
        self.refs.len() / self.dims.max(1)
    }

    #[must_use]
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// Writes [`FAMILIAR_FILE`] into a model folder.
    pub fn save(&self, dir: &Path) -> Result<(), FamiliarError> {
        let path = dir.join(FAMILIAR_FILE);
        let mut bytes = Vec::with_capacity(24 + self.refs.len() * 4);
        bytes.extend_from_slice(MAGIC);
        for x in [self.dims, self.neighbours, self.count()] {
            bytes.extend_from_slice(&(x as u32).to_le_bytes());
        }
        bytes.extend_from_slice(&self.scale.to_le_bytes());
        for x in &self.refs {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
        std::fs::write(&path, bytes).map_err(|why| FamiliarError::Io {
            path: path.display().to_string(),
            why,
        })
    }

    /// Reads a model folder's [`FAMILIAR_FILE`] for a rig of `valid` joints; `None` where the
    /// folder has none (a model trained before it existed).
    pub fn load(dir: &Path, valid: usize) -> Result<Option<Self>, FamiliarError> {
        let path = dir.join(FAMILIAR_FILE);
        let name = path.display().to_string();
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(why) => return Err(FamiliarError::Io { path: name, why }),
        };
        Self::from_bytes(&bytes, &name, valid).map(Some)
    }

    fn from_bytes(bytes: &[u8], name: &str, valid: usize) -> Result<Self, FamiliarError> {
        let format = || FamiliarError::Format(name.to_string());
        if bytes.len() < 24 || &bytes[..8] != MAGIC {
            return Err(format());
        }
        let word = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().expect("4 bytes"));
        let (dims, neighbours, count) = (word(8) as usize, word(12) as usize, word(16) as usize);
        let scale = f32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes"));
        let expected = feature_width(valid);
        if dims != expected {
            return Err(FamiliarError::Width {
                path: name.to_string(),
                found: dims,
                expected,
            });
        }
        if count == 0 {
            return Err(FamiliarError::Empty(name.to_string()));
        }
        if count > MAX_INTERVALS
            || neighbours == 0
            || !(scale.is_finite() && scale > 0.0)
            || bytes.len() != 24 + count * dims * 4
        {
            return Err(format());
        }
        let refs: Vec<f32> = bytes[24..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect();
        if refs.iter().any(|x| !x.is_finite()) {
            return Err(format());
        }
        Ok(Self {
            dims,
            neighbours,
            scale,
            refs,
        })
    }
}

/// How far an interval's in-betweens move toward the cubic fill as its keys grow unlike the
/// training motion: none up to unlikeness `from`, all the way from `to`, linear between.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloorAtCubic {
    pub from: f32,
    pub to: f32,
}

impl FloorAtCubic {
    /// The share of the cubic fill at `unlikeness`.
    #[must_use]
    pub fn share(&self, unlikeness: f32) -> f32 {
        if unlikeness <= self.from {
            0.0
        } else if unlikeness >= self.to {
            1.0
        } else {
            (unlikeness - self.from) / (self.to - self.from)
        }
    }
}

impl std::fmt::Display for FloorAtCubic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.from, self.to)
    }
}

/// Saved as its `FROM:TO` text, and checked as `--floor-at-cubic` is when read.
impl serde::Serialize for FloorAtCubic {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for FloorAtCubic {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

impl std::str::FromStr for FloorAtCubic {
    type Err = String;

    /// `FROM:TO`, `0 ≤ FROM < TO`.
    fn from_str(text: &str) -> Result<Self, String> {
        let bad = || format!("{text}: expected FROM:TO (unlikeness, 0 ≤ FROM < TO), e.g. 1.5:3");
        let (a, b) = text.split_once(':').ok_or_else(bad)?;
        let (from, to): (f32, f32) = (
            a.trim().parse().map_err(|_| bad())?,
            b.trim().parse().map_err(|_| bad())?,
        );
        if from.is_finite() && to.is_finite() && from >= 0.0 && from < to {
            Ok(Self { from, to })
        } else {
            Err(bad())
        }
    }
}

impl FloorAtCubic {
    /// A floor as the command line and a model folder name it: `FROM:TO`, or `off` (`None`).
    pub fn parse_setting(text: &str) -> Result<Option<Self>, String> {
        if text.trim() == "off" {
            Ok(None)
        } else {
            text.parse().map(Some)
        }
    }
}

/// A floor a model folder may record in its `model.json` (`"off"` or `"FROM:TO"`; absent: the
/// field is `None`), for `#[serde(with)]` on an `Option<Option<FloorAtCubic>>`.
pub mod setting {
    use super::FloorAtCubic;
    use serde::Deserialize;

    pub fn serialize<S: serde::Serializer>(
        floor: &Option<Option<FloorAtCubic>>,
        s: S,
    ) -> Result<S::Ok, S::Error> {
        match floor {
            None => s.serialize_none(),
            Some(None) => s.serialize_str("off"),
            Some(Some(floor)) => s.collect_str(floor),
        }
    }

    pub fn deserialize<'de, D: serde::Deserializer<'de>>(
        d: D,
    ) -> Result<Option<Option<FloorAtCubic>>, D::Error> {
        let text = String::deserialize(d)?;
        FloorAtCubic::parse_setting(&text)
            .map(Some)
            .map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stage2::window::spaced_keys;

    fn set_of(skeleton: &inbetween_core::Skeleton, speed: f32) -> TargetMotionSet {
        use inbetween_core::Pose;
        let n = skeleton.len();
        let poses: Vec<Pose> = (0..200u16)
            .map(|t| {
                let x = f32::from(t) / 30.0;
                Pose {
                    root_pos: Vec3::new(0.0, 0.9, x * speed),
                    rot_local: (0..n)
                        .map(|j| Quat::from_rotation_x(0.4 * (x * 6.0 + j as f32).sin()))
                        .collect(),
                }
            })
            .collect();
        let clip = inbetween_core::Clip::from_poses(&poses, n, 30.0).expect("clip");
        TargetMotionSet {
            clips: vec![(
                "walk".into(),
                inbetween_core::kinematics::fk_clip(skeleton, &clip),
            )],
        }
    }

    fn rig() -> (Rig, inbetween_core::Skeleton) {
        let skeleton = inbetween_core::fixtures::test_humanoid();
        let anatomy = inbetween_core::Anatomy::analyse(&skeleton).expect("anatomy");
        (Rig::new(&skeleton, &anatomy), skeleton)
    }

    #[test]
    fn training_motion_reads_about_one_and_other_motion_further() {
        let (rig, skeleton) = rig();
        let set = set_of(&skeleton, 1.4);
        let family =
            Familiarity::build(&set, &rig, 64, 3, |f, _| spaced_keys(f, 8)).expect("familiarity");
        assert_eq!(family.dims(), feature_width(rig.valid.len()));
        let same = interval_features(&rig, &set.clips[0].1, 40, 48);
        let u_same = family.unlikeness(&same);
        assert!(u_same < 1.5, "training motion: {u_same}");
        // Running three times as fast, with the arms swinging elsewhere.
        let other = set_of(&skeleton, 6.0);
        let far = interval_features(&rig, &other.clips[0].1, 40, 48);
        let u_far = family.unlikeness(&far);
        assert!(u_far > 2.0 * u_same, "unlike motion: {u_far} vs {u_same}");
    }

    #[test]
    fn a_saved_sample_loads_the_same_and_a_broken_one_is_refused() {
        let (rig, skeleton) = rig();
        let set = set_of(&skeleton, 1.4);
        let family =
            Familiarity::build(&set, &rig, 64, 3, |f, _| spaced_keys(f, 8)).expect("familiarity");
        let dir = std::env::temp_dir().join(format!("inbetween-familiar-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        family.save(&dir).expect("save");
        let v = rig.valid.len();
        assert_eq!(Familiarity::load(&dir, v).expect("load"), Some(family));
        assert!(matches!(
            Familiarity::load(&dir, v + 1),
            Err(FamiliarError::Width { .. })
        ));
        let path = dir.join(FAMILIAR_FILE);
        let mut bytes = std::fs::read(&path).expect("read");
        bytes.truncate(bytes.len() - 3);
        std::fs::write(&path, &bytes).expect("write");
        assert!(matches!(
            Familiarity::load(&dir, v),
            Err(FamiliarError::Format(_))
        ));
        std::fs::remove_dir_all(&dir).ok();
        assert_eq!(Familiarity::load(&dir, v).expect("no file"), None);
    }

    #[test]
    fn the_floor_is_none_then_linear_then_whole() {
        let floor: FloorAtCubic = "1.5:3".parse().expect("valid");
        assert_eq!(floor.share(1.0), 0.0);
        assert!((floor.share(2.25) - 0.5).abs() < 1e-6);
        assert_eq!(floor.share(9.0), 1.0);
        assert!("3:1.5".parse::<FloorAtCubic>().is_err());
        assert!("x".parse::<FloorAtCubic>().is_err());
    }
}
