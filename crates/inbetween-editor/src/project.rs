//! The document as a project file (the format is `io::project`'s).

use std::path::Path;

use inbetween_io::project::Project;

use super::document::{Contacts, Document, EditCommand, Message};
use crate::error::EditorError;
use inbetween_core::contacts::{ContactsFile, DEFAULT_BLEND_FRAMES};

pub use inbetween_io::project::{PROJECT_EXTENSION, is_project};

/// The document's project: what a project file keeps of it.
#[must_use]
pub fn project_of(doc: &Document) -> Project {
    let contacts = doc.contacts();
    Project {
        name: doc.name().to_owned(),
        source: doc.source().cloned(),
        skeleton: (**doc.skeleton()).clone(),
        method: doc.interpolator(),
        keys: doc.keys().clone(),
        fps: doc.fps(),
        contacts: Some(ContactsFile::new(
            doc.skeleton(),
            contacts.thresholds,
            DEFAULT_BLEND_FRAMES,
            &contacts.pins,
        )),
        contacts_auto: contacts.auto,
        body_map: doc.body_map().cloned(),
        ground_truth: doc
            .truth_source()
            .filter(|_| doc.ground_truth().is_some())
            .cloned(),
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
    let mut problems = Vec::new();
    if let Some(source) = project.source {
        // The ground truth is read again from the source, as it was imported.
        if let Some(how) = project.ground_truth {
            match crate::import::ground_truth_from(&source, &how, doc.skeleton(), doc.frames()) {
                Ok((truth, mesh)) => {
                    doc = doc.with_ground_truth(truth);
                    if let Some(mesh) = mesh {
                        doc = doc.with_mesh(mesh);
                    }
                }
                Err(e) => problems.push(format!("its ground truth: {e}")),
            }
            doc = doc.with_truth_source(how);
        }
        doc = doc.with_source(source);
    }
    if let Some(map) = project.body_map {
        doc.apply(EditCommand::SetBodyMap(Some(Box::new(map))));
        if let Some(m) = doc.message() {
            problems.push(format!("its body map: {}", m.text));
            doc.apply(EditCommand::DismissMessage);
        }
    }
    let mut contacts = Contacts {
        auto: project.contacts_auto,
        ..doc.contacts().clone()
    };
    if let Some(file) = project.contacts {
        match file.thresholds() {
            Ok(t) => contacts.thresholds = t,
            Err(e) => problems.push(format!("its contact thresholds: {e}")),
        }
        match doc.anatomy() {
            Some(anatomy) => match file.ranges(doc.skeleton(), anatomy, doc.frames()) {
                Ok(pins) => contacts.pins = pins,
                Err(e) => problems.push(format!("its pins: {e}")),
            },
            None if !file.pins.is_empty() => {
                problems.push("its pins: the skeleton does not read as a body".into());
            }
            None => {}
        }
    }
    doc = doc.with_contacts(contacts);
    if !problems.is_empty() {
        doc.apply(EditCommand::ShowMessage(Message {
            is_error: true,
            text: format!("The project opened without {}", problems.join("; ")),
        }));
    }
    // The model comes later (from the fill worker): PC-MRL is chosen then if the project has it.
    doc.with_method(project.method)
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
        doc.apply(EditCommand::AddKey { frame: 3 });
        let path = dir.join(format!("wave.{PROJECT_EXTENSION}"));
        save_project(&doc, &path).expect("save");
        assert!(is_project(&path));
        let back = load_project(&path).expect("load");
        assert_eq!(back.keys().key_frames(), doc.keys().key_frames());
        assert_eq!(back.skeleton().fingerprint(), doc.skeleton().fingerprint());
        assert_eq!(back.interpolator(), doc.interpolator());
        for (t, pose) in doc.keys().iter() {
            let other = back.keys().get(t).expect("same key");
            assert!((other.root_pos - pose.root_pos).length() < 1e-5);
        }
        // Pins and a body map come back too.
        let e = doc.anatomy().expect("a body").end_effectors;
        doc.apply(EditCommand::AddPin(crate::document::ContactRange {
            joint: e.right_ankle,
            start: 5,
            end: 9,
        }));
        doc.apply(EditCommand::SetContactAuto(false));
        let map = inbetween_core::body_map::BodyMap::from_anatomy(
            doc.skeleton(),
            doc.anatomy().expect("a body"),
        );
        doc.apply(EditCommand::SetBodyMap(Some(Box::new(map.clone()))));
        save_project(&doc, &path).expect("save");
        let back = load_project(&path).expect("load");
        assert_eq!(back.contacts(), doc.contacts());
        assert_eq!(back.body_map(), Some(&map));
        assert!(back.message().is_none(), "{:?}", back.message());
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
