//! Image effects, clips and images over OfxImageEffectSuiteV1.
//!
//! Spec: <https://openfx.readthedocs.io/en/main/Reference/ofxImageEffectSuite.html>

use crate::names;
use crate::param::ParamSet;
use crate::property::PropertySet;
use crate::status::{Result, Status};
use crate::suites::Suites;
use crate::{sys, RectD, RectI};
use std::ffi::{c_void, CStr, CString};

/// An image effect (descriptor or instance) handle with the host's suites.
#[derive(Debug, Clone, Copy)]
pub struct ImageEffect {
    handle: sys::OfxImageEffectHandle,
    suites: &'static Suites,
}

impl ImageEffect {
    /// Wraps the `handle` argument of an image-effect action.
    #[must_use]
    pub fn new(handle: sys::OfxImageEffectHandle, suites: &'static Suites) -> Self {
        ImageEffect { handle, suites }
    }

    /// The raw handle (also the handle for the message suite).
    #[must_use]
    pub fn raw(&self) -> sys::OfxImageEffectHandle {
        self.handle
    }

    /// The suites this effect was created with.
    #[must_use]
    pub fn suites(&self) -> &'static Suites {
        self.suites
    }

    /// The effect's property set.
    pub fn properties(&self) -> Result<PropertySet> {
        let f = self.suites.image_effect.getPropertySet.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut out: sys::OfxPropertySetHandle = std::ptr::null_mut();
        // SAFETY: host function on a host handle; `out` is a live out-pointer.
        Status(unsafe { f(self.handle, &mut out) }).ok()?;
        Ok(PropertySet::new(out, self.suites.property))
    }

    /// The effect's parameter set.
    pub fn params(&self) -> Result<ParamSet> {
        let f = self.suites.image_effect.getParamSet.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut out: sys::OfxParamSetHandle = std::ptr::null_mut();
        // SAFETY: as above.
        Status(unsafe { f(self.handle, &mut out) }).ok()?;
        Ok(ParamSet::new(out, self.suites))
    }

    /// Defines a clip (describe-in-context) and returns its descriptor properties.
    pub fn define_clip(&self, name: &CStr) -> Result<PropertySet> {
        let f = self.suites.image_effect.clipDefine.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut props: sys::OfxPropertySetHandle = std::ptr::null_mut();
        // SAFETY: as above; `name` is NUL-terminated and 'static enough for the call.
        Status(unsafe { f(self.handle, name.as_ptr(), &mut props) }).ok()?;
        Ok(PropertySet::new(props, self.suites.property))
    }

    /// Looks up a clip of an instance by name.
    pub fn clip(&self, name: &CStr) -> Result<Clip> {
        let f = self.suites.image_effect.clipGetHandle.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut clip: sys::OfxImageClipHandle = std::ptr::null_mut();
        let mut props: sys::OfxPropertySetHandle = std::ptr::null_mut();
        // SAFETY: as above.
        Status(unsafe { f(self.handle, name.as_ptr(), &mut clip, &mut props) }).ok()?;
        if clip.is_null() {
            return Err(Status::ERR_BAD_HANDLE);
        }
        Ok(Clip { handle: clip, props: PropertySet::new(props, self.suites.property), suites: self.suites })
    }

    /// Whether the host wants the current render to stop (false when the host lacks `abort`).
    #[must_use]
    pub fn aborted(&self) -> bool {
        match self.suites.image_effect.abort {
            // SAFETY: host function on a host handle.
            Some(f) => unsafe { f(self.handle) != 0 },
            None => false,
        }
    }

    /// Sets the instance-data pointer (kOfxPropInstanceData).
    pub fn set_instance_data(&self, data: *mut c_void) -> Result<()> {
        self.properties()?.set_pointer(names::PROP_INSTANCE_DATA, 0, data)
    }

    /// Reads the instance-data pointer (null when none was set).
    pub fn instance_data(&self) -> Result<*mut c_void> {
        self.properties()?.get_pointer(names::PROP_INSTANCE_DATA, 0)
    }
}

