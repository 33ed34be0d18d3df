//! The glTF container: GLB chunks, the JSON document, buffer data and accessor reads.
//!
//! Everything that indexes into bytes lives here and is bounds-checked with checked arithmetic,
//! so the importer above it can treat a read as either good data or a typed error.

use std::path::Path;

use base64::Engine as _;
use gltf_json::accessor::sparse::Sparse;
use gltf_json::accessor::{Accessor, ComponentType, Type};
use gltf_json::validation::Checked;

use super::GltfError;

/// Accessors larger than this many elements without a buffer view (all zeros plus sparse
/// substitutions) are refused: they would be an allocation an attacker chooses for free.
const MAX_UNBACKED_ELEMENTS: u64 = 1 << 22;

/// A parsed file: the JSON twice (typed for reading, raw for writing back) and its buffers.
pub(super) struct Container {
    pub json: serde_json::Value,
    pub root: gltf_json::Root,
    /// Buffer data by index; `None` where it could not be loaded (the reason is in `missing`).
    pub buffers: Vec<Option<Vec<u8>>>,
    pub missing: Vec<(usize, String)>,
}

/// Why the bytes behind an accessor cannot be had.
enum ViewError {
    MissingBuffer { buffer: usize, reason: String },
    Bad(String),
}

impl From<String> for ViewError {
    fn from(detail: String) -> Self {
        Self::Bad(detail)
    }
}

impl From<&str> for ViewError {
    fn from(detail: &str) -> Self {
        Self::Bad(detail.to_string())
    }
}

/// Accessor contents converted to `f32`, `count × components`.
pub(super) struct Floats {
    pub values: Vec<f32>,
    pub count: usize,
}

impl Container {
    pub fn parse(
        bytes: &[u8],
        file: &str,
        base_dir: Option<&Path>,
        warnings: &mut Vec<String>,
    ) -> Result<Self, GltfError> {
        let (json_bytes, bin) = if bytes.starts_with(b"glTF") {
            split_glb(bytes, file)?
        } else {
            (bytes, None)
        };
        let (json, root) = read_json(json_bytes, file)?;
        let version = root.asset.version.as_str();
        if !version.starts_with("2.") {
            warnings.push(format!("asset version is `{version}`, read as glTF 2.0"));
        }
        let LoadedBuffers { buffers, missing } = load_buffers(&root, bin, base_dir, warnings);
        Ok(Self {
            json,
            root,
            buffers,
            missing,
        })
    }

    /// An accessor read as floats (normalised integers scaled to [0, 1] or [-1, 1], other
    /// integers taken as they are). `types` lists the accepted element types.
    pub fn read_floats(
        &self,
        file: &str,
        accessor: usize,
        types: &[Type],
        float_only: bool,
        purpose: &str,
    ) -> Result<Floats, GltfError> {
        let read = AccessorRead {
            file,
            accessor,
            purpose,
        };
        let acc = self
            .root
            .accessors
            .get(accessor)
            .ok_or_else(|| GltfError::BadIndex {
                file: file.to_string(),
                what: "accessor",
                index: accessor,
                count: self.root.accessors.len(),
            })?;
        let layout = read.element_layout(acc, types, float_only)?;
        let mut values = match acc.buffer_view {
            Some(view) => {
                let offset = acc.byte_offset.map_or(0, |o| o.0);
                self.dense_values(&read, view.value(), offset, &layout)?
            }
            None => read.unbacked_values(acc, &layout)?,
        };
        if let Some(sparse) = &acc.sparse {
            self.apply_sparse(&read, sparse, &layout, &mut values)?;
        }
        read.check_finite(&values, layout.components)?;
        Ok(Floats {
            values,
            count: as_usize(layout.count),
        })
    }

