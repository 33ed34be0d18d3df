//! The open document and the one place that changes it.
//!
//! Panels read a `&Document` (through its accessors: the fields are private) and push
//! [`EditCommand`]s; [`Document::apply`] carries them out. That is where undo/redo snapshots are
//! taken, where a change to the keys bumps the [`Document::revision`] (which marks the
//! in-betweens stale and makes the app ask the fill worker for a new fill), and where failures
//! become a message for the user instead of a panic. How the document is looked at (playhead,
//! selected joint, overlays) is not in here: see [`crate::view`].

use std::path::PathBuf;
use std::sync::Arc;

use glam::{Quat, Vec3};
use thiserror::Error;

use crate::backend::{
    Anatomy, CharacterMesh, Clip, FillMethod, GlobalMotion, Keyframes, Pose, Skeleton,
    fk_local_frame,
};
use crate::fill::{ContactPass, FillError, FillResult, ModelStatus};
use inbetween_core::anatomy::AnatomyError;
pub use inbetween_core::body_map::BodyMap;
use inbetween_core::body_map::BodyMapError;
use inbetween_core::contacts::{ContactError, pinned_joint};
pub use inbetween_core::contacts::{ContactRange, ContactThresholds};
use inbetween_core::interp::KeyError;
pub use inbetween_core::interp::{FreeTangent, KeyKind, TangentChannel, TangentMode};
use inbetween_core::kinematics::global_to_local;
pub use inbetween_core::mirror::PoseMirror;
use inbetween_core::mirror::mirror_pose;
use inbetween_io::character::Character;

mod keys;
mod pins;

pub use keys::{CopiedKeys, KeyPart, ScaledKeys};
use keys::{delete_parts, retime};
pub use pins::PinnedKeyOff;

/// Each document's revisions start in a range of their own, so that a fill answered for an
/// earlier document (still on the worker when another file was opened) is never taken as this
/// document's.
fn first_revision() -> u64 {
    static NEXT_DOCUMENT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    (NEXT_DOCUMENT.fetch_add(1, std::sync::atomic::Ordering::Relaxed) << 32) + 1
}

/// Most undo steps kept.
const UNDO_LIMIT: usize = 200;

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
    pub error: Option<Arc<FillError>>,
    /// Mean joint position error of each frame against the ground truth, metres (when the
    /// document has one of the same length).
    pub frame_errors_m: Option<Arc<Vec<f32>>>,
    /// FK of LERP on the same keys (for the A/B overlay; `None` when the fill is LERP).
    pub lerp_global: Option<Arc<GlobalMotion>>,
    /// The contact ranges the fill held (pinned and detected), for the pin rows.
    pub contacts: Arc<Vec<ContactRange>>,
    /// What the floors at cubic (by familiarity and by doubt) did to the learned intervals.
    pub floor: Option<crate::fill::FloorReport>,
}

/// Global joint positions and rotations of one frame.
#[derive(Clone, Debug, Default)]
pub struct FramePose {
    pub pos: Vec<Vec3>,
    pub rot: Vec<Quat>,
}

impl FramePose {
    /// The pose shown at `frame`: from the fill when it matches the skeleton, else FK of the key
    /// pose.
    #[must_use]
    pub fn at(doc: &Document, frame: usize) -> Self {
        let n = doc.skeleton().len();
        // A key being edited shows at once, before the fill catches up.
        if doc.fill_is_stale()
            && let Some(key) = doc.keys().get(frame)
        {
            let (pos, rot) = fk_local_frame(doc.skeleton(), key);
            return Self { pos, rot };
        }
        if let Some(g) = doc.fill().global.as_deref()
            && g.num_joints == n
            && frame < g.frames()
        {
            return Self {
                pos: g.frame_pos(frame).to_vec(),
                rot: g.frame_rot(frame).to_vec(),
            };
        }
        let pose = doc.pose_at(frame);
        let (pos, rot) = fk_local_frame(doc.skeleton(), &pose);
        Self { pos, rot }
    }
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

/// Why an edit was refused. The document is left as it was, and the error becomes its
/// [`Message`] (its `Display` is the text the user reads).
#[derive(Debug, Error, PartialEq)]
pub enum EditError {
    #[error(transparent)]
    Keys(#[from] KeyError),
    #[error("frame {frame} is past the end of the clip ({frames} frames)")]
    PastTheEnd { frame: usize, frames: usize },
    #[error("there is no key at frame {0}")]
    NoKey(usize),
    #[error("that would leave no key")]
    NoKeyLeft,
    #[error("no keys selected to copy")]
    NothingToCopy,
    #[error("no joints to key: select a joint")]
    NoJointsToKey,
    #[error("cannot shorten the clip to {frames} frames: {source}")]
    Shorten { frames: usize, source: KeyError },
    #[error("frame rate {0}: expected 1 to 1000 fps")]
    FrameRate(f32),
    #[error("{} needs a model for this skeleton", .0.label())]
    NeedsModel(FillMethod),
    #[error("there is no learned model for this skeleton (Model ▸ Adapt)")]
    NoLearnedModel,
    #[error("those keys were copied from another skeleton ({copied}), this one is {this}")]
    OtherSkeleton { copied: String, this: String },
    #[error("the pasted keys run past the end of the clip (frame {0})")]
    PastePastTheEnd(usize),
    #[error("no joint {0} in this skeleton")]
    NoJoint(usize),
    #[error("that pose has {pose} joints, the skeleton {skeleton}")]
    PoseJoints { pose: usize, skeleton: usize },
    #[error("that pose is not a number")]
    NotANumber,
    #[error("mirroring needs a body with a left and a right side (see Inspect)")]
    NoSidesToMirror,
    #[error(transparent)]
    BodyMap(#[from] BodyMapError),
    #[error("without a body map the skeleton does not read as a body: {0}")]
    NoBody(AnatomyError),
    #[error(transparent)]
    Contacts(#[from] ContactError),
    #[error("pins need a body with hands and feet (see Inspect)")]
    PinsNeedABody,
    #[error(
        "{joint} is not a hand or a foot, so it cannot be pinned (the end effectors are {}, {}, {} and {})",
        .end_effectors[0], .end_effectors[1], .end_effectors[2], .end_effectors[3]
    )]
    NotAHandOrFoot {
        joint: String,
        /// The left hand, right hand, left foot and right foot.
        end_effectors: [String; 4],
    },
    #[error("a pin over frames {start}–{end} does not fit a clip of {frames} frames")]
    PinPastTheEnd {
        start: usize,
        end: usize,
        frames: usize,
    },
    #[error("no pin at frame {0} to remove")]
    NoPin(usize),
    #[error("retime by {0}: expected a factor above 0")]
    RetimeFactor(f32),
    #[error(
        "the key at frame {frame} would land at frame {to}, before the clip's start: put the playhead earlier or retime by less"
    )]
    RetimeBeforeStart { frame: usize, to: i64 },
}

