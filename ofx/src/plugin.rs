//! The plugin side of the OpenFX C entry points: a [`Plugin`] trait, the typed [`Action`] the action
//! string becomes, and [`export_plugin!`](crate::export_plugin), which exports
//! `OfxGetNumberOfPlugins`, `OfxGetPlugin` and `OfxSetHost`.
//!
//! Every `extern "C"` function here is a thin shim: [`guard`] around a safe inner function that
//! returns a [`Status`]. A panic is logged (through the hook installed on first contact) and
//! answered with kOfxStatFailed, so it never unwinds into the host (where Rust aborts the process).
//!
//! Spec: <https://openfx.readthedocs.io/en/main/Reference/ofxCoreAPI.html>,
//! <https://openfx.readthedocs.io/en/main/Reference/ofxActionsGeneral.html>

use crate::effect::ImageEffect;
use crate::names;
use crate::property::PropertySet;
use crate::status::{Result, Status};
use crate::suites::Suites;
use crate::sys;
use std::ffi::{c_char, c_int, c_void, CStr};
use std::io::Write;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

/// An action, parsed once from the host's string.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Action {
    /// kOfxActionLoad
    Load,
    /// kOfxActionUnload
    Unload,
    /// kOfxActionDescribe
    Describe,
    /// kOfxImageEffectActionDescribeInContext
    DescribeInContext,
    /// kOfxActionCreateInstance
    CreateInstance,
    /// kOfxActionDestroyInstance
    DestroyInstance,
    /// kOfxActionBeginInstanceChanged
    BeginInstanceChanged,
    /// kOfxActionInstanceChanged
    InstanceChanged,
    /// kOfxActionEndInstanceChanged
    EndInstanceChanged,
    /// kOfxActionPurgeCaches
    PurgeCaches,
    /// kOfxActionSyncPrivateData
    SyncPrivateData,
    /// kOfxActionBeginInstanceEdit
    BeginInstanceEdit,
    /// kOfxActionEndInstanceEdit
    EndInstanceEdit,
    /// kOfxImageEffectActionGetRegionOfDefinition
    GetRegionOfDefinition,
    /// kOfxImageEffectActionGetRegionsOfInterest
    GetRegionsOfInterest,
    /// kOfxImageEffectActionGetTimeDomain
    GetTimeDomain,
    /// kOfxImageEffectActionGetFramesNeeded
    GetFramesNeeded,
    /// kOfxImageEffectActionGetClipPreferences
    GetClipPreferences,
    /// kOfxImageEffectActionIsIdentity
    IsIdentity,
    /// kOfxImageEffectActionRender
    Render,
    /// kOfxImageEffectActionBeginSequenceRender
    BeginSequenceRender,
    /// kOfxImageEffectActionEndSequenceRender
    EndSequenceRender,
    /// Anything else (answered with ReplyDefault unless the plugin knows it).
    Other(String),
}