/// An instance clip handle with its property set.
#[derive(Debug, Clone, Copy)]
pub struct Clip {
    handle: sys::OfxImageClipHandle,
    props: PropertySet,
    suites: &'static Suites,
}

impl Clip {
    /// The clip's property set.
    #[must_use]
    pub fn properties(&self) -> PropertySet {
        self.props
    }

    /// Whether an input is connected (kOfxImageClipPropConnected; true when the host does not say).
    #[must_use]
    pub fn connected(&self) -> bool {
        self.props.get_bool(names::IMAGE_CLIP_PROP_CONNECTED).unwrap_or(true)
    }

    /// The clip's region of definition at `time`, in canonical coordinates.
    pub fn region_of_definition(&self, time: f64) -> Result<RectD> {
        let f = self
            .suites
            .image_effect
            .clipGetRegionOfDefinition
            .ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut rod = RectD { x1: 0.0, y1: 0.0, x2: 0.0, y2: 0.0 };
        // SAFETY: host function on a host clip handle; `rod` is a live out-pointer.
        Status(unsafe { f(self.handle, time, &mut rod) }).ok()?;
        Ok(rod)
    }

    /// Fetches the image at `time`, optionally limited to `region` (canonical). `Ok(None)` when the
    /// host has no image (unconnected input, or kOfxStatFailed as the spec allows).
    pub fn image(&self, time: f64, region: Option<&RectD>) -> Result<Option<Image>> {
        let f = self.suites.image_effect.clipGetImage.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut h: sys::OfxPropertySetHandle = std::ptr::null_mut();
        let region_ptr = region.map_or(std::ptr::null(), |r| r as *const RectD);
        // SAFETY: host function on a host clip handle; region is null or a live rect.
        let st = Status(unsafe { f(self.handle, time, region_ptr, &mut h) });
        if st == Status::FAILED || (st == Status::OK && h.is_null()) {
            return Ok(None);
        }
        st.ok()?;
        Ok(Some(Image { props: PropertySet::new(h, self.suites.property), suites: self.suites }))
    }
}

/// Pixel depth of an image or clip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BitDepth {
    /// kOfxBitDepthByte: u8 per channel.
    Byte,
    /// kOfxBitDepthShort: u16 per channel.
    Short,
    /// kOfxBitDepthHalf: f16 per channel (not supported by SpriteGraph; listed to refuse it by name).
    Half,
    /// kOfxBitDepthFloat: f32 per channel.
    Float,
}

impl BitDepth {
    /// Parses an OpenFX depth string.
    #[must_use]
    pub fn parse(s: &str) -> Option<BitDepth> {
        let n = |c: &CStr| c.to_str().unwrap_or_default() == s;
        if n(names::BIT_DEPTH_BYTE) {
            Some(BitDepth::Byte)
        } else if n(names::BIT_DEPTH_SHORT) {
            Some(BitDepth::Short)
        } else if n(names::BIT_DEPTH_HALF) {
            Some(BitDepth::Half)
        } else if n(names::BIT_DEPTH_FLOAT) {
            Some(BitDepth::Float)
        } else {
            None
        }
    }

    /// Bytes per channel.
    #[must_use]
    pub fn bytes(self) -> usize {
        match self {
            BitDepth::Byte => 1,
            BitDepth::Short | BitDepth::Half => 2,
            BitDepth::Float => 4,
        }
    }
}

/// Pixel components of an image or clip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Components {
    /// kOfxImageComponentRGBA
    Rgba,
    /// kOfxImageComponentRGB
    Rgb,
    /// kOfxImageComponentAlpha
    Alpha,
}