/// A message shown to the user until dismissed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Message {
    pub is_error: bool,
    pub text: String,
}

/// Every change to the document. The view has commands of its own
/// ([`ViewCommand`](crate::view::ViewCommand)); edits "at the playhead" carry the frame.
#[derive(Clone, Debug)]
#[must_use]
pub enum EditCommand {
    /// Key the pose on screen at `frame` (replacing a key already there).
    AddKey {
        frame: usize,
    },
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
    /// Select a key (undo restores the selection with the keys).
    SelectKey(Option<usize>),
    /// Pose one joint at `frame`: its local rotation, and for the root its position too.
    /// The key there is updated, or made from the pose on screen.
    PoseJoint {
        frame: usize,
        joint: usize,
        rot_local: Quat,
        root_pos: Option<Vec3>,
    },
    /// Key some joints of the pose on screen at `frame` (`None`: the whole pose), merged into a
    /// key there.
    KeyJoints {
        frame: usize,
        joints: Option<Vec<usize>>,
    },
    /// Move parts of keys to new frames (the dope sheet's move and retime): one undo step.
    RetimeKeys {
        label: &'static str,
        moves: Vec<(KeyPart, usize)>,
    },
    /// Scale parts of keys in time by `factor` about `pivot` (see [`Document::scaled_keys`]).
    ScaleKeys {
        parts: Vec<KeyPart>,
        pivot: usize,
        factor: f32,
    },
    /// Delete parts of keys.
    DeleteKeys(Vec<KeyPart>),
    /// Paste copied keys with the first at frame `at`.
    PasteKeys {
        at: usize,
        keys: CopiedKeys,
    },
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
    /// The tangent mode of the key at `frame` (the graph view's menu), taking the free tangent
    /// of `channel` off it (that would win over the mode): one undo step.
    SetTangentMode {
        frame: usize,
        mode: TangentMode,
        channel: Option<TangentChannel>,
    },
    /// A free tangent of the key at `frame` (dragging a handle in the graph view).
    SetFreeTangent {
        frame: usize,
        tangent: FreeTangent,
    },
    /// Take the free tangent of `channel` (`None`: every one) off the key at `frame`: its
    /// tangents follow its mode again.
    ResetHandles {
        frame: usize,
        channel: Option<TangentChannel>,
    },
    /// Change one joint of the key at `frame` (the graph view): its local rotation, and for the
    /// root its position too.
    SetKeyJoint {
        frame: usize,
        joint: usize,
        rot_local: Quat,
        root_pos: Option<Vec3>,
    },
    /// Key `pose` at `frame` (an IK drag: every joint at once; a pasted pose).
    SetPose {
        label: &'static str,
        frame: usize,
        pose: Pose,
    },
    /// Mirror the pose at `frame` (keying it): `joint` and the bones below it, or (`None`) the
    /// whole pose.
    MirrorPose {
        frame: usize,
        mode: PoseMirror,
        joint: Option<usize>,
    },
    /// Read the skeleton with this body map (its roles), or go back to the guess.
    SetBodyMap(Option<Box<BodyMap>>),
    /// Detect planted feet on the fill and hold them, or not.
    SetContactAuto(bool),
    /// The height and speed under which a foot counts as planted.
    SetContactThresholds(ContactThresholds),
    /// Pin a hand or foot over a frame range (merged with pins it overlaps); the keys inside
    /// are solved to where the first key inside puts it (one undo step).
    AddPin(ContactRange),
    /// Solve every key inside a pin to where the pin holds its hand or foot.
    SolveKeysToPins,
    /// Remove the pin of `joint` that covers `frame`.
    RemovePin {
        joint: usize,
        frame: usize,
    },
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
    name: String,
    /// The file the document was imported from.
    source: Option<PathBuf>,
    skeleton: Arc<Skeleton>,
    /// `None` when the skeleton could not be read as a human body (no point cloud then).
    anatomy: Option<Arc<Anatomy>>,
    /// The body map the anatomy was read with, when the user gave one (else the guess).
    body_map: Option<BodyMap>,
    keys: Keyframes,
    fps: f32,
    interpolator: FillMethod,
    /// Switch to PC-MRL when a model arrives (a new document, a project saved with it, Adapt).
    wants_learned: bool,
    model: ModelStatus,
    /// The imported motion the keys were taken from (FK of every frame), shown as a ghost and
    /// compared with the fill.
    ground_truth: Option<Arc<GlobalMotion>>,
    /// How the source file was read for the ground truth (a project keeps it, to read it again).
    truth_source: Option<inbetween_io::project::GroundTruthSource>,
    /// The character's mesh (glTF characters), skinned on the skeleton in the viewport.
    mesh: Option<Arc<CharacterMesh>>,
    fill: Fill,
    /// Pins and automatic contacts: document data (saved, undone like keys).
    contacts: Contacts,
    /// The selected key: edits select the key they make, undo restores the selection.
    selected_key: Option<usize>,
    message: Option<Message>,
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
            truth_source: None,
            mesh: None,
            fill: Fill::default(),
            contacts: Contacts::default(),
            selected_key: None,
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

