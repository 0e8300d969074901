//! Messages: persistent messages of OfxMessageSuiteV2, falling back to a one-off v1 message.
//!
//! The text goes as the format string with `%` escaped, because hosts differ in whether they apply
//! printf arguments (Natron ignores them).
//!
//! Spec: <https://openfx.readthedocs.io/en/main/Reference/ofxMessageSuite.html>

use crate::effect::cstring;
use crate::names;
use crate::status::{Result, Status};
use crate::suites::Suites;
use std::ffi::{c_void, CStr};

/// Message severity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MessageKind {
    /// kOfxMessageError
    Error,
    /// kOfxMessageWarning
    Warning,
    /// kOfxMessageMessage
    Message,
}

impl MessageKind {
    fn name(self) -> &'static CStr {
        match self {
            MessageKind::Error => names::MESSAGE_ERROR,
            MessageKind::Warning => names::MESSAGE_WARNING,
            MessageKind::Message => names::MESSAGE_MESSAGE,
        }
    }
}

/// `text` as a printf format that prints exactly `text`.
fn as_format(text: &str) -> String {
    text.replace('%', "%%")
}

/// Shows `text` as a persistent message on `handle` (an effect instance). Without the v2 suite it
/// posts a one-off v1 message instead. A host answering ReplyDefault (Natron in batch) is fine.
// The pointer is an opaque host handle handed back to the host, never dereferenced here.
#[allow(clippy::not_unsafe_ptr_arg_deref)]
pub fn set_persistent(suites: &Suites, handle: *mut c_void, kind: MessageKind, id: &str, text: &str) -> Result<()> {
    let id = cstring(id)?;
    let fmt = cstring(&as_format(text))?;
    if let Some(f) = suites.message_v2.and_then(|s| s.setPersistentMessage) {
        // SAFETY: host variadic function given a format with no conversions and no varargs.
        return Status(unsafe { f(handle, kind.name().as_ptr(), id.as_ptr(), fmt.as_ptr()) }).ok_or_default();
    }
    if let Some(f) = suites.message_v1.and_then(|s| s.message) {
        // SAFETY: as above.
        return Status(unsafe { f(handle, kind.name().as_ptr(), id.as_ptr(), fmt.as_ptr()) }).ok_or_default();
    }
    Err(Status::ERR_MISSING_HOST_FEATURE)
}

/// Clears the persistent message on `handle` (nothing to do without the v2 suite).
// The pointer is an opaque host handle handed back to the host, never dereferenced here.
#[allow(clippy::not_unsafe_ptr_arg_deref)]
pub fn clear_persistent(suites: &Suites, handle: *mut c_void) -> Result<()> {
    match suites.message_v2.and_then(|s| s.clearPersistentMessage) {
        // SAFETY: host function on a host handle.
        Some(f) => Status(unsafe { f(handle) }).ok_or_default(),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn percent_is_escaped() {
        assert_eq!(super::as_format("50% of /tmp/a%d"), "50%% of /tmp/a%%d");
    }
}
