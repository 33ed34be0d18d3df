//! BVH import and export. Import parses the text (hierarchy, then motion frame by frame), guesses
//! units and the up axis from frame 0, and converts once into the core's frame (Y up, +Z forward,
//! metres): a [`Skeleton`] and a [`Clip`]. Export writes a skeleton and clip back as BVH text.

mod error;
mod export;
mod import;
mod lexer;
#[cfg(test)]
mod tests;

use std::fmt;
use std::str::FromStr;

pub use error::BvhError;
pub(crate) use error::quote;
pub use export::{save_bvh, write_bvh};
pub use import::{load_bvh, parse_bvh, parse_bvh_bytes};

use inbetween_core::{Clip, Skeleton};

/// A coordinate axis of a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub const ALL: [Self; 3] = [Self::X, Self::Y, Self::Z];

    /// 0, 1 or 2.
    #[must_use]
    pub fn index(self) -> usize {
        match self {
            Self::X => 0,
            Self::Y => 1,
            Self::Z => 2,
        }
    }

    /// The axis as a letter, as BVH channel names spell it.
    #[must_use]
    pub fn letter(self) -> char {
        match self {
            Self::X => 'X',
            Self::Y => 'Y',
            Self::Z => 'Z',
        }
    }
}

impl FromStr for Axis {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text.trim() {
            "x" | "X" => Ok(Self::X),
            "y" | "Y" => Ok(Self::Y),
            "z" | "Z" => Ok(Self::Z),
            other => Err(format!("`{other}` is not an axis (expected x, y or z)")),
        }
    }
}

/// One BVH channel: a position or a rotation (degrees) along or about an axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    Position(Axis),
    Rotation(Axis),
}

impl Channel {
    /// Parses `Xposition`, `Zrotation`… (case-insensitive).
    #[must_use]
    pub fn parse(name: &str) -> Option<Self> {
        let (axis, kind) = name.split_at_checked(1)?;
        let axis = axis.parse::<Axis>().ok()?;
        if kind.eq_ignore_ascii_case("position") {
            Some(Self::Position(axis))
        } else if kind.eq_ignore_ascii_case("rotation") {
            Some(Self::Rotation(axis))
        } else {
            None
        }
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Position(a) => write!(f, "{}position", a.letter()),
            Self::Rotation(a) => write!(f, "{}rotation", a.letter()),
        }
    }
}

/// The channels of every joint, in skeleton order, as a file listed them.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ChannelLayout {
    pub joints: Vec<Vec<Channel>>,
}

/// A three-axis Euler order: `ZXY` means `R = Rz · Rx · Ry` (the BVH reading of
/// `Zrotation Xrotation Yrotation`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum RotationOrder {
    XYZ,
    XZY,
    YXZ,
    YZX,
    #[default]
    ZXY,
    ZYX,
}

impl RotationOrder {
    /// The axes in product order.
    #[must_use]
    pub fn axes(self) -> [Axis; 3] {
        use Axis::{X, Y, Z};
        match self {
            Self::XYZ => [X, Y, Z],
            Self::XZY => [X, Z, Y],
            Self::YXZ => [Y, X, Z],
            Self::YZX => [Y, Z, X],
            Self::ZXY => [Z, X, Y],
            Self::ZYX => [Z, Y, X],
        }
    }

    /// The order of three distinct axes, if they are.
    #[must_use]
    pub fn from_axes(axes: [Axis; 3]) -> Option<Self> {
        [
            Self::XYZ,
            Self::XZY,
            Self::YXZ,
            Self::YZX,
            Self::ZXY,
            Self::ZYX,
        ]
        .into_iter()
        .find(|o| o.axes() == axes)
    }

    /// glam's intrinsic order of the same name (`from_euler(ZXY, a, b, c) = Rz(a)·Rx(b)·Ry(c)`).
    pub(crate) fn glam(self) -> glam::EulerRot {
        match self {
            Self::XYZ => glam::EulerRot::XYZ,
            Self::XZY => glam::EulerRot::XZY,
            Self::YXZ => glam::EulerRot::YXZ,
            Self::YZX => glam::EulerRot::YZX,
            Self::ZXY => glam::EulerRot::ZXY,
            Self::ZYX => glam::EulerRot::ZYX,
        }
    }
}