    /// The document imported from the file at `path`.
    #[must_use]
    pub fn with_source(mut self, path: PathBuf) -> Self {
        self.source = Some(path);
        self
    }

    /// The document with the character's mesh (skinned on its skeleton).
    #[must_use]
    pub fn with_mesh(mut self, mesh: Arc<CharacterMesh>) -> Self {
        self.mesh = Some(mesh);
        self
    }

    /// The document with the motion its keys were taken from (FK of every frame); ignored when
    /// its length is not the clip's.
    #[must_use]
    pub fn with_ground_truth(mut self, truth: Arc<GlobalMotion>) -> Self {
        if truth.frames() == self.frames() {
            self.ground_truth = Some(truth);
        }
        self
    }

    /// The document with how its source was read for the ground truth (kept by projects).
    #[must_use]
    pub fn with_truth_source(mut self, how: inbetween_io::project::GroundTruthSource) -> Self {
        self.truth_source = Some(how);
        self
    }

    /// How the source file was read for the ground truth, when there is one.
    #[must_use]
    pub fn truth_source(&self) -> Option<&inbetween_io::project::GroundTruthSource> {
        self.truth_source.as_ref()
    }

    /// The document with these contacts to start with (not an undo step).
    #[must_use]
    pub fn with_contacts(mut self, contacts: Contacts) -> Self {
        self.contacts = contacts;
        self
    }

    /// The document with the fill method a project chose: kept when offered now, PC-MRL (or
    /// not) chosen when the model comes.
    #[must_use]
    pub fn with_method(mut self, method: FillMethod) -> Self {
        self.wants_learned = method.is_learned();
        if self.methods().contains(&method) {
            self.interpolator = method;
        }
        self
    }

    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The file the document was imported from.
    #[must_use]
    pub fn source(&self) -> Option<&PathBuf> {
        self.source.as_ref()
    }

    #[must_use]
    pub fn skeleton(&self) -> &Arc<Skeleton> {
        &self.skeleton
    }

    /// The skeleton read as a human body; `None` when it could not be (no point cloud, pins or
    /// mirroring then).
    #[must_use]
    pub fn anatomy(&self) -> Option<&Arc<Anatomy>> {
        self.anatomy.as_ref()
    }

    /// The body map the anatomy was read with, when the user gave one (else the guess).
    #[must_use]
    pub fn body_map(&self) -> Option<&BodyMap> {
        self.body_map.as_ref()
    }

    #[must_use]
    pub fn keys(&self) -> &Keyframes {
        &self.keys
    }

    #[must_use]
    pub fn fps(&self) -> f32 {
        self.fps
    }

    /// The clip's fill method.
    #[must_use]
    pub fn interpolator(&self) -> FillMethod {
        self.interpolator
    }

    #[must_use]
    pub fn model(&self) -> &ModelStatus {
        &self.model
    }

    /// The imported motion the keys were taken from (FK of every frame).
    #[must_use]
    pub fn ground_truth(&self) -> Option<&GlobalMotion> {
        self.ground_truth.as_deref()
    }

    /// The character's mesh (glTF characters).
    #[must_use]
    pub fn mesh(&self) -> Option<&Arc<CharacterMesh>> {
        self.mesh.as_ref()
    }

    /// The latest in-betweens.
    #[must_use]
    pub fn fill(&self) -> &Fill {
        &self.fill
    }

