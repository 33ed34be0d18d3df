//! How the open document is looked at: the playhead and playback, the selected joint and the
//! overlays. None of it is saved in the project or undone; the app keeps the [`View`] next to the
//! [`Document`] and changes it only through [`View::apply`], which never touches the document
//! (no undo step, no new revision, no new fill).

use crate::backend::BodyGroup;
use crate::document::Document;
use thiserror::Error;

/// Colour of a body group (gamma-space RGB).
#[must_use]
pub fn group_color(group: Option<BodyGroup>) -> [f32; 3] {
    match group {
        Some(BodyGroup::SpineHead) => [0.86, 0.88, 0.92],
        Some(BodyGroup::LeftArm) => [0.30, 0.72, 0.98],
        Some(BodyGroup::RightArm) => [0.99, 0.58, 0.24],
        Some(BodyGroup::LeftLeg) => [0.38, 0.86, 0.55],
        Some(BodyGroup::RightLeg) => [0.96, 0.42, 0.60],
        None => [0.55, 0.57, 0.62],
    }
}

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

/// Why a change of the view was refused (the view is left as it was).
#[derive(Debug, Error, PartialEq, Eq)]
pub enum ViewError {
    #[error("a play range of frames {start}–{end} does not fit a clip of {frames} frames")]
    PlayRange {
        start: usize,
        end: usize,
        frames: usize,
    },
    #[error("no ground truth to compare with: this document was not imported from motion")]
    NoGroundTruth,
}

/// Every change to the view.
#[derive(Clone, Debug, PartialEq)]
#[must_use]
pub enum ViewCommand {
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
    SelectJoint(Option<usize>),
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
}

/// What the user is looking at. A new document starts with a new view.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// The frame on screen.
    playhead: usize,
    /// Fractional frame while playing.
    play_pos_frames: f64,
    playing: bool,
    looping: bool,
    /// Playback speed multiplier.
    speed: f32,
    /// Play only these frames (in and out, inclusive); `None`: the whole clip.
    play_range: Option<(usize, usize)>,
    selected_joint: Option<usize>,
    point_cloud: PointCloudSettings,
    /// Draw the ground truth (when there is one) as a ghost.
    show_ground_truth: bool,
    /// Onion skin: ghosts of the keys before and after the playhead.
    onion_skin: bool,
    /// Onion skin of the in-betweens too: a ghost every this many frames between those keys
    /// (0: none).
    onion_every: usize,
    /// A/B: LERP on the same keys overlaid on the fill.
    compare_lerp: bool,
    /// A/B side by side: the fill on the left, this on the right, one camera.
    side_by_side: Option<CompareWith>,
    /// Mesh, bones or both (for characters with a mesh).
    display: CharacterDisplay,
    /// The path of the selected joint over the whole clip.
    motion_trail: bool,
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
            selected_joint: None,
            point_cloud: PointCloudSettings::default(),
            // Both off until asked for (View menu): in the front and side views they lie over
            // the character, as Blender's onion skin is off until turned on.
            show_ground_truth: false,
            onion_skin: false,
            onion_every: 0,
            compare_lerp: false,
            side_by_side: None,
            display: CharacterDisplay::default(),
            motion_trail: true,
        }
    }
}

impl View {
    /// The frame on screen.
    #[must_use]
    pub fn playhead(&self) -> usize {
        self.playhead
    }

    #[must_use]
    pub fn playing(&self) -> bool {
        self.playing
    }

    #[must_use]
    pub fn looping(&self) -> bool {
        self.looping
    }

    /// Playback speed multiplier.
    #[must_use]
    pub fn speed(&self) -> f32 {
        self.speed
    }

    /// Whether the user set a play range (it may no longer fit a shortened clip).
    #[must_use]
    pub fn has_play_range(&self) -> bool {
        self.play_range.is_some()
    }

    /// The frames playback runs over (inclusive) in a clip of `frames`: the play range, or the
    /// whole clip.
    #[must_use]
    pub fn play_range(&self, frames: usize) -> (usize, usize) {
        let last = frames.saturating_sub(1);
        match self.play_range {
            Some((a, b)) if b <= last && a <= b => (a, b),
            _ => (0, last),
        }
    }

    #[must_use]
    pub fn selected_joint(&self) -> Option<usize> {
        self.selected_joint
    }

    #[must_use]
    pub fn point_cloud(&self) -> PointCloudSettings {
        self.point_cloud
    }

    /// Whether the ground truth (when there is one) is drawn as a ghost.
    #[must_use]
    pub fn show_ground_truth(&self) -> bool {
        self.show_ground_truth
    }

