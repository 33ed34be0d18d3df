//! BVH text → [`BvhFile`]. The hierarchy is parsed into raw joints (file units, f64), frame 0 is
//! parsed and run through FK to find the up axis and the units, then every frame is converted
//! (scaled in f64, stored as f32) and the result is rotated once into the core's axes.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use glam::{DQuat, Quat, Vec3};

use super::error::quote;
use super::lexer::{Lexer, Token};
use super::{Axis, BvhError, BvhFile, BvhImportOptions, BvhInfo, Channel, ChannelLayout};
use crate::line_tokens::{ASCII_SPACE, LineTokens};
use inbetween_core::kinematics::{fk_local, rest_positions};
use inbetween_core::limits;
use inbetween_core::skeleton::{KNOWN_UNITS, guess_units};
use inbetween_core::{Clip, Joint, Skeleton};

/// Reads and parses a BVH file.
pub fn load_bvh(path: &Path, opts: &BvhImportOptions) -> Result<BvhFile, BvhError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| BvhError::Io {
        file: file.clone(),
        source,
    })?;
    parse_bvh_bytes(&bytes, &file, opts)
}

/// Parses BVH bytes, refusing anything that is not UTF-8 text. `source_name` names the input in
/// errors.
pub fn parse_bvh_bytes(
    bytes: &[u8],
    source_name: &str,
    opts: &BvhImportOptions,
) -> Result<BvhFile, BvhError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| not_text(bytes, e.valid_up_to(), source_name, "invalid UTF-8"))?;
    parse_bvh(text, source_name, opts)
}

fn not_text(bytes: &[u8], byte_offset: usize, file: &str, what: &'static str) -> BvhError {
    let line = 1 + bytes
        .get(..byte_offset)
        .map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count());
    BvhError::NotText {
        file: file.to_string(),
        line,
        byte_offset,
        what,
    }
}

/// Parses BVH text. `source_name` names the input in errors.
pub fn parse_bvh(
    text: &str,
    source_name: &str,
    opts: &BvhImportOptions,
) -> Result<BvhFile, BvhError> {
    if let Some(byte_offset) = text.find('\0') {
        return Err(not_text(
            text.as_bytes(),
            byte_offset,
            source_name,
            "a NUL byte",
        ));
    }
    if text.trim_start_matches('\u{feff}').trim().is_empty() {
        return Err(BvhError::Empty {
            file: source_name.to_string(),
        });
    }
    let mut parser = Parser {
        lx: Lexer::new(text),
        file: source_name,
    };
    let joints = parser.hierarchy()?;
    let header = parser.motion_header(&joints)?;
    parser.finish(joints, header, opts)
}

/// A joint as the file has it: file units, f64.
struct RawJoint {
    name: String,
    parent: Option<usize>,
    offset: [f64; 3],
    end_site: Option<[f64; 3]>,
    channels: Vec<Channel>,
    /// Index of its first channel's value on a motion line.
    first_value: usize,
    /// Line of its `ROOT` / `JOINT` keyword.
    line: usize,
}

impl RawJoint {
    fn has_position_channel(&self) -> bool {
        self.channels
            .iter()
            .any(|c| matches!(c, Channel::Position(_)))
    }

    /// Its offset in one frame: position channels replace the `OFFSET` component by component,
    /// and its local rotation, the product of its rotation channels in listed order (degrees).
    fn local_transform(&self, values: &[f64]) -> ([f64; 3], DQuat) {
        let mut offset = self.offset;
        let mut rot = DQuat::IDENTITY;
        let own = values.get(self.first_value..).unwrap_or(&[]);
        for (channel, &value) in self.channels.iter().zip(own) {
            match *channel {
                Channel::Position(axis) => offset[axis.index()] = value,
                Channel::Rotation(axis) => rot *= axis_rotation(axis, value),
            }
        }
        (offset, rot)
    }
}

/// Rotation about a coordinate axis by `degrees`.
fn axis_rotation(axis: Axis, degrees: f64) -> DQuat {
    let (s, c) = (degrees.to_radians() * 0.5).sin_cos();
    match axis {
        Axis::X => DQuat::from_xyzw(s, 0.0, 0.0, c),
        Axis::Y => DQuat::from_xyzw(0.0, s, 0.0, c),
        Axis::Z => DQuat::from_xyzw(0.0, 0.0, s, c),
    }
}

/// What follows `MOTION`.
struct MotionHeader {
    frames: usize,
    frame_time_secs: f64,
    fps: f32,
}

