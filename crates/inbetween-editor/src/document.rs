//! The open document and the one place that changes it.
//!
//! Panels read a `&Document` and push [`EditCommand`]s; [`Document::apply`] carries them out.
//! That is where undo/redo snapshots are taken, where a change to the keys bumps the
//! [`Document::revision`] (which marks the in-betweens stale and makes the app ask the fill
//! worker for a new fill), and where failures become a message for the user instead of a panic.

use std::path::PathBuf;
use std::sync::Arc;

use glam::{Quat, Vec3};

use super::backend::{
    Anatomy, CharacterMesh, Clip, FillMethod, GlobalMotion, Keyframes, Pcmrl, Pose, Skeleton,
    model_store,
};
use super::fill::FillResult;
pub use crate::dopesheet::{CopiedKeys, KeyPart};
use crate::dopesheet::{delete_parts, retime};
pub use inbetween_core::body_map::BodyMap;
use inbetween_core::contacts::pinned_joint;
pub use inbetween_core::contacts::{ContactRange, ContactThresholds};
pub use inbetween_core::interp::KeyKind;
use inbetween_core::kinematics::global_to_local;
pub use inbetween_core::mirror::PoseMirror;
use inbetween_core::mirror::mirror_pose;
use inbetween_io::character::Character;

/// Each document's revisions start in a range of their own, so that a fill answered for an
/// earlier document (still on the worker when another file was opened) is never taken as this
/// document's.
fn first_revision() -> u64 {
    static NEXT_DOCUMENT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    (NEXT_DOCUMENT.fetch_add(1, std::sync::atomic::Ordering::Relaxed) << 32) + 1
}

/// Most undo steps kept.
const UNDO_LIMIT: usize = 200;

/// The point cloud overlay's settings (METHOD §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointCloudSettings {
    pub visible: bool,
    pub sigma_m: f32,
    pub num_points: usize,
    pub seed: u64,
    /// Frames of trail behind each point (0: none).
    pub trail_frames: usize,
    /// Colour the points by joint instead of by body group.
    pub by_joint: bool,
}

impl Default for PointCloudSettings {
    fn default() -> Self {
        Self {
            visible: false,
            sigma_m: 0.05,
            num_points: 1024,
            seed: 1,
            trail_frames: 6,
            by_joint: false,
        }
    }
}

/// The learned in-betweener for the open skeleton, or why there is none.
#[derive(Clone)]
pub enum ModelStatus {
    Ready {
        model: Arc<Pcmrl>,
        /// One line for the status bar: what it was trained for and on.
        summary: String,
    },
    Missing(String),
    /// Being looked up and loaded on the fill worker.
    Loading,
}

impl std::fmt::Debug for ModelStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Ready { summary, .. } => write!(f, "Ready({summary})"),
            Self::Missing(why) => write!(f, "Missing({why})"),
            Self::Loading => write!(f, "Loading"),
        }
    }
}

impl ModelStatus {
    /// Looks for a model of `skeleton` in the model stores and loads it.
    #[must_use]
    pub fn find(skeleton: &Skeleton) -> Self {
        Self::find_in(skeleton, &model_store::stores())
    }

    #[must_use]
    pub fn find_in(skeleton: &Skeleton, stores: &[PathBuf]) -> Self {
        let Some(found) = model_store::find_model(skeleton, stores) else {
            return Self::Missing(
                "no PC-MRL model for this skeleton yet: Adapt to this character trains one".into(),
            );
        };
        match Pcmrl::load(&found.dir).map(Pcmrl::for_live_fill) {
            Ok(model) => {
                let m = &found.meta;
                let data: Vec<&str> = m
                    .run
                    .sources
                    .iter()
                    .map(|s| s.rsplit('/').find(|p| !p.is_empty()).unwrap_or(s))
                    .collect();
                let ensemble = if model.members().is_empty() {
                    String::new()
                } else {
                    let presets: Vec<&str> = model
                        .members()
                        .iter()
                        .map(|x| x.config().preset.as_str())
                        .collect();
                    format!(" with {}", presets.join(", "))
                };
                let summary = format!(
                    "PC-MRL {}{ensemble} · {} steps · trained for {} ({} joints{}) on {}",
                    m.config.preset,
                    m.run.step,
                    m.run.target_fingerprint,
                    m.run.target_skeleton.joints.len(),
                    if found.exact {
                        ""
                    } else {
                        ", other bone lengths"
                    },
                    data.join(", ")
                );
                Self::Ready {
                    model: Arc::new(model),
                    summary,
                }
            }
            Err(e) => Self::Missing(format!(
                "the PC-MRL model in {} could not be read: {e}",
                found.dir.display()
            )),
        }
    }

    #[must_use]
    pub fn model(&self) -> Option<&Arc<Pcmrl>> {
        match self {
            Self::Ready { model, .. } => Some(model),
            Self::Missing(_) | Self::Loading => None,
        }
    }
}

/// How the character is drawn when it has a mesh.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CharacterDisplay {
    Bones,
    Mesh,
    /// The mesh see-through, the bones inside.
    #[default]
    Both,
}

impl CharacterDisplay {
    pub const ALL: [Self; 3] = [Self::Mesh, Self::Bones, Self::Both];

    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::Bones => "Bones",
            Self::Mesh => "Mesh",
            Self::Both => "Mesh + bones",
        }
    }

    #[must_use]
    pub fn draws_bones(self) -> bool {
        self != Self::Mesh
    }
}

/// What the right half of the A/B view shows next to the fill.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CompareWith {
    Lerp,
    GroundTruth,
}

impl CompareWith {
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::Lerp => "LERP",
            Self::GroundTruth => "ground truth",
        }
    }
}