    /// Whether ghosts of the keys before and after the playhead are drawn.
    #[must_use]
    pub fn onion_skin(&self) -> bool {
        self.onion_skin
    }

    /// A ghost every this many in-betweens between those keys (0: none).
    #[must_use]
    pub fn onion_every(&self) -> usize {
        self.onion_every
    }

    /// Whether LERP on the same keys is overlaid on the fill.
    #[must_use]
    pub fn compare_lerp(&self) -> bool {
        self.compare_lerp
    }

    /// What the right half of the A/B side by side shows, when it is on.
    #[must_use]
    pub fn side_by_side(&self) -> Option<CompareWith> {
        self.side_by_side
    }

    /// Mesh, bones or both (for characters with a mesh).
    #[must_use]
    pub fn display(&self) -> CharacterDisplay {
        self.display
    }

    /// Whether the selected joint's path over the clip is drawn.
    #[must_use]
    pub fn motion_trail(&self) -> bool {
        self.motion_trail
    }

    /// Carries out one command on `doc`'s view; `Err` says why it was refused (the view is then
    /// unchanged).
    pub fn apply(&mut self, command: ViewCommand, doc: &Document) -> Result<(), ViewError> {
        let last = doc.frames().saturating_sub(1);
        match command {
            ViewCommand::SetPlayhead(frame) => self.set_playhead(frame.min(last)),
            ViewCommand::Step(delta) => {
                self.playing = false;
                let frame = (self.playhead as i64 + delta).clamp(0, last as i64) as usize;
                self.set_playhead(frame);
            }
            ViewCommand::SetPlaying(playing) => {
                let (first, last) = self.play_range(doc.frames());
                let outside = self.playhead < first || self.playhead > last;
                if playing && (outside || (!self.looping && self.playhead >= last)) {
                    self.set_playhead(first);
                }
                self.playing = playing;
            }
            ViewCommand::SetLooping(looping) => self.looping = looping,
            ViewCommand::SetPlayRange(range) => {
                self.play_range = match range {
                    None => None,
                    Some((a, b)) if a.max(b) > last => {
                        return Err(ViewError::PlayRange {
                            start: a,
                            end: b,
                            frames: doc.frames(),
                        });
                    }
                    Some((a, b)) => Some((a.min(b), a.max(b))),
                };
            }
            ViewCommand::SetSpeed(speed) => {
                self.speed = if speed.is_finite() {
                    speed.clamp(0.05, 8.0)
                } else {
                    1.0
                };
            }
            ViewCommand::Tick { dt_secs } => self.tick(dt_secs, doc),
            ViewCommand::SelectJoint(joint) => {
                self.selected_joint = joint.filter(|j| *j < doc.skeleton().len());
            }
            ViewCommand::SetPointCloud(mut s) => {
                s.sigma_m = if s.sigma_m.is_finite() {
                    s.sigma_m.clamp(0.0, 0.5)
                } else {
                    0.05
                };
                s.num_points = s.num_points.clamp(1, 65_536);
                self.point_cloud = s;
            }
            ViewCommand::SetShowGroundTruth(show) => self.show_ground_truth = show,
            ViewCommand::SetOnionSkin(show) => self.onion_skin = show,
            ViewCommand::SetOnionEvery(n) => self.onion_every = n.min(1000),
            ViewCommand::SetCompareLerp(show) => self.compare_lerp = show,
            ViewCommand::SetSideBySide(with) => {
                if with == Some(CompareWith::GroundTruth) && doc.ground_truth().is_none() {
                    return Err(ViewError::NoGroundTruth);
                }
                self.side_by_side = with;
            }
            ViewCommand::SetDisplay(display) => self.display = display,
            ViewCommand::SetMotionTrail(show) => self.motion_trail = show,
        }
        Ok(())
    }

    /// Keeps the view inside `doc` after an edit to it: a playhead past the end of a shortened
    /// clip moves to its last frame.
    pub fn follow(&mut self, doc: &Document) {
        let last = doc.frames().saturating_sub(1);
        if self.playhead > last {
            self.set_playhead(last);
        }
    }

    fn set_playhead(&mut self, frame: usize) {
        self.playhead = frame;
        self.play_pos_frames = frame as f64;
    }