struct Parser<'a> {
    lx: Lexer<'a>,
    file: &'a str,
}

/// How a token reads in an error message.
fn found(token: Option<Token<'_>>) -> String {
    token.map_or_else(|| "the end of the file".to_string(), |t| quote(t.text))
}

fn is_keyword(token: &str) -> bool {
    [
        "OFFSET", "CHANNELS", "JOINT", "End", "ROOT", "MOTION", "{", "}",
    ]
    .iter()
    .any(|k| token.eq_ignore_ascii_case(k))
}

impl<'a> Parser<'a> {
    fn syntax(&self, line: usize, expected: impl Into<String>, found: String) -> BvhError {
        BvhError::Syntax {
            file: self.file.to_string(),
            line,
            expected: expected.into(),
            found,
        }
    }

    /// The next token, which must be `keyword` (case-insensitive).
    fn expect(&mut self, keyword: &str) -> Result<Token<'a>, BvhError> {
        match self.lx.next_token() {
            Some(t) if t.text.eq_ignore_ascii_case(keyword) => Ok(t),
            other => {
                let line = other.map_or(self.lx.line(), |t| t.line);
                Err(self.syntax(line, format!("`{keyword}`"), found(other)))
            }
        }
    }

    fn number(&mut self, what: &dyn Fn() -> String) -> Result<f64, BvhError> {
        let token = self.lx.next_token();
        let line = token.map_or(self.lx.line(), |t| t.line);
        let Some(value) = token.and_then(|t| t.text.parse::<f64>().ok()) else {
            return Err(self.syntax(line, format!("a number ({})", what()), found(token)));
        };
        if !value.is_finite() {
            return Err(BvhError::NonFinite {
                file: self.file.to_string(),
                line,
                what: what(),
            });
        }
        Ok(value)
    }

    fn vec3(&mut self, what: &dyn Fn() -> String) -> Result<[f64; 3], BvhError> {
        Ok([self.number(what)?, self.number(what)?, self.number(what)?])
    }

    /// A joint name runs to the end of its keyword's line (names with spaces exist), and the
    /// block's `{` follows, on that line or the next.
    fn name_and_brace(&mut self, keyword: Token<'a>) -> Result<String, BvhError> {
        let mut name = String::new();
        while let Some(t) = self
            .lx
            .peek()
            .filter(|t| t.line == keyword.line && t.text != "{")
        {
            if let Some(t) = self.lx.next_on_line(t.line) {
                if !name.is_empty() {
                    name.push(' ');
                }
                name.push_str(t.text);
            }
        }
        if name.is_empty() {
            let next = self.lx.peek();
            return Err(self.syntax(
                keyword.line,
                format!("a joint name after `{}`", keyword.text),
                found(next),
            ));
        }
        self.expect("{")?;
        Ok(name)
    }

    /// `HIERARCHY ROOT … }`: the joints in file order (parents first).
    fn hierarchy(&mut self) -> Result<Vec<RawJoint>, BvhError> {
        self.expect("HIERARCHY")?;
        let root = self.expect("ROOT")?;
        let name = self.name_and_brace(root)?;
        let mut joints = vec![RawJoint {
            name,
            parent: None,
            offset: [0.0; 3],
            end_site: None,
            channels: Vec::new(),
            first_value: 0,
            line: root.line,
        }];
        let mut first_line: HashMap<String, usize> = HashMap::new();
        first_line.insert(joints[0].name.clone(), root.line);
        let mut has_offset = vec![false];
        // Open joint blocks; iterative so that deep nesting cannot overflow the stack.
        let mut open = vec![0_usize];
        let mut value_count = 0_usize;
        while let Some(&current) = open.last() {
            let Some(token) = self.lx.next_token() else {
                return Err(self.missing_brace(&joints[current]));
            };
            let word = token.text;
            if word.eq_ignore_ascii_case("OFFSET") {
                if has_offset[current] {
                    return Err(self.syntax(token.line, "one `OFFSET` per joint", quote(word)));
                }
                let joint_name = &joints[current].name;
                let offset = self.vec3(&|| format!("OFFSET of joint `{joint_name}`"))?;
                joints[current].offset = offset;
                has_offset[current] = true;
            } else if word.eq_ignore_ascii_case("CHANNELS") {
                if !joints[current].channels.is_empty() {
                    return Err(self.syntax(
                        token.line,
                        "one `CHANNELS` line per joint",
                        quote(word),
                    ));
                }
                let channels = self.channels(&joints[current].name)?;
                joints[current].first_value = value_count;
                value_count += channels.len();
                joints[current].channels = channels;
            } else if word.eq_ignore_ascii_case("JOINT") {
                let limit = limits::check_joints(joints.len() + 1)
                    .and_then(|()| limits::check_depth(open.len()));
                if let Err(source) = limit {
                    return Err(self.limit(token.line, source));
                }
                let name = self.name_and_brace(token)?;
                if let Some(&first) = first_line.get(&name) {
                    return Err(BvhError::DuplicateJoint {
                        file: self.file.to_string(),
                        line: token.line,
                        name,
                        first_line: first,
                    });
                }
                first_line.insert(name.clone(), token.line);
                open.push(joints.len());
                has_offset.push(false);
                joints.push(RawJoint {
                    name,
                    parent: Some(current),
                    offset: [0.0; 3],
                    end_site: None,
                    channels: Vec::new(),
                    first_value: value_count,
                    line: token.line,
                });
            } else if word.eq_ignore_ascii_case("End") {
                let end_site = self.end_site(token, &joints[current].name)?;
                // A second End Site on one joint has no place in the skeleton; the first wins.
                joints[current].end_site.get_or_insert(end_site);
            } else if word == "}" {
                if !has_offset[current] {
                    let name = &joints[current].name;
                    return Err(self.syntax(
                        token.line,
                        format!("`OFFSET` in joint `{name}`"),
                        quote(word),
                    ));
                }
                open.pop();
            } else if word.eq_ignore_ascii_case("MOTION") {
                return Err(self.missing_brace(&joints[current]));
            } else {
                return Err(self.syntax(
                    token.line,
                    "`OFFSET`, `CHANNELS`, `JOINT`, `End Site` or `}`",
                    quote(word),
                ));
            }
        }
        match self.lx.peek() {
            Some(t) if t.text.eq_ignore_ascii_case("MOTION") => Ok(joints),
            Some(t) if t.text.eq_ignore_ascii_case("ROOT") => Err(self.syntax(
                t.line,
                "`MOTION` (only one `ROOT` is supported)",
                quote(t.text),
            )),
            other => Err(self.syntax(
                other.map_or(self.lx.line(), |t| t.line),
                "`MOTION`",
                found(other),
            )),
        }
    }

    fn missing_brace(&self, joint: &RawJoint) -> BvhError {
        BvhError::MissingBrace {
            file: self.file.to_string(),
            line: self.lx.line(),
            joint: joint.name.clone(),
            open_line: joint.line,
        }
    }

    /// `CHANNELS n name…`.
    fn channels(&mut self, joint: &str) -> Result<Vec<Channel>, BvhError> {
        let token = self.lx.next_token();
        let Some(count) = token.and_then(|t| t.text.parse::<usize>().ok()) else {
            let line = token.map_or(self.lx.line(), |t| t.line);
            return Err(self.syntax(line, "a channel count after `CHANNELS`", found(token)));
        };
        // No reservation from `count`: the names must be in the text, so growth is bounded by it.
        let mut channels = Vec::new();
        while channels.len() < count {
            let token = self.lx.next_token();
            match token.map(|t| (t, Channel::parse(t.text))) {
                Some((_, Some(channel))) => channels.push(channel),
                Some((t, None)) if !is_keyword(t.text) => {
                    return Err(BvhError::BadChannel {
                        file: self.file.to_string(),
                        line: t.line,
                        joint: joint.to_string(),
                        channel: quote(t.text),
                    });
                }
                _ => {
                    let line = token.map_or(self.lx.line(), |t| t.line);
                    let expected = format!(
                        "{count} channel names after `CHANNELS {count}` (got {})",
                        channels.len()
                    );
                    return Err(self.syntax(line, expected, found(token)));
                }
            }
        }
        Ok(channels)
    }

    /// `End Site { OFFSET x y z }` (the `End` is already read).
    fn end_site(&mut self, end: Token<'a>, joint: &str) -> Result<[f64; 3], BvhError> {
        if self
            .lx
            .peek()
            .is_some_and(|t| t.line == end.line && t.text.eq_ignore_ascii_case("Site"))
        {
            self.lx.next_token();
        }
        self.expect("{")?;
        self.expect("OFFSET")?;
        let offset = self.vec3(&|| format!("End Site OFFSET of joint `{joint}`"))?;
        self.expect("}")?;
        Ok(offset)
    }

    /// The next line with something on it, trimmed.
    fn header_line(&mut self) -> Option<(&'a str, usize)> {
        while let Some((text, line)) = self.lx.next_line() {
            let text = text.trim();
            if !text.is_empty() {
                return Some((text, line));
            }
        }
        None
    }

    /// `MOTION`, `Frames: n`, `Frame Time: t` (any spacing and case).
    fn motion_header(&mut self, joints: &[RawJoint]) -> Result<MotionHeader, BvhError> {
        self.expect("MOTION")?;
        let Some((text, frames_line)) = self.header_line() else {
            return Err(self.syntax(self.lx.line(), "`Frames:` and a frame count", found(None)));
        };
        let frames = strip_label(text, &["frames"]).and_then(|n| n.parse::<usize>().ok());
        let Some(frames) = frames else {
            return Err(self.syntax(frames_line, "`Frames:` and a frame count", quote(text)));
        };
        let value_count: usize = joints.iter().map(|j| j.channels.len()).sum();
        if value_count == 0 && frames > 0 {
            let expected = format!("joints with CHANNELS to animate the {frames} frames");
            return Err(self.syntax(frames_line, expected, "no channels in the hierarchy".into()));
        }
        let Some((text, line)) = self.header_line() else {
            return Err(BvhError::BadFrameTime {
                file: self.file.to_string(),
                line: self.lx.line(),
                found: found(None),
            });
        };
        let Some(value) = strip_label(text, &["frame", "time"]) else {
            return Err(self.syntax(line, "`Frame Time:` and seconds per frame", quote(text)));
        };
        let frame_time_secs = value.parse::<f64>().unwrap_or(f64::NAN);
        let fps = (1.0 / frame_time_secs) as f32;
        if !(frame_time_secs > 0.0 && frame_time_secs.is_finite() && fps.is_finite() && fps > 0.0) {
            return Err(BvhError::BadFrameTime {
                file: self.file.to_string(),
                line,
                found: quote(value),
            });
        }
        let within =
            limits::check_fps(fps).and_then(|()| limits::check_frames(frames, joints.len()));
        if let Err(source) = within {
            return Err(self.limit(line, source));
        }
        Ok(MotionHeader {
            frames,
            frame_time_secs,
            fps,
        })
    }

    fn limit(&self, line: usize, source: limits::LimitError) -> BvhError {
        BvhError::Limit {
            file: self.file.to_string(),
            line,
            source,
        }
    }

    /// Everything after the header: frames, units, axes, and the final skeleton and clip.
    fn finish(
        self,
        joints: Vec<RawJoint>,
        header: MotionHeader,
        opts: &BvhImportOptions,
    ) -> Result<BvhFile, BvhError> {
        let file = self.file;
        let value_count: usize = joints.iter().map(|j| j.channels.len()).sum();
        let motion_text = self.lx.rest();
        let mut lines = MotionLines {
            tokens: LineTokens::new(motion_text, &ASCII_SPACE),
            next_line: self.lx.line(),
            last_line: self.lx.line().saturating_sub(1).max(1),
            file,
        };
        let mut warnings = Vec::new();

        // Frame 0 decides units and axes, so it is read before anything is converted.
        let mut values = vec![0.0_f64; value_count];
        let frame0 = if header.frames > 0 {
            let line = lines
                .read(&joints, &mut values)?
                .ok_or(BvhError::MissingFrames {
                    file: file.to_string(),
                    line: lines.last_line(),
                    expected: header.frames,
                    found: 0,
                })?;
            Some((values.clone(), line))
        } else {
            None
        };
        let frame0_values = frame0.as_ref().map(|(v, _)| v.as_slice());

        let rest_offsets = rest_offsets(&joints, frame0_values);

        let detect = Detection::run(&joints, &rest_offsets, frame0_values, file)?;
        let up_used = opts.up.unwrap_or(detect.up);
        let height_file_units = detect.extent_file_units[up_used.index()];
        let (units_name, metres_per_unit, units_guessed) =
            choose_units(opts.units, height_file_units, &mut warnings);
        let scale = f64::from(metres_per_unit);

        let skeleton = build_skeleton(&joints, &rest_offsets, scale, file)?;

        let world_from_file =
            world_from_file(&joints, &detect, up_used, opts.facing_fix, &mut warnings);

        let clip = match frame0 {
            None => None,
            Some((values0, line0)) => {
                let mut motion =
                    MotionBuilder::new(&joints, &skeleton, header.frames, motion_text.len());
                motion.push(&joints, &values0, scale, line0, file)?;
                while motion.frames() < header.frames {
                    let Some(line) = lines.read(&joints, &mut values)? else {
                        return Err(BvhError::MissingFrames {
                            file: file.to_string(),
                            line: lines.last_line(),
                            expected: header.frames,
                            found: motion.frames(),
                        });
                    };
                    motion.push(&joints, &values, scale, line, file)?;
                }
                let fps = opts
                    .fps
                    .filter(|f| f.is_finite() && *f > 0.0)
                    .unwrap_or(header.fps);
                Some(motion.build(skeleton.len(), fps, file)?)
            }
        };
        let extra = lines.count_non_blank();
        if extra > 0 {
            warnings.push(format!(
                "{extra} motion line(s) after the {} frames announced by `Frames:` were ignored",
                header.frames
            ));
        }

        let (skeleton, clip) = if world_from_file == Quat::IDENTITY {
            (skeleton, clip)
        } else {
            (
                skeleton.rotated(world_from_file),
                clip.map(|c| c.rotated(world_from_file)),
            )
        };
        let info = BvhInfo {
            units_name,
            metres_per_unit,
            units_guessed,
            standing_height_m: (f64::from(height_file_units) * scale) as f32,
            up_detected: detect.up,
            up_used,
            facing_fixed: opts.facing_fix,
            frame_time_secs: header.frame_time_secs,
            frames: header.frames,
            channels: ChannelLayout {
                joints: joints.iter().map(|j| j.channels.clone()).collect(),
            },
            warnings,
        };
        Ok(BvhFile {
            skeleton,
            clip,
            info,
        })
    }
}