    #[must_use]
    pub fn contacts(&self) -> &Contacts {
        &self.contacts
    }

    #[must_use]
    pub fn selected_key(&self) -> Option<usize> {
        self.selected_key
    }

    /// The message for the user, until dismissed.
    #[must_use]
    pub fn message(&self) -> Option<&Message> {
        self.message.as_ref()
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

    /// The model is being looked up (it comes with [`Self::set_model`]); with `choose_it` it is
    /// chosen when it comes, whatever method the user chose before (after adapting to this
    /// character).
    pub fn look_for_model(&mut self, choose_it: bool) {
        self.model = ModelStatus::Loading;
        self.wants_learned |= choose_it;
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

    /// What an edit at `frame` starts from: the key there, else the pose shown there.
    #[must_use]
    pub fn pose_to_edit(&self, frame: usize) -> Pose {
        self.keys
            .get(frame)
            .cloned()
            .unwrap_or_else(|| self.pose_at(frame))
    }

    /// Copies parts of keys (the dope sheet's Ctrl+C), frames counted from the first.
    pub fn copy_keys(&self, parts: &[KeyPart]) -> Result<CopiedKeys, EditError> {
        let Some(first) = parts.iter().map(|p| p.frame).min() else {
            return Err(EditError::NothingToCopy);
        };
        let mut copied = Vec::new();
        for p in parts {
            let (Some(pose), Some(meta)) = (self.keys.get(p.frame), self.keys.meta(p.frame)) else {
                return Err(EditError::NoKey(p.frame));
            };
            let joints = p.joints.clone().or_else(|| meta.joints.clone());
            copied.push((p.frame - first, pose.clone(), joints, meta.kind));
        }
        Ok(CopiedKeys {
            fingerprint: self.skeleton.fingerprint(),
            keys: copied,
        })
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
        if let Err(e) = result {
            self.message = Some(Message {
                is_error: true,
                text: e.to_string(),
            });
        }
    }

    fn try_apply(&mut self, command: EditCommand) -> Result<(), EditError> {
        match command {
            EditCommand::AddKey { frame } => self.set_key("Add key", frame, self.pose_at(frame))?,
            EditCommand::DeleteKey { frame } => self.delete_key(frame)?,
            EditCommand::ToggleKey { frame } => self.toggle_key(frame)?,
            EditCommand::MoveKey { from, to } => self.move_key(from, to)?,
            EditCommand::KeyJoints { frame, joints } => self.key_joints(frame, joints)?,
            EditCommand::SelectKey(frame) => {
                self.selected_key = frame.filter(|f| self.keys.contains(*f));
            }
            EditCommand::SetFrames(frames) => self.set_frames(frames)?,
            EditCommand::SetFps(fps) => self.set_fps(fps)?,
            EditCommand::SetInterpolator(method) => self.set_interpolator(method)?,
            EditCommand::BeginGroup => self.begin_group(),
            EditCommand::EndGroup => self.group_depth = self.group_depth.saturating_sub(1),
            EditCommand::Undo => self.undo_redo(true),
            EditCommand::Redo => self.undo_redo(false),
            EditCommand::RetimeKeys { label, moves } => self.retime_keys(label, &moves)?,
            EditCommand::ScaleKeys {
                parts,
                pivot,
                factor,
            } => self.scale_keys(&parts, pivot, factor)?,
            EditCommand::DeleteKeys(parts) => self.delete_keys(&parts)?,
            EditCommand::PasteKeys { at, keys } => self.paste_keys(at, &keys)?,
            EditCommand::SetKeyKind { frames, kind } => self.set_key_kind(&frames, kind)?,
            EditCommand::SetIntervalMethod { frame, method } => {
                self.set_interval_method(frame, method)?;
            }
            EditCommand::SetTangentMode {
                frame,
                mode,
                channel,
            } => self.edit_keys("Handle type", |keys| {
                keys.set_tangent_mode(frame, mode)?;
                if let Some(c) = channel {
                    keys.clear_free_tangents(frame, Some(c))?;
                }
                Ok(())
            })?,
            EditCommand::SetFreeTangent { frame, tangent } => {
                self.edit_keys("Move handle", |keys| {
                    keys.set_free_tangent(frame, tangent)?;
                    Ok(())
                })?;
            }
            EditCommand::ResetHandles { frame, channel } => {
                self.edit_keys("Reset handles", |keys| {
                    keys.clear_free_tangents(frame, channel)?;
                    Ok(())
                })?;
            }
            EditCommand::PoseJoint {
                frame,
                joint,
                rot_local,
                root_pos,
            } => self.pose_joint(frame, JointTurn::new(joint, rot_local, root_pos))?,
            EditCommand::SetKeyJoint {
                frame,
                joint,
                rot_local,
                root_pos,
            } => self.set_key_joint(frame, JointTurn::new(joint, rot_local, root_pos))?,
            EditCommand::SetPose { label, frame, pose } => self.set_pose(label, frame, pose)?,
            EditCommand::MirrorPose { frame, mode, joint } => {
                self.mirror_pose(frame, mode, joint)?;
            }
            EditCommand::SetBodyMap(map) => self.set_body_map(map)?,
            EditCommand::SetContactAuto(auto) => self.set_contact_auto(auto),
            EditCommand::SetContactThresholds(thresholds) => {
                self.set_contact_thresholds(thresholds)?;
            }
            EditCommand::AddPin(pin) => self.add_pin(pin)?,
            EditCommand::SolveKeysToPins => {
                let pins = self.contacts.pins.clone();
                self.solve_keys_to(&pins, "Solve keys to pins")?;
            }
            EditCommand::RemovePin { joint, frame } => self.remove_pin(joint, frame)?,
            EditCommand::ShowMessage(m) => self.message = Some(m),
            EditCommand::DismissMessage => self.message = None,
        }
        Ok(())
    }

    // Keys one at a time.

    fn delete_key(&mut self, frame: usize) -> Result<(), EditError> {
        self.edit_keys("Delete key", |keys| {
            keys.remove(frame)?;
            Ok(())
        })?;
        if self.selected_key == Some(frame) {
            self.selected_key = None;
        }
        Ok(())
    }

    /// Deletes the key at `frame`, or keys the ground truth's pose there (else the pose shown).
    fn toggle_key(&mut self, frame: usize) -> Result<(), EditError> {
        if frame >= self.frames() {
            return Err(EditError::PastTheEnd {
                frame,
                frames: self.frames(),
            });
        }
        if self.keys.contains(frame) {
            return self.delete_key(frame);
        }
        let pose = self
            .truth_pose(frame)
            .unwrap_or_else(|| self.pose_at(frame));
        self.set_key("Add key", frame, pose)
    }

    fn move_key(&mut self, from: usize, to: usize) -> Result<(), EditError> {
        if from != to {
            self.edit_keys("Move key", |keys| Ok(keys.move_key(from, to)?))?;
        }
        self.selected_key = Some(to);
        Ok(())
    }

    /// Keys the pose to edit at `frame`: all joints, or only `joints`.
    fn key_joints(&mut self, frame: usize, joints: Option<Vec<usize>>) -> Result<(), EditError> {
        let pose = self.pose_to_edit(frame);
        let Some(js) = joints else {
            return self.set_key("Add key", frame, pose);
        };
        if js.is_empty() {
            return Err(EditError::NoJointsToKey);
        }
        self.edit_keys("Key joints", |keys| {
            Ok(keys.insert_joints(frame, pose, &js)?)
        })?;
        self.selected_key = Some(frame);
        Ok(())
    }

    // The clip's length, rate and method.

    fn set_frames(&mut self, frames: usize) -> Result<(), EditError> {
        let frames = frames.clamp(2, 100_000);
        if frames != self.frames() {
            self.edit_keys("Change length", |keys| {
                keys.set_frames(frames)
                    .map_err(|source| EditError::Shorten { frames, source })
            })?;
        }
        Ok(())
    }

    fn set_fps(&mut self, fps: f32) -> Result<(), EditError> {
        if !(fps.is_finite() && (1.0..=1000.0).contains(&fps)) {
            return Err(EditError::FrameRate(fps));
        }
        if (fps - self.fps).abs() > f32::EPSILON {
            self.snapshot("Change frame rate");
            self.fps = fps;
            self.revision += 1;
        }
        Ok(())
    }

    fn set_interpolator(&mut self, method: FillMethod) -> Result<(), EditError> {
        if !self.methods().contains(&method) {
            return Err(EditError::NeedsModel(method));
        }
        self.wants_learned = method.is_learned();
        if method != self.interpolator {
            self.interpolator = method;
            self.revision += 1;
        }
        Ok(())
    }

    /// Starts a group of commands that undo as one (groups nest).
    fn begin_group(&mut self) {
        if self.group_depth == 0 {
            self.group_snapshot_taken = false;
        }
        self.group_depth += 1;
    }

    // Many keys at once (the dope sheet).

    fn retime_keys(
        &mut self,
        label: &'static str,
        moves: &[(KeyPart, usize)],
    ) -> Result<(), EditError> {
        self.edit_keys(label, |keys| {
            *keys = retime(keys, moves)?;
            Ok(())
        })
    }

    /// Where [`EditCommand::ScaleKeys`] takes the parts, and the clip's length after it.
    pub fn scaled_keys(
        &self,
        parts: &[KeyPart],
        pivot: usize,
        factor: f32,
    ) -> Result<ScaledKeys, EditError> {
        keys::scale(&self.keys, parts, pivot, factor)
    }

    fn scale_keys(
        &mut self,
        parts: &[KeyPart],
        pivot: usize,
        factor: f32,
    ) -> Result<(), EditError> {
        let scaled = self.scaled_keys(parts, pivot, factor)?;
        let grew = scaled.frames > self.frames();
        self.edit_keys("Retime keys", |keys| {
            if grew {
                keys.set_frames(scaled.frames)?;
            }
            *keys = retime(keys, &scaled.moves)?;
            Ok(())
        })?;
        let mut notes = Vec::new();
        if grew {
            notes.push(format!("the clip grew to {} frames", scaled.frames));
        }
        for (from, to) in &scaled.joined {
            notes.push(format!(
                "the key from frame {from} joined the key at {to} (it landed a frame from it)"
            ));
        }
        if !notes.is_empty() {
            self.message = Some(Message {
                is_error: false,
                text: format!("Retimed ×{factor}: {}", notes.join("; ")),
            });
        }
        Ok(())
    }

    fn delete_keys(&mut self, parts: &[KeyPart]) -> Result<(), EditError> {
        self.edit_keys("Delete keys", |keys| {
            *keys = delete_parts(keys, parts)?;
            Ok(())
        })?;
        self.selected_key = None;
        Ok(())
    }

    /// Pastes copied keys with the first at `at`, when they are of this skeleton and fit.
    fn paste_keys(&mut self, at: usize, copied: &CopiedKeys) -> Result<(), EditError> {
        if copied.fingerprint != self.skeleton.fingerprint() {
            return Err(EditError::OtherSkeleton {
                copied: copied.fingerprint.clone(),
                this: self.skeleton.fingerprint(),
            });
        }
        let frames = self.frames();
        self.edit_keys("Paste keys", |keys| {
            for (offset, pose, joints, kind) in &copied.keys {
                let frame = at + offset;
                if frame >= frames {
                    return Err(EditError::PastePastTheEnd(frame));
                }
                match joints {
                    Some(js) => keys.insert_joints(frame, pose.clone(), js),
                    None => keys.insert(frame, pose.clone()).map(|_| ()),
                }?;
                keys.set_kind(frame, *kind)?;
            }
            Ok(())
        })
    }

    fn set_key_kind(&mut self, frames: &[usize], kind: KeyKind) -> Result<(), EditError> {
        self.edit_keys("Key type", |keys| {
            for &f in frames {
                keys.set_kind(f, kind)?;
            }
            Ok(())
        })
    }

    /// The method of the interval from the key at `frame` (`None`: the clip's).
    fn set_interval_method(
        &mut self,
        frame: usize,
        method: Option<FillMethod>,
    ) -> Result<(), EditError> {
        if method == Some(FillMethod::Pcmrl) && !self.methods().contains(&FillMethod::Pcmrl) {
            return Err(EditError::NoLearnedModel);
        }
        self.edit_keys("Interval method", |keys| {
            keys.set_method_to_next(frame, method)?;
            Ok(())
        })
    }

    // Poses.

    /// Turns a joint of the pose to edit at `frame` (keying it there).
    fn pose_joint(&mut self, frame: usize, turn: JointTurn) -> Result<(), EditError> {
        turn.check(&self.skeleton)?;
        let mut pose = self.pose_to_edit(frame);
        turn.apply(&mut pose);
        self.set_key("Pose", frame, pose)
    }

    /// Turns a joint of the key at `frame` (the graph view's curves).
    fn set_key_joint(&mut self, frame: usize, turn: JointTurn) -> Result<(), EditError> {
        turn.check(&self.skeleton)?;
        let Some(mut pose) = self.keys.get(frame).cloned() else {
            return Err(EditError::NoKey(frame));
        };
        turn.apply(&mut pose);
        self.set_key("Edit curve", frame, pose)
    }

    /// Keys a whole pose, when it is of this skeleton and all numbers.
    fn set_pose(&mut self, label: &'static str, frame: usize, pose: Pose) -> Result<(), EditError> {
        if pose.rot_local.len() != self.skeleton.len() {
            return Err(EditError::PoseJoints {
                pose: pose.rot_local.len(),
                skeleton: self.skeleton.len(),
            });
        }
        if !(pose.root_pos.is_finite()
            && pose
                .rot_local
                .iter()
                .all(|q| q.is_finite() && q.length() > 0.5))
        {
            return Err(EditError::NotANumber);
        }
        self.set_key(label, frame, pose)
    }

    /// Mirrors the pose to edit at `frame` (only the subtree of `joint`, when given).
    fn mirror_pose(
        &mut self,
        frame: usize,
        mode: PoseMirror,
        joint: Option<usize>,
    ) -> Result<(), EditError> {
        let Some(anatomy) = self.anatomy.clone() else {
            return Err(EditError::NoSidesToMirror);
        };
        let only = match joint {
            None => None,
            Some(j) if j < self.skeleton.len() => {
                Some(inbetween_core::anatomy::subtree(&self.skeleton, j))
            }
            Some(j) => return Err(EditError::NoJoint(j)),
        };
        let pose = self.pose_to_edit(frame);
        let mirrored = mirror_pose(&self.skeleton, &anatomy.pairs, &pose, mode, only.as_deref());
        self.set_key(mode.label(), frame, mirrored)
    }

    // The body map and contacts.

    /// Reads the body from `map`, or (without one) guesses it from the skeleton.
    fn set_body_map(&mut self, map: Option<Box<BodyMap>>) -> Result<(), EditError> {
        let anatomy = match &map {
            Some(map) => Anatomy::from_body_map(&self.skeleton, map)?,
            None => Anatomy::analyse(&self.skeleton).map_err(EditError::NoBody)?,
        };
        self.anatomy = Some(Arc::new(anatomy));
        self.body_map = map.map(|m| *m);
        self.revision += 1;
        Ok(())
    }

    fn set_contact_auto(&mut self, auto: bool) {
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

    fn set_contact_thresholds(&mut self, thresholds: ContactThresholds) -> Result<(), EditError> {
        thresholds.validate()?;
        let mut contacts = self.contacts.clone();
        contacts.thresholds = thresholds;
        self.set_contacts("Contact thresholds", contacts);
        Ok(())
    }

    /// Adds a pin, merged with the pins of the same joint it overlaps or touches.
    fn add_pin(&mut self, pin: ContactRange) -> Result<(), EditError> {
        let pin = self.checked_pin(pin)?;
        let mut contacts = self.contacts.clone();
        let (mut start, mut end) = (pin.start, pin.end);
        contacts.pins.retain(|p| {
            let touches = p.joint == pin.joint && p.start <= end + 1 && start <= p.end + 1;
            if touches {
                start = start.min(p.start);
                end = end.max(p.end);
            }
            !touches
        });
        let merged = ContactRange {
            joint: pin.joint,
            start,
            end,
        };
        contacts.pins.push(merged);
        contacts.pins.sort_by_key(|p| (p.joint, p.start));
        // The pin and its keys are one undo step.
        self.begin_group();
        self.set_contacts("Pin", contacts);
        let solved = self.solve_keys_to(&[merged], "Pin");
        self.group_depth = self.group_depth.saturating_sub(1);
        solved
    }

    /// The keys inside pins that put their hand or foot elsewhere than the pin holds it.
    #[must_use]
    pub fn keys_off_pins(&self) -> Vec<PinnedKeyOff> {
        pins::keys_off_pins(
            &self.skeleton,
            &self.keys,
            self.interpolator,
            &self.contacts.pins,
        )
    }

    /// Solves the keys inside `pins` to the pins ([`pins::solve_keys_to_pins`]); names the keys
    /// the limb cannot reach from.
    fn solve_keys_to(
        &mut self,
        pins: &[ContactRange],
        label: &'static str,
    ) -> Result<(), EditError> {
        let (skeleton, default) = (self.skeleton.clone(), self.interpolator);
        let mut unreached = Vec::new();
        self.edit_keys(label, |keys| {
            let (solved, missed) = pins::solve_keys_to_pins(&skeleton, keys, default, pins)?;
            *keys = solved;
            unreached = missed;
            Ok(())
        })?;
        if !unreached.is_empty() {
            let named: Vec<String> = unreached
                .iter()
                .map(|o| {
                    format!(
                        "the key at frame {} ({:.0} cm off)",
                        o.frame,
                        o.off_m * 100.0
                    )
                })
                .collect();
            self.message = Some(Message {
                is_error: true,
                text: format!(
                    "{} cannot reach where its pin holds it from {}: move those keys or the pin",
                    self.skeleton.joint(unreached[0].pin.joint).name,
                    named.join(", ")
                ),
            });
        }
        Ok(())
    }

    /// Removes the pins of `joint` over `frame`.
    fn remove_pin(&mut self, joint: usize, frame: usize) -> Result<(), EditError> {
        let mut contacts = self.contacts.clone();
        let before = contacts.pins.len();
        contacts
            .pins
            .retain(|p| !(p.joint == joint && p.contains(frame)));
        if contacts.pins.len() == before {
            return Err(EditError::NoPin(frame));
        }
        self.set_contacts("Remove pin", contacts);
        Ok(())
    }

    /// The contact pass the fill runs: pins and automatic contacts, on a body.
    #[must_use]
    pub fn contact_pass(&self) -> Option<ContactPass> {
        let anatomy = self.anatomy.clone()?;
        self.contacts.active().then(|| ContactPass {
            anatomy,
            auto: self.contacts.auto.then_some(self.contacts.thresholds),
            pins: self.contacts.pins.clone(),
        })
    }

    /// Takes a fill the worker finished: it shows from now on unless it answers an older request
    /// than the fill on screen (the newest request wins), or another document (revisions of each
    /// document lie in their own range). Not an edit: nothing to undo, no new revision.
    pub fn accept_fill(&mut self, result: FillResult) {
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
        self.fill.floor = result.floor;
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
            Err(e) => self.fill.error = Some(Arc::new(e)),
        }
    }

    /// Keys `pose` at `frame` (replacing a key there) and selects it.
    fn set_key(&mut self, label: &'static str, frame: usize, pose: Pose) -> Result<(), EditError> {
        self.edit_keys(label, |keys| {
            keys.insert(frame, pose)?;
            Ok(())
        })?;
        self.selected_key = Some(frame);
        Ok(())
    }

    /// A pin on an end effector inside the clip, held at the joint the contact pass holds
    /// (the ankle for a toe), or why not.
    fn checked_pin(&self, pin: ContactRange) -> Result<ContactRange, EditError> {
        let Some(anatomy) = self.anatomy.as_deref() else {
            return Err(EditError::PinsNeedABody);
        };
        let name = |j: usize| {
            self.skeleton
                .joints()
                .get(j)
                .map_or_else(|| format!("joint {j}"), |x| x.name.clone())
        };
        let Some(joint) = pinned_joint(anatomy, pin.joint) else {
            let e = anatomy.end_effectors;
            return Err(EditError::NotAHandOrFoot {
                joint: name(pin.joint),
                end_effectors: [e.left_hand, e.right_hand, e.left_foot, e.right_foot].map(name),
            });
        };
        let (start, end) = (pin.start.min(pin.end), pin.start.max(pin.end));
        if end >= self.frames() {
            return Err(EditError::PinPastTheEnd {
                start,
                end,
                frames: self.frames(),
            });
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
        edit: impl FnOnce(&mut Keyframes) -> Result<(), EditError>,
    ) -> Result<(), EditError> {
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
            selected_key: self.selected_key,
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
            selected_key: std::mem::replace(&mut self.selected_key, snap.selected_key),
            contacts: std::mem::replace(&mut self.contacts, snap.contacts),
        });
        self.revision += 1;
    }
}

/// One joint's new local rotation, and for the root its new position too.
struct JointTurn {
    joint: usize,
    rot_local: Quat,
    root_pos: Option<Vec3>,
}

impl JointTurn {
    fn new(joint: usize, rot_local: Quat, root_pos: Option<Vec3>) -> Self {
        Self {
            joint,
            rot_local,
            root_pos,
        }
    }

