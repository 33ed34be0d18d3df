//! AMC text (with its [`AsfSkeleton`]) → a [`Clip`]. Each frame is a number on its own line and
//! then one line per bone: its name and its degrees of freedom in the ASF's `dof` order. A bone's
//! local rotation is `C · M · C⁻¹`, `C` from its `axis` and `M` from its values; the root's
//! values follow `:root order`.

use std::collections::HashMap;

use glam::{DQuat, DVec3, Quat, Vec3};

use super::skeleton::{AsfSkeleton, RootChannel, fixed_axes};
use super::{AsfError, quote};
use crate::bvh::Axis;
use crate::line_tokens::{ASCII_SPACE_AND_VERTICAL_TAB, LineTokens};
use inbetween_core::Clip;

/// What [`parse_amc`] read.
#[derive(Clone, Debug, PartialEq)]
pub struct AmcMotion {
    /// `None` when the file holds no frames.
    pub clip: Option<Clip>,
    /// Whether angles were radians (`:RADIANS`, or the ASF's `angle rad` without a header).
    pub radians: bool,
    pub warnings: Vec<String>,
}

/// How one bone's values are read.
struct BoneSlot {
    /// Values it takes on a line.
    dofs: usize,
    /// Index of its first value in a frame's values.
    first: usize,
    /// For each value, the axis it turns about in the parent's frame (`C · axis`, since
    /// `C · R(axis, θ) · C⁻¹ = R(C · axis, θ)`), or `None` for a translation.
    axes: Vec<Option<DVec3>>,
}

/// `R(u, θ) · q` for a unit axis `u`, with `(s, c) = sin_cos(θ / 2)`, written out: this runs
/// once per value of every frame, and stays cheap in unoptimised builds.
#[inline]
fn turn(u: DVec3, s: f64, c: f64, q: [f64; 4]) -> [f64; 4] {
    let (ax, ay, az, aw) = (u.x * s, u.y * s, u.z * s, c);
    let [bx, by, bz, bw] = q;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

/// f64 `[x, y, z, w]` → an f32 quaternion.
fn to_quat(q: [f64; 4]) -> Quat {
    Quat::from_xyzw(q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32)
}

/// The world axis of a coordinate axis turned by `c`.
fn turned(c: DQuat, axis: Axis) -> DVec3 {
    let e = match axis {
        Axis::X => DVec3::X,
        Axis::Y => DVec3::Y,
        Axis::Z => DVec3::Z,
    };
    c * e
}

/// Parses AMC text for `asf`, at `metres_per_unit` and `fps`. `source_name` names it in errors.
pub fn parse_amc(
    text: &str,
    source_name: &str,
    asf: &AsfSkeleton,
    metres_per_unit: f64,
    fps: f32,
) -> Result<AmcMotion, AsfError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if text.trim().is_empty() {
        return Err(AsfError::Empty {
            file: source_name.to_string(),
            expected: "`:FULLY-SPECIFIED`, `:DEGREES` and frames",
        });
    }
    let mut reader = AmcReader::new(text, source_name, asf, metres_per_unit);
    let mut cursor = LineTokens::new(text, &ASCII_SPACE_AND_VERTICAL_TAB);
    let mut line = 0;
    loop {
        line += 1;
        if line > 1 && !cursor.next_line() {
            break;
        }
        reader.read_line(&mut cursor, line)?;
    }
    reader.finish(fps)
}

/// Where each bone's values go in a frame, and how a bone line's name finds its slot.
struct Slots<'a> {
    asf: &'a AsfSkeleton,
    /// Slot 0 is the root; slot i + 1 is bone i (= core joint i + 1).
    slots: Vec<BoneSlot>,
    by_name: HashMap<&'a str, usize>,
    /// Slots whose line every frame must have.
    needed: usize,
    /// Values in one frame, over all slots.
    value_count: usize,
}

