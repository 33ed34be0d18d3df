//! ASF text → [`AsfSkeleton`]: `:units`, `:root`, `:bonedata` and `:hierarchy`, checked, in file
//! units and f64; [`AsfSkeleton::skeleton`] turns it into the core's joints.

use std::collections::HashMap;
use std::iter::Peekable;

use glam::{DQuat, Vec3};

use super::{AsfError, quote};
use crate::bvh::Axis;
use inbetween_core::{Joint, Skeleton};

/// Metres per inch: ASF lengths are inches divided by `:units length` (CMU's 0.45).
pub const METRES_PER_INCH: f64 = 0.0254;

/// One channel of the root's `order` line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RootChannel {
    Translation(Axis),
    Rotation(Axis),
}

/// `:root`: the order of the root's AMC values and its preset position and orientation.
#[derive(Clone, Debug, PartialEq)]
pub struct AsfRoot {
    /// The AMC values of `root`, in file order (`TX TY TZ RX RY RZ` in CMU's files); rotations
    /// are applied in this order about fixed axes.
    pub order: Vec<RootChannel>,
    /// The order `orientation` is applied in (first axis first).
    pub axis: [Axis; 3],
    /// Preset position, file units, added to every frame's translation.
    pub position: [f64; 3],
    /// Preset orientation, the file's angle unit.
    pub orientation: [f64; 3],
    /// Line of `:root`.
    pub line: usize,
}

/// One bone of `:bonedata`.
#[derive(Clone, Debug, PartialEq)]
pub struct AsfBone {
    pub name: String,
    /// Unit direction of the bone in the rest pose, world axes.
    pub direction: [f64; 3],
    /// File units.
    pub length: f64,
    /// The bone's local axes, as angles (the file's angle unit) applied in `axis_order`.
    pub axis: [f64; 3],
    /// First axis first (`XYZ`: X, then Y, then Z, about fixed axes).
    pub axis_order: [Axis; 3],
    /// Rotational degrees of freedom in the order their values appear in an AMC line (and are
    /// applied: first listed first).
    pub dofs: Vec<Axis>,
    /// `limits` as written (not enforced).
    pub limits: Vec<(f64, f64)>,
    /// Index of the parent in [`AsfSkeleton::bones`]; `None` for a child of the root.
    pub parent: Option<usize>,
    /// Line of the bone's `begin`.
    pub line: usize,
}

impl AsfBone {
    /// `direction · length`, file units.
    #[must_use]
    pub fn vector(&self) -> [f64; 3] {
        self.direction.map(|d| d * self.length)
    }
}

/// A parsed ASF file.
#[derive(Clone, Debug, PartialEq)]
pub struct AsfSkeleton {
    /// The file's name in errors.
    pub file: String,
    /// `:name`, if any.
    pub name: Option<String>,
    /// `:units length`.
    pub length_unit: f64,
    /// Whether `:units angle` is `rad` (else degrees).
    pub radians: bool,
    pub root: AsfRoot,
    /// Bones in the core's joint order (parents before children, depth first in `:hierarchy`
    /// order); joint `i + 1` of [`AsfSkeleton::skeleton`] is bone `i`, joint 0 the root.
    pub bones: Vec<AsfBone>,
    /// Things the user should know.
    pub warnings: Vec<String>,
}

/// The rotation of `angles` about fixed axes, first axis of `order` first.
pub(super) fn fixed_axes(order: [Axis; 3], angles: [f64; 3], radians: bool) -> DQuat {
    let mut q = DQuat::IDENTITY;
    for axis in order {
        q = axis_rotation(axis, angles[axis.index()], radians) * q;
    }
    q
}

/// Rotation about a coordinate axis.
pub(super) fn axis_rotation(axis: Axis, angle: f64, radians: bool) -> DQuat {
    let rad = if radians { angle } else { angle.to_radians() };
    let (s, c) = (rad * 0.5).sin_cos();
    match axis {
        Axis::X => DQuat::from_xyzw(s, 0.0, 0.0, c),
        Axis::Y => DQuat::from_xyzw(0.0, s, 0.0, c),
        Axis::Z => DQuat::from_xyzw(0.0, 0.0, s, c),
    }
}