    /// The `layout.count` elements stored in buffer view `view` from `offset` on, converted.
    fn dense_values(
        &self,
        read: &AccessorRead<'_>,
        view: usize,
        offset: u64,
        layout: &ElementLayout,
    ) -> Result<Vec<f32>, GltfError> {
        let (bytes, stride) = self
            .elements(view, offset, layout.count, layout.elem_size)
            .map_err(|e| read.view_error(e, ""))?;
        let (components, comp_size) = (layout.components, layout.comp_size);
        let mut values = Vec::with_capacity(bytes_to_len(layout.count, components));
        for e in 0..as_usize(layout.count) {
            let start = e * stride;
            for c in 0..components {
                let at = start + c * comp_size;
                values.push((layout.convert)(&bytes[at..at + comp_size]));
            }
        }
        Ok(values)
    }

    /// Writes an accessor's sparse substitutions over `values`.
    fn apply_sparse(
        &self,
        read: &AccessorRead<'_>,
        sparse: &Sparse,
        layout: &ElementLayout,
        values: &mut [f32],
    ) -> Result<(), GltfError> {
        let (count, components, comp_size) = (layout.count, layout.components, layout.comp_size);
        let n = sparse.count.0;
        if n > count {
            return Err(read.bad(format!("{n} sparse elements in an accessor of {count}")));
        }
        let Checked::Valid(index_type) = sparse.indices.component_type else {
            return Err(read.bad("unknown sparse index type".into()));
        };
        let index_size = index_type.0.size();
        let (index_bytes, _) = self
            .elements(
                sparse.indices.buffer_view.value(),
                sparse.indices.byte_offset.0,
                n,
                index_size,
            )
            .map_err(|e| read.view_error(e, "sparse indices: "))?;
        let (value_bytes, _) = self
            .elements(
                sparse.values.buffer_view.value(),
                sparse.values.byte_offset.0,
                n,
                layout.elem_size,
            )
            .map_err(|e| read.view_error(e, "sparse values: "))?;
        for k in 0..as_usize(n) {
            let target = sparse_index(&index_bytes[k * index_size..(k + 1) * index_size]);
            if target >= count {
                return Err(read.bad(format!(
                    "sparse index {target} is past the {count} elements"
                )));
            }
            let target = as_usize(target);
            for c in 0..components {
                let at = k * layout.elem_size + c * comp_size;
                values[target * components + c] =
                    (layout.convert)(&value_bytes[at..at + comp_size]);
            }
        }
        Ok(())
    }

    /// The bytes of `count` elements of `elem_size` bytes starting `offset` bytes into a buffer
    /// view, and the stride between them. Every bound is checked here; a caller may index
    /// `bytes[e * stride + k]` for `e < count`, `k < elem_size` freely.
    fn elements(
        &self,
        view: usize,
        offset: u64,
        count: u64,
        elem_size: usize,
    ) -> Result<(&[u8], usize), ViewError> {
        let v = self.root.buffer_views.get(view).ok_or_else(|| {
            format!(
                "buffer view {view} does not exist ({} in the file)",
                self.root.buffer_views.len()
            )
        })?;
        let buffer = v.buffer.value();
        let data = match self.buffers.get(buffer) {
            None => {
                return Err(format!(
                    "buffer view {view} names buffer {buffer}, which does not exist"
                )
                .into());
            }
            Some(None) => {
                let reason = self
                    .missing
                    .iter()
                    .find(|(b, _)| *b == buffer)
                    .map_or("not loaded", |(_, r)| r.as_str());
                return Err(ViewError::MissingBuffer {
                    buffer,
                    reason: reason.to_string(),
                });
            }
            Some(Some(data)) => data.as_slice(),
        };
        let view_offset = v.byte_offset.map_or(0, |o| o.0);
        let view_len = v.byte_length.0;
        let view_end = view_offset
            .checked_add(view_len)
            .ok_or("buffer view range overflows")?;
        if view_end > data.len() as u64 {
            return Err(format!(
                "buffer view {view} spans bytes {view_offset}..{view_end} of buffer {buffer}, which has {}",
                data.len()
            ).into());
        }
        let stride = match v.byte_stride {
            Some(s) => s.0,
            None => elem_size,
        };
        if stride < elem_size {
            return Err(format!(
                "byte stride {stride} is smaller than an element ({elem_size} bytes)"
            )
            .into());
        }
        if count == 0 {
            return Ok((&[], stride));
        }
        let span = (count - 1)
            .checked_mul(stride as u64)
            .and_then(|s| s.checked_add(elem_size as u64))
            .and_then(|s| s.checked_add(offset))
            .ok_or("accessor range overflows")?;
        if span > view_len {
            return Err(format!(
                "{count} elements of {elem_size} bytes (stride {stride}) from offset {offset} need {span} bytes, \
                 the buffer view has {view_len}"
            ).into());
        }
        let start = as_usize(view_offset + offset);
        Ok((&data[start..start + as_usize(span - offset)], stride))
    }
}

