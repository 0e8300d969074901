//! Host memory (OfxMemorySuiteV1), so the host can count what the plugin holds.
//!
//! Spec: <https://openfx.readthedocs.io/en/main/Reference/ofxMemorySuite.html>

use crate::status::{Result, Status};
use crate::suites::Suites;
use std::ffi::c_void;

/// A block of host memory, freed on drop.
#[derive(Debug)]
pub struct HostBuffer {
    ptr: *mut u8,
    len: usize,
    suites: &'static Suites,
}

impl HostBuffer {
    /// Allocates `len` bytes from the host, zeroed.
    ///
    /// # Errors
    /// kOfxStatErrMissingHostFeature without the suite, kOfxStatErrMemory when the host refuses.
// The pointer is an opaque host handle handed back to the host, never dereferenced here.
#[allow(clippy::not_unsafe_ptr_arg_deref)]
    pub fn new(suites: &'static Suites, handle: *mut c_void, len: usize) -> Result<HostBuffer> {
        let alloc = suites.memory.and_then(|m| m.memoryAlloc).ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut p: *mut c_void = std::ptr::null_mut();
        // SAFETY: host function; `p` is a live out-pointer.
        Status(unsafe { alloc(handle, len, &mut p) }).ok()?;
        if p.is_null() {
            return Err(Status::ERR_MEMORY);
        }
        // SAFETY: the host returned `len` writable bytes.
        unsafe { std::ptr::write_bytes(p as *mut u8, 0, len) };
        Ok(HostBuffer { ptr: p as *mut u8, len, suites })
    }

    /// The bytes.
    #[must_use]
    pub fn as_mut_slice(&mut self) -> &mut [u8] {
        // SAFETY: ptr/len describe the live allocation we own exclusively.
        unsafe { std::slice::from_raw_parts_mut(self.ptr, self.len) }
    }
}

impl Drop for HostBuffer {
    fn drop(&mut self) {
        if let Some(free) = self.suites.memory.and_then(|m| m.memoryFree) {
            // SAFETY: freeing the block we allocated, once.
            let _ = unsafe { free(self.ptr as *mut c_void) };
        }
    }
}