/// Rest offsets: joints with position channels take their frame-0 value (Bandai's Hips OFFSET is
/// bogus; its channels hold the truth).
fn rest_offsets(joints: &[RawJoint], frame0_values: Option<&[f64]>) -> Vec<[f64; 3]> {
    joints
        .iter()
        .map(|j| match frame0_values {
            Some(v) if j.parent.is_some() && j.has_position_channel() => j.local_transform(v).0,
            _ => j.offset,
        })
        .collect()
}

/// Metres per file unit, its name, and whether it was guessed: the override where it is a
/// positive number (named after the known unit it matches), else guessed from the standing
/// height in file units. An override that is not usable is ignored with a warning.
fn choose_units(
    given: Option<f32>,
    height_file_units: f32,
    warnings: &mut Vec<String>,
) -> (&'static str, f32, bool) {
    let units_given = given.filter(|m| m.is_finite() && *m > 0.0);
    if let Some(m) = given.filter(|_| units_given.is_none()) {
        warnings.push(format!(
            "ignored the units override {m} (metres per unit must be positive)"
        ));
    }
    match units_given {
        Some(m) => {
            let name = KNOWN_UNITS
                .iter()
                .find(|u| (u.1 - m).abs() <= 1e-6 * m)
                .map_or("custom", |u| u.0);
            (name, m, false)
        }
        None => {
            let (name, m) = guess_units(height_file_units);
            (name, m, true)
        }
    }
}

