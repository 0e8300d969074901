//! Status codes: the `kOfxStat*` table that bindgen drops (they are `((int) n)` cast macros in
//! `ofxCore.h` and `ofxImageEffect.h`), wrapped in a `#[must_use]` newtype.
//!
//! Spec: <https://openfx.readthedocs.io/en/main/Reference/ofxStatusCodes.html>

use std::fmt;

/// An OpenFX status code. `#[must_use]`: a status that is dropped is an error that is lost.
#[must_use]
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Status(pub i32);

/// `Ok` carries the value, `Err` the status that the host or the plugin reported.
pub type Result<T> = std::result::Result<T, Status>;

impl Status {
    /// kOfxStatOK
    pub const OK: Status = Status(0);
    /// kOfxStatFailed
    pub const FAILED: Status = Status(1);
    /// kOfxStatErrFatal
    pub const ERR_FATAL: Status = Status(2);
    /// kOfxStatErrUnknown
    pub const ERR_UNKNOWN: Status = Status(3);
    /// kOfxStatErrMissingHostFeature
    pub const ERR_MISSING_HOST_FEATURE: Status = Status(4);
    /// kOfxStatErrUnsupported
    pub const ERR_UNSUPPORTED: Status = Status(5);
    /// kOfxStatErrExists
    pub const ERR_EXISTS: Status = Status(6);
    /// kOfxStatErrFormat
    pub const ERR_FORMAT: Status = Status(7);
    /// kOfxStatErrMemory
    pub const ERR_MEMORY: Status = Status(8);
    /// kOfxStatErrBadHandle
    pub const ERR_BAD_HANDLE: Status = Status(9);
    /// kOfxStatErrBadIndex
    pub const ERR_BAD_INDEX: Status = Status(10);
    /// kOfxStatErrValue
    pub const ERR_VALUE: Status = Status(11);
    /// kOfxStatReplyYes
    pub const REPLY_YES: Status = Status(12);
    /// kOfxStatReplyNo
    pub const REPLY_NO: Status = Status(13);
    /// kOfxStatReplyDefault
    pub const REPLY_DEFAULT: Status = Status(14);
    /// kOfxStatErrImageFormat (ofxImageEffect.h)
    pub const ERR_IMAGE_FORMAT: Status = Status(1000);

    /// The OpenFX name of this code, or `None` for a code outside the table.
    #[must_use]
    pub fn name(self) -> Option<&'static str> {
        Some(match self.0 {
            0 => "kOfxStatOK",
            1 => "kOfxStatFailed",
            2 => "kOfxStatErrFatal",
            3 => "kOfxStatErrUnknown",
            4 => "kOfxStatErrMissingHostFeature",
            5 => "kOfxStatErrUnsupported",
            6 => "kOfxStatErrExists",
            7 => "kOfxStatErrFormat",
            8 => "kOfxStatErrMemory",
            9 => "kOfxStatErrBadHandle",
            10 => "kOfxStatErrBadIndex",
            11 => "kOfxStatErrValue",
            12 => "kOfxStatReplyYes",
            13 => "kOfxStatReplyNo",
            14 => "kOfxStatReplyDefault",
            1000 => "kOfxStatErrImageFormat",
            1001 => "kOfxStatGLOutOfMemory",
            1002 => "kOfxStatGLRenderFailed",
            _ => return None,
        })
    }

    /// `Ok(())` for kOfxStatOK, `Err(self)` for anything else, so `?` works on suite calls.
    pub fn ok(self) -> Result<()> {
        if self == Status::OK {
            Ok(())
        } else {
            Err(self)
        }
    }

    /// `Ok(())` for kOfxStatOK and kOfxStatReplyDefault (both mean "all is well" for many actions).
    pub fn ok_or_default(self) -> Result<()> {
        if self == Status::OK || self == Status::REPLY_DEFAULT {
            Ok(())
        } else {
            Err(self)
        }
    }

    /// The raw code to hand back to the host.
    #[must_use]
    pub fn code(self) -> i32 {
        self.0
    }
}

impl From<i32> for Status {
    fn from(code: i32) -> Self {
        Status(code)
    }
}

impl fmt::Debug for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.name() {
            Some(n) => write!(f, "{n}"),
            None => write!(f, "OfxStatus({})", self.0),
        }
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

impl std::error::Error for Status {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ok_maps_to_result() {
        assert_eq!(Status::OK.ok(), Ok(()));
        assert_eq!(Status::FAILED.ok(), Err(Status::FAILED));
        assert_eq!(Status::REPLY_DEFAULT.ok_or_default(), Ok(()));
        assert_eq!(Status::ERR_VALUE.ok_or_default(), Err(Status::ERR_VALUE));
    }

    #[test]
    fn debug_names_codes() {
        assert_eq!(format!("{:?}", Status::ERR_IMAGE_FORMAT), "kOfxStatErrImageFormat");
        assert_eq!(format!("{:?}", Status(77)), "OfxStatus(77)");
        // The one status bindgen keeps agrees with ours.
        assert_eq!(crate::sys::kOfxStatOK as i32, Status::OK.0);
    }
}