impl AsfSkeleton {
    /// Metres per file unit from `:units length` (one unit = 1/length inch).
    #[must_use]
    pub fn metres_per_unit(&self) -> f64 {
        METRES_PER_INCH / self.length_unit
    }

    /// The core skeleton, `metres_per_unit` metres per file unit: joint 0 is `root`, joint
    /// `i + 1` is bone `i`. A bone's joint is where the bone starts (its parent's end, as in CMU's
    /// viewer), so its offset is the parent bone's vector; a bone without children gets its own
    /// vector as its end site. ASF's rest pose (every degree of freedom zero) is the skeleton's
    /// rest pose, with identity rotations.
    pub fn skeleton(&self, metres_per_unit: f64) -> Result<Skeleton, AsfError> {
        let metres = |v: [f64; 3], bone: &AsfBone, what: &str| {
            let out = Vec3::new(
                (v[0] * metres_per_unit) as f32,
                (v[1] * metres_per_unit) as f32,
                (v[2] * metres_per_unit) as f32,
            );
            if out.is_finite() {
                Ok(out)
            } else {
                Err(AsfError::NonFinite {
                    file: self.file.clone(),
                    line: bone.line,
                    what: format!("{what} of bone `{}` in metres", bone.name),
                })
            }
        };
        let mut has_child = vec![false; self.bones.len()];
        for b in &self.bones {
            if let Some(p) = b.parent {
                has_child[p] = true;
            }
        }
        let root_offset =
            Vec3::from_array(self.root.position.map(|p| (p * metres_per_unit) as f32));
        if !root_offset.is_finite() {
            return Err(AsfError::NonFinite {
                file: self.file.clone(),
                line: self.root.line,
                what: "the root's position in metres".into(),
            });
        }
        let mut joints = Vec::with_capacity(self.bones.len() + 1);
        joints.push(Joint {
            name: "root".into(),
            parent: None,
            offset: root_offset,
            end_site: None,
        });
        for (i, bone) in self.bones.iter().enumerate() {
            let offset = match bone.parent {
                None => Vec3::ZERO,
                Some(p) => metres(self.bones[p].vector(), &self.bones[p], "the vector")?,
            };
            let end_site = if has_child[i] {
                None
            } else {
                Some(metres(bone.vector(), bone, "the vector")?)
            };
            joints.push(Joint {
                name: bone.name.clone(),
                parent: Some(bone.parent.map_or(0, |p| p + 1)),
                offset,
                end_site,
            });
        }
        Skeleton::new(joints).map_err(|source| AsfError::Skeleton {
            file: self.file.clone(),
            source,
        })
    }
}

/// A line with something on it: its 1-based number and its text without the comment.
#[derive(Clone, Copy)]
struct Line<'a> {
    number: usize,
    text: &'a str,
}

/// The lines of an ASF with something on them, comments (`#…`) removed. Byte scans (every
/// boundary is an ASCII byte, so a char boundary too): they stay cheap in unoptimised builds.
fn content_lines(text: &str) -> Vec<Line<'_>> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let (mut start, mut number) = (0, 1);
    while start <= bytes.len() {
        let mut end = start;
        while end < bytes.len() && bytes[end] != b'\n' {
            end += 1;
        }
        let mut cut = start;
        while cut < end && bytes[cut] != b'#' {
            cut += 1;
        }
        let (mut a, mut b) = (start, cut);
        while a < b && SPACE[usize::from(bytes[a])] {
            a += 1;
        }
        while b > a && SPACE[usize::from(bytes[b - 1])] {
            b -= 1;
        }
        if let Some(line) = text.get(a..b).filter(|t| !t.is_empty()) {
            out.push(Line { number, text: line });
        }
        start = end + 1;
        number += 1;
    }
    out
}