/// Names one accessor read (which accessor of which file, and what for) in its errors.
struct AccessorRead<'a> {
    file: &'a str,
    accessor: usize,
    purpose: &'a str,
}

/// How an accessor's elements lie in bytes and become floats.
struct ElementLayout {
    /// Components per element.
    components: usize,
    /// Bytes per component.
    comp_size: usize,
    /// Bytes per element, `components × comp_size`.
    elem_size: usize,
    /// Elements in the accessor.
    count: u64,
    convert: fn(&[u8]) -> f32,
}

impl AccessorRead<'_> {
    fn bad(&self, detail: String) -> GltfError {
        GltfError::BadAccessor {
            file: self.file.to_string(),
            accessor: self.accessor,
            purpose: self.purpose.to_string(),
            detail,
        }
    }

    /// A [`ViewError`] as the error of this read, `what` saying which part of it failed.
    fn view_error(&self, e: ViewError, what: &str) -> GltfError {
        match e {
            ViewError::MissingBuffer { buffer, reason } => GltfError::MissingBuffer {
                file: self.file.to_string(),
                buffer,
                detail: format!(
                    "{reason} (needed for accessor {}, {})",
                    self.accessor, self.purpose
                ),
            },
            ViewError::Bad(detail) => self.bad(format!("{what}{detail}")),
        }
    }

    /// Checks the accessor's element and component types against what the caller accepts.
    fn element_layout(
        &self,
        acc: &Accessor,
        types: &[Type],
        float_only: bool,
    ) -> Result<ElementLayout, GltfError> {
        let Checked::Valid(ty) = acc.type_ else {
            return Err(self.bad("unknown element type".into()));
        };
        let Checked::Valid(component) = acc.component_type else {
            return Err(self.bad("unknown component type".into()));
        };
        let component = component.0;
        if !types.contains(&ty) {
            return Err(self.bad(format!(
                "element type is {}, expected {}",
                type_name(ty),
                type_names(types)
            )));
        }
        if float_only && component != ComponentType::F32 {
            return Err(self.bad(format!("components are {component:?}, expected FLOAT")));
        }
        if matches!(ty, Type::Mat2 | Type::Mat3 | Type::Mat4) && component != ComponentType::F32 {
            // Byte and short matrices have per-column padding; no animation data uses them.
            return Err(self.bad("only FLOAT matrices are supported".into()));
        }
        let components = ty.multiplicity();
        let comp_size = component.size();
        Ok(ElementLayout {
            components,
            comp_size,
            elem_size: comp_size * components,
            count: acc.count.0,
            convert: converter(component, acc.normalized),
        })
    }

    /// The zeros of an accessor without a buffer view, which only sparse data may fill.
    fn unbacked_values(
        &self,
        acc: &Accessor,
        layout: &ElementLayout,
    ) -> Result<Vec<f32>, GltfError> {
        let count = layout.count;
        if acc.sparse.is_none() {
            return Err(self.bad("has neither a buffer view nor sparse data".into()));
        }
        if count > MAX_UNBACKED_ELEMENTS {
            return Err(self.bad(format!(
                "{count} elements without a buffer view is more than allowed"
            )));
        }
        Ok(vec![0.0; bytes_to_len(count, layout.components)])
    }

    /// Refuses values that are not finite, naming the first such element.
    fn check_finite(&self, values: &[f32], components: usize) -> Result<(), GltfError> {
        match values.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(i) => Err(GltfError::NonFinite {
                file: self.file.to_string(),
                what: format!(
                    "accessor {} ({}), element {}",
                    self.accessor,
                    self.purpose,
                    i / components.max(1)
                ),
            }),
        }
    }
}