impl Components {
    /// Parses an OpenFX components string.
    #[must_use]
    pub fn parse(s: &str) -> Option<Components> {
        let n = |c: &CStr| c.to_str().unwrap_or_default() == s;
        if n(names::IMAGE_COMPONENT_RGBA) {
            Some(Components::Rgba)
        } else if n(names::IMAGE_COMPONENT_RGB) {
            Some(Components::Rgb)
        } else if n(names::IMAGE_COMPONENT_ALPHA) {
            Some(Components::Alpha)
        } else {
            None
        }
    }

    /// Channels per pixel.
    #[must_use]
    pub fn channels(self) -> usize {
        match self {
            Components::Rgba => 4,
            Components::Rgb => 3,
            Components::Alpha => 1,
        }
    }
}

/// A fetched image, released when dropped.
#[derive(Debug)]
pub struct Image {
    props: PropertySet,
    suites: &'static Suites,
}

/// The checked description of an image's memory, read from the image itself.
#[derive(Debug, Clone, Copy)]
pub struct ImageLayout {
    /// Pointer to the pixel at (bounds.x1, bounds.y1).
    pub data: *mut u8,
    /// Pixel bounds (x2, y2 exclusive); need not start at 0.
    pub bounds: RectI,
    /// Bytes from one row to the next, may be negative.
    pub row_bytes: isize,
    /// Channel depth.
    pub depth: BitDepth,
    /// Channels.
    pub components: Components,
    /// Pixel aspect ratio of the image (1 when the host does not say).
    pub pixel_aspect: f64,
}

impl Image {
    /// The image's property set.
    #[must_use]
    pub fn properties(&self) -> PropertySet {
        self.props
    }

    /// Reads and checks data, bounds, rowBytes, depth and components. Unknown or unsupported
    /// depths and components are kOfxStatErrImageFormat; a null data pointer with a non-empty
    /// image, or rows shorter than a pixel row, kOfxStatErrValue.
    pub fn layout(&self) -> Result<ImageLayout> {
        let p = self.props;
        let data = p.get_pointer(names::IMAGE_PROP_DATA, 0)? as *mut u8;
        let b = p.get_ints::<4>(names::IMAGE_PROP_BOUNDS)?;
        let bounds = RectI { x1: b[0], y1: b[1], x2: b[2], y2: b[3] };
        let row_bytes = p.get_int(names::IMAGE_PROP_ROW_BYTES, 0)? as isize;
        let depth = BitDepth::parse(&p.get_string(names::IMAGE_EFFECT_PROP_PIXEL_DEPTH, 0)?)
            .ok_or(Status::ERR_IMAGE_FORMAT)?;
        let components = Components::parse(&p.get_string(names::IMAGE_EFFECT_PROP_COMPONENTS, 0)?)
            .ok_or(Status::ERR_IMAGE_FORMAT)?;
        let pixel_aspect = p.get_double(names::IMAGE_PROP_PIXEL_ASPECT_RATIO, 0).unwrap_or(1.0);
        let w = i64::from(bounds.x2) - i64::from(bounds.x1);
        let h = i64::from(bounds.y2) - i64::from(bounds.y1);
        if w < 0 || h < 0 {
            return Err(Status::ERR_VALUE);
        }
        if w > 0 && h > 0 {
            let min_row = w as usize * depth.bytes() * components.channels();
            if data.is_null() || row_bytes.unsigned_abs() < min_row {
                return Err(Status::ERR_VALUE);
            }
        }
        Ok(ImageLayout { data, bounds, row_bytes, depth, components, pixel_aspect })
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        if let Some(f) = self.suites.image_effect.clipReleaseImage {
            // SAFETY: the handle came from clipGetImage and is released exactly once, here.
            let _ = unsafe { f(self.props.raw()) };
        }
    }
}

/// Builds a `CString` for a name made at run time (interior NULs are kOfxStatErrValue).
pub fn cstring(s: &str) -> Result<CString> {
    CString::new(s).map_err(|_| Status::ERR_VALUE)
}