/// ASCII white space, as a table (cheap per byte in unoptimised builds too).
const SPACE: [bool; 256] = {
    let mut t = [false; 256];
    t[b' ' as usize] = true;
    t[b'\t' as usize] = true;
    t[b'\r' as usize] = true;
    t[b'\n' as usize] = true;
    t[0x0c] = true;
    t
};

/// What separates tokens of a section (`limits (-10 170)` reads as three tokens).
const SEPARATOR: [bool; 256] = {
    let mut t = SPACE;
    t[b'(' as usize] = true;
    t[b')' as usize] = true;
    t[b',' as usize] = true;
    t
};

fn is_separator(b: u8) -> bool {
    SEPARATOR[usize::from(b)]
}

/// A token of a section, with its line.
#[derive(Clone, Copy)]
struct Token<'a> {
    line: usize,
    text: &'a str,
}

struct Parser<'a> {
    file: &'a str,
    lines: Vec<Line<'a>>,
    pos: usize,
}

fn found(token: Option<Token<'_>>) -> String {
    token.map_or_else(|| "the end of the section".to_string(), |t| quote(t.text))
}

impl<'a> Parser<'a> {
    fn syntax(&self, line: usize, expected: impl Into<String>, found: String) -> AsfError {
        AsfError::Syntax {
            file: self.file.to_string(),
            line,
            expected: expected.into(),
            found,
        }
    }

    /// The lines up to the next `:keyword`, as tokens (`(`, `)` and `,` separate like spaces).
    fn section_tokens(&mut self) -> Vec<Token<'a>> {
        let mut out = Vec::new();
        while let Some(line) = self.lines.get(self.pos).copied() {
            if line.text.starts_with(':') {
                break;
            }
            self.pos += 1;
            let bytes = line.text.as_bytes();
            let mut i = 0;
            while i < bytes.len() {
                while i < bytes.len() && is_separator(bytes[i]) {
                    i += 1;
                }
                let start = i;
                while i < bytes.len() && !is_separator(bytes[i]) {
                    i += 1;
                }
                if let Some(text) = line.text.get(start..i).filter(|t| !t.is_empty()) {
                    out.push(Token {
                        line: line.number,
                        text,
                    });
                }
            }
        }
        out
    }

    /// The lines up to the next `:keyword`.
    fn section_lines(&mut self) -> Vec<Line<'a>> {
        let start = self.pos;
        while self
            .lines
            .get(self.pos)
            .is_some_and(|l| !l.text.starts_with(':'))
        {
            self.pos += 1;
        }
        self.lines[start..self.pos].to_vec()
    }

    fn number(&self, token: Option<Token<'a>>, line: usize, what: &str) -> Result<f64, AsfError> {
        let Some(value) = token.and_then(|t| t.text.parse::<f64>().ok()) else {
            return Err(self.syntax(
                token.map_or(line, |t| t.line),
                format!("a number ({what})"),
                found(token),
            ));
        };
        if value.is_finite() {
            Ok(value)
        } else {
            Err(AsfError::NonFinite {
                file: self.file.to_string(),
                line: token.map_or(line, |t| t.line),
                what: what.to_string(),
            })
        }
    }

    fn vec3(
        &self,
        tokens: &mut impl Iterator<Item = Token<'a>>,
        line: usize,
        what: &str,
    ) -> Result<[f64; 3], AsfError> {
        Ok([
            self.number(tokens.next(), line, what)?,
            self.number(tokens.next(), line, what)?,
            self.number(tokens.next(), line, what)?,
        ])
    }
}

/// `XYZ` → [X, Y, Z] (three distinct axes, any case).
fn axis_order(text: &str) -> Option<[Axis; 3]> {
    let &[a, b, c] = text.as_bytes() else {
        return None;
    };
    let axis = |byte: u8| match byte.to_ascii_uppercase() {
        b'X' => Some(Axis::X),
        b'Y' => Some(Axis::Y),
        b'Z' => Some(Axis::Z),
        _ => None,
    };
    let out = [axis(a)?, axis(b)?, axis(c)?];
    let distinct = out[0] != out[1] && out[1] != out[2] && out[0] != out[2];
    distinct.then_some(out)
}

