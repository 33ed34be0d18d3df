//! The document as a project file (the format is `io::project`'s).

use std::path::Path;

use inbetween_io::project::Project;

use super::document::{Document, EditCommand};
use crate::error::EditorError;
use inbetween_core::contacts::{ContactsFile, DEFAULT_BLEND_FRAMES};

pub use inbetween_io::project::{PROJECT_EXTENSION, is_project};

/// The document's project: what a project file keeps of it.
#[must_use]
pub fn project_of(doc: &Document) -> Project {
    Project {
        name: doc.name.clone(),
        source: doc.source.clone(),
        skeleton: (*doc.skeleton).clone(),
        method: doc.interpolator,
        keys: doc.keys.clone(),
        fps: doc.fps,
        contacts: Some(ContactsFile::new(
            &doc.skeleton,
            doc.contacts.thresholds,
            DEFAULT_BLEND_FRAMES,
            &doc.contacts.pins,
        )),
        contacts_auto: doc.contacts.auto,
        body_map: doc.body_map.clone(),
    }
}

/// Writes the document to `path` atomically (a full disk leaves the old file whole).
pub fn save_project(doc: &Document, path: &Path) -> Result<(), EditorError> {
    project_of(doc)
        .save(path)
        .map_err(|source| EditorError::Save {
            path: path.to_path_buf(),
            source: Box::new(source),
        })
}

/// A new document on a project; its fill method is kept when this machine offers it. A body map
/// or pins that no longer fit are left out with a message; the keys always load.
#[must_use]
pub fn document_of(project: Project) -> Document {
    let mut doc = Document::new(project.name, project.skeleton, project.keys, project.fps);
    doc.source = project.source;
    let mut problems = Vec::new();
    if let Some(map) = project.body_map {
        doc.apply(EditCommand::SetBodyMap(Some(Box::new(map))));
        if let Some(m) = doc.message.take() {
            problems.push(format!("its body map: {}", m.text));
        }
    }
    doc.contacts.auto = project.contacts_auto;
    if let Some(file) = project.contacts {
        match file.thresholds() {
            Ok(t) => doc.contacts.thresholds = t,
            Err(e) => problems.push(format!("its contact thresholds: {e}")),
        }
        match doc.anatomy.clone() {
            Some(anatomy) => match file.ranges(&doc.skeleton, &anatomy, doc.frames()) {
                Ok(pins) => doc.contacts.pins = pins,
                Err(e) => problems.push(format!("its pins: {e}")),
            },
            None if !file.pins.is_empty() => {
                problems.push("its pins: the skeleton does not read as a body".into());
            }
            None => {}
        }
    }
    if !problems.is_empty() {
        doc.message = Some(crate::document::Message {
            is_error: true,
            text: format!("The project opened without {}", problems.join("; ")),
        });
    }
    // The model comes later (from the fill worker): PC-MRL is chosen then if the project has it.
    doc.wants_learned = project.method.is_learned();
    if doc.methods().contains(&project.method) {
        doc.interpolator = project.method;
    }
    doc
}

/// Reads a project file into a new document.
pub fn load_project(path: &Path) -> Result<Document, EditorError> {
    Ok(document_of(Project::read(path)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_io::character::default_character;

    #[test]
    fn a_project_round_trips_and_a_broken_one_is_an_error() {
        let dir = std::env::temp_dir().join(format!("inbetween-project-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let mut doc = Document::from_character(default_character().expect("bundled"));
        doc.apply(EditCommand::SetPlayhead(3));
        doc.apply(EditCommand::AddKeyAtPlayhead);
        let path = dir.join(format!("wave.{PROJECT_EXTENSION}"));
        save_project(&doc, &path).expect("save");
        assert!(is_project(&path));
        let back = load_project(&path).expect("load");
        assert_eq!(back.keys.key_frames(), doc.keys.key_frames());
        assert_eq!(back.skeleton.fingerprint(), doc.skeleton.fingerprint());
        assert_eq!(back.interpolator, doc.interpolator);
        for (t, pose) in doc.keys.iter() {
            let other = back.keys.get(t).expect("same key");
            assert!((other.root_pos - pose.root_pos).length() < 1e-5);
        }
        // Pins and a body map come back too.
        let e = doc.anatomy.as_deref().expect("a body").end_effectors;
        doc.apply(EditCommand::AddPin(crate::document::ContactRange {
            joint: e.right_ankle,
            start: 5,
            end: 9,
        }));
        doc.apply(EditCommand::SetContactAuto(false));
        let map = inbetween_core::body_map::BodyMap::from_anatomy(
            &doc.skeleton,
            doc.anatomy.as_deref().expect("a body"),
        );
        doc.apply(EditCommand::SetBodyMap(Some(Box::new(map.clone()))));
        save_project(&doc, &path).expect("save");
        let back = load_project(&path).expect("load");
        assert_eq!(back.contacts, doc.contacts);
        assert_eq!(back.body_map, Some(map));
        assert!(back.message.is_none(), "{:?}", back.message);
        std::fs::write(&path, "{ not json").expect("write");
        assert!(
            load_project(&path)
                .expect_err("broken")
                .to_string()
                .contains("not a project file")
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