impl Action {
    /// Parses an action name.
    #[must_use]
    pub fn parse(name: &CStr) -> Action {
        let table: [(&CStr, Action); 22] = [
            (names::ACTION_LOAD, Action::Load),
            (names::ACTION_UNLOAD, Action::Unload),
            (names::ACTION_DESCRIBE, Action::Describe),
            (names::IMAGE_EFFECT_ACTION_DESCRIBE_IN_CONTEXT, Action::DescribeInContext),
            (names::ACTION_CREATE_INSTANCE, Action::CreateInstance),
            (names::ACTION_DESTROY_INSTANCE, Action::DestroyInstance),
            (names::ACTION_BEGIN_INSTANCE_CHANGED, Action::BeginInstanceChanged),
            (names::ACTION_INSTANCE_CHANGED, Action::InstanceChanged),
            (names::ACTION_END_INSTANCE_CHANGED, Action::EndInstanceChanged),
            (names::ACTION_PURGE_CACHES, Action::PurgeCaches),
            (names::ACTION_SYNC_PRIVATE_DATA, Action::SyncPrivateData),
            (names::ACTION_BEGIN_INSTANCE_EDIT, Action::BeginInstanceEdit),
            (names::ACTION_END_INSTANCE_EDIT, Action::EndInstanceEdit),
            (names::IMAGE_EFFECT_ACTION_GET_REGION_OF_DEFINITION, Action::GetRegionOfDefinition),
            (names::IMAGE_EFFECT_ACTION_GET_REGIONS_OF_INTEREST, Action::GetRegionsOfInterest),
            (names::IMAGE_EFFECT_ACTION_GET_TIME_DOMAIN, Action::GetTimeDomain),
            (names::IMAGE_EFFECT_ACTION_GET_FRAMES_NEEDED, Action::GetFramesNeeded),
            (names::IMAGE_EFFECT_ACTION_GET_CLIP_PREFERENCES, Action::GetClipPreferences),
            (names::IMAGE_EFFECT_ACTION_IS_IDENTITY, Action::IsIdentity),
            (names::IMAGE_EFFECT_ACTION_RENDER, Action::Render),
            (names::IMAGE_EFFECT_ACTION_BEGIN_SEQUENCE_RENDER, Action::BeginSequenceRender),
            (names::IMAGE_EFFECT_ACTION_END_SEQUENCE_RENDER, Action::EndSequenceRender),
        ];
        table
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, a)| a)
            .unwrap_or_else(|| Action::Other(name.to_string_lossy().into_owned()))
    }
}

/// The arguments of one action call.
#[derive(Debug, Clone, Copy)]
pub struct ActionArgs {
    /// The effect handle (null for Load and Unload).
    pub effect: ImageEffect,
    /// inArgs (may be null: treat optional arguments as optional).
    pub in_args: PropertySet,
    /// outArgs (may be null).
    pub out_args: PropertySet,
}

/// An OpenFX image-effect plugin.
pub trait Plugin: Send + Sync + 'static {
    /// Reverse-domain identifier, e.g. `org.example.Effect`.
    fn identifier(&self) -> &'static CStr;
    /// (major, minor) version.
    fn version(&self) -> (u32, u32);
    /// Where the panic hook appends its reports (hosts swallow stderr).
    fn log_file(&self) -> PathBuf;
    /// Answers one action: Ok(kOfxStatOK) or Ok(kOfxStatReplyDefault), or the error status.
    /// Unknown actions should return ReplyDefault.
    fn action(&self, action: Action, args: ActionArgs) -> Result<Status>;
    /// Answers one overlay-interact action (`action` is the raw name, e.g. kOfxInteractActionPenDown);
    /// `interact` is the interact handle. Default: ReplyDefault.
    fn overlay(&self, action: &CStr, interact: crate::interact::Interact, in_args: PropertySet, out_args: PropertySet) -> Result<Status> {
        let _ = (action, interact, in_args, out_args);
        Ok(Status::REPLY_DEFAULT)
    }
}

static PLUGIN: OnceLock<&'static dyn Plugin> = OnceLock::new();
static PLUGIN_STRUCT: OnceLock<PluginStruct> = OnceLock::new();
static LOG_LOCK: Mutex<()> = Mutex::new(());

struct PluginStruct(sys::OfxPlugin);
// SAFETY: the struct holds pointers to 'static NUL-terminated strings and plain function pointers;
// it is never mutated after construction.
unsafe impl Send for PluginStruct {}
// SAFETY: as above.
unsafe impl Sync for PluginStruct {}