/// Units as read from `:units`.
struct Units {
    length: Option<f64>,
    radians: bool,
}

/// Parses ASF text. `source_name` names the input in errors.
pub fn parse_asf(text: &str, source_name: &str) -> Result<AsfSkeleton, AsfError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut p = Parser {
        file: source_name,
        lines: content_lines(text),
        pos: 0,
    };
    if p.lines.is_empty() {
        return Err(AsfError::Empty {
            file: source_name.to_string(),
            expected: "`:units`, `:root`, `:bonedata` and `:hierarchy`",
        });
    }
    let sections = read_sections(&mut p)?;
    assemble(&p, sections)
}

/// The sections of an ASF as read, each with the line of its keyword.
struct Sections<'a> {
    units: Option<(Units, usize)>,
    root: Option<AsfRoot>,
    bones: Option<(Vec<AsfBone>, usize)>,
    hierarchy: Option<(Vec<Line<'a>>, usize)>,
    name: Option<String>,
    warnings: Vec<String>,
}

/// Reads every section, each at most once; sections not read are noted in the warnings.
fn read_sections<'a>(p: &mut Parser<'a>) -> Result<Sections<'a>, AsfError> {
    let source_name = p.file;
    let mut units: Option<(Units, usize)> = None;
    let mut root: Option<AsfRoot> = None;
    let mut bones: Option<(Vec<AsfBone>, usize)> = None;
    let mut hierarchy: Option<(Vec<Line<'_>>, usize)> = None;
    let mut name = None;
    let mut warnings = Vec::new();
    while let Some(line) = p.lines.get(p.pos).copied() {
        p.pos += 1;
        let mut words = line.text.split_whitespace();
        let keyword = words.next().unwrap_or("");
        if !keyword.starts_with(':') {
            return Err(p.syntax(
                line.number,
                "a section keyword (`:units`, `:root`, `:bonedata`, `:hierarchy`, …)",
                quote(keyword),
            ));
        }
        let once = |p: &Parser<'_>, seen: bool| {
            if seen {
                Err(p.syntax(
                    line.number,
                    format!("one `{keyword}` section"),
                    quote(keyword),
                ))
            } else {
                Ok(())
            }
        };
        match keyword.to_ascii_lowercase().as_str() {
            ":version" | ":documentation" => {
                p.section_lines();
            }
            ":name" => {
                name = words.next().map(str::to_string);
                p.section_lines();
            }
            ":units" => {
                once(p, units.is_some())?;
                let lines = p.section_lines();
                units = Some((read_units(p, &lines)?, line.number));
            }
            ":root" => {
                once(p, root.is_some())?;
                let tokens = p.section_tokens();
                root = Some(read_root(p, &tokens, line.number)?);
            }
            ":bonedata" => {
                once(p, bones.is_some())?;
                let length_given = units.as_ref().is_some_and(|(u, _)| u.length.is_some());
                if !length_given {
                    return Err(AsfError::MissingUnits {
                        file: source_name.to_string(),
                        line: line.number,
                    });
                }
                let tokens = p.section_tokens();
                bones = Some((read_bones(p, &tokens)?, line.number));
            }
            ":hierarchy" => {
                once(p, hierarchy.is_some())?;
                hierarchy = Some((p.section_lines(), line.number));
            }
            _ => {
                warnings.push(format!(
                    "line {}: the section `{keyword}` is not read",
                    line.number
                ));
                p.section_lines();
            }
        }
    }
    Ok(Sections {
        units,
        root,
        bones,
        hierarchy,
        name,
        warnings,
    })
}