    fn tick(&mut self, dt_secs: f32, doc: &Document) {
        if !self.playing || !dt_secs.is_finite() || dt_secs <= 0.0 {
            return;
        }
        let (first, last) = self.play_range(doc.frames());
        let (start, end) = (first as f64, last as f64 + 1.0);
        let mut pos = self.play_pos_frames + f64::from(dt_secs * doc.fps() * self.speed);
        if pos < start {
            pos = start;
        }
        if pos >= end - 1.0 {
            if self.looping {
                pos = start + (pos - start) % (end - start);
            } else {
                pos = end - 1.0;
                self.playing = false;
            }
        }
        self.play_pos_frames = pos;
        let frame = pos.floor().max(0.0) as usize;
        self.playhead = frame.clamp(first, last);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::document::EditCommand;
    use inbetween_io::character::default_character;

    fn doc() -> Document {
        Document::from_character(default_character().expect("bundled character"))
    }

    #[test]
    fn playback_loops_and_stepping_stops_it() {
        let (d, mut v) = (doc(), View::default());
        v.apply(ViewCommand::SetPlaying(true), &d).expect("plays");
        let frames = d.frames();
        let clip_secs = frames as f32 / d.fps();
        v.apply(
            ViewCommand::Tick {
                dt_secs: clip_secs * 1.5,
            },
            &d,
        )
        .expect("ticks");
        assert!(v.playing() && v.playhead() < frames);
        v.apply(ViewCommand::Step(1), &d).expect("steps");
        assert!(!v.playing());
    }

    #[test]
    fn view_commands_leave_the_document_and_its_undo_alone() {
        let (d, mut v) = (doc(), View::default());
        let (revision, keys) = (d.revision(), d.keys().clone());
        let joint = d.skeleton().len() - 1;
        for c in [
            ViewCommand::SetPlayhead(7),
            ViewCommand::Step(2),
            ViewCommand::SetPlayRange(Some((9, 3))),
            ViewCommand::SetPlaying(true),
            ViewCommand::Tick { dt_secs: 0.1 },
            ViewCommand::SetSpeed(2.0),
            ViewCommand::SelectJoint(Some(joint)),
            ViewCommand::SetOnionEvery(3),
            ViewCommand::SetCompareLerp(true),
            ViewCommand::SetSideBySide(Some(CompareWith::Lerp)),
            ViewCommand::SetDisplay(CharacterDisplay::Bones),
        ] {
            v.apply(c, &d).expect("a view change");
        }
        assert_eq!(d.revision(), revision, "no new fill");
        assert!(!d.can_undo(), "no undo step");
        assert_eq!(d.keys(), &keys);
        assert_eq!(v.play_range(d.frames()), (3, 9), "in and out in order");
        assert_eq!(v.selected_joint(), Some(joint));
    }

    #[test]
    fn refused_view_commands_leave_the_view_as_it_was() {
        let (d, mut v) = (doc(), View::default());
        let before = v.clone();
        let past = d.frames() + 10;
        let refused = v
            .apply(ViewCommand::SetPlayRange(Some((2, past))), &d)
            .expect_err("past the end");
        assert_eq!(
            refused,
            ViewError::PlayRange {
                start: 2,
                end: past,
                frames: d.frames()
            }
        );
        assert!(refused.to_string().contains("does not fit"), "{refused}");
        assert!(d.ground_truth().is_none());
        assert_eq!(
            v.apply(
                ViewCommand::SetSideBySide(Some(CompareWith::GroundTruth)),
                &d
            ),
            Err(ViewError::NoGroundTruth)
        );
        v.apply(ViewCommand::SelectJoint(Some(d.skeleton().len())), &d)
            .expect("no such joint: nothing selected");
        assert_eq!(v, before);
        v.apply(ViewCommand::SetPlayhead(past), &d)
            .expect("clamped");
        assert_eq!(
            v.playhead(),
            d.frames() - 1,
            "the playhead stays in the clip"
        );
    }

    #[test]
    fn the_playhead_follows_a_shorter_clip_and_an_undo() {
        let (mut d, mut v) = (doc(), View::default());
        let frames = d.frames();
        d.apply(EditCommand::SetFrames(frames + 20));
        v.apply(ViewCommand::SetPlayhead(frames + 15), &d)
            .expect("in the longer clip");
        v.follow(&d);
        assert_eq!(v.playhead(), frames + 15, "still inside: left alone");
        d.apply(EditCommand::Undo);
        v.follow(&d);
        assert_eq!(
            v.playhead(),
            frames - 1,
            "the last frame of the clip undone to"
        );
        d.apply(EditCommand::Redo);
        v.apply(ViewCommand::SetPlayhead(frames + 15), &d)
            .expect("in the longer clip");
        d.apply(EditCommand::SetFrames(frames + 10));
        v.follow(&d);
        assert_eq!(
            v.playhead(),
            frames + 9,
            "the last frame of the shortened clip"
        );
    }
}