/// The turn from the file's axes to ours: `up` onto +Y, then half a turn about it with
/// `facing_fix`. Without the fix, a character that seems to face away gets a warning.
fn world_from_file(
    joints: &[RawJoint],
    detect: &Detection,
    up: Axis,
    facing_fix: bool,
    warnings: &mut Vec<String>,
) -> Quat {
    let world_from_file = up_to_y(up);
    let facing = facing_warning(joints, detect, world_from_file);
    if let Some(w) = facing.filter(|_| !facing_fix) {
        warnings.push(w);
    }
    if facing_fix {
        Quat::from_rotation_y(std::f32::consts::PI) * world_from_file
    } else {
        world_from_file
    }
}

/// `label` words (case-insensitive, any spacing), then an optional `:`; returns what follows.
fn strip_label<'t>(text: &'t str, words: &[&str]) -> Option<&'t str> {
    let mut rest = text;
    for word in words {
        let head = rest.get(..word.len())?;
        if !head.eq_ignore_ascii_case(word) {
            return None;
        }
        rest = rest.get(word.len()..)?.trim_start();
    }
    Some(rest.strip_prefix(':').unwrap_or(rest).trim())
}

/// The motion lines after the header, one frame per non-blank line.
struct MotionLines<'a> {
    tokens: LineTokens<'a>,
    /// 1-based number of the line the tokens are on.
    next_line: usize,
    /// The last line with something on it (the header's last line before any frame).
    last_line: usize,
    file: &'a str,
}