/// The skeleton from its sections: the required ones present, bones ordered depth first.
fn assemble(p: &Parser<'_>, sections: Sections<'_>) -> Result<AsfSkeleton, AsfError> {
    let source_name = p.file;
    let Sections {
        units,
        root,
        bones,
        hierarchy,
        name,
        warnings,
    } = sections;
    let last_line = p.lines.last().map_or(1, |l| l.number);
    let Some((units, _)) = units else {
        return Err(AsfError::MissingUnits {
            file: source_name.to_string(),
            line: bones.as_ref().map_or(last_line, |b| b.1),
        });
    };
    let Some(length_unit) = units.length else {
        return Err(AsfError::MissingUnits {
            file: source_name.to_string(),
            line: last_line,
        });
    };
    let Some(root) = root else {
        return Err(p.syntax(last_line, "a `:root` section", "none".into()));
    };
    let Some((mut bones, bones_line)) = bones else {
        return Err(p.syntax(last_line, "a `:bonedata` section", "none".into()));
    };
    if let Some(b) = bones.iter().find(|b| b.name.eq_ignore_ascii_case("root")) {
        return Err(AsfError::DuplicateBone {
            file: source_name.to_string(),
            line: b.line,
            name: b.name.clone(),
            first_line: root.line,
        });
    }
    let (hier_lines, hier_line) = hierarchy.unwrap_or((Vec::new(), bones_line));
    let children = read_hierarchy(p, &bones, &hier_lines, hier_line)?;
    bones = depth_first(source_name, bones, &children)?;
    Ok(AsfSkeleton {
        file: source_name.to_string(),
        name,
        length_unit,
        radians: units.radians,
        root,
        bones,
        warnings,
    })
}

fn read_units(p: &Parser<'_>, lines: &[Line<'_>]) -> Result<Units, AsfError> {
    let mut units = Units {
        length: None,
        radians: false,
    };
    for line in lines {
        let mut words = line.text.split_whitespace();
        let key = words.next().unwrap_or("");
        let value = words.next();
        let bad = |what, found: Option<&str>| AsfError::BadUnits {
            file: p.file.to_string(),
            line: line.number,
            what,
            found: found.map_or_else(|| "nothing".to_string(), quote),
        };
        match key.to_ascii_lowercase().as_str() {
            "length" => {
                let v = value.and_then(|v| v.parse::<f64>().ok());
                match v {
                    Some(v) if v.is_finite() && v > 0.0 => units.length = Some(v),
                    _ => return Err(bad("expected a positive `length` (units per inch)", value)),
                }
            }
            "angle" => match value.map(str::to_ascii_lowercase).as_deref() {
                Some("deg" | "degrees" | "degree") => units.radians = false,
                Some("rad" | "radians" | "radian") => units.radians = true,
                _ => return Err(bad("expected `angle deg` or `angle rad`", value)),
            },
            // Mass and anything else do not change the motion.
            _ => {}
        }
    }
    Ok(units)
}

fn read_root(p: &Parser<'_>, tokens: &[Token<'_>], line: usize) -> Result<AsfRoot, AsfError> {
    let mut root = AsfRoot {
        order: Vec::new(),
        axis: [Axis::X, Axis::Y, Axis::Z],
        position: [0.0; 3],
        orientation: [0.0; 3],
        line,
    };
    let mut it = tokens.iter().copied().peekable();
    let mut has_order = false;
    while let Some(t) = it.next() {
        match t.text.to_ascii_lowercase().as_str() {
            "order" => {
                has_order = true;
                while let Some(&next) = it.peek().filter(|n| n.line == t.line) {
                    it.next();
                    let lower = next.text.to_ascii_lowercase();
                    let axis = lower.get(1..).and_then(|a| a.parse::<Axis>().ok());
                    let channel = match (lower.as_bytes().first(), axis) {
                        (Some(b't'), Some(a)) => RootChannel::Translation(a),
                        (Some(b'r'), Some(a)) => RootChannel::Rotation(a),
                        _ => {
                            return Err(AsfError::BadDof {
                                file: p.file.to_string(),
                                line: next.line,
                                bone: "root".into(),
                                dof: quote(next.text),
                                why: "the root's order takes TX TY TZ RX RY RZ",
                            });
                        }
                    };
                    if root.order.contains(&channel) {
                        return Err(AsfError::BadDof {
                            file: p.file.to_string(),
                            line: next.line,
                            bone: "root".into(),
                            dof: quote(next.text),
                            why: "it is listed twice",
                        });
                    }
                    root.order.push(channel);
                }
            }
            "axis" => {
                let order = it.next();
                root.axis = order.and_then(|o| axis_order(o.text)).ok_or_else(|| {
                    p.syntax(
                        t.line,
                        "an axis order after `axis` (e.g. XYZ)",
                        found(order),
                    )
                })?;
            }
            "position" => root.position = p.vec3(&mut it, t.line, "the root's position")?,
            "orientation" => {
                root.orientation = p.vec3(&mut it, t.line, "the root's orientation")?;
            }
            _ => {
                return Err(p.syntax(
                    t.line,
                    "`order`, `axis`, `position` or `orientation` in `:root`",
                    quote(t.text),
                ));
            }
        }
    }
    if !has_order {
        return Err(p.syntax(line, "an `order` line in `:root`", "none".into()));
    }
    Ok(root)
}