impl<'a> Slots<'a> {
    fn new(asf: &'a AsfSkeleton) -> Self {
        let mut slots = Vec::with_capacity(asf.bones.len() + 1);
        let root_c = fixed_axes(asf.root.axis, asf.root.orientation, asf.radians);
        slots.push(BoneSlot {
            dofs: asf.root.order.len(),
            first: 0,
            axes: asf
                .root
                .order
                .iter()
                .map(|c| match *c {
                    RootChannel::Translation(_) => None,
                    RootChannel::Rotation(a) => Some(turned(root_c, a)),
                })
                .collect(),
        });
        let mut value_count = asf.root.order.len();
        for b in &asf.bones {
            let c = fixed_axes(b.axis_order, b.axis, asf.radians);
            slots.push(BoneSlot {
                dofs: b.dofs.len(),
                first: value_count,
                axes: b.dofs.iter().map(|&a| Some(turned(c, a))).collect(),
            });
            value_count += b.dofs.len();
        }
        let needed = slots.iter().filter(|s| s.dofs > 0).count();
        let by_name = std::iter::once(("root", 0))
            .chain(
                asf.bones
                    .iter()
                    .enumerate()
                    .map(|(i, b)| (b.name.as_str(), i + 1)),
            )
            .collect();
        Self {
            asf,
            slots,
            by_name,
            needed,
            value_count,
        }
    }

    /// The bone name of slot `s`.
    fn name(&self, s: usize) -> &'a str {
        if s == 0 {
            "root"
        } else {
            self.asf.bones[s - 1].name.as_str()
        }
    }

    /// Slot `s`'s degrees of freedom as the ASF names them, for errors.
    fn dof_names(&self, s: usize) -> String {
        if s == 0 {
            self.asf
                .root
                .order
                .iter()
                .map(|c| match c {
                    RootChannel::Translation(a) => format!("T{}", a.letter()),
                    RootChannel::Rotation(a) => format!("R{}", a.letter()),
                })
                .collect::<Vec<_>>()
                .join(" ")
        } else {
            self.asf.bones[s - 1]
                .dofs
                .iter()
                .map(|a| format!("r{}", a.letter().to_ascii_lowercase()))
                .collect::<Vec<_>>()
                .join(" ")
        }
    }
}

/// Slots in the order the previous frame listed them: the next line is nearly always the next
/// of these, so the name is compared with one string instead of looked up.
struct OrderHint {
    order: Vec<usize>,
    pos: usize,
    /// True during the first frame, whose order is the one predicted after it.
    learning: bool,
}

impl OrderHint {
    /// The slot the previous frame had at this place, if it is `bone`'s.
    fn predict(&self, slots: &Slots<'_>, bone: &str) -> Option<usize> {
        let &s = self.order.get(self.pos)?;
        (slots.name(s) == bone).then_some(s)
    }

    /// Slot `s` was the one at this place.
    fn advance(&mut self, s: usize) {
        self.pos += 1;
        if self.learning {
            self.order.push(s);
        }
    }

    /// A new frame starts: predict from its first line again.
    fn next_frame(&mut self) {
        self.learning = false;
        self.pos = 0;
    }
}

/// The state of one AMC read, line by line.
struct AmcReader<'a> {
    file: &'a str,
    asf: &'a AsfSkeleton,
    slots: Slots<'a>,
    metres_per_unit: f64,
    radians: bool,
    warnings: Vec<String>,
    in_header: bool,
    /// The current frame: its number's text and line.
    frame: Option<(&'a str, usize)>,
    /// The line each slot was given on in the current frame (0: not yet).
    given_on: Vec<usize>,
    /// The current frame's values, all slots one after the other.
    values: Vec<f64>,
    hint: OrderHint,
    root_pos: Vec<Vec3>,
    rot_local: Vec<Quat>,
    last_frame_number: Option<i64>,
    /// How many times a frame number was not the previous one plus one.
    gaps: usize,
    /// The first of them: line, previous number, this number.
    first_gap: Option<(usize, i64, i64)>,
}

impl<'a> AmcReader<'a> {
    fn new(text: &str, file: &'a str, asf: &'a AsfSkeleton, metres_per_unit: f64) -> Self {
        let slots = Slots::new(asf);
        let n = asf.bones.len() + 1;
        let size_hint = text.len() / (slots.value_count.max(1) * 8 + 1);
        Self {
            file,
            asf,
            given_on: vec![0; slots.slots.len()],
            values: vec![0.0; slots.value_count],
            hint: OrderHint {
                order: Vec::with_capacity(slots.slots.len()),
                pos: 0,
                learning: true,
            },
            slots,
            metres_per_unit,
            radians: asf.radians,
            warnings: Vec::new(),
            in_header: true,
            frame: None,
            root_pos: Vec::with_capacity(size_hint),
            rot_local: Vec::with_capacity(size_hint * n),
            last_frame_number: None,
            gaps: 0,
            first_gap: None,
        }
    }

