//! Property sets: typed, multi-dimensional get/set over OfxPropertySuiteV1.
//!
//! Spec: <https://openfx.readthedocs.io/en/main/Reference/ofxPropertySuite.html>

use crate::status::{Result, Status};
use crate::sys;
use std::ffi::{c_char, c_int, c_void, CStr, CString};

/// A property set handle paired with the suite that reads and writes it.
///
/// Invariant: `handle` came from the host (or is null, in which case every call fails with
/// kOfxStatErrBadHandle before reaching the host).
#[derive(Debug, Clone, Copy)]
pub struct PropertySet {
    handle: sys::OfxPropertySetHandle,
    suite: &'static sys::OfxPropertySuiteV1,
}

macro_rules! call {
    ($self:ident, $f:ident, $($arg:expr),*) => {{
        if $self.handle.is_null() {
            return Err(Status::ERR_BAD_HANDLE);
        }
        let f = $self.suite.$f.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        // SAFETY: the handle is non-null and came from the host; every pointer argument points at
        // live, correctly typed storage for the duration of the call.
        Status(unsafe { f($self.handle, $($arg),*) })
    }};
}

impl PropertySet {
    /// Pairs a raw handle with the property suite.
    #[must_use]
    pub fn new(handle: sys::OfxPropertySetHandle, suite: &'static sys::OfxPropertySuiteV1) -> Self {
        PropertySet { handle, suite }
    }

    /// The raw handle.
    #[must_use]
    pub fn raw(&self) -> sys::OfxPropertySetHandle {
        self.handle
    }

    /// Whether the handle is null (an optional inArgs the host did not pass).
    #[must_use]
    pub fn is_null(&self) -> bool {
        self.handle.is_null()
    }

    /// Sets the string at `index`.
    pub fn set_string(&self, name: &CStr, index: usize, value: &CStr) -> Result<()> {
        call!(self, propSetString, name.as_ptr(), index as c_int, value.as_ptr()).ok()
    }

    /// Sets a string from a Rust `&str` (interior NULs are rejected with kOfxStatErrValue).
    pub fn set_str(&self, name: &CStr, index: usize, value: &str) -> Result<()> {
        let v = CString::new(value).map_err(|_| Status::ERR_VALUE)?;
        self.set_string(name, index, &v)
    }

    /// Sets every value of a string property, in order.
    pub fn set_strings(&self, name: &CStr, values: &[&CStr]) -> Result<()> {
        for (i, v) in values.iter().enumerate() {
            self.set_string(name, i, v)?;
        }
        Ok(())
    }

    /// Sets the int at `index`.
    pub fn set_int(&self, name: &CStr, index: usize, value: i32) -> Result<()> {
        call!(self, propSetInt, name.as_ptr(), index as c_int, value).ok()
    }

    /// Sets every int of a property.
    pub fn set_ints(&self, name: &CStr, values: &[i32]) -> Result<()> {
        for (i, v) in values.iter().enumerate() {
            self.set_int(name, i, *v)?;
        }
        Ok(())
    }

    /// Sets a boolean (an int 0/1).
    pub fn set_bool(&self, name: &CStr, value: bool) -> Result<()> {
        self.set_int(name, 0, i32::from(value))
    }

    /// Sets the double at `index`.
    pub fn set_double(&self, name: &CStr, index: usize, value: f64) -> Result<()> {
        call!(self, propSetDouble, name.as_ptr(), index as c_int, value).ok()
    }

    /// Sets every double of a property.
    pub fn set_doubles(&self, name: &CStr, values: &[f64]) -> Result<()> {
        for (i, v) in values.iter().enumerate() {
            self.set_double(name, i, *v)?;
        }
        Ok(())
    }

    /// Sets the pointer at `index`.
// The pointer is an opaque host handle handed back to the host, never dereferenced here.
#[allow(clippy::not_unsafe_ptr_arg_deref)]
    pub fn set_pointer(&self, name: &CStr, index: usize, value: *mut c_void) -> Result<()> {
        call!(self, propSetPointer, name.as_ptr(), index as c_int, value).ok()
    }

    /// Reads the string at `index`, copied out (the host owns its storage).
    pub fn get_string(&self, name: &CStr, index: usize) -> Result<String> {
        let mut out: *mut c_char = std::ptr::null_mut();
        call!(self, propGetString, name.as_ptr(), index as c_int, &mut out).ok()?;
        if out.is_null() {
            return Err(Status::ERR_VALUE);
        }
        // SAFETY: the host returned a NUL-terminated string that lives at least until the next
        // call on this property; we copy it out at once.
        let s = unsafe { CStr::from_ptr(out) };
        Ok(s.to_string_lossy().into_owned())
    }

    /// Reads the int at `index`.
    pub fn get_int(&self, name: &CStr, index: usize) -> Result<i32> {
        let mut out: c_int = 0;
        call!(self, propGetInt, name.as_ptr(), index as c_int, &mut out).ok()?;
        Ok(out)
    }

    /// Reads a boolean (int ≠ 0).
    pub fn get_bool(&self, name: &CStr) -> Result<bool> {
        self.get_int(name, 0).map(|v| v != 0)
    }

    /// Reads the double at `index`.
    pub fn get_double(&self, name: &CStr, index: usize) -> Result<f64> {
        let mut out: f64 = 0.0;
        call!(self, propGetDouble, name.as_ptr(), index as c_int, &mut out).ok()?;
        Ok(out)
    }

    /// Reads `N` doubles (a point, a rect).
    pub fn get_doubles<const N: usize>(&self, name: &CStr) -> Result<[f64; N]> {
        let mut out = [0.0; N];
        for (i, v) in out.iter_mut().enumerate() {
            *v = self.get_double(name, i)?;
        }
        Ok(out)
    }

    /// Reads `N` ints (a rect).
    pub fn get_ints<const N: usize>(&self, name: &CStr) -> Result<[i32; N]> {
        let mut out = [0; N];
        for (i, v) in out.iter_mut().enumerate() {
            *v = self.get_int(name, i)?;
        }
        Ok(out)
    }

    /// Reads the pointer at `index`.
    pub fn get_pointer(&self, name: &CStr, index: usize) -> Result<*mut c_void> {
        let mut out: *mut c_void = std::ptr::null_mut();
        call!(self, propGetPointer, name.as_ptr(), index as c_int, &mut out).ok()?;
        Ok(out)
    }

    /// The number of values a property holds.
    pub fn dimension(&self, name: &CStr) -> Result<usize> {
        let mut out: c_int = 0;
        call!(self, propGetDimension, name.as_ptr(), &mut out).ok()?;
        usize::try_from(out).map_err(|_| Status::ERR_VALUE)
    }

    /// Every string of a property.
    pub fn get_strings(&self, name: &CStr) -> Result<Vec<String>> {
        (0..self.dimension(name)?).map(|i| self.get_string(name, i)).collect()
    }
}