/// What the user is looking at: not part of the undo history.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// The frame on screen.
    pub playhead: usize,
    /// Fractional frame while playing.
    pub play_pos_frames: f64,
    pub playing: bool,
    pub looping: bool,
    /// Playback speed multiplier.
    pub speed: f32,
    /// Play only these frames (in and out, inclusive); `None`: the whole clip.
    pub play_range: Option<(usize, usize)>,
    pub selected_key: Option<usize>,
    pub selected_joint: Option<usize>,
    pub point_cloud: PointCloudSettings,
    /// Draw the ground truth (when there is one) as a ghost.
    pub show_ground_truth: bool,
    /// Onion skin: ghosts of the keys before and after the playhead.
    pub onion_skin: bool,
    /// Onion skin of the in-betweens too: a ghost every this many frames between those keys
    /// (0: none).
    pub onion_every: usize,
    /// A/B: LERP on the same keys overlaid on the fill.
    pub compare_lerp: bool,
    /// A/B side by side: the fill on the left, this on the right, one camera.
    pub side_by_side: Option<CompareWith>,
    /// Mesh, bones or both (for characters with a mesh).
    pub display: CharacterDisplay,
    /// The path of the selected joint over the whole clip.
    pub motion_trail: bool,
    /// The key pose copied with Ctrl+C, pasted at the playhead with Ctrl+V.
    pub clipboard: Option<Pose>,
    /// Keys copied in the dope sheet.
    pub copied_keys: Option<CopiedKeys>,
    /// Ctrl+V pastes keys (copied last) rather than a pose.
    pub paste_keys_next: bool,
}

impl Default for View {
    fn default() -> Self {
        Self {
            playhead: 0,
            play_pos_frames: 0.0,
            playing: false,
            looping: true,
            speed: 1.0,
            play_range: None,
            selected_key: None,
            selected_joint: None,
            point_cloud: PointCloudSettings::default(),
            show_ground_truth: true,
            onion_skin: true,
            onion_every: 0,
            compare_lerp: false,
            side_by_side: None,
            display: CharacterDisplay::default(),
            motion_trail: true,
            clipboard: None,
            copied_keys: None,
            paste_keys_next: false,
        }
    }
}

/// The latest in-betweens and how they were made.
#[derive(Clone, Debug, Default)]
pub struct Fill {
    pub clip: Option<Arc<Clip>>,
    /// FK of `clip`, every frame.
    pub global: Option<Arc<GlobalMotion>>,
    /// The document revision this fill was made from.
    pub revision: u64,
    /// `None` until the first fill comes back.
    pub method: Option<FillMethod>,
    pub last_fill_secs: Option<f32>,
    pub error: Option<String>,
    /// Mean joint position error of each frame against the ground truth, metres (when the
    /// document has one of the same length).
    pub frame_errors_m: Option<Arc<Vec<f32>>>,
    /// FK of LERP on the same keys (for the A/B overlay; `None` when the fill is LERP).
    pub lerp_global: Option<Arc<GlobalMotion>>,
    /// The contact ranges the fill held (pinned and detected), for the pin rows.
    pub contacts: Arc<Vec<ContactRange>>,
}

/// How the fill keeps hands and feet planted: a contact pass after the interpolator holds each
/// pinned range and, with `auto`, each range where a foot of the fill is near the ground and slow.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Contacts {
    /// Detect planted feet on the fill and hold them.
    pub auto: bool,
    pub thresholds: ContactThresholds,
    /// Ranges pinned by hand (end effectors only), sorted by joint then frame.
    pub pins: Vec<ContactRange>,
}

impl Default for Contacts {
    fn default() -> Self {
        Self {
            auto: true,
            thresholds: ContactThresholds::default(),
            pins: Vec::new(),
        }
    }
}

impl Contacts {
    /// Whether the fill runs a contact pass at all.
    #[must_use]
    pub fn active(&self) -> bool {
        self.auto || !self.pins.is_empty()
    }
}

/// Mean over joints of the distance between `fill` and `truth`, per frame; `None` when their
/// frames or joints differ.
#[must_use]
pub fn frame_errors(truth: &GlobalMotion, fill: &GlobalMotion) -> Option<Vec<f32>> {
    if truth.num_joints != fill.num_joints
        || truth.frames() != fill.frames()
        || truth.num_joints == 0
    {
        return None;
    }
    let n = truth.num_joints as f32;
    Some(
        (0..truth.frames())
            .map(|t| {
                truth
                    .frame_pos(t)
                    .iter()
                    .zip(fill.frame_pos(t))
                    .map(|(a, b)| a.distance(*b))
                    .sum::<f32>()
                    / n
            })
            .collect(),
    )
}

/// A message shown to the user until dismissed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Message {
    pub is_error: bool,
    pub text: String,
}

/// Every change to the document or the view.
#[derive(Clone, Debug)]
#[must_use]
pub enum EditCommand {
    /// Key the pose on screen at the playhead (replacing a key already there).
    AddKeyAtPlayhead,
    DeleteKey {
        frame: usize,
    },
    /// Remove the key at `frame`, or key it: from the ground truth when there is one (imported
    /// motion as the source of keys), else the pose on screen.
    ToggleKey {
        frame: usize,
    },
    /// Move a key to a free frame; the selection follows it.
    MoveKey {
        from: usize,
        to: usize,
    },
    SetFrames(usize),
    SetFps(f32),
    /// Everything until the matching `EndGroup` is one undo step (a drag).
    BeginGroup,
    EndGroup,
    Undo,
    Redo,
    SetInterpolator(FillMethod),
    SelectKey(Option<usize>),
    SelectJoint(Option<usize>),
    SetPlayhead(usize),
    /// Step the playhead by whole frames (stops playback).
    Step(i64),
    SetPlaying(bool),
    SetLooping(bool),
    /// Play between these frames (in, out), or the whole clip.
    SetPlayRange(Option<(usize, usize)>),
    SetSpeed(f32),
    /// Advance playback by wall-clock time.
    Tick {
        dt_secs: f32,
    },
    SetPointCloud(PointCloudSettings),
    /// Show or hide the ground-truth ghost.
    SetShowGroundTruth(bool),
    /// Show or hide the onion skin (previous and next key).
    SetOnionSkin(bool),
    /// Onion-skin every Nth in-between (0: none).
    SetOnionEvery(usize),
    /// Overlay LERP on the same keys (A/B).
    SetCompareLerp(bool),
    /// A/B side by side with LERP or the ground truth, or off.
    SetSideBySide(Option<CompareWith>),
    SetDisplay(CharacterDisplay),
    /// Show or hide the selected joint's motion trail.
    SetMotionTrail(bool),
    /// Pose one joint at the playhead: its local rotation, and for the root its position too.
    /// The key there is updated, or made from the pose on screen.
    PoseJoint {
        joint: usize,
        rot_local: Quat,
        root_pos: Option<Vec3>,
    },
    /// Key some joints of the pose on screen at the playhead (`None`: the whole pose), merged
    /// into a key there.
    KeyJoints(Option<Vec<usize>>),
    /// Move parts of keys to new frames (the dope sheet's move and retime): one undo step.
    RetimeKeys {
        label: &'static str,
        moves: Vec<(KeyPart, usize)>,
    },
    /// Delete parts of keys.
    DeleteKeys(Vec<KeyPart>),
    /// Copy parts of keys (the dope sheet's Ctrl+C).
    CopyKeys(Vec<KeyPart>),
    /// Paste copied keys with the first at the playhead.
    PasteKeys,
    /// Key or breakdown.
    SetKeyKind {
        frames: Vec<usize>,
        kind: KeyKind,
    },
    /// The fill method of the interval from the key at `frame` to the next (`None`: the clip's).
    SetIntervalMethod {
        frame: usize,
        method: Option<FillMethod>,
    },
    /// Change one joint of the key at `frame` (the graph view): its local rotation, and for the
    /// root its position too.
    SetKeyJoint {
        frame: usize,
        joint: usize,
        rot_local: Quat,
        root_pos: Option<Vec3>,
    },
    /// Key `pose` at the playhead (an IK drag: every joint at once).
    SetPose {
        label: &'static str,
        pose: Pose,
    },
    /// Mirror the pose at the playhead (keying it): the selected joint and the bones below it
    /// when `selected_only`, else the whole pose.
    MirrorPose {
        mode: PoseMirror,
        selected_only: bool,
    },
    /// Read the skeleton with this body map (its roles), or go back to the guess.
    SetBodyMap(Option<Box<BodyMap>>),
    /// Detect planted feet on the fill and hold them, or not.
    SetContactAuto(bool),
    /// The height and speed under which a foot counts as planted.
    SetContactThresholds(ContactThresholds),
    /// Pin a hand or foot over a frame range (merged with pins it overlaps).
    AddPin(ContactRange),
    /// Remove the pin of `joint` that covers `frame`.
    RemovePin {
        joint: usize,
        frame: usize,
    },
    /// Copy the selected key's pose (or the pose on screen).
    CopyPose,
    /// Key the copied pose at the playhead.
    PastePose,
    FillFinished(Box<FillResult>),
    ShowMessage(Message),
    DismissMessage,
}