    /// Reads line `line`, whose start `cursor` is at.
    fn read_line(&mut self, cursor: &mut LineTokens<'a>, line: usize) -> Result<(), AsfError> {
        let Some(first) = cursor.token() else {
            return Ok(());
        };
        if first.starts_with('#') {
            return Ok(());
        }
        if first.starts_with(':') {
            return self.header_keyword(first, line);
        }
        // A frame number: one integer alone on its line.
        let is_number =
            first.as_bytes()[0].is_ascii_digit() && first.bytes().all(|b| b.is_ascii_digit());
        let second = cursor.token();
        if is_number && second.is_none() {
            return self.start_frame(first, line);
        }
        self.bone_line(cursor, first, second, line)
    }

    fn header_keyword(&mut self, keyword: &str, line: usize) -> Result<(), AsfError> {
        if !self.in_header {
            return Err(AsfError::Syntax {
                file: self.file.to_string(),
                line,
                expected: "a frame number or a bone line (header keywords come first)".into(),
                found: quote(keyword),
            });
        }
        match keyword.to_ascii_uppercase().as_str() {
            ":FULLY-SPECIFIED" => {}
            ":DEGREES" => self.radians = false,
            ":RADIANS" => self.radians = true,
            other => self
                .warnings
                .push(format!("line {line}: ignored the header `{other}`")),
        }
        Ok(())
    }

    /// A frame number on `line`: ends the frame before it, and notes a gap in the numbering.
    fn start_frame(&mut self, number: &'a str, line: usize) -> Result<(), AsfError> {
        self.in_header = false;
        if let Some(done) = self.frame {
            self.finish_frame(done)?;
            self.hint.next_frame();
        }
        let parsed = number.parse::<i64>().ok();
        if let (Some(prev), Some(now)) = (self.last_frame_number, parsed)
            && now != prev.saturating_add(1)
        {
            self.gaps += 1;
            self.first_gap.get_or_insert((line, prev, now));
        }
        self.last_frame_number = parsed;
        self.frame = Some((number, line));
        Ok(())
    }

    /// A bone's line: its name `bone`, then its values from `second` on.
    fn bone_line(
        &mut self,
        cursor: &mut LineTokens<'a>,
        bone: &str,
        second: Option<&str>,
        line: usize,
    ) -> Result<(), AsfError> {
        let Some((frame, _)) = self.frame else {
            return Err(AsfError::Syntax {
                file: self.file.to_string(),
                line,
                expected: "a frame number before the first bone line".into(),
                found: quote(bone),
            });
        };
        let s = self.which_slot(bone, line)?;
        if self.given_on[s] != 0 {
            return Err(AsfError::RepeatedBone {
                file: self.file.to_string(),
                line,
                bone: bone.to_string(),
                frame: frame.to_string(),
                first_line: self.given_on[s],
            });
        }
        self.given_on[s] = line;
        let count = self.read_values(cursor, s, bone, second, line)?;
        let dofs = self.slots.slots[s].dofs;
        if count != dofs {
            return Err(AsfError::WrongValueCount {
                file: self.file.to_string(),
                line,
                bone: bone.to_string(),
                expected: dofs,
                found: count,
                dofs: if dofs == 0 {
                    "it has no dof".into()
                } else {
                    self.slots.dof_names(s)
                },
            });
        }
        Ok(())
    }

    /// The slot of the bone named `bone`: the one the previous frame had here, else by name.
    fn which_slot(&mut self, bone: &str, line: usize) -> Result<usize, AsfError> {
        let predicted = self.hint.predict(&self.slots, bone);
        let Some(s) = predicted.or_else(|| self.slots.by_name.get(bone).copied()) else {
            return Err(AsfError::UnknownBone {
                file: self.file.to_string(),
                line,
                bone: bone.to_string(),
                asf: self.asf.file.clone(),
            });
        };
        self.hint.advance(s);
        Ok(s)
    }

    /// Stores slot `s`'s values, `first` and the rest of the line; returns how many the line
    /// has (all are counted, only the slot's own are stored).
    fn read_values(
        &mut self,
        cursor: &mut LineTokens<'a>,
        s: usize,
        bone: &str,
        first: Option<&str>,
        line: usize,
    ) -> Result<usize, AsfError> {
        let slot = &self.slots.slots[s];
        let mut count = 0;
        let mut next = first;
        while let Some(token) = next {
            next = cursor.token();
            if count < slot.dofs {
                self.values[slot.first + count] = parse_value(self.file, line, bone, count, token)?;
            }
            count += 1;
        }
        Ok(count)
    }

