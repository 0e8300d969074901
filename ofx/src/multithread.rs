//! Host threads (OfxMultiThreadSuiteV1): run a closure on the host's worker threads, or inline when
//! the host offers none.
//!
//! Spec: <https://openfx.readthedocs.io/en/main/Reference/ofxMultiThreadSuite.html>

use crate::status::{Result, Status};
use crate::suites::Suites;
use std::ffi::{c_uint, c_void};
use crate::plugin::guard;
use std::sync::atomic::{AtomicBool, Ordering};

struct Job<'a> {
    f: &'a (dyn Fn(u32, u32) + Sync),
    panicked: AtomicBool,
}

unsafe extern "C" fn trampoline(index: c_uint, max: c_uint, arg: *mut c_void) {
    // SAFETY: `arg` is the `Job` that `run` keeps alive until multiThread returns.
    let job = unsafe { &*(arg as *const Job<'_>) };
    if !guard(false, || {
        (job.f)(index, max);
        true
    }) {
        job.panicked.store(true, Ordering::SeqCst);
    }
}

/// The number of CPUs the host says it has (1 when it has no suite).
#[must_use]
pub fn num_cpus(suites: &Suites) -> u32 {
    let Some(f) = suites.multithread.and_then(|m| m.multiThreadNumCPUs) else { return 1 };
    let mut n: c_uint = 1;
    // SAFETY: host function with a live out-pointer.
    match Status(unsafe { f(&mut n) }).ok() {
        Ok(()) => n.max(1),
        Err(_) => 1,
    }
}

/// Calls `f(index, count)` for `index` in `0..count` on host threads and waits for all of them.
/// A panic in a worker is caught there and reported as kOfxStatFailed.
pub fn run(suites: &Suites, threads: u32, f: &(dyn Fn(u32, u32) + Sync)) -> Result<()> {
    let job = Job { f, panicked: AtomicBool::new(false) };
    match suites.multithread.and_then(|m| m.multiThread) {
        Some(mt) if threads > 1 => {
            // SAFETY: the trampoline matches OfxThreadFunctionV1 and `job` outlives the call.
            Status(unsafe { mt(Some(trampoline), threads, &job as *const Job<'_> as *mut c_void) }).ok()?;
        }
        _ => {
            for i in 0..threads.max(1) {
                if !guard(false, || {
                    f(i, threads.max(1));
                    true
                }) {
                    job.panicked.store(true, Ordering::SeqCst);
                }
            }
        }
    }
    if job.panicked.load(Ordering::SeqCst) {
        Err(Status::FAILED)
    } else {
        Ok(())
    }
}
