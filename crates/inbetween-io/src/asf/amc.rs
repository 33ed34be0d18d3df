//! AMC text (with its [`AsfSkeleton`]) → a [`Clip`]. Each frame is a number on its own line and
//! then one line per bone: its name and its degrees of freedom in the ASF's `dof` order. A bone's
//! local rotation is `C · M · C⁻¹`, `C` from its `axis` and `M` from its values; the root's
//! values follow `:root order`.

use std::collections::HashMap;

use glam::{DQuat, DVec3, Quat, Vec3};

use super::skeleton::{AsfSkeleton, RootChannel, fixed_axes};
use super::{AsfError, quote};
use crate::bvh::Axis;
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

/// Space within a line (`\n` ends lines and is handled apart), as a table: a lookup per byte
/// stays cheap even in unoptimised test builds.
const INLINE_SPACE: [bool; 256] = {
    let mut table = [false; 256];
    table[b' ' as usize] = true;
    table[b'\t' as usize] = true;
    table[b'\r' as usize] = true;
    table[0x0b] = true;
    table[0x0c] = true;
    table
};

/// Tokens of a text line by line: the hot loop of an import sees every byte here.
struct Cursor<'a> {
    text: &'a str,
    pos: usize,
}

impl<'a> Cursor<'a> {
    /// The next token on the current line, or `None` at its end (the cursor stays on the `\n`).
    fn token(&mut self) -> Option<&'a str> {
        let bytes = self.text.as_bytes();
        let mut pos = self.pos;
        while pos < bytes.len() && INLINE_SPACE[usize::from(bytes[pos])] {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && bytes[pos] != b'\n' && !INLINE_SPACE[usize::from(bytes[pos])] {
            pos += 1;
        }
        self.pos = pos;
        // Token boundaries are ASCII bytes, so they are char boundaries too.
        (pos > start).then(|| self.text.get(start..pos)).flatten()
    }

    /// Moves past the current line's `\n`; false at the end of the text.
    fn next_line(&mut self) -> bool {
        let bytes = self.text.as_bytes();
        while self.pos < bytes.len() && bytes[self.pos] != b'\n' {
            self.pos += 1;
        }
        if self.pos >= bytes.len() {
            return false;
        }
        self.pos += 1;
        true
    }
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
    let file = source_name;
    if text.trim().is_empty() {
        return Err(AsfError::Empty {
            file: file.to_string(),
            expected: "`:FULLY-SPECIFIED`, `:DEGREES` and frames",
        });
    }
    // Slot 0 is the root; slot i + 1 is bone i (= core joint i + 1).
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
    // Slots whose line every frame must have.
    let needed = slots.iter().filter(|s| s.dofs > 0).count();
    let names: HashMap<&str, usize> = std::iter::once(("root", 0))
        .chain(
            asf.bones
                .iter()
                .enumerate()
                .map(|(i, b)| (b.name.as_str(), i + 1)),
        )
        .collect();
    let slot_name = |s: usize| {
        if s == 0 {
            "root"
        } else {
            asf.bones[s - 1].name.as_str()
        }
    };
    let dof_names = |s: usize| -> String {
        if s == 0 {
            asf.root
                .order
                .iter()
                .map(|c| match c {
                    RootChannel::Translation(a) => format!("T{}", a.letter()),
                    RootChannel::Rotation(a) => format!("R{}", a.letter()),
                })
                .collect::<Vec<_>>()
                .join(" ")
        } else {
            asf.bones[s - 1]
                .dofs
                .iter()
                .map(|a| format!("r{}", a.letter().to_ascii_lowercase()))
                .collect::<Vec<_>>()
                .join(" ")
        }
    };

