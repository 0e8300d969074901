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

    /// The raw handle.
    #[must_use]
    pub fn raw(&self) -> sys::OfxInteractHandle {
        self.handle
    }

    /// The suites.
    #[must_use]
    pub fn suites(&self) -> &'static Suites {
        self.suites
    }

    /// Swaps the overlay's buffers (only meaningful in a host-managed GL context).
    pub fn swap_buffers(&self) -> Result<()> {
        let f = self.suite()?.interactSwapBuffers.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        // SAFETY: host function on a host handle.
        Status(unsafe { f(self.handle) }).ok()
    }
}

/// Host-side overlay drawing through OfxDrawSuiteV1 (hosts that offer it).
#[derive(Debug, Clone, Copy)]
pub struct DrawContext {
    ctx: sys::OfxDrawContextHandle,
    suite: &'static sys::OfxDrawSuiteV1,
}

impl DrawContext {
    /// The draw context of a Draw action's inArgs, when the host has the suite and passed one.
    #[must_use]
    pub fn from_args(suites: &Suites, in_args: &PropertySet) -> Option<DrawContext> {
        let suite = suites.draw?;
        let ctx = in_args.get_pointer(crate::names::interact::PROP_DRAW_CONTEXT, 0).ok()?;
        (!ctx.is_null()).then_some(DrawContext { ctx: ctx as sys::OfxDrawContextHandle, suite })
    }

    /// Sets the colour of what follows.
    pub fn colour(&self, rgba: [f32; 4]) -> Result<()> {
        let f = self.suite.setColour.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let c = sys::OfxRGBAColourF { r: rgba[0], g: rgba[1], b: rgba[2], a: rgba[3] };
        // SAFETY: host function with a live context and colour.
        Status(unsafe { f(self.ctx, &c) }).ok()
    }

    /// Sets the line width (screen pixels).
    pub fn line_width(&self, w: f32) -> Result<()> {
        let f = self.suite.setLineWidth.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        // SAFETY: host function with a live context.
        Status(unsafe { f(self.ctx, w) }).ok()
    }

    /// Draws line segments (pairs of canonical points).
    pub fn lines(&self, points: &[[f64; 2]]) -> Result<()> {
        self.primitive(sys::OfxDrawPrimitive_kOfxDrawPrimitiveLines, points)
    }

    /// Draws an ellipse inscribed in the box of two corner points.
    pub fn ellipse(&self, corners: [[f64; 2]; 2]) -> Result<()> {
        self.primitive(sys::OfxDrawPrimitive_kOfxDrawPrimitiveEllipse, &corners)
    }

    fn primitive(&self, kind: sys::OfxDrawPrimitive, points: &[[f64; 2]]) -> Result<()> {
        let f = self.suite.draw.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let pts: Vec<sys::OfxPointD> = points.iter().map(|p| sys::OfxPointD { x: p[0], y: p[1] }).collect();
        // SAFETY: host function; `pts` lives through the call.
        Status(unsafe { f(self.ctx, kind, pts.as_ptr(), pts.len() as i32) }).ok()
    }
}