impl<'a> MotionLines<'a> {
    /// Where a "the file ends here" error points.
    fn last_line(&self) -> usize {
        self.last_line
    }

    /// The next token on the current line, or `None` at its end.
    fn next_token(&mut self) -> Option<&'a str> {
        self.tokens.token()
    }

    /// Moves past the current line's `\n`; false at the end of the text.
    fn next_line_start(&mut self) -> bool {
        if !self.tokens.next_line() {
            return false;
        }
        self.next_line += 1;
        true
    }

    /// Reads the next frame into `values`; returns its line, or `None` at the end of the text.
    fn read(&mut self, joints: &[RawJoint], values: &mut [f64]) -> Result<Option<usize>, BvhError> {
        loop {
            let line = self.next_line;
            let mut count = 0;
            while let Some(token) = self.next_token() {
                if let Some(slot) = values.get_mut(count) {
                    *slot = parse_value(token, count, joints, line, self.file)?;
                }
                count += 1;
            }
            let more = self.next_line_start();
            if count == 0 {
                if more {
                    continue;
                }
                return Ok(None);
            }
            self.last_line = line;
            if count != values.len() {
                return Err(BvhError::WrongValueCount {
                    file: self.file.to_string(),
                    line,
                    expected: values.len(),
                    found: count,
                });
            }
            return Ok(Some(line));
        }
    }

    /// How many of the remaining lines have something on them.
    fn count_non_blank(&mut self) -> usize {
        let mut count = 0;
        loop {
            if self.next_token().is_some() {
                count += 1;
                while self.next_token().is_some() {}
            }
            if !self.next_line_start() {
                return count;
            }
        }
    }
}