    let mut radians = asf.radians;
    let mut warnings = Vec::new();
    let mut in_header = true;
    // The current frame: its number's text and line, and the line each slot was given on (0: not
    // yet).
    let mut frame: Option<(&str, usize)> = None;
    let mut given_on = vec![0_usize; slots.len()];
    let mut values = vec![0.0_f64; value_count];
    // Slots in the order the previous frame listed them: the next line is nearly always the next
    // of these, so the name is compared with one string instead of looked up.
    let mut hint: Vec<usize> = Vec::with_capacity(slots.len());
    let mut hint_pos = 0;
    let mut learning_order = true;

    let n = asf.bones.len() + 1;
    let size_hint = text.len() / (value_count.max(1) * 8 + 1);
    let mut root_pos: Vec<Vec3> = Vec::with_capacity(size_hint);
    let mut rot_local: Vec<Quat> = Vec::with_capacity(size_hint * n);
    let mut last_frame_number: Option<i64> = None;
    let mut gaps = 0_usize;

    let scale = metres_per_unit;
    let finish_frame = |frame: (&str, usize),
                        given_on: &mut [usize],
                        values: &[f64],
                        radians: bool,
                        root_pos: &mut Vec<Vec3>,
                        rot_local: &mut Vec<Quat>|
     -> Result<(), AsfError> {
        let given = given_on
            .iter()
            .zip(&slots)
            .filter(|&(&line, slot)| line != 0 && slot.dofs > 0)
            .count();
        if given != needed {
            let missing = given_on
                .iter()
                .enumerate()
                .filter(|&(s, &line)| line == 0 && slots[s].dofs > 0)
                .map(|(s, _)| format!("`{}`", slot_name(s)))
                .collect();
            return Err(AsfError::TruncatedFrame {
                file: file.to_string(),
                line: frame.1,
                frame: frame.0.to_string(),
                missing,
            });
        }
        let half = if radians {
            0.5
        } else {
            0.5 * std::f64::consts::PI / 180.0
        };
        // The root: translation plus the preset position, rotations about fixed axes in order.
        let mut pos = asf.root.position;
        let mut m = [0.0, 0.0, 0.0, 1.0];
        for (k, (channel, axis)) in asf.root.order.iter().zip(&slots[0].axes).enumerate() {
            let v = values[k];
            match (*channel, axis) {
                (_, Some(u)) => {
                    let (s, c) = (v * half).sin_cos();
                    m = turn(*u, s, c, m);
                }
                (RootChannel::Translation(a), None) => pos[a.index()] += v,
                (RootChannel::Rotation(_), None) => {}
            }
        }
        let p = Vec3::new(
            (pos[0] * scale) as f32,
            (pos[1] * scale) as f32,
            (pos[2] * scale) as f32,
        );
        if !p.is_finite() {
            return Err(AsfError::NonFinite {
                file: file.to_string(),
                line: given_on[0],
                what: "the root's position in metres".into(),
            });
        }
        root_pos.push(p);
        rot_local.push(to_quat(m));
        for slot in &slots[1..] {
            let mut m = [0.0, 0.0, 0.0, 1.0];
            for (k, axis) in slot.axes.iter().enumerate() {
                if let Some(u) = axis {
                    let (s, c) = (values[slot.first + k] * half).sin_cos();
                    m = turn(*u, s, c, m);
                }
            }
            rot_local.push(to_quat(m));
        }
        given_on.fill(0);
        Ok(())
    };