thread_local! {
    /// Set while this thread is inside [`log`], so a panic there cannot re-enter it from the panic
    /// hook and deadlock on [`LOG_LOCK`].
    static IN_LOG: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Appends one line to the plugin's log file (best effort; logging never fails an action, and a
/// call from inside a call on the same thread is dropped).
pub fn log(line: &str) {
    let Some(p) = PLUGIN.get() else { return };
    // `try_with`: during thread teardown the flag may be gone; then skip rather than panic.
    if IN_LOG.try_with(|f| f.replace(true)).unwrap_or(true) {
        return;
    }
    {
        let _guard = LOG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(p.log_file()) {
            let _ = writeln!(f, "{line}");
        }
    }
    let _ = IN_LOG.try_with(|f| f.set(false));
}

/// Runs `f` for the host and gives `on_panic` if it panics, so no panic unwinds into C. The
/// panic's payload is dropped under a second `catch_unwind` and leaked if its own `Drop` panics
/// too: a payload dropped here unguarded could otherwise still unwind into the host.
pub fn guard<T>(on_panic: T, f: impl FnOnce() -> T) -> T {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(v) => v,
        Err(payload) => {
            if let Err(again) = catch_unwind(AssertUnwindSafe(move || drop(payload))) {
                std::mem::forget(again);
            }
            on_panic
        }
    }
}

fn install_panic_hook() {
    static ONCE: OnceLock<()> = OnceLock::new();
    ONCE.get_or_init(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            log(&format!("panic: {info}"));
            previous(info);
        }));
    });
}