/// Which joint and channel value `index` of a motion line belongs to (for error messages).
fn describe_value(index: usize, joints: &[RawJoint]) -> String {
    joints
        .iter()
        .find_map(|j| {
            let k = index.checked_sub(j.first_value)?;
            j.channels
                .get(k)
                .map(|c| format!("{c} of joint `{}`", j.name))
        })
        .unwrap_or_else(|| format!("value {}", index + 1))
}

fn parse_value(
    token: &str,
    index: usize,
    joints: &[RawJoint],
    line: usize,
    file: &str,
) -> Result<f64, BvhError> {
    match token.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(BvhError::NonFinite {
            file: file.to_string(),
            line,
            what: format!("{} ({})", describe_value(index, joints), quote(token)),
        }),
        Err(_) => Err(BvhError::Syntax {
            file: file.to_string(),
            line,
            expected: format!("a number for {}", describe_value(index, joints)),
            found: quote(token),
        }),
    }
}

/// f64 file units → f32 metres, refusing what f32 cannot hold.
fn to_metres(v: [f64; 3], scale: f64) -> Option<Vec3> {
    let out = Vec3::new(
        (v[0] * scale) as f32,
        (v[1] * scale) as f32,
        (v[2] * scale) as f32,
    );
    out.is_finite().then_some(out)
}

fn build_skeleton(
    joints: &[RawJoint],
    rest_offsets: &[[f64; 3]],
    scale: f64,
    file: &str,
) -> Result<Skeleton, BvhError> {
    let too_large = |j: &RawJoint, what: &str| BvhError::NonFinite {
        file: file.to_string(),
        line: j.line,
        what: format!("{what} of joint `{}` in metres", j.name),
    };
    let mut out = Vec::with_capacity(joints.len());
    for (j, &offset) in joints.iter().zip(rest_offsets) {
        let offset = to_metres(offset, scale).ok_or_else(|| too_large(j, "OFFSET"))?;
        let end_site = match j.end_site {
            Some(e) => Some(to_metres(e, scale).ok_or_else(|| too_large(j, "End Site"))?),
            None => None,
        };
        out.push(Joint {
            name: j.name.clone(),
            parent: j.parent,
            offset,
            end_site,
        });
    }
    Skeleton::new(out).map_err(|source| BvhError::Skeleton {
        file: file.to_string(),
        source,
    })
}