fn read_bones(p: &Parser<'_>, tokens: &[Token<'_>]) -> Result<Vec<AsfBone>, AsfError> {
    let mut bones: Vec<AsfBone> = Vec::new();
    let mut first_line: HashMap<String, usize> = HashMap::new();
    let mut it = tokens.iter().copied().peekable();
    while let Some(begin) = it.next() {
        if !begin.text.eq_ignore_ascii_case("begin") {
            return Err(p.syntax(begin.line, "`begin` of a bone", quote(begin.text)));
        }
        let mut name: Option<String> = None;
        let mut direction = None;
        let mut length = None;
        let mut axis = ([0.0; 3], [Axis::X, Axis::Y, Axis::Z]);
        let mut dofs = Vec::new();
        let mut limits = Vec::new();
        loop {
            let Some(t) = it.next() else {
                return Err(p.syntax(
                    tokens.last().map_or(begin.line, |t| t.line),
                    format!("`end` of the bone begun on line {}", begin.line),
                    found(None),
                ));
            };
            const KEYS: [&str; 10] = [
                "end",
                "id",
                "name",
                "direction",
                "length",
                "axis",
                "dof",
                "limits",
                "bodymass",
                "cofmass",
            ];
            let lower;
            let key = if KEYS.contains(&t.text) {
                t.text
            } else {
                lower = t.text.to_ascii_lowercase();
                lower.as_str()
            };
            match key {
                "end" => break,
                "id" => {
                    p.number(it.next(), t.line, "the bone's id")?;
                }
                "name" => {
                    let n = it.next().filter(|n| n.line == t.line);
                    let Some(n) = n else {
                        return Err(p.syntax(t.line, "a bone name after `name`", found(n)));
                    };
                    name = Some(n.text.to_string());
                }
                "direction" => direction = Some(p.vec3(&mut it, t.line, "the bone's direction")?),
                "length" => {
                    let l = p.number(it.next(), t.line, "the bone's length")?;
                    if l < 0.0 {
                        return Err(p.syntax(t.line, "a length ≥ 0", quote(&l.to_string())));
                    }
                    length = Some(l);
                }
                "axis" => axis = read_axis(p, &mut it, t.line)?,
                "dof" => read_dofs(p, &mut it, t.line, name.as_deref(), &mut dofs)?,
                "limits" => limits = read_limits(&mut it),
                "bodymass" | "cofmass" => {
                    p.number(it.next(), t.line, t.text)?;
                }
                _ => {
                    return Err(p.syntax(
                        t.line,
                        "`id`, `name`, `direction`, `length`, `axis`, `dof`, `limits` or `end`",
                        quote(t.text),
                    ));
                }
            }
        }
        let (name, direction, length) =
            required_fields(p, begin.line, name, direction, length, &first_line)?;
        first_line.insert(name.clone(), begin.line);
        bones.push(AsfBone {
            name,
            direction,
            length,
            axis: axis.0,
            axis_order: axis.1,
            dofs,
            limits,
            parent: None,
            line: begin.line,
        });
    }
    Ok(bones)
}