/// What undo restores.
#[derive(Clone, Debug)]
struct Snapshot {
    label: &'static str,
    keys: Keyframes,
    fps: f32,
    selected_key: Option<usize>,
    contacts: Contacts,
}

/// An open character with its keys.
#[derive(Clone, Debug)]
pub struct Document {
    pub name: String,
    pub source: Option<PathBuf>,
    pub skeleton: Arc<Skeleton>,
    /// `None` when the skeleton could not be read as a human body (no point cloud then).
    pub anatomy: Option<Arc<Anatomy>>,
    /// The body map the anatomy was read with, when the user gave one (else the guess).
    pub body_map: Option<BodyMap>,
    pub keys: Keyframes,
    pub fps: f32,
    pub interpolator: FillMethod,
    /// Switch to PC-MRL when a model arrives (a new document, a project saved with it, Adapt).
    pub wants_learned: bool,
    pub model: ModelStatus,
    /// The imported motion the keys were taken from (FK of every frame), shown as a ghost and
    /// compared with the fill.
    pub ground_truth: Option<Arc<GlobalMotion>>,
    /// The character's mesh (glTF characters), skinned on the skeleton in the viewport.
    pub mesh: Option<Arc<CharacterMesh>>,
    pub fill: Fill,
    /// Pins and automatic contacts: document data (saved, undone like keys).
    pub contacts: Contacts,
    pub view: View,
    pub message: Option<Message>,
    /// Bumped by every change that needs a new fill.
    revision: u64,
    undo: Vec<Snapshot>,
    redo: Vec<Snapshot>,
    group_depth: u32,
    group_snapshot_taken: bool,
}

impl Document {
    /// A document on a character and its keys.
    #[must_use]
    pub fn new(name: String, skeleton: Skeleton, keys: Keyframes, fps: f32) -> Self {
        // A body map the user made for this skeleton (kept in the model store) before the guess.
        let stored = crate::backend::model_store::user_store()
            .and_then(|store| inbetween_io::body_maps::load_stored(&store, &skeleton).ok())
            .flatten();
        let mapped = stored.and_then(|map| {
            Anatomy::from_body_map(&skeleton, &map)
                .ok()
                .map(|a| (Arc::new(a), map))
        });
        let (anatomy, body_map) = match mapped {
            Some((a, map)) => (Some(a), Some(map)),
            None => (Anatomy::analyse(&skeleton).ok().map(Arc::new), None),
        };
        // The model is looked up on the fill worker ([`crate::fill::FillWorker::find_model`]);
        // cubic until it comes, PC-MRL then if one fits.
        let model = ModelStatus::Loading;
        let interpolator = FillMethod::Cubic;
        Self {
            name,
            source: None,
            skeleton: Arc::new(skeleton),
            anatomy,
            body_map,
            keys,
            fps,
            interpolator,
            wants_learned: true,
            model,
            ground_truth: None,
            mesh: None,
            fill: Fill::default(),
            contacts: Contacts::default(),
            view: View::default(),
            message: None,
            revision: first_revision(),
            undo: Vec::new(),
            redo: Vec::new(),
            group_depth: 0,
            group_snapshot_taken: false,
        }
    }

    /// Which document this is: the same for every revision of it, another for every new one
    /// (fills and models found for an earlier document are told apart by it).
    #[must_use]
    pub fn id(&self) -> u64 {
        self.revision >> 32
    }

    /// The bundled character with its demo.
    #[must_use]
    pub fn from_character(c: Character) -> Self {
        let name = format!("{} · {}", c.name, c.demo_name);
        Self::new(name, c.skeleton, c.keys, c.fps)
    }

    /// The fill methods on offer: PC-MRL first when a model fits, then the baselines.
    #[must_use]
    pub fn methods(&self) -> Vec<FillMethod> {
        self.model
            .model()
            .map(|_| FillMethod::Pcmrl)
            .into_iter()
            .chain(FillMethod::BASELINES)
            .collect()
    }

