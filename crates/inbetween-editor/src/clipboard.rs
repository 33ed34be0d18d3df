//! What Ctrl+C copied: a pose, or parts of keys. Neither the document's nor the view's: not
//! saved, not undone.
//!
//! The copy lives here, not on the system clipboard, which a copy leaves as it was. Ctrl+V
//! reaches the editor as a key whatever the system clipboard holds (see
//! [`crate::native_options`]).

use crate::backend::Pose;
use crate::document::CopiedKeys;

/// The copied pose and keys, and which came last (Ctrl+V pastes that one).
#[derive(Clone, Debug, Default)]
pub struct Clipboard {
    pose: Option<Pose>,
    keys: Option<CopiedKeys>,
    keys_last: bool,
}

impl Clipboard {
    /// The copied pose (Ctrl+C with no keys selected).
    #[must_use]
    pub fn pose(&self) -> Option<&Pose> {
        self.pose.as_ref()
    }

    /// The keys copied in the dope sheet.
    #[must_use]
    pub fn keys(&self) -> Option<&CopiedKeys> {
        self.keys.as_ref()
    }

    /// Whether keys were copied after the pose (Ctrl+V pastes them then).
    #[must_use]
    pub fn keys_copied_last(&self) -> bool {
        self.keys_last
    }

    pub fn copy_pose(&mut self, pose: Pose) {
        self.pose = Some(pose);
        self.keys_last = false;
    }

    pub fn copy_keys(&mut self, keys: CopiedKeys) {
        self.keys = Some(keys);
        self.keys_last = true;
    }
}