/// What a bone begun on `line` must have: a name not used before (`first_line` holds those), a
/// direction (made a unit vector) and a length.
fn required_fields(
    p: &Parser<'_>,
    line: usize,
    name: Option<String>,
    direction: Option<[f64; 3]>,
    length: Option<f64>,
    first_line: &HashMap<String, usize>,
) -> Result<(String, [f64; 3], f64), AsfError> {
    let Some(name) = name else {
        return Err(p.syntax(line, "a `name` in this bone", "none".into()));
    };
    if let Some(&first) = first_line.get(&name) {
        return Err(AsfError::DuplicateBone {
            file: p.file.to_string(),
            line,
            name,
            first_line: first,
        });
    }
    let Some(direction) = direction else {
        return Err(p.syntax(
            line,
            format!("a `direction` in bone `{name}`"),
            "none".into(),
        ));
    };
    let Some(length) = length else {
        return Err(p.syntax(line, format!("a `length` in bone `{name}`"), "none".into()));
    };
    // Direction is meant to be a unit vector; a sloppy one keeps the bone's stated length.
    let norm = direction.iter().map(|d| d * d).sum::<f64>().sqrt();
    let direction = if norm > 1e-12 {
        direction.map(|d| d / norm)
    } else {
        [0.0; 3]
    };
    Ok((name, direction, length))
}

/// What follows a bone's `axis`: three angles, then the order they turn in where the line goes
/// on (XYZ where it does not).
fn read_axis<'a>(
    p: &Parser<'a>,
    it: &mut Peekable<impl Iterator<Item = Token<'a>>>,
    line: usize,
) -> Result<([f64; 3], [Axis; 3]), AsfError> {
    let angles = p.vec3(it, line, "the bone's axis")?;
    let order = it.peek().copied().filter(|o| o.line == line);
    let order = match order {
        Some(o) => {
            it.next();
            axis_order(o.text)
                .ok_or_else(|| p.syntax(o.line, "an axis order (e.g. XYZ)", quote(o.text)))?
        }
        None => [Axis::X, Axis::Y, Axis::Z],
    };
    Ok((angles, order))
}

/// The rotations on a bone's `dof` line, added to `dofs`; one listed twice, a translation or a
/// length is refused (the error names `bone`, `?` before its `name`).
fn read_dofs<'a>(
    p: &Parser<'a>,
    it: &mut Peekable<impl Iterator<Item = Token<'a>>>,
    line: usize,
    bone: Option<&str>,
    dofs: &mut Vec<Axis>,
) -> Result<(), AsfError> {
    while let Some(&d) = it.peek().filter(|d| d.line == line) {
        it.next();
        let lower = d.text.to_ascii_lowercase();
        let bad = |why| AsfError::BadDof {
            file: p.file.to_string(),
            line: d.line,
            bone: bone.unwrap_or("?").to_string(),
            dof: quote(d.text),
            why,
        };
        let rot = lower.strip_prefix('r').and_then(|a| a.parse::<Axis>().ok());
        match rot {
            Some(a) if dofs.contains(&a) => return Err(bad("it is listed twice")),
            Some(a) => dofs.push(a),
            None if matches!(lower.as_str(), "tx" | "ty" | "tz" | "l") => {
                return Err(bad(
                    "translation and length degrees of freedom are not supported \
                     (only rx, ry and rz)",
                ));
            }
            None => return Err(bad("expected rx, ry or rz")),
        }
    }
    Ok(())
}

/// The `(low, high)` pairs after a bone's `limits`, as long as two numbers follow.
fn read_limits<'a>(it: &mut Peekable<impl Iterator<Item = Token<'a>> + Clone>) -> Vec<(f64, f64)> {
    let mut limits = Vec::new();
    while let Some(&v) = it.peek() {
        let (Ok(lo), Some(hi)) = (
            v.text.parse::<f64>(),
            it.clone().nth(1).and_then(|h| h.text.parse::<f64>().ok()),
        ) else {
            break;
        };
        it.next();
        it.next();
        limits.push((lo, hi));
    }
    limits
}