/// A sparse index from its 1, 2 or 4 little-endian bytes.
fn sparse_index(raw: &[u8]) -> u64 {
    match raw.len() {
        1 => u64::from(raw[0]),
        2 => u64::from(u16::from_le_bytes([raw[0], raw[1]])),
        _ => u64::from(u32::from_le_bytes([raw[0], raw[1], raw[2], raw[3]])),
    }
}

/// Splits a GLB into its JSON chunk and optional BIN chunk (unknown chunks are skipped, as the
/// specification asks).
fn split_glb<'a>(bytes: &'a [u8], file: &str) -> Result<(&'a [u8], Option<&'a [u8]>), GltfError> {
    let err = |detail: String| GltfError::Glb {
        file: file.to_string(),
        detail,
    };
    let word = |at: usize| -> Option<u32> {
        let b = bytes.get(at..at.checked_add(4)?)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(err(format!("header is {} bytes, expected 12", bytes.len())));
    };
    if version != 2 {
        return Err(err(format!("container version {version}, expected 2")));
    }
    let length = length as usize;
    if length < 12 {
        return Err(err(format!(
            "declared length {length} is shorter than the header"
        )));
    }
    if length > bytes.len() {
        return Err(err(format!(
            "declared length {length} but the data has {} bytes (truncated?)",
            bytes.len()
        )));
    }
    let mut at = 12;
    let mut json = None;
    let mut bin = None;
    while at < length {
        let (Some(chunk_len), Some(kind)) = (word(at), word(at + 4)) else {
            return Err(err(format!("chunk header at byte {at} is cut off")));
        };
        let start = at + 8;
        let end = start
            .checked_add(chunk_len as usize)
            .filter(|&e| e <= length)
            .ok_or_else(|| {
                err(format!(
                    "chunk at byte {at} declares {chunk_len} bytes, past the end ({length})"
                ))
            })?;
        let data = &bytes[start..end];
        match &kind.to_le_bytes() {
            b"JSON" if json.is_none() => json = Some(data),
            b"JSON" => return Err(err("two JSON chunks".into())),
            b"BIN\0" if json.is_none() => {
                return Err(err("BIN chunk before the JSON chunk".into()));
            }
            b"BIN\0" if bin.is_none() => bin = Some(data),
            b"BIN\0" => return Err(err("two BIN chunks".into())),
            _ => {}
        }
        // Chunks are 4-byte aligned; tolerate writers that forgot the padding at the very end.
        at = end.checked_add(3).map_or(length, |e| (e & !3).min(length));
        if end == length {
            break;
        }
    }
    let json = json.ok_or_else(|| err("no JSON chunk".into()))?;
    Ok((json, bin))
}

/// The JSON document (after an optional byte order mark), raw and typed.
fn read_json(
    json_bytes: &[u8],
    file: &str,
) -> Result<(serde_json::Value, gltf_json::Root), GltfError> {
    let json_bytes = json_bytes
        .strip_prefix(b"\xEF\xBB\xBF")
        .unwrap_or(json_bytes);
    let first = json_bytes.iter().find(|b| !b.is_ascii_whitespace());
    if first != Some(&b'{') {
        return Err(GltfError::NotGltf {
            file: file.to_string(),
            detail: "expected a GLB header (`glTF`) or a JSON object".into(),
        });
    }
    let json: serde_json::Value =
        serde_json::from_slice(json_bytes).map_err(|source| GltfError::Json {
            file: file.to_string(),
            source,
        })?;
    let root: gltf_json::Root =
        serde_json::from_value(json.clone()).map_err(|source| GltfError::Json {
            file: file.to_string(),
            source,
        })?;
    Ok((json, root))
}

/// Every buffer's data by index, `None` where it cannot be loaded, and the reasons for those
/// (the fields of [`Container`] of the same names).
struct LoadedBuffers {
    buffers: Vec<Option<Vec<u8>>>,
    missing: Vec<(usize, String)>,
}