/// Frame 0 in file units, and what it says about the file's axes and size.
struct Detection {
    /// Global joint positions of the rest pose (identity rotations), file units.
    rest_pos: Vec<Vec3>,
    /// Global joint positions of frame 0 (the rest pose without frames), file units.
    frame0_pos: Vec<Vec3>,
    /// Extent (max − min) of the body's joints and end sites along each file axis, file units.
    extent_file_units: [f32; 3],
    up: Axis,
}

impl Detection {
    fn run(
        joints: &[RawJoint],
        rest_offsets: &[[f64; 3]],
        frame0: Option<&[f64]>,
        file: &str,
    ) -> Result<Self, BvhError> {
        let skeleton = build_skeleton(joints, rest_offsets, 1.0, file)?;
        let n = joints.len();
        let rest_pos = rest_positions(&skeleton);
        let frame0_pos = match frame0 {
            None => {
                let tips = skeleton
                    .joints()
                    .iter()
                    .zip(&rest_pos)
                    .filter_map(|(j, &p)| j.end_site.map(|e| p + e));
                rest_pos.iter().copied().chain(tips).collect()
            }
            Some(values) => {
                let mut rot_local = vec![Quat::IDENTITY; n];
                let mut root_pos = skeleton.joint(0).offset;
                for (i, j) in joints.iter().enumerate() {
                    let (offset, rot) = j.local_transform(values);
                    rot_local[i] = rot.as_quat().normalize();
                    if i == 0 {
                        root_pos = to_metres(offset, 1.0).unwrap_or(Vec3::ZERO);
                    }
                }
                let mut pos = vec![Vec3::ZERO; n];
                let mut rot = vec![Quat::IDENTITY; n];
                fk_local(&skeleton, root_pos, &rot_local, None, &mut pos, &mut rot);
                let tips = skeleton.joints().iter().zip(pos.iter().zip(&rot));
                let tips: Vec<Vec3> = tips
                    .filter_map(|(j, (&p, &r))| j.end_site.map(|e| p + r * e))
                    .collect();
                pos.extend(tips);
                pos
            }
        };
        // A root with one child is a reference node (Bandai's `joint_Root` stays at the origin
        // while the body walks metres away): it is not part of the body being measured.
        let skip_root = n > 2 && skeleton.children(0).len() == 1;
        let body = frame0_pos.iter().skip(usize::from(skip_root));
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for &p in body {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        let extent_file_units = (hi - lo)
            .to_array()
            .map(|e| if e.is_finite() { e } else { 0.0 });
        // BVH is Y up in practice; only a clear Z dominance (a standing Z-up character) switches.
        let [_, ey, ez] = extent_file_units;
        let up = if ez > 1.5 * ey { Axis::Z } else { Axis::Y };
        Ok(Self {
            rest_pos,
            frame0_pos,
            extent_file_units,
            up,
        })
    }
}

/// The rotation that takes a file whose up axis is `up` to Y up (Z up: `(x, y, z) → (x, z, −y)`,
/// so a Z-up character facing −Y ends up facing +Z).
fn up_to_y(up: Axis) -> Quat {
    match up {
        Axis::X => Quat::from_rotation_z(std::f32::consts::FRAC_PI_2),
        Axis::Y => Quat::IDENTITY,
        Axis::Z => Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2),
    }
}

/// Left (+1) or right (−1) from a joint name: `Left…`/`left…`, `L`/`l` before a capital or `_`
/// (`LHipJoint`, `lShldr`), `…_L`/`….L`; lower-case ASF names (`lfemur`) count only when the
/// mirrored name (`rfemur`) exists, which keeps `lowerback` out.
pub(super) fn side_from_name(name: &str, lower_names: &HashSet<String>) -> i32 {
    let lower = name.to_ascii_lowercase();
    let bytes = name.as_bytes();
    let second_is_cap = bytes
        .get(1)
        .is_some_and(|b| b.is_ascii_uppercase() || *b == b'_');
    for (side, word, letter) in [(1, "left", b'l'), (-1, "right", b'r')] {
        if lower.starts_with(word)
            || (bytes
                .first()
                .is_some_and(|b| b.to_ascii_lowercase() == letter)
                && second_is_cap)
            || lower.ends_with(&format!("_{}", letter as char))
            || lower.ends_with(&format!(".{}", letter as char))
        {
            return side;
        }
    }
    let mirrored = |from: char, to: char| {
        lower
            .strip_prefix(from)
            .is_some_and(|rest| lower_names.contains(&format!("{to}{rest}")))
    };
    if mirrored('l', 'r') {
        1
    } else if mirrored('r', 'l') {
        -1
    } else {
        0
    }
}