/// Registers the plugin object (called by [`export_plugin!`](crate::export_plugin)).
pub fn register(make: fn() -> &'static dyn Plugin) -> &'static dyn Plugin {
    let p = *PLUGIN.get_or_init(make);
    install_panic_hook();
    p
}

unsafe extern "C" fn set_host_entry(host: *mut sys::OfxHost) {
    guard((), || {
        // SAFETY: the host passes a valid OfxHost that lives until unload (or null, refused).
        if let Some(h) = unsafe { host.as_ref() } {
            match Suites::fetch(h) {
                Ok(s) => {
                    Suites::install(s);
                }
                Err(e) => log(&format!("setHost: required suites missing ({e:?})")),
            }
        }
    });
}

fn main_entry_inner(action: *const c_char, handle: *const c_void, in_args: sys::OfxPropertySetHandle, out_args: sys::OfxPropertySetHandle) -> Status {
    if action.is_null() {
        return Status::ERR_BAD_HANDLE;
    }
    // SAFETY: the host passes a NUL-terminated action name.
    let action = Action::parse(unsafe { CStr::from_ptr(action) });
    let Some(plugin) = PLUGIN.get() else { return Status::ERR_FATAL };
    let suites = match Suites::get() {
        Ok(s) => s,
        // Without suites we can still say "nothing to do" to load/unload; all else needs a host.
        Err(e) => {
            return match action {
                Action::Load | Action::Unload => Status::ERR_MISSING_HOST_FEATURE,
                _ => e,
            }
        }
    };
    let args = ActionArgs {
        effect: ImageEffect::new(handle as sys::OfxImageEffectHandle, suites),
        in_args: PropertySet::new(in_args, suites.property),
        out_args: PropertySet::new(out_args, suites.property),
    };
    match plugin.action(action.clone(), args) {
        Ok(st) => st,
        Err(st) => {
            log(&format!("{action:?} failed: {st:?}"));
            st
        }
    }
}

unsafe extern "C" fn main_entry(action: *const c_char, handle: *const c_void, in_args: sys::OfxPropertySetHandle, out_args: sys::OfxPropertySetHandle) -> c_int {
    guard(Status::FAILED, || main_entry_inner(action, handle, in_args, out_args)).code()
}

fn overlay_inner(action: *const c_char, handle: *const c_void, in_args: sys::OfxPropertySetHandle, out_args: sys::OfxPropertySetHandle) -> Status {
    if action.is_null() {
        return Status::ERR_BAD_HANDLE;
    }
    let (Some(plugin), Ok(suites)) = (PLUGIN.get(), Suites::get()) else { return Status::ERR_FATAL };
    // SAFETY: the host passes a NUL-terminated action name.
    let name = unsafe { CStr::from_ptr(action) };
    let interact = crate::interact::Interact::new(handle as sys::OfxInteractHandle, suites);
    match plugin.overlay(name, interact, PropertySet::new(in_args, suites.property), PropertySet::new(out_args, suites.property)) {
        Ok(st) => st,
        Err(st) => {
            log(&format!("overlay {name:?} failed: {st:?}"));
            st
        }
    }
}

/// The overlay interact's entry point (the value of kOfxImageEffectPluginPropOverlayInteractV1),
/// behind [`guard`] like the main entry.
///
/// # Safety
/// Called by the host with its own handles and NUL-terminated action names.
pub unsafe extern "C" fn overlay_entry(action: *const c_char, handle: *const c_void, in_args: sys::OfxPropertySetHandle, out_args: sys::OfxPropertySetHandle) -> c_int {
    guard(Status::FAILED, || overlay_inner(action, handle, in_args, out_args)).code()
}

/// Body of `OfxGetPlugin`: the plugin struct for index 0, null otherwise.
pub fn get_plugin(nth: c_int, make: fn() -> &'static dyn Plugin) -> *mut sys::OfxPlugin {
    guard(std::ptr::null_mut(), || {
        let p = register(make);
        if nth != 0 {
            return std::ptr::null_mut();
        }
        let s = PLUGIN_STRUCT.get_or_init(|| {
            let (major, minor) = p.version();
            PluginStruct(sys::OfxPlugin {
                pluginApi: names::IMAGE_EFFECT_PLUGIN_API.as_ptr(),
                apiVersion: 1,
                pluginIdentifier: p.identifier().as_ptr(),
                pluginVersionMajor: major,
                pluginVersionMinor: minor,
                setHost: Some(set_host_entry),
                mainEntry: Some(main_entry),
            })
        });
        &s.0 as *const sys::OfxPlugin as *mut sys::OfxPlugin
    })
}

/// Body of `OfxSetHost` (OpenFX 1.4): the same as the struct's setHost.
pub fn set_host(host: *const sys::OfxHost, make: fn() -> &'static dyn Plugin) -> c_int {
    guard(Status::FAILED.code(), || {
        register(make);
        // SAFETY: forwarded host pointer; checked for null inside.
        unsafe { set_host_entry(host as *mut sys::OfxHost) };
        if Suites::get().is_ok() {
            Status::OK.code()
        } else {
            Status::ERR_MISSING_HOST_FEATURE.code()
        }
    })
}

/// Exports the three OpenFX entry points for one plugin. `$make` is a `fn() -> &'static dyn Plugin`.
#[macro_export]
macro_rules! export_plugin {
    ($make:expr) => {
        /// OpenFX entry point: the number of plugins in this binary.
        #[no_mangle]
        pub extern "C" fn OfxGetNumberOfPlugins() -> ::std::ffi::c_int {
            1
        }

        /// OpenFX entry point: the nth plugin's description.
        #[no_mangle]
        pub extern "C" fn OfxGetPlugin(nth: ::std::ffi::c_int) -> *mut $crate::sys::OfxPlugin {
            $crate::plugin::get_plugin(nth, $make)
        }

        /// OpenFX 1.4 entry point: the host, before any plugin is fetched.
        #[no_mangle]
        pub extern "C" fn OfxSetHost(host: *const $crate::sys::OfxHost) -> ::std::ffi::c_int {
            $crate::plugin::set_host(host, $make)
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actions_parse() {
        assert_eq!(Action::parse(names::IMAGE_EFFECT_ACTION_RENDER), Action::Render);
        assert_eq!(Action::parse(names::ACTION_CREATE_INSTANCE), Action::CreateInstance);
        assert_eq!(Action::parse(c"uk.co.thefoundry.Whatever"), Action::Other("uk.co.thefoundry.Whatever".into()));
    }
}