impl FromStr for RotationOrder {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let mut axes = [Axis::X; 3];
        let chars: Vec<char> = text.trim().chars().collect();
        let parsed = chars.len() == 3
            && chars
                .iter()
                .zip(&mut axes)
                .all(|(c, slot)| c.to_string().parse().map(|a| *slot = a).is_ok());
        parsed
            .then(|| Self::from_axes(axes))
            .flatten()
            .ok_or_else(|| {
                format!("`{text}` is not a rotation order (expected three distinct axes, e.g. ZXY)")
            })
    }
}

/// How to read a BVH file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BvhImportOptions {
    /// Metres per file unit; `None` guesses it from the standing height (a 1.7 m person).
    pub units: Option<f32>,
    /// The file's up axis; `None` detects it from frame 0 (BVH is nearly always Y up).
    pub up: Option<Axis>,
    /// Turn the character 180° about Y, for files whose character faces −Z.
    pub facing_fix: bool,
    /// Frames per second to use instead of the header's `Frame Time:`.
    pub fps: Option<f32>,
}

/// How to write a BVH file.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhExportOptions {
    /// Metres per written unit: 1 writes metres, 0.01 centimetres.
    pub metres_per_unit: f64,
    /// Euler order of joints that the layout does not cover.
    pub rotation_order: RotationOrder,
    /// Channels per joint as a file had them (from [`BvhInfo::channels`]); joints keep them where
    /// the motion allows, and get what they lack (position channels for animated offsets, a full
    /// three-axis rotation where one or two axes cannot express the motion). Ignored when its
    /// joint count differs from the skeleton's.
    pub layout: Option<ChannelLayout>,
    /// `Frame Time:` to write; `None` uses the clip's frame rate (1/30 s without a clip).
    pub frame_time_secs: Option<f64>,
}

impl Default for BvhExportOptions {
    fn default() -> Self {
        Self {
            metres_per_unit: 1.0,
            rotation_order: RotationOrder::ZXY,
            layout: None,
            frame_time_secs: None,
        }
    }
}

/// What an import found out about a file.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhInfo {
    /// Name of the units (`cm`, `cmu`, …; `custom` for an override that is no known unit).
    pub units_name: &'static str,
    /// Metres per file unit, as applied.
    pub metres_per_unit: f32,
    /// Whether the units were guessed (true) or given in [`BvhImportOptions::units`].
    pub units_guessed: bool,
    /// Height of frame 0 (the rest pose without frames) along the up axis, metres.
    pub standing_height_m: f32,
    /// The up axis that frame 0 suggests.
    pub up_detected: Axis,
    /// The up axis that was converted to Y (the override, or the detected one).
    pub up_used: Axis,
    /// Whether the character was turned 180° about Y ([`BvhImportOptions::facing_fix`]).
    pub facing_fixed: bool,
    /// `Frame Time:` from the header, seconds.
    pub frame_time_secs: f64,
    /// `Frames:` from the header.
    pub frames: usize,
    /// Every joint's channels, in skeleton order, for faithful export.
    pub channels: ChannelLayout,
    /// Things the user should know (a facing that looks wrong, ignored extra lines, …).
    pub warnings: Vec<String>,
}

impl BvhInfo {
    /// Frames per second from the header.
    #[must_use]
    pub fn fps(&self) -> f64 {
        1.0 / self.frame_time_secs
    }

    /// How the file's axes were converted, in words (for an import report).
    #[must_use]
    pub fn axes_description(&self) -> String {
        let up = match self.up_used {
            Axis::Y => "Y up as in the file".to_string(),
            other => format!("{} up in the file, turned to Y up", other.letter()),
        };
        let facing = if self.facing_fixed {
            ", turned 180° about Y to face +Z"
        } else {
            ""
        };
        let detected = if self.up_detected == self.up_used {
            String::new()
        } else {
            format!(" (frame 0 suggested {} up)", self.up_detected.letter())
        };
        format!("{up}{facing}{detected}")
    }
}

/// An imported BVH file.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhFile {
    /// Metres, Y up, +Z forward.
    pub skeleton: Skeleton,
    /// The motion; `None` when the file has zero frames.
    pub clip: Option<Clip>,
    pub info: BvhInfo,
}

impl BvhFile {
    /// Export options that write this file back with its own channel layout, frame time and units.
    #[must_use]
    pub fn export_options(&self) -> BvhExportOptions {
        BvhExportOptions {
            metres_per_unit: f64::from(self.info.metres_per_unit),
            rotation_order: RotationOrder::ZXY,
            layout: Some(self.info.channels.clone()),
            frame_time_secs: Some(self.info.frame_time_secs),
        }
    }
}