/// Loads every buffer the document declares.
fn load_buffers(
    root: &gltf_json::Root,
    bin: Option<&[u8]>,
    base_dir: Option<&Path>,
    warnings: &mut Vec<String>,
) -> LoadedBuffers {
    let mut buffers = Vec::with_capacity(root.buffers.len());
    let mut missing = Vec::new();
    for (index, buffer) in root.buffers.iter().enumerate() {
        let declared = buffer.byte_length.0;
        let loaded = inbetween_core::limits::check_buffer_bytes(declared)
            .map_err(|e| e.to_string())
            .and_then(|()| load_buffer(index, buffer.uri.as_deref(), bin, base_dir, declared));
        match loaded {
            Ok(mut data) => {
                let declared = usize::try_from(buffer.byte_length.0).unwrap_or(usize::MAX);
                if data.len() < declared {
                    warnings.push(format!(
                        "buffer {index} holds {} bytes but declares {declared}; reads past its end will fail",
                        data.len()
                    ));
                } else {
                    // A GLB BIN chunk is padded to 4 bytes; the buffer is only `byteLength` long.
                    data.truncate(declared);
                }
                buffers.push(Some(data));
            }
            Err(reason) => {
                missing.push((index, reason));
                buffers.push(None);
            }
        }
    }
    LoadedBuffers { buffers, missing }
}

/// Loads one buffer: the GLB BIN chunk, a `data:` URI or a file next to the glTF.
fn load_buffer(
    index: usize,
    uri: Option<&str>,
    bin: Option<&[u8]>,
    base_dir: Option<&Path>,
    byte_length: u64,
) -> Result<Vec<u8>, String> {
    let Some(uri) = uri else {
        return match (index, bin) {
            (0, Some(bin)) => Ok(bin.to_vec()),
            (0, None) => Err("it has no URI and the file has no GLB BIN chunk".into()),
            _ => Err("it has no URI (only buffer 0 of a GLB may be the BIN chunk)".into()),
        };
    };
    if let Some(rest) = uri.strip_prefix("data:") {
        return decode_data_uri(rest);
    }
    if uri.contains("://") || uri.starts_with('/') || uri.starts_with('\\') {
        return Err(format!(
            "URI `{}` is not a relative file path",
            shorten(uri)
        ));
    }
    let Some(base) = base_dir else {
        return Err(format!(
            "it is the external file `{}` and no folder was given to look in",
            shorten(uri)
        ));
    };
    read_beside(base, uri, byte_length)
}

/// Reads at most `max_bytes` of the file a relative `uri` names inside `base` (the glTF's own
/// folder): after percent-decoding and normalising `.` and `..`, the path must stay inside the
/// folder (symbolic links included) and name a regular file, never a device, a pipe or a folder.
pub(super) fn read_beside(base: &Path, uri: &str, max_bytes: u64) -> Result<Vec<u8>, String> {
    use std::io::Read as _;
    use std::path::Component;
    let decoded = percent_decode(uri);
    let mut relative = std::path::PathBuf::new();
    for part in Path::new(&decoded).components() {
        match part {
            Component::Normal(p) => relative.push(p),
            Component::CurDir => {}
            Component::ParentDir => {
                if !relative.pop() {
                    return Err(format!("URI `{}` leaves the glTF's folder", shorten(uri)));
                }
            }
            Component::RootDir | Component::Prefix(_) => {
                return Err(format!(
                    "URI `{}` is not a relative file path",
                    shorten(uri)
                ));
            }
        }
    }
    let path = base.join(&relative);
    let cannot = |e: std::io::Error| format!("cannot read `{}`: {e}", path.display());
    let (real_base, real) = (
        base.canonicalize().map_err(cannot)?,
        path.canonicalize().map_err(cannot)?,
    );
    if !real.starts_with(&real_base) {
        return Err(format!(
            "URI `{}` leads outside the glTF's folder (to `{}`)",
            shorten(uri),
            real.display()
        ));
    }
    let file = std::fs::File::open(&real).map_err(cannot)?;
    let meta = file.metadata().map_err(cannot)?;
    if !meta.is_file() {
        return Err(format!("`{}` is not a regular file", path.display()));
    }
    let mut data = Vec::with_capacity(usize::try_from(meta.len().min(max_bytes)).unwrap_or(0));
    file.take(max_bytes)
        .read_to_end(&mut data)
        .map_err(cannot)?;
    Ok(data)
}