    /// Replaces the learned model (found for a new document, or after adapting to this
    /// character), choosing it unless the user or the project chose another method.
    pub fn set_model(&mut self, model: ModelStatus) {
        let ready = model.model().is_some();
        self.model = model;
        if ready && self.wants_learned {
            self.interpolator = FillMethod::Pcmrl;
        } else if self.interpolator.is_learned() {
            self.interpolator = FillMethod::Cubic;
        }
        self.revision += 1;
    }

    /// Clip length in frames.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.keys.frames()
    }

    /// Bumped by every change that needs a new fill.
    #[must_use]
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Whether the in-betweens on screen were made from older keys.
    #[must_use]
    pub fn fill_is_stale(&self) -> bool {
        self.fill.revision != self.revision
    }

    #[must_use]
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    #[must_use]
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// What Undo would undo, for the menu.
    #[must_use]
    pub fn undo_label(&self) -> Option<&'static str> {
        self.undo.last().map(|s| s.label)
    }

    #[must_use]
    pub fn redo_label(&self) -> Option<&'static str> {
        self.redo.last().map(|s| s.label)
    }

    /// The pose shown at `frame`: the fill when there is one for this many frames, else the
    /// key at or before it.
    #[must_use]
    pub fn pose_at(&self, frame: usize) -> Pose {
        if let Some(clip) = &self.fill.clip
            && frame < clip.frames()
            && clip.num_joints() == self.skeleton.len()
        {
            return Pose {
                root_pos: clip.root_positions()[frame],
                rot_local: clip.frame_rotations(frame).to_vec(),
            };
        }
        self.keys
            .iter()
            .take_while(|(f, _)| *f <= frame)
            .last()
            .or_else(|| self.keys.iter().next())
            .map_or_else(
                || Pose {
                    root_pos: Vec3::ZERO,
                    rot_local: self.skeleton.rest_rot_local().to_vec(),
                },
                |(_, p)| p.clone(),
            )
    }

    /// The ground truth's pose at `frame`, as local rotations.
    #[must_use]
    pub fn truth_pose(&self, frame: usize) -> Option<Pose> {
        let truth = self.ground_truth.as_deref()?;
        if truth.num_joints != self.skeleton.len() || frame >= truth.frames() {
            return None;
        }
        let mut rot_local = vec![Quat::IDENTITY; truth.num_joints];
        global_to_local(&self.skeleton, truth.frame_rot(frame), &mut rot_local);
        Some(Pose {
            root_pos: truth.frame_pos(frame)[0],
            rot_local,
        })
    }

    /// Carries out one command.
    pub fn apply(&mut self, command: EditCommand) {
        let result = self.try_apply(command);
        if let Err(text) = result {
            self.message = Some(Message {
                is_error: true,
                text,
            });
        }
    }

    fn try_apply(&mut self, command: EditCommand) -> Result<(), String> {
        match command {
            EditCommand::AddKeyAtPlayhead => {
                let frame = self.view.playhead;
                self.set_key("Add key", frame, self.pose_at(frame))?;
            }
            EditCommand::DeleteKey { frame } => {
                self.edit_keys("Delete key", |keys| {
                    keys.remove(frame).map(|_| ()).map_err(|e| e.to_string())
                })?;
                if self.view.selected_key == Some(frame) {
                    self.view.selected_key = None;
                }
            }
            EditCommand::ToggleKey { frame } => {
                if frame >= self.frames() {
                    return Err(format!(
                        "frame {frame} is past the end of the clip ({} frames)",
                        self.frames()
                    ));
                }
                if self.keys.contains(frame) {
                    return self.try_apply(EditCommand::DeleteKey { frame });
                }
                let pose = self
                    .truth_pose(frame)
                    .unwrap_or_else(|| self.pose_at(frame));
                self.set_key("Add key", frame, pose)?;
            }
            EditCommand::MoveKey { from, to } => {
                if from != to {
                    self.edit_keys("Move key", |keys| {
                        keys.move_key(from, to).map_err(|e| e.to_string())
                    })?;
                }
                self.view.selected_key = Some(to);
            }
            EditCommand::SetFrames(frames) => {
                let frames = frames.clamp(2, 100_000);
                if frames != self.frames() {
                    self.edit_keys("Change length", |keys| {
                        keys.set_frames(frames)
                            .map_err(|e| format!("cannot shorten the clip to {frames} frames: {e}"))
                    })?;
                    self.view.playhead = self.view.playhead.min(frames - 1);
                    self.view.play_pos_frames = self.view.playhead as f64;
                }
            }
            EditCommand::SetFps(fps) => {
                if !(fps.is_finite() && (1.0..=1000.0).contains(&fps)) {
                    return Err(format!("frame rate {fps}: expected 1 to 1000 fps"));
                }
                if (fps - self.fps).abs() > f32::EPSILON {
                    self.snapshot("Change frame rate");
                    self.fps = fps;
                    self.revision += 1;
                }
            }
            EditCommand::BeginGroup => {
                if self.group_depth == 0 {
                    self.group_snapshot_taken = false;
                }
                self.group_depth += 1;
            }
            EditCommand::EndGroup => self.group_depth = self.group_depth.saturating_sub(1),
            EditCommand::Undo => self.undo_redo(true),
            EditCommand::Redo => self.undo_redo(false),
            EditCommand::SetInterpolator(method) => {
                if !self.methods().contains(&method) {
                    return Err(format!(
                        "{} needs a model for this skeleton",
                        method.label()
                    ));
                }
                self.wants_learned = method.is_learned();
                if method != self.interpolator {
                    self.interpolator = method;
                    self.revision += 1;
                }
            }
            EditCommand::SelectKey(frame) => {
                self.view.selected_key = frame.filter(|f| self.keys.contains(*f));
            }
            EditCommand::SelectJoint(joint) => {
                self.view.selected_joint = joint.filter(|j| *j < self.skeleton.len());
            }
            EditCommand::SetPlayhead(frame) => {
                self.view.playhead = frame.min(self.frames().saturating_sub(1));
                self.view.play_pos_frames = self.view.playhead as f64;
            }
            EditCommand::Step(delta) => {
                self.view.playing = false;
                let last = self.frames().saturating_sub(1) as i64;
                let frame = (self.view.playhead as i64 + delta).clamp(0, last) as usize;
                self.view.playhead = frame;
                self.view.play_pos_frames = frame as f64;
            }
            EditCommand::SetPlaying(playing) => {
                let (first, last) = self.play_range();
                let outside = self.view.playhead < first || self.view.playhead > last;
                if playing && (outside || (!self.view.looping && self.view.playhead >= last)) {
                    self.view.playhead = first;
                    self.view.play_pos_frames = first as f64;
                }
                self.view.playing = playing;
            }
            EditCommand::SetPlayRange(range) => {
                let last = self.frames().saturating_sub(1);
                self.view.play_range = match range {
                    None => None,
                    Some((a, b)) if a.max(b) > last => {
                        return Err(format!(
                            "a play range of frames {a}–{b} does not fit a clip of {} frames",
                            self.frames()
                        ));
                    }
                    Some((a, b)) => Some((a.min(b), a.max(b))),
                };
            }
            EditCommand::SetLooping(looping) => self.view.looping = looping,
            EditCommand::SetShowGroundTruth(show) => self.view.show_ground_truth = show,
            EditCommand::SetOnionSkin(show) => self.view.onion_skin = show,
            EditCommand::SetOnionEvery(n) => self.view.onion_every = n.min(1000),
            EditCommand::SetCompareLerp(show) => self.view.compare_lerp = show,
            EditCommand::SetSideBySide(with) => {
                if with == Some(CompareWith::GroundTruth) && self.ground_truth.is_none() {
                    return Err("no ground truth to compare with: this document was not imported from motion".into());
                }
                self.view.side_by_side = with;
            }
            EditCommand::SetDisplay(display) => self.view.display = display,
            EditCommand::SetMotionTrail(show) => self.view.motion_trail = show,
            EditCommand::PoseJoint {
                joint,
                rot_local,
                root_pos,
            } => {
                if joint >= self.skeleton.len() {
                    return Err(format!("no joint {joint} in this skeleton"));
                }
                if !(rot_local.is_finite() && rot_local.length() > 0.5)
                    || root_pos.is_some_and(|p| !p.is_finite())
                {
                    return Err("that pose is not a number".into());
                }
                let frame = self.view.playhead;
                let mut pose = self
                    .keys
                    .get(frame)
                    .cloned()
                    .unwrap_or_else(|| self.pose_at(frame));
                pose.rot_local[joint] = rot_local.normalize();
                if let Some(p) = root_pos {
                    pose.root_pos = p;
                }
                self.set_key("Pose", frame, pose)?;
            }
            EditCommand::KeyJoints(joints) => {
                let frame = self.view.playhead;
                let pose = self
                    .keys
                    .get(frame)
                    .cloned()
                    .unwrap_or_else(|| self.pose_at(frame));
                match joints {
                    None => self.set_key("Add key", frame, pose)?,
                    Some(js) => {
                        if js.is_empty() {
                            return Err("no joints to key: select a joint".into());
                        }
                        self.edit_keys("Key joints", |keys| {
                            keys.insert_joints(frame, pose, &js)
                                .map_err(|e| e.to_string())
                        })?;
                        self.view.selected_key = Some(frame);
                    }
                }
            }
            EditCommand::RetimeKeys { label, moves } => {
                self.edit_keys(label, |keys| {
                    *keys = retime(keys, &moves)?;
                    Ok(())
                })?;
            }
            EditCommand::DeleteKeys(parts) => {
                self.edit_keys("Delete keys", |keys| {
                    *keys = delete_parts(keys, &parts)?;
                    Ok(())
                })?;
                self.view.selected_key = None;
            }
            EditCommand::CopyKeys(parts) => {
                let Some(first) = parts.iter().map(|p| p.frame).min() else {
                    return Err("no keys selected to copy".into());
                };
                let mut copied = Vec::new();
                for p in &parts {
                    let (Some(pose), Some(meta)) =
                        (self.keys.get(p.frame), self.keys.meta(p.frame))
                    else {
                        return Err(format!("there is no key at frame {}", p.frame));
                    };
                    let joints = p.joints.clone().or_else(|| meta.joints.clone());
                    copied.push((p.frame - first, pose.clone(), joints, meta.kind));
                }
                self.view.copied_keys = Some(CopiedKeys {
                    fingerprint: self.skeleton.fingerprint(),
                    keys: copied,
                });
                self.view.paste_keys_next = true;
            }
            EditCommand::PasteKeys => {
                let Some(copied) = self.view.copied_keys.clone() else {
                    return Err("no keys copied yet: select keys in the dope sheet, Ctrl+C".into());
                };
                if copied.fingerprint != self.skeleton.fingerprint() {
                    return Err(format!(
                        "those keys were copied from another skeleton ({}), this one is {}",
                        copied.fingerprint,
                        self.skeleton.fingerprint()
                    ));
                }
                let at = self.view.playhead;
                let frames = self.frames();
                self.edit_keys("Paste keys", |keys| {
                    for (offset, pose, joints, kind) in &copied.keys {
                        let frame = at + offset;
                        if frame >= frames {
                            return Err(format!(
                                "the pasted keys run past the end of the clip (frame {frame})"
                            ));
                        }
                        match joints {
                            Some(js) => keys.insert_joints(frame, pose.clone(), js),
                            None => keys.insert(frame, pose.clone()).map(|_| ()),
                        }
                        .map_err(|e| e.to_string())?;
                        keys.set_kind(frame, *kind).map_err(|e| e.to_string())?;
                    }
                    Ok(())
                })?;
            }
            EditCommand::SetKeyKind { frames, kind } => {
                self.edit_keys("Key type", |keys| {
                    for &f in &frames {
                        keys.set_kind(f, kind).map_err(|e| e.to_string())?;
                    }
                    Ok(())
                })?;
            }
            EditCommand::SetIntervalMethod { frame, method } => {
                if method == Some(FillMethod::Pcmrl) && !self.methods().contains(&FillMethod::Pcmrl)
                {
                    return Err(
                        "there is no learned model for this skeleton (Model ▸ Adapt)".into(),
                    );
                }
                self.edit_keys("Interval method", |keys| {
                    keys.set_method_to_next(frame, method)
                        .map(|_| ())
                        .map_err(|e| e.to_string())
                })?;
            }
            EditCommand::SetKeyJoint {
                frame,
                joint,
                rot_local,
                root_pos,
            } => {
                if joint >= self.skeleton.len() {
                    return Err(format!("no joint {joint} in this skeleton"));
                }
                if !(rot_local.is_finite() && rot_local.length() > 0.5)
                    || root_pos.is_some_and(|p| !p.is_finite())
                {
                    return Err("that pose is not a number".into());
                }
                let Some(mut pose) = self.keys.get(frame).cloned() else {
                    return Err(format!("there is no key at frame {frame}"));
                };
                pose.rot_local[joint] = rot_local.normalize();
                if let Some(p) = root_pos {
                    pose.root_pos = p;
                }
                self.set_key("Edit curve", frame, pose)?;
            }
            EditCommand::SetPose { label, pose } => {
                if pose.rot_local.len() != self.skeleton.len() {
                    return Err(format!(
                        "that pose has {} joints, the skeleton {}",
                        pose.rot_local.len(),
                        self.skeleton.len()
                    ));
                }
                if !(pose.root_pos.is_finite()
                    && pose
                        .rot_local
                        .iter()
                        .all(|q| q.is_finite() && q.length() > 0.5))
                {
                    return Err("that pose is not a number".into());
                }
                self.set_key(label, self.view.playhead, pose)?;
            }
            EditCommand::MirrorPose {
                mode,
                selected_only,
            } => {
                let Some(anatomy) = self.anatomy.clone() else {
                    return Err(
                        "mirroring needs a body with a left and a right side (see Inspect)".into(),
                    );
                };
                let only = match (selected_only, self.view.selected_joint) {
                    (false, _) => None,
                    (true, Some(j)) if j < self.skeleton.len() => {
                        Some(inbetween_core::anatomy::subtree(&self.skeleton, j))
                    }
                    (true, _) => return Err("select a joint to mirror".into()),
                };
                let frame = self.view.playhead;
                let pose = self
                    .keys
                    .get(frame)
                    .cloned()
                    .unwrap_or_else(|| self.pose_at(frame));
                let mirrored =
                    mirror_pose(&self.skeleton, &anatomy.pairs, &pose, mode, only.as_deref());
                self.set_key(mode.label(), frame, mirrored)?;
            }
            EditCommand::SetBodyMap(map) => {
                let anatomy = match &map {
                    Some(map) => {
                        Anatomy::from_body_map(&self.skeleton, map).map_err(|e| e.to_string())?
                    }
                    None => Anatomy::analyse(&self.skeleton).map_err(|e| {
                        format!("without a body map the skeleton does not read as a body: {e}")
                    })?,
                };
                self.anatomy = Some(Arc::new(anatomy));
                self.body_map = map.map(|m| *m);
                self.revision += 1;
            }
            EditCommand::SetContactAuto(auto) => {
                let mut contacts = self.contacts.clone();
                contacts.auto = auto;
                self.set_contacts(
                    if auto {
                        "Detect contacts"
                    } else {
                        "No contact detection"
                    },
                    contacts,
                );
            }
            EditCommand::SetContactThresholds(thresholds) => {
                thresholds.validate().map_err(|e| e.to_string())?;
                let mut contacts = self.contacts.clone();
                contacts.thresholds = thresholds;
                self.set_contacts("Contact thresholds", contacts);
            }
            EditCommand::AddPin(pin) => {
                let pin = self.checked_pin(pin)?;
                let mut contacts = self.contacts.clone();
                // Merge with the pins of the same joint it overlaps or touches.
                let (mut start, mut end) = (pin.start, pin.end);
                contacts.pins.retain(|p| {
                    let touches = p.joint == pin.joint && p.start <= end + 1 && start <= p.end + 1;
                    if touches {
                        start = start.min(p.start);
                        end = end.max(p.end);
                    }
                    !touches
                });
                contacts.pins.push(ContactRange {
                    joint: pin.joint,
                    start,
                    end,
                });
                contacts.pins.sort_by_key(|p| (p.joint, p.start));
                self.set_contacts("Pin", contacts);
            }
            EditCommand::RemovePin { joint, frame } => {
                let mut contacts = self.contacts.clone();
                let before = contacts.pins.len();
                contacts
                    .pins
                    .retain(|p| !(p.joint == joint && p.contains(frame)));
                if contacts.pins.len() == before {
                    return Err(format!("no pin at frame {frame} to remove"));
                }
                self.set_contacts("Remove pin", contacts);
            }
            EditCommand::CopyPose => {
                self.view.paste_keys_next = false;
                let frame = self.view.selected_key.unwrap_or(self.view.playhead);
                self.view.clipboard = Some(
                    self.keys
                        .get(frame)
                        .cloned()
                        .unwrap_or_else(|| self.pose_at(frame)),
                );
            }
            EditCommand::PastePose => {
                let Some(pose) = self.view.clipboard.clone() else {
                    return Err("nothing copied yet: select a key and press Ctrl+C".into());
                };
                self.set_key("Paste key", self.view.playhead, pose)?;
            }
            EditCommand::SetSpeed(speed) => {
                self.view.speed = if speed.is_finite() {
                    speed.clamp(0.05, 8.0)
                } else {
                    1.0
                };
            }
            EditCommand::Tick { dt_secs } => self.tick(dt_secs),
            EditCommand::SetPointCloud(settings) => {
                let mut s = settings;
                s.sigma_m = if s.sigma_m.is_finite() {
                    s.sigma_m.clamp(0.0, 0.5)
                } else {
                    0.05
                };
                s.num_points = s.num_points.clamp(1, 65_536);
                self.view.point_cloud = s;
            }
            EditCommand::FillFinished(result) => self.accept_fill(*result),
            EditCommand::ShowMessage(m) => self.message = Some(m),
            EditCommand::DismissMessage => self.message = None,
        }
        Ok(())
    }

    fn tick(&mut self, dt_secs: f32) {
        if !self.view.playing || !dt_secs.is_finite() || dt_secs <= 0.0 {
            return;
        }
        let (first, last) = self.play_range();
        let (start, end) = (first as f64, last as f64 + 1.0);
        let mut pos = self.view.play_pos_frames + f64::from(dt_secs * self.fps * self.view.speed);
        if pos < start {
            pos = start;
        }
        if pos >= end - 1.0 {
            if self.view.looping {
                pos = start + (pos - start) % (end - start);
            } else {
                pos = end - 1.0;
                self.view.playing = false;
            }
        }
        self.view.play_pos_frames = pos;
        let frame = pos.floor().max(0.0) as usize;
        self.view.playhead = frame.clamp(first, last);
    }

    /// The contact pass the fill runs: pins and automatic contacts, on a body.
    #[must_use]
    pub fn contact_pass(&self) -> Option<crate::fill::ContactPass> {
        let anatomy = self.anatomy.clone()?;
        self.contacts.active().then(|| crate::fill::ContactPass {
            anatomy,
            auto: self.contacts.auto.then_some(self.contacts.thresholds),
            pins: self.contacts.pins.clone(),
        })
    }

    /// The frames playback runs over (inclusive): the play range, or the whole clip.
    #[must_use]
    pub fn play_range(&self) -> (usize, usize) {
        let last = self.frames().saturating_sub(1);
        match self.view.play_range {
            Some((a, b)) if b <= last && a <= b => (a, b),
            _ => (0, last),
        }
    }

    fn accept_fill(&mut self, result: FillResult) {
        // An answer to an older request is dropped: the newest request wins; so is an answer
        // for another document (revisions of each document lie in their own range).
        if result.revision < self.fill.revision
            || result.revision > self.revision
            || result.revision >> 32 != self.revision >> 32
        {
            return;
        }
        self.fill.revision = result.revision;
        self.fill.method = Some(result.method);
        self.fill.last_fill_secs = Some(result.secs);
        self.fill.lerp_global = result.lerp;
        self.fill.contacts = Arc::new(result.contacts);
        match result.outcome {
            Ok((clip, global)) => {
                self.fill.frame_errors_m = self
                    .ground_truth
                    .as_deref()
                    .and_then(|truth| frame_errors(truth, &global))
                    .map(Arc::new);
                self.fill.clip = Some(clip);
                self.fill.global = Some(global);
                self.fill.error = None;
            }
            Err(text) => self.fill.error = Some(text),
        }
    }

    /// Keys `pose` at `frame` (replacing a key there) and selects it.
    fn set_key(&mut self, label: &'static str, frame: usize, pose: Pose) -> Result<(), String> {
        self.edit_keys(label, |keys| {
            keys.insert(frame, pose)
                .map(|_| ())
                .map_err(|e| e.to_string())
        })?;
        self.view.selected_key = Some(frame);
        Ok(())
    }

    /// A pin on an end effector inside the clip, held at the joint the contact pass holds
    /// (the ankle for a toe), or why not.
    fn checked_pin(&self, pin: ContactRange) -> Result<ContactRange, String> {
        let Some(anatomy) = self.anatomy.as_deref() else {
            return Err("pins need a body with hands and feet (see Inspect)".into());
        };
        let name = |j: usize| {
            self.skeleton
                .joints()
                .get(j)
                .map_or_else(|| format!("joint {j}"), |x| x.name.clone())
        };
        let Some(joint) = pinned_joint(anatomy, pin.joint) else {
            let e = anatomy.end_effectors;
            return Err(format!(
                "{} is not a hand or a foot, so it cannot be pinned (the end effectors are {}, {}, {} and {})",
                name(pin.joint),
                name(e.left_hand),
                name(e.right_hand),
                name(e.left_foot),
                name(e.right_foot)
            ));
        };
        let (start, end) = (pin.start.min(pin.end), pin.start.max(pin.end));
        if end >= self.frames() {
            return Err(format!(
                "a pin over frames {start}–{end} does not fit a clip of {} frames",
                self.frames()
            ));
        }
        Ok(ContactRange { joint, start, end })
    }

    /// Takes an undo snapshot and sets new contacts (a change refills).
    fn set_contacts(&mut self, label: &'static str, contacts: Contacts) {
        if contacts != self.contacts {
            self.snapshot(label);
            self.contacts = contacts;
            self.revision += 1;
        }
    }

    /// Edits a copy of the keys; on success takes an undo snapshot and keeps the copy.
    fn edit_keys(
        &mut self,
        label: &'static str,
        edit: impl FnOnce(&mut Keyframes) -> Result<(), String>,
    ) -> Result<(), String> {
        let mut keys = self.keys.clone();
        edit(&mut keys)?;
        if keys != self.keys {
            self.snapshot(label);
            self.keys = keys;
            self.revision += 1;
        }
        Ok(())
    }

    fn snapshot(&mut self, label: &'static str) {
        if self.group_depth > 0 {
            if self.group_snapshot_taken {
                return;
            }
            self.group_snapshot_taken = true;
        }
        self.undo.push(Snapshot {
            label,
            keys: self.keys.clone(),
            fps: self.fps,
            selected_key: self.view.selected_key,
            contacts: self.contacts.clone(),
        });
        if self.undo.len() > UNDO_LIMIT {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    fn undo_redo(&mut self, undo: bool) {
        let (from, to) = if undo {
            (&mut self.undo, &mut self.redo)
        } else {
            (&mut self.redo, &mut self.undo)
        };
        let Some(snap) = from.pop() else {
            return;
        };
        to.push(Snapshot {
            label: snap.label,
            keys: std::mem::replace(&mut self.keys, snap.keys),
            fps: std::mem::replace(&mut self.fps, snap.fps),
            selected_key: std::mem::replace(&mut self.view.selected_key, snap.selected_key),
            contacts: std::mem::replace(&mut self.contacts, snap.contacts),
        });
        let last = self.frames().saturating_sub(1);
        self.view.playhead = self.view.playhead.min(last);
        self.revision += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_io::character::default_character;

    fn doc() -> Document {
        Document::from_character(default_character().expect("bundled character"))
    }

    #[test]
    fn pins_merge_undo_and_refuse_what_is_not_a_hand_or_foot() {
        let mut d = doc();
        let e = d.anatomy.as_deref().expect("a body").end_effectors;
        let rev = d.revision();
        let pin = |joint, start, end| ContactRange { joint, start, end };
        d.apply(EditCommand::AddPin(pin(e.left_ankle, 10, 20)));
        d.apply(EditCommand::AddPin(pin(e.left_ankle, 18, 30)));
        d.apply(EditCommand::AddPin(pin(e.right_hand, 40, 35)));
        let mut expected = vec![pin(e.left_ankle, 10, 30), pin(e.right_hand, 35, 40)];
        expected.sort_by_key(|p| (p.joint, p.start));
        assert_eq!(
            d.contacts.pins, expected,
            "overlapping pins merge, ends sort"
        );
        assert!(d.revision() > rev, "a pin refills");
        // A toe pins its ankle.
        if e.left_foot != e.left_ankle {
            d.apply(EditCommand::AddPin(pin(e.left_foot, 50, 52)));
            assert!(
                d.contacts
                    .pins
                    .iter()
                    .any(|p| p.joint == e.left_ankle && p.start == 50)
            );
        }
        let before = d.contacts.clone();
        let spine = d.skeleton.find("Spine").expect("joint");
        d.apply(EditCommand::AddPin(pin(spine, 1, 5)));
        assert!(
            d.message
                .as_ref()
                .is_some_and(|m| m.is_error && m.text.contains("not a hand or a foot"))
        );
        d.apply(EditCommand::AddPin(pin(e.left_ankle, 5, 5000)));
        assert!(
            d.message
                .as_ref()
                .is_some_and(|m| m.text.contains("does not fit"))
        );
        d.apply(EditCommand::SetContactThresholds(ContactThresholds {
            height_m: -1.0,
            speed_m_per_s: 0.3,
        }));
        assert!(d.message.as_ref().is_some_and(|m| m.is_error));
        assert_eq!(d.contacts, before, "bad input leaves the contacts alone");
        d.apply(EditCommand::RemovePin {
            joint: e.left_ankle,
            frame: 12,
        });
        assert!(
            !d.contacts
                .pins
                .iter()
                .any(|p| p.joint == e.left_ankle && p.contains(12))
        );
        d.apply(EditCommand::Undo);
        assert_eq!(d.contacts, before, "undo brings the pin back");
    }

    #[test]
    fn add_key_then_undo_and_redo() {
        let mut d = doc();
        let before = d.keys.key_frames();
        d.apply(EditCommand::SetPlayhead(5));
        d.apply(EditCommand::AddKeyAtPlayhead);
        assert!(d.keys.contains(5), "key added at the playhead");
        assert_eq!(d.view.selected_key, Some(5));
        let rev = d.revision();
        d.apply(EditCommand::Undo);
        assert_eq!(d.keys.key_frames(), before);
        assert!(d.revision() > rev, "undo asks for a new fill");
        d.apply(EditCommand::Redo);
        assert!(d.keys.contains(5));
    }

    #[test]
    fn toggling_a_key_takes_the_ground_truth_pose_and_toggles_back() {
        let mut d = doc();
        // A ground truth: the wave itself, turned a little at every frame.
        let clip = {
            let mut poses: Vec<Pose> = (0..d.frames()).map(|f| d.pose_at(f)).collect();
            for (f, p) in poses.iter_mut().enumerate() {
                let turn = Quat::from_rotation_y(0.01 * f as f32);
                p.rot_local[0] = turn * p.rot_local[0];
            }
            Clip::from_poses(&poses, d.skeleton.len(), d.fps).expect("clip")
        };
        d.ground_truth = Some(Arc::new(inbetween_core::kinematics::fk_clip(
            &d.skeleton,
            &clip,
        )));
        assert!(!d.keys.contains(7));
        d.apply(EditCommand::ToggleKey { frame: 7 });
        let key = d.keys.get(7).expect("keyed").clone();
        let truth = clip.pose(7);
        assert!(key.root_pos.distance(truth.root_pos) < 1e-5);
        for (a, b) in key.rot_local.iter().zip(&truth.rot_local) {
            assert!(a.angle_between(*b) < 1e-3, "{a} vs {b}");
        }
        d.apply(EditCommand::ToggleKey { frame: 7 });
        assert!(!d.keys.contains(7), "toggled off");
        d.apply(EditCommand::ToggleKey { frame: 10_000 });
        assert!(d.message.as_ref().is_some_and(|m| m.is_error));
    }

    #[test]
    fn a_drag_is_one_undo_step() {
        let mut d = doc();
        let before = d.keys.key_frames();
        let from = before[1];
        d.apply(EditCommand::BeginGroup);
        for to in from + 1..from + 4 {
            d.apply(EditCommand::MoveKey { from: to - 1, to });
        }
        d.apply(EditCommand::EndGroup);
        assert!(d.keys.contains(from + 3));
        assert_eq!(d.view.selected_key, Some(from + 3));
        d.apply(EditCommand::Undo);
        assert_eq!(
            d.keys.key_frames(),
            before,
            "one undo reverts the whole drag"
        );
        assert!(!d.can_undo());
    }

    #[test]
    fn refused_edits_become_messages_not_panics() {
        let mut d = doc();
        let frames = d.keys.key_frames();
        d.apply(EditCommand::MoveKey {
            from: frames[0],
            to: frames[1],
        });
        let m = d.message.clone().expect("a message");
        assert!(
            m.is_error && m.text.contains("already holds a key"),
            "{m:?}"
        );
        assert_eq!(d.keys.key_frames(), frames, "document unchanged");
        d.apply(EditCommand::SetFrames(10));
        assert!(d.message.is_some());
        assert_eq!(d.keys.key_frames(), frames);
        d.apply(EditCommand::SetFps(f32::NAN));
        assert!(d.fps.is_finite());
        assert!(!d.can_undo(), "failed edits leave no undo step");
    }

    #[test]
    fn playback_loops_and_stepping_stops_it() {
        let mut d = doc();
        d.apply(EditCommand::SetPlaying(true));
        let frames = d.frames();
        let clip_secs = frames as f32 / d.fps;
        d.apply(EditCommand::Tick {
            dt_secs: clip_secs * 1.5,
        });
        assert!(d.view.playing && d.view.playhead < frames);
        d.apply(EditCommand::Step(1));
        assert!(!d.view.playing);
    }

    #[test]
    fn old_fills_do_not_replace_newer_ones() {
        let mut d = doc();
        let mk = |revision| FillResult {
            revision,
            method: FillMethod::Cubic,
            secs: 0.001,
            outcome: Err("x".into()),
            lerp: None,
            contacts: Vec::new(),
        };
        for _ in 0..5 {
            d.apply(EditCommand::Step(1));
            d.apply(EditCommand::AddKeyAtPlayhead);
        }
        let now = d.revision();
        d.apply(EditCommand::FillFinished(Box::new(mk(now - 1))));
        d.apply(EditCommand::FillFinished(Box::new(mk(now - 3))));
        assert_eq!(d.fill.revision, now - 1);
        // An answer for another document is not this one's.
        let other = doc();
        d.apply(EditCommand::FillFinished(Box::new(mk(other.revision()))));
        assert_eq!(d.fill.revision, now - 1);
    }
}
