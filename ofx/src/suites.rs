//! The host's suite tables, fetched once when the host calls `setHost` and kept for the life of the
//! loaded binary.
//!
//! A required suite that the host lacks, or a required function pointer that is null, is
//! kOfxStatErrMissingHostFeature, never a panic. Optional suites (message v2, multithread, memory,
//! interact) are `Option`s and callers fall back.
//!
//! Spec: <https://openfx.readthedocs.io/en/main/Reference/ofxHostStruct.html>

use crate::names;
use crate::property::PropertySet;
use crate::status::{Result, Status};
use crate::sys;
use std::ffi::CStr;
use std::sync::OnceLock;

/// The suites one host handed us.
#[derive(Debug, Clone, Copy)]
pub struct Suites {
    /// The host's own property set (name, label, capabilities).
    pub host: sys::OfxPropertySetHandle,
    /// OfxPropertySuiteV1 (required).
    pub property: &'static sys::OfxPropertySuiteV1,
    /// OfxImageEffectSuiteV1 (required).
    pub image_effect: &'static sys::OfxImageEffectSuiteV1,
    /// OfxParameterSuiteV1 (required).
    pub parameter: &'static sys::OfxParameterSuiteV1,
    /// OfxMemorySuiteV1 (optional).
    pub memory: Option<&'static sys::OfxMemorySuiteV1>,
    /// OfxMultiThreadSuiteV1 (optional).
    pub multithread: Option<&'static sys::OfxMultiThreadSuiteV1>,
    /// OfxMessageSuiteV2 (optional; persistent messages).
    pub message_v2: Option<&'static sys::OfxMessageSuiteV2>,
    /// OfxMessageSuiteV1 (optional; fallback for hosts without v2).
    pub message_v1: Option<&'static sys::OfxMessageSuiteV1>,
    /// OfxInteractSuiteV1 (optional; overlays).
    pub interact: Option<&'static sys::OfxInteractSuiteV1>,
    /// OfxDrawSuiteV1 (optional; host-side overlay drawing, OpenFX 1.5).
    pub draw: Option<&'static sys::OfxDrawSuiteV1>,
}

// SAFETY: every field is either a host-owned, immutable function table that the OpenFX spec says
// stays valid until the binary is unloaded, or the host property handle, which the spec allows
// reading from any thread. We never write through these pointers.
unsafe impl Send for Suites {}
// SAFETY: as above; shared reads of immutable tables.
unsafe impl Sync for Suites {}

static SUITES: OnceLock<Suites> = OnceLock::new();

fn fetch_raw<T>(host: &sys::OfxHost, name: &CStr, version: i32) -> Option<&'static T> {
    let fetch = host.fetchSuite?;
    // SAFETY: fetchSuite is the host's function; the name is NUL-terminated; a null result means
    // "no such suite". A non-null result points at a static table of type T for that version.
    let ptr = unsafe { fetch(host.host, name.as_ptr(), version) } as *const T;
    // SAFETY: see above; the table lives until unload, so 'static is honest for this binary.
    unsafe { ptr.as_ref() }
}

impl Suites {
    /// Fetches every suite from `host`.
    ///
    /// # Errors
    /// kOfxStatErrMissingHostFeature when a required suite or one of the functions we call is absent.
    pub fn fetch(host: &sys::OfxHost) -> Result<Suites> {
        let missing = Status::ERR_MISSING_HOST_FEATURE;
        let property: &sys::OfxPropertySuiteV1 =
            fetch_raw(host, names::PROPERTY_SUITE, 1).ok_or(missing)?;
        let image_effect: &sys::OfxImageEffectSuiteV1 =
            fetch_raw(host, names::IMAGE_EFFECT_SUITE, 1).ok_or(missing)?;
        let parameter: &sys::OfxParameterSuiteV1 =
            fetch_raw(host, names::PARAMETER_SUITE, 1).ok_or(missing)?;
        // The functions without which no action can be answered.
        let required = [
            property.propSetString.is_some(),
            property.propSetInt.is_some(),
            property.propSetDouble.is_some(),
            property.propSetPointer.is_some(),
            property.propGetString.is_some(),
            property.propGetInt.is_some(),
            property.propGetDouble.is_some(),
            property.propGetPointer.is_some(),
            property.propGetDimension.is_some(),
            image_effect.getPropertySet.is_some(),
            image_effect.getParamSet.is_some(),
            image_effect.clipDefine.is_some(),
            image_effect.clipGetHandle.is_some(),
            image_effect.clipGetImage.is_some(),
            image_effect.clipReleaseImage.is_some(),
            parameter.paramDefine.is_some(),
            parameter.paramGetHandle.is_some(),
            parameter.paramGetValueAtTime.is_some(),
        ];
        if required.iter().any(|ok| !ok) {
            return Err(missing);
        }
        Ok(Suites {
            host: host.host,
            property,
            image_effect,
            parameter,
            memory: fetch_raw(host, names::MEMORY_SUITE, 1),
            multithread: fetch_raw(host, names::MULTI_THREAD_SUITE, 1),
            message_v2: fetch_raw(host, names::MESSAGE_SUITE, 2),
            message_v1: fetch_raw(host, names::MESSAGE_SUITE, 1),
            interact: fetch_raw(host, names::INTERACT_SUITE, 1),
            draw: fetch_raw(host, names::interact::DRAW_SUITE, 1),
        })
    }

    /// Stores the suites for this binary. A second host (Natron scans, then loads again) keeps the
    /// first set: hosts hand the same tables each time.
    pub fn install(suites: Suites) -> &'static Suites {
        SUITES.get_or_init(|| suites)
    }

    /// The installed suites.
    ///
    /// # Errors
    /// kOfxStatErrMissingHostFeature if the host never called `setHost`.
    pub fn get() -> Result<&'static Suites> {
        SUITES.get().ok_or(Status::ERR_MISSING_HOST_FEATURE)
    }

    /// The host's property set.
    #[must_use]
    pub fn host_properties(&self) -> PropertySet {
        PropertySet::new(self.host, self.property)
    }

    /// The host's name (`kOfxPropName`), e.g. `fr.inria.Natron`, or empty if it does not say.
    #[must_use]
    pub fn host_name(&self) -> String {
        self.host_properties().get_string(names::PROP_NAME, 0).unwrap_or_default()
    }
}