    let mut cursor = Cursor { text, pos: 0 };
    let mut line = 0;
    loop {
        line += 1;
        if line > 1 && !cursor.next_line() {
            break;
        }
        let Some(first) = cursor.token() else {
            continue;
        };
        if first.starts_with('#') {
            continue;
        }
        if first.starts_with(':') {
            if !in_header {
                return Err(AsfError::Syntax {
                    file: file.to_string(),
                    line,
                    expected: "a frame number or a bone line (header keywords come first)".into(),
                    found: quote(first),
                });
            }
            match first.to_ascii_uppercase().as_str() {
                ":FULLY-SPECIFIED" => {}
                ":DEGREES" => radians = false,
                ":RADIANS" => radians = true,
                other => warnings.push(format!("line {line}: ignored the header `{other}`")),
            }
            continue;
        }
        // A frame number: one integer alone on its line.
        let is_number =
            first.as_bytes()[0].is_ascii_digit() && first.bytes().all(|b| b.is_ascii_digit());
        let second = cursor.token();
        if is_number && second.is_none() {
            in_header = false;
            if let Some(done) = frame {
                finish_frame(
                    done,
                    &mut given_on,
                    &values,
                    radians,
                    &mut root_pos,
                    &mut rot_local,
                )?;
                learning_order = false;
                hint_pos = 0;
            }
            let number = first.parse::<i64>().ok();
            if let (Some(prev), Some(now)) = (last_frame_number, number)
                && now != prev + 1
            {
                gaps += 1;
            }
            last_frame_number = number;
            frame = Some((first, line));
            continue;
        }
        if frame.is_none() {
            return Err(AsfError::Syntax {
                file: file.to_string(),
                line,
                expected: "a frame number before the first bone line".into(),
                found: quote(first),
            });
        }
        // Which bone: the one the previous frame had here, else by name.
        let mut predicted = None;
        if hint_pos < hint.len() && slot_name(hint[hint_pos]) == first {
            predicted = Some(hint[hint_pos]);
        }
        let Some(s) = predicted.or_else(|| names.get(first).copied()) else {
            return Err(AsfError::UnknownBone {
                file: file.to_string(),
                line,
                bone: first.to_string(),
                asf: asf.file.clone(),
            });
        };
        hint_pos += 1;
        if learning_order {
            hint.push(s);
        }
        if given_on[s] != 0 {
            return Err(AsfError::RepeatedBone {
                file: file.to_string(),
                line,
                bone: first.to_string(),
                frame: frame.map_or_else(String::new, |f| f.0.to_string()),
                first_line: given_on[s],
            });
        }
        given_on[s] = line;
        let slot = &slots[s];
        let mut count = 0;
        let mut next = second;
        while let Some(token) = next {
            next = cursor.token();
            if count < slot.dofs {
                let value = match token.parse::<f64>() {
                    Ok(v) if v.is_finite() => v,
                    Ok(_) => {
                        return Err(AsfError::NonFinite {
                            file: file.to_string(),
                            line,
                            what: format!(
                                "value {} of bone `{first}` ({})",
                                count + 1,
                                quote(token)
                            ),
                        });
                    }
                    Err(_) => {
                        return Err(AsfError::Syntax {
                            file: file.to_string(),
                            line,
                            expected: format!("a number for value {} of bone `{first}`", count + 1),
                            found: quote(token),
                        });
                    }
                };
                values[slot.first + count] = value;
            }
            count += 1;
        }
        if count != slot.dofs {
            return Err(AsfError::WrongValueCount {
                file: file.to_string(),
                line,
                bone: first.to_string(),
                expected: slot.dofs,
                found: count,
                dofs: if slot.dofs == 0 {
                    "it has no dof".into()
                } else {
                    dof_names(s)
                },
            });
        }
    }
    if let Some(done) = frame {
        // A frame cut off by the end of the file names the frame's line, and what it lacks.
        finish_frame(
            done,
            &mut given_on,
            &values,
            radians,
            &mut root_pos,
            &mut rot_local,
        )?;
    }
    if gaps > 0 {
        warnings.push(format!(
            "the frame numbers skip or repeat {gaps} time(s); frames are read in file order"
        ));
    }
    let clip = if root_pos.is_empty() {
        None
    } else {
        Some(
            Clip::new(n, fps, root_pos, rot_local).map_err(|source| AsfError::Clip {
                file: file.to_string(),
                source,
            })?,
        )
    };
    Ok(AmcMotion {
        clip,
        radians,
        warnings,
    })
}