/// Decodes the part of a `data:` URI after `data:` (only base64 payloads occur in glTF).
pub(super) fn decode_data_uri(rest: &str) -> Result<Vec<u8>, String> {
    let Some((header, payload)) = rest.split_once(',') else {
        return Err("data URI without a `,`".into());
    };
    if !header.ends_with(";base64") {
        return Err(format!("data URI `data:{}` is not base64", shorten(header)));
    }
    base64::engine::general_purpose::STANDARD
        .decode(payload.trim())
        .map_err(|e| format!("bad base64 in data URI: {e}"))
}

/// `%20` → space and so on; malformed escapes are kept as they are.
pub(super) fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && let Some(hex) = bytes.get(i + 1..i + 3)
            && let Ok(text) = std::str::from_utf8(hex)
            && let Ok(value) = u8::from_str_radix(text, 16)
        {
            out.push(value);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn shorten(text: &str) -> String {
    if text.chars().count() > 60 {
        format!("{}…", text.chars().take(60).collect::<String>())
    } else {
        text.to_string()
    }
}

/// A function turning the little-endian bytes of one component into an `f32`.
fn converter(component: ComponentType, normalized: bool) -> fn(&[u8]) -> f32 {
    // The normalisation formulas are the specification's (`max(c / 127, -1)` and so on).
    match (component, normalized) {
        (ComponentType::F32, _) => |b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        (ComponentType::I8, true) => |b| (f32::from(b[0] as i8) / 127.0).max(-1.0),
        (ComponentType::U8, true) => |b| f32::from(b[0]) / 255.0,
        (ComponentType::I16, true) => {
            |b| (f32::from(i16::from_le_bytes([b[0], b[1]])) / 32767.0).max(-1.0)
        }
        (ComponentType::U16, true) => |b| f32::from(u16::from_le_bytes([b[0], b[1]])) / 65535.0,
        (ComponentType::U32, true) => {
            |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32 / u32::MAX as f32
        }
        (ComponentType::I8, false) => |b| f32::from(b[0] as i8),
        (ComponentType::U8, false) => |b| f32::from(b[0]),
        (ComponentType::I16, false) => |b| f32::from(i16::from_le_bytes([b[0], b[1]])),
        (ComponentType::U16, false) => |b| f32::from(u16::from_le_bytes([b[0], b[1]])),
        (ComponentType::U32, false) => |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
    }
}

/// `count × components` as a length; callers have already bounded `count` by real data.
fn bytes_to_len(count: u64, components: usize) -> usize {
    as_usize(count).saturating_mul(components)
}

fn as_usize(v: u64) -> usize {
    usize::try_from(v).unwrap_or(usize::MAX)
}

fn type_name(ty: Type) -> &'static str {
    match ty {
        Type::Scalar => "SCALAR",
        Type::Vec2 => "VEC2",
        Type::Vec3 => "VEC3",
        Type::Vec4 => "VEC4",
        Type::Mat2 => "MAT2",
        Type::Mat3 => "MAT3",
        Type::Mat4 => "MAT4",
    }
}

