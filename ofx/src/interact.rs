//! Overlay interacts (OfxInteractSuiteV1): redraw requests and the interact's property set.
//!
//! Spec: <https://openfx.readthedocs.io/en/main/Reference/ofxInteractSuite.html>

use crate::property::PropertySet;
use crate::status::{Result, Status};
use crate::suites::Suites;
use crate::sys;

/// An interact handle with the suites.
#[derive(Debug, Clone, Copy)]
pub struct Interact {
    handle: sys::OfxInteractHandle,
    suites: &'static Suites,
}

impl Interact {
    /// Wraps a raw handle.
    #[must_use]
    pub fn new(handle: sys::OfxInteractHandle, suites: &'static Suites) -> Self {
        Interact { handle, suites }
    }

    fn suite(&self) -> Result<&'static sys::OfxInteractSuiteV1> {
        self.suites.interact.ok_or(Status::ERR_MISSING_HOST_FEATURE)
    }

    /// The interact's properties (pixel scale, background colour, the effect it belongs to).
    pub fn properties(&self) -> Result<PropertySet> {
        let f = self.suite()?.interactGetPropertySet.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut p: sys::OfxPropertySetHandle = std::ptr::null_mut();
        // SAFETY: host function on a host handle; live out-pointer.
        Status(unsafe { f(self.handle, &mut p) }).ok()?;
        Ok(PropertySet::new(p, self.suites.property))
    }

    /// Asks the host to redraw the overlay.
    pub fn redraw(&self) -> Result<()> {
        let f = self.suite()?.interactRedraw.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        // SAFETY: host function on a host handle.
        Status(unsafe { f(self.handle) }).ok()
    }

    /// Swaps the overlay's buffers (only meaningful in a host-managed GL context).
    pub fn swap_buffers(&self) -> Result<()> {
        let f = self.suite()?.interactSwapBuffers.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        // SAFETY: host function on a host handle.
        Status(unsafe { f(self.handle) }).ok()
    }
}
