//! The node tree every part of a glTF import reads: each node's parent and rest transform
//! ([`Trs`]), matrices split into scale, rotation and translation ([`decompose`]), and the
//! [`Importer`] that the skeleton, animation and mesh readers share, with its warnings and what
//! is left of the file's sampling budget.

use glam::{DMat3, DMat4, DQuat, DVec3};

use super::GltfError;
use super::container::Container;
use inbetween_core::limits;

/// Most `frames × joints` over all animations of one file.
const MAX_FILE_JOINT_FRAMES: u64 = limits::MAX_SAMPLED_FILE as u64;
/// Below this a world scale is degenerate: no rotation can be read off it.
const MIN_SCALE: f64 = 1e-12;

/// A node's local transform at rest.
#[derive(Clone, Copy, Debug)]
pub(super) struct Trs {
    pub(super) translation: DVec3,
    pub(super) rotation: DQuat,
    pub(super) scale: DVec3,
    /// The node gave a matrix: at rest use it exactly, not its decomposition.
    matrix: Option<DMat4>,
}

impl Trs {
    pub(super) fn matrix(&self) -> DMat4 {
        self.matrix.unwrap_or_else(|| {
            DMat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
        })
    }
}

/// A world (or local) matrix split into scale, rotation and translation, without NaN.
#[derive(Clone, Copy, Debug)]
pub(super) struct Decomposed {
    pub scale: DVec3,
    pub rotation: DQuat,
    pub translation: DVec3,
    pub degenerate: bool,
}

pub(super) fn decompose(m: &DMat4) -> Decomposed {
    let translation = m.w_axis.truncate();
    let (x, y, z) = (
        m.x_axis.truncate(),
        m.y_axis.truncate(),
        m.z_axis.truncate(),
    );
    let det = DMat3::from_cols(x, y, z).determinant();
    let mut scale = DVec3::new(x.length(), y.length(), z.length());
    if det < 0.0 {
        scale.x = -scale.x;
    }
    let finite = scale.is_finite() && translation.is_finite();
    if !finite || scale.abs().min_element() < MIN_SCALE {
        return Decomposed {
            scale,
            rotation: DQuat::IDENTITY,
            translation,
            degenerate: true,
        };
    }
    let rot = DMat3::from_cols(x / scale.x, y / scale.y, z / scale.z);
    let q = DQuat::from_mat3(&rot);
    let len = q.length();
    let rotation = if len.is_finite() && len > 1e-9 {
        q / len
    } else {
        DQuat::IDENTITY
    };
    Decomposed {
        scale,
        rotation,
        translation,
        degenerate: false,
    }
}

/// Everything the import works on.
pub(super) struct Importer<'a> {
    pub(super) c: &'a Container,
    pub(super) file: &'a str,
    pub(super) warnings: Vec<String>,
    /// Parent node of each node (the first, if the file gives several).
    pub(super) parent: Vec<Option<usize>>,
    /// What is left of [`MAX_FILE_JOINT_FRAMES`] for the animations still to sample.
    pub(super) joint_frames_left: u64,
}

impl Importer<'_> {
    pub(super) fn new<'a>(
        c: &'a Container,
        file: &'a str,
        warnings: Vec<String>,
    ) -> Result<Importer<'a>, GltfError> {
        let n = c.root.nodes.len();
        let mut parent = vec![None; n];
        let mut extra_parents = 0usize;
        for (p, node) in c.root.nodes.iter().enumerate() {
            for child in node.children.iter().flatten() {
                let child = child.value();
                if child >= n {
                    return Err(GltfError::BadIndex {
                        file: file.to_string(),
                        what: "node",
                        index: child,
                        count: n,
                    });
                }
                if parent[child].is_some() {
                    extra_parents += 1;
                } else {
                    parent[child] = Some(p);
                }
            }
        }
        let mut me = Importer {
            c,
            file,
            warnings,
            parent,
            joint_frames_left: MAX_FILE_JOINT_FRAMES,
        };
        if extra_parents > 0 {
            me.warn(format!("{extra_parents} node(s) are children of more than one node; the first parent is used"));
        }
        Ok(me)
    }

    pub(super) fn warn(&mut self, text: String) {
        if !self.warnings.contains(&text) {
            self.warnings.push(text);
        }
    }

    pub(super) fn bad_index(&self, what: &'static str, index: usize, count: usize) -> GltfError {
        GltfError::BadIndex {
            file: self.file.to_string(),
            what,
            index,
            count,
        }
    }

    /// `node` and its ancestors, bottom up; refuses cycles.
    pub(super) fn path_to_top(&self, node: usize) -> Result<Vec<usize>, GltfError> {
        let mut path = vec![node];
        let mut cur = node;
        while let Some(p) = self.parent[cur] {
            if path.len() > self.parent.len() || p == node {
                return Err(GltfError::NodeCycle {
                    file: self.file.to_string(),
                    node: p,
                });
            }
            path.push(p);
            cur = p;
        }
        Ok(path)
    }

    pub(super) fn node_trs(&self, node: usize) -> Result<Trs, GltfError> {
        let n = &self.c.root.nodes[node];
        let what = || {
            format!(
                "node {node} (`{}`) transform",
                n.name.as_deref().unwrap_or("")
            )
        };
        let non_finite = || GltfError::NonFinite {
            file: self.file.to_string(),
            what: what(),
        };
        if let Some(m) = n.matrix {
            if !m.iter().all(|v| v.is_finite()) {
                return Err(non_finite());
            }
            let m = DMat4::from_cols_array(&m.map(f64::from));
            let d = decompose(&m);
            return Ok(Trs {
                translation: d.translation,
                rotation: d.rotation,
                scale: d.scale,
                matrix: Some(m),
            });
        }
        let t = n.translation.unwrap_or([0.0; 3]);
        let r = n.rotation.map_or([0.0, 0.0, 0.0, 1.0], |q| q.0);
        let s = n.scale.unwrap_or([1.0; 3]);
        if !(t.iter().chain(&r).chain(&s).all(|v| v.is_finite())) {
            return Err(non_finite());
        }
        let q = DQuat::from_xyzw(
            f64::from(r[0]),
            f64::from(r[1]),
            f64::from(r[2]),
            f64::from(r[3]),
        );
        let len = q.length();
        let rotation = if len > 1e-9 { q / len } else { DQuat::IDENTITY };
        Ok(Trs {
            translation: DVec3::from_array(t.map(f64::from)),
            rotation,
            scale: DVec3::from_array(s.map(f64::from)),
            matrix: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decomposition_survives_degenerate_matrices() {
        let d = decompose(&DMat4::ZERO);
        assert!(d.degenerate && d.rotation == DQuat::IDENTITY);
        let m = DMat4::from_scale_rotation_translation(
            DVec3::splat(0.01),
            DQuat::from_rotation_x(-1.0),
            DVec3::new(1.0, 2.0, 3.0),
        );
        let d = decompose(&m);
        assert!((d.scale - DVec3::splat(0.01)).length() < 1e-12);
        assert!(d.rotation.angle_between(DQuat::from_rotation_x(-1.0)) < 1e-9);
        let mirrored = decompose(&DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0)));
        assert!(mirrored.scale.x < 0.0 && !mirrored.degenerate);
    }
}