fn type_names(types: &[Type]) -> String {
    types
        .iter()
        .map(|&t| type_name(t))
        .collect::<Vec<_>>()
        .join(" or ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
        let mut json = json.as_bytes().to_vec();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = bin.to_vec();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
        let mut out = b"glTF".to_vec();
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&u32::try_from(total).unwrap().to_le_bytes());
        out.extend_from_slice(&u32::try_from(json.len()).unwrap().to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json);
        if !bin.is_empty() {
            out.extend_from_slice(&u32::try_from(bin.len()).unwrap().to_le_bytes());
            out.extend_from_slice(b"BIN\0");
            out.extend_from_slice(&bin);
        }
        out
    }

    #[test]
    fn reads_strided_normalised_and_sparse_accessors() {
        // Two VEC2 of normalised i16 at stride 8, then a sparse override of element 1.
        let mut bin = Vec::new();
        for v in [32767i16, -32767, 0, 0] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        for v in [0i16, 16384, 0, 0] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        bin.extend_from_slice(&[1u8, 0, 0, 0]); // sparse index (u8) + padding
        bin.extend_from_slice(&1.5f32.to_le_bytes());
        bin.extend_from_slice(&(-2.0f32).to_le_bytes());
        let json = r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":28}],
          "bufferViews":[{"buffer":0,"byteLength":16,"byteStride":8},{"buffer":0,"byteOffset":16,"byteLength":1},
                         {"buffer":0,"byteOffset":20,"byteLength":8}],
          "accessors":[{"bufferView":0,"componentType":5122,"normalized":true,"count":2,"type":"VEC2"},
                       {"componentType":5126,"count":3,"type":"VEC2",
                        "sparse":{"count":1,"indices":{"bufferView":1,"componentType":5121},"values":{"bufferView":2}}}]}"#;
        let bytes = glb(json, &bin);
        let mut warnings = Vec::new();
        let c = Container::parse(&bytes, "t.glb", None, &mut warnings).unwrap();
        let a = c
            .read_floats("t.glb", 0, &[Type::Vec2], false, "test")
            .unwrap();
        assert_eq!(a.values, vec![1.0, -1.0, 0.0, 16384.0 / 32767.0]);
        let b = c
            .read_floats("t.glb", 1, &[Type::Vec2], true, "test")
            .unwrap();
        assert_eq!(b.values, vec![0.0, 0.0, 1.5, -2.0, 0.0, 0.0]);
        assert!(
            c.read_floats("t.glb", 0, &[Type::Vec3], false, "test")
                .is_err()
        );
        assert!(
            c.read_floats("t.glb", 0, &[Type::Vec2], true, "test")
                .is_err()
        );
        assert!(
            c.read_floats("t.glb", 9, &[Type::Vec2], false, "test")
                .is_err()
        );
    }

    #[test]
    fn refuses_reads_past_the_view_and_broken_containers() {
        let json = r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":8}],
          "bufferViews":[{"buffer":0,"byteLength":8}],
          "accessors":[{"bufferView":0,"byteOffset":4,"componentType":5126,"count":2,"type":"SCALAR"},
                       {"bufferView":0,"componentType":5126,"count":4294967295,"type":"MAT4"}]}"#;
        let bytes = glb(json, &[0; 8]);
        let mut w = Vec::new();
        let c = Container::parse(&bytes, "t.glb", None, &mut w).unwrap();
        assert!(matches!(
            c.read_floats("t.glb", 0, &[Type::Scalar], true, "x"),
            Err(GltfError::BadAccessor { .. })
        ));
        assert!(matches!(
            c.read_floats("t.glb", 1, &[Type::Mat4], true, "x"),
            Err(GltfError::BadAccessor { .. })
        ));
        for cut in [0, 5, 12, 19, 20, bytes.len() - 1] {
            let _ = Container::parse(&bytes[..cut], "t.glb", None, &mut w);
        }
        let mut bad_len = bytes.clone();
        bad_len[8..12].copy_from_slice(&3u32.to_le_bytes());
        assert!(matches!(
            Container::parse(&bad_len, "t.glb", None, &mut w),
            Err(GltfError::Glb { .. })
        ));
    }

    #[test]
    fn decodes_uris() {
        assert_eq!(
            decode_data_uri("application/octet-stream;base64,AAEC").unwrap(),
            vec![0, 1, 2]
        );
        assert!(decode_data_uri("text/plain,hello").is_err());
        assert_eq!(percent_decode("my%20file.bin"), "my file.bin");
        assert_eq!(percent_decode("100%"), "100%");
    }
}