/// `:hierarchy` → children of the root (index 0) and of each bone (index + 1), in file order.
fn read_hierarchy(
    p: &Parser<'_>,
    bones: &[AsfBone],
    lines: &[Line<'_>],
    section_line: usize,
) -> Result<Vec<Vec<usize>>, AsfError> {
    let index: HashMap<&str, usize> = bones
        .iter()
        .enumerate()
        .map(|(i, b)| (b.name.as_str(), i + 1))
        .collect();
    let lookup = |name: &str, line: usize| {
        if name.eq_ignore_ascii_case("root") {
            return Ok(0);
        }
        index
            .get(name)
            .copied()
            .ok_or_else(|| AsfError::UnknownBone {
                file: p.file.to_string(),
                line,
                bone: name.to_string(),
                asf: "(no such bone in `:bonedata`)".into(),
            })
    };
    let mut children = vec![Vec::new(); bones.len() + 1];
    let mut parent_line: Vec<Option<usize>> = vec![None; bones.len() + 1];
    let mut open = false;
    let mut closed = false;
    for line in lines {
        let mut words = line.text.split_whitespace();
        let first = words.next().unwrap_or("");
        if first.eq_ignore_ascii_case("begin") && !open && !closed {
            open = true;
            continue;
        }
        if first.eq_ignore_ascii_case("end") && open {
            open = false;
            closed = true;
            continue;
        }
        if !open {
            return Err(p.syntax(
                line.number,
                "`begin` … `end` around the hierarchy",
                quote(first),
            ));
        }
        let parent = lookup(first, line.number)?;
        for child in words {
            let c = lookup(child, line.number)?;
            if c == 0 || parent_line[c].is_some() {
                return Err(AsfError::Hierarchy {
                    file: p.file.to_string(),
                    line: line.number,
                    bone: child.to_string(),
                    problem: "has a second parent here",
                });
            }
            parent_line[c] = Some(line.number);
            children[parent].push(c);
        }
    }
    if open {
        let line = lines.last().map_or(section_line, |l| l.number);
        return Err(p.syntax(line, "`end` closing `:hierarchy`", found(None)));
    }
    if let Some(orphan) = (1..=bones.len()).find(|&i| parent_line[i].is_none()) {
        let bone = &bones[orphan - 1];
        return Err(AsfError::Hierarchy {
            file: p.file.to_string(),
            line: bone.line,
            bone: bone.name.clone(),
            problem: "is not attached to anything in `:hierarchy`",
        });
    }
    Ok(children)
}

/// Bones reordered depth first from the root, with parents set; a loop is an error.
fn depth_first(
    file: &str,
    bones: Vec<AsfBone>,
    children: &[Vec<usize>],
) -> Result<Vec<AsfBone>, AsfError> {
    // (hierarchy index, new index of its parent)
    let mut order: Vec<(usize, Option<usize>)> = Vec::with_capacity(bones.len());
    let mut stack: Vec<(usize, Option<usize>)> =
        children[0].iter().rev().map(|&c| (c, None)).collect();
    while let Some((node, parent)) = stack.pop() {
        let new_index = order.len();
        order.push((node, parent));
        stack.extend(children[node].iter().rev().map(|&c| (c, Some(new_index))));
    }
    let mut reached = vec![false; bones.len() + 1];
    for &(node, _) in &order {
        reached[node] = true;
    }
    if let Some(lost) = (1..=bones.len()).find(|&i| !reached[i]) {
        let bone = &bones[lost - 1];
        return Err(AsfError::Hierarchy {
            file: file.to_string(),
            line: bone.line,
            bone: bone.name.clone(),
            problem: "is in a loop of `:hierarchy` that never reaches the root",
        });
    }
    let mut slots: Vec<Option<AsfBone>> = bones.into_iter().map(Some).collect();
    Ok(order
        .into_iter()
        .filter_map(|(node, parent)| {
            let mut bone = slots.get_mut(node - 1)?.take()?;
            bone.parent = parent;
            Some(bone)
        })
        .collect())
}