/// A warning when the character's left side sits at −x, i.e. it faces −Z. The rest pose decides
/// (a take may start facing anywhere); frame 0 only when the rest pose has no left–right extent
/// along x.
fn facing_warning(
    joints: &[RawJoint],
    detect: &Detection,
    world_from_file: Quat,
) -> Option<String> {
    let lower_names: HashSet<String> = joints.iter().map(|j| j.name.to_ascii_lowercase()).collect();
    let sides: Vec<i32> = joints
        .iter()
        .map(|j| side_from_name(&j.name, &lower_names))
        .collect();
    let left_minus_right_x = |pos: &[Vec3]| {
        let (mut left, mut right) = ((0.0_f32, 0_u16), (0.0_f32, 0_u16));
        for (&side, &p) in sides.iter().zip(pos) {
            let x = (world_from_file * p).x;
            match side {
                1 => left = (left.0 + x, left.1.saturating_add(1)),
                -1 => right = (right.0 + x, right.1.saturating_add(1)),
                _ => {}
            }
        }
        (left.1 > 0 && right.1 > 0)
            .then(|| left.0 / f32::from(left.1) - right.0 / f32::from(right.1))
    };
    let size = detect.extent_file_units.into_iter().fold(0.0_f32, f32::max);
    let rest = left_minus_right_x(&detect.rest_pos)?;
    let (dx, pose) = if rest.abs() > 0.01 * size {
        (rest, "rest pose")
    } else {
        (left_minus_right_x(&detect.frame0_pos)?, "frame 0")
    };
    (dx < 0.0).then(|| {
        format!(
            "the character's left joints sit at −x in the {pose}, so it faces −Z, not +Z; \
             import with the facing fix to turn it 180° about Y"
        )
    })
}

/// Accumulates converted frames.
struct MotionBuilder {
    root_pos: Vec<Vec3>,
    rot_local: Vec<Quat>,
    /// `frames × joints`, present when a joint below the root has position channels.
    offsets: Option<Vec<Vec3>>,
    /// Skeleton offsets, for joints without position channels.
    rest_offsets: Vec<Vec3>,
}

impl MotionBuilder {
    fn new(
        joints: &[RawJoint],
        skeleton: &Skeleton,
        frames: usize,
        remaining_bytes: usize,
    ) -> Self {
        // `Frames:` can claim anything; a frame needs at least two bytes per value of text, so the
        // text bounds what is worth reserving.
        let values: usize = joints.iter().map(|j| j.channels.len()).sum();
        let frames = frames.min(remaining_bytes / (2 * values.max(1)) + 1);
        let n = joints.len();
        let animated = joints.iter().skip(1).any(RawJoint::has_position_channel);
        Self {
            root_pos: Vec::with_capacity(frames),
            rot_local: Vec::with_capacity(frames.saturating_mul(n)),
            offsets: animated.then(|| Vec::with_capacity(frames.saturating_mul(n))),
            rest_offsets: skeleton.offsets().collect(),
        }
    }

    fn frames(&self) -> usize {
        self.root_pos.len()
    }

    fn push(
        &mut self,
        joints: &[RawJoint],
        values: &[f64],
        scale: f64,
        line: usize,
        file: &str,
    ) -> Result<(), BvhError> {
        for (i, (j, &rest)) in joints.iter().zip(&self.rest_offsets).enumerate() {
            let (offset, rot) = j.local_transform(values);
            let metres = || {
                to_metres(offset, scale).ok_or_else(|| BvhError::NonFinite {
                    file: file.to_string(),
                    line,
                    what: format!("position of joint `{}` in metres", j.name),
                })
            };
            if i == 0 {
                self.root_pos.push(metres()?);
            }
            if let Some(offsets) = self.offsets.as_mut() {
                offsets.push(if i > 0 && j.has_position_channel() {
                    metres()?
                } else {
                    rest
                });
            }
            self.rot_local.push(rot.as_quat());
        }
        Ok(())
    }

    fn build(self, num_joints: usize, fps: f32, file: &str) -> Result<Clip, BvhError> {
        let err = |source| BvhError::Clip {
            file: file.to_string(),
            source,
        };
        let clip = Clip::new(num_joints, fps, self.root_pos, self.rot_local).map_err(err)?;
        match self.offsets {
            Some(offsets) => clip.with_local_offsets(offsets).map_err(err),
            None => Ok(clip),
        }
    }
}