    /// Turns the values of the frame numbered `frame.0` (on line `frame.1`) into a pose.
    fn finish_frame(&mut self, frame: (&str, usize)) -> Result<(), AsfError> {
        self.check_complete(frame)?;
        let half = if self.radians {
            0.5
        } else {
            0.5 * std::f64::consts::PI / 180.0
        };
        self.push_root(half)?;
        self.push_bones(half);
        self.given_on.fill(0);
        Ok(())
    }

    /// Refuses a frame that lacks a line for a bone with degrees of freedom.
    fn check_complete(&self, frame: (&str, usize)) -> Result<(), AsfError> {
        let slots = &self.slots.slots;
        let given = self
            .given_on
            .iter()
            .zip(slots)
            .filter(|&(&line, slot)| line != 0 && slot.dofs > 0)
            .count();
        if given == self.slots.needed {
            return Ok(());
        }
        let missing = self
            .given_on
            .iter()
            .enumerate()
            .filter(|&(s, &line)| line == 0 && slots[s].dofs > 0)
            .map(|(s, _)| format!("`{}`", self.slots.name(s)))
            .collect();
        Err(AsfError::TruncatedFrame {
            file: self.file.to_string(),
            line: frame.1,
            frame: frame.0.to_string(),
            missing,
        })
    }

    /// The root: translation plus the preset position, rotations about fixed axes in order.
    /// `half` turns a value into half its angle in radians.
    fn push_root(&mut self, half: f64) -> Result<(), AsfError> {
        let root = &self.asf.root;
        let mut pos = root.position;
        let mut m = [0.0, 0.0, 0.0, 1.0];
        for (k, (channel, axis)) in root.order.iter().zip(&self.slots.slots[0].axes).enumerate() {
            let v = self.values[k];
            match (*channel, axis) {
                (_, Some(u)) => {
                    let (s, c) = (v * half).sin_cos();
                    m = turn(*u, s, c, m);
                }
                (RootChannel::Translation(a), None) => pos[a.index()] += v,
                (RootChannel::Rotation(_), None) => {}
            }
        }
        let scale = self.metres_per_unit;
        let p = Vec3::new(
            (pos[0] * scale) as f32,
            (pos[1] * scale) as f32,
            (pos[2] * scale) as f32,
        );
        if !p.is_finite() {
            return Err(AsfError::NonFinite {
                file: self.file.to_string(),
                line: self.given_on[0],
                what: "the root's position in metres".into(),
            });
        }
        self.root_pos.push(p);
        self.rot_local.push(to_quat(m));
        Ok(())
    }

    /// Every bone's local rotation, `C · M · C⁻¹` as turns about its `C`-turned axes.
    fn push_bones(&mut self, half: f64) {
        for slot in &self.slots.slots[1..] {
            let mut m = [0.0, 0.0, 0.0, 1.0];
            for (k, axis) in slot.axes.iter().enumerate() {
                if let Some(u) = axis {
                    let (s, c) = (self.values[slot.first + k] * half).sin_cos();
                    m = turn(*u, s, c, m);
                }
            }
            self.rot_local.push(to_quat(m));
        }
    }

    /// Ends the last frame and makes the clip.
    fn finish(mut self, fps: f32) -> Result<AmcMotion, AsfError> {
        if let Some(done) = self.frame {
            // A frame cut off by the end of the file names the frame's line, and what it lacks.
            self.finish_frame(done)?;
        }
        if let Some((line, prev, now)) = self.first_gap {
            self.warnings.push(format!(
                "the frame numbers skip or repeat {} time(s), first at line {line} ({now} after \
                 {prev}); frames are read in file order",
                self.gaps
            ));
        }
        let clip = if self.root_pos.is_empty() {
            None
        } else {
            let n = self.asf.bones.len() + 1;
            Some(
                Clip::new(n, fps, self.root_pos, self.rot_local).map_err(|source| {
                    AsfError::Clip {
                        file: self.file.to_string(),
                        source,
                    }
                })?,
            )
        };
        Ok(AmcMotion {
            clip,
            radians: self.radians,
            warnings: self.warnings,
        })
    }
}

/// Value `index` (from 0) of bone `bone` on `line`, a finite number.
fn parse_value(
    file: &str,
    line: usize,
    bone: &str,
    index: usize,
    token: &str,
) -> Result<f64, AsfError> {
    match token.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(AsfError::NonFinite {
            file: file.to_string(),
            line,
            what: format!("value {} of bone `{bone}` ({})", index + 1, quote(token)),
        }),
        Err(_) => Err(AsfError::Syntax {
            file: file.to_string(),
            line,
            expected: format!("a number for value {} of bone `{bone}`", index + 1),
            found: quote(token),
        }),
    }
}