    /// Why the turn cannot be made in `skeleton`, if it cannot.
    fn check(&self, skeleton: &Skeleton) -> Result<(), EditError> {
        if self.joint >= skeleton.len() {
            return Err(EditError::NoJoint(self.joint));
        }
        if !(self.rot_local.is_finite() && self.rot_local.length() > 0.5)
            || self.root_pos.is_some_and(|p| !p.is_finite())
        {
            return Err(EditError::NotANumber);
        }
        Ok(())
    }

    fn apply(&self, pose: &mut Pose) {
        pose.rot_local[self.joint] = self.rot_local.normalize();
        if let Some(p) = self.root_pos {
            pose.root_pos = p;
        }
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
    fn a_key_a_pin_cannot_reach_is_named_and_left_as_it_was() {
        let mut d = doc();
        let e = d.anatomy.as_deref().expect("a body").end_effectors;
        let keys = d.keys().key_frames();
        let (a, b) = (keys[1], keys[2]);
        // The second key's body a metre and a half on: its leg cannot reach the first's foot.
        let mut far = d.keys().get(b).cloned().expect("key");
        far.root_pos.x += 1.5;
        d.apply(EditCommand::SetPose {
            label: "far",
            frame: b,
            pose: far.clone(),
        });
        d.apply(EditCommand::AddPin(ContactRange {
            joint: e.left_ankle,
            start: a,
            end: b,
        }));
        assert_eq!(d.contacts.pins.len(), 1, "the pin is kept");
        assert_eq!(d.keys().get(b), Some(&far), "the key is left as it was");
        let m = d.message().expect("a message");
        assert!(
            m.text.contains(&format!("the key at frame {b}")),
            "{}",
            m.text
        );
        let off = d.keys_off_pins();
        assert_eq!(off.iter().map(|o| o.frame).collect::<Vec<_>>(), vec![b]);
        assert!(off[0].off_m > 1.0);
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
        d.apply(EditCommand::AddKey { frame: 5 });
        assert!(d.keys.contains(5), "key added at the playhead");
        assert_eq!(d.selected_key, Some(5));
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
        assert_eq!(d.selected_key, Some(from + 3));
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
    fn refused_edits_are_typed_and_say_what_the_user_reads() {
        let mut d = doc();
        let frames = d.frames();
        let past = d.try_apply(EditCommand::ToggleKey { frame: frames });
        assert_eq!(
            past,
            Err(EditError::PastTheEnd {
                frame: frames,
                frames
            })
        );
        assert_eq!(
            past.unwrap_err().to_string(),
            format!("frame {frames} is past the end of the clip ({frames} frames)")
        );
        let fps = d.try_apply(EditCommand::SetFps(0.0)).unwrap_err();
        assert_eq!(fps, EditError::FrameRate(0.0));
        assert_eq!(fps.to_string(), "frame rate 0: expected 1 to 1000 fps");
        d.apply(EditCommand::SetFps(0.0));
        assert_eq!(
            d.message().map(|m| m.text.as_str()),
            Some("frame rate 0: expected 1 to 1000 fps"),
            "the message is the error's text"
        );
    }

    #[test]
    fn old_fills_do_not_replace_newer_ones() {
        let mut d = doc();
        let mk = |revision| FillResult {
            revision,
            method: FillMethod::Cubic,
            secs: 0.001,
            outcome: Err(FillError::NoModel(FillMethod::Pcmrl)),
            lerp: None,
            contacts: Vec::new(),
            floor: None,
        };
        for frame in 1..=5 {
            d.apply(EditCommand::AddKey { frame });
        }
        let now = d.revision();
        d.accept_fill(mk(now - 1));
        d.accept_fill(mk(now - 3));
        assert_eq!(d.fill.revision, now - 1);
        // An answer for another document is not this one's.
        let other = doc();
        d.accept_fill(mk(other.revision()));
        assert_eq!(d.fill.revision, now - 1);
    }
}
