//! The objects behind the handles this host gives plugins. Each is `#[repr(C)]` with its property
//! set first, so a property-set handle of the object and the object's own handle coincide.

use crate::image::HostImage;
use crate::props::PropSet;
use parking_lot::Mutex;
use std::collections::{HashMap, HashSet};
use std::ffi::CString;
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::sync::Arc;

/// The host descriptor.
#[repr(C)]
pub struct HostObj {
    /// kOfxPropName, capabilities.
    pub props: PropSet,
    /// Suites `fetchSuite` pretends not to have ("name:version").
    pub missing: Mutex<HashSet<String>>,
    /// Threads `multiThreadNumCPUs` reports.
    pub threads: u32,
    /// The OfxHost struct handed to the plugin.
    pub ofx: Mutex<Option<Box<ofx::sys::OfxHost>>>,
}

/// A message the plugin posted.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    /// kOfxMessageError, ...
    pub kind: String,
    /// Message id.
    pub id: String,
    /// Text (printf already applied).
    pub text: String,
}

/// An effect: plugin descriptor, context descriptor or instance.
#[repr(C)]
pub struct EffectObj {
    /// Effect properties.
    pub props: PropSet,
    /// Parameters.
    pub params: Box<ParamSetObj>,
    /// Clips by name. Boxed so each clip keeps its address (the plugin holds it as a handle)
    /// while the vector grows.
    #[allow(clippy::vec_box)]
    pub clips: Mutex<Vec<Box<ClipObj>>>,
    /// One-off messages.
    pub messages: Mutex<Vec<Message>>,
    /// The persistent message shown, if any.
    pub persistent: Mutex<Option<Message>>,
    /// Every persistent message ever set, in order (a message another action cleared since is
    /// still here).
    pub persistent_log: Mutex<Vec<Message>>,
    /// What `abort` answers.
    pub abort: AtomicBool,
}

impl EffectObj {
    /// An empty effect.
    pub fn new() -> Box<EffectObj> {
        Box::new(EffectObj {
            props: PropSet::new(),
            params: Box::new(ParamSetObj { props: PropSet::new(), params: Mutex::new(Vec::new()), edit_log: Mutex::new(Vec::new()) }),
            clips: Mutex::new(Vec::new()),
            messages: Mutex::new(Vec::new()),
            persistent: Mutex::new(None),
            persistent_log: Mutex::new(Vec::new()),
            abort: AtomicBool::new(false),
        })
    }

    /// A clip by name.
    pub fn clip(&self, name: &str) -> Option<*const ClipObj> {
        self.clips.lock().iter().find(|c| c.name == name).map(|c| &**c as *const ClipObj)
    }
}

/// A parameter set.
#[repr(C)]
pub struct ParamSetObj {
    /// Its properties.
    pub props: PropSet,
    /// Parameters in definition order, boxed so each keeps its address (a handle the plugin
    /// holds) while the vector grows.
    #[allow(clippy::vec_box)]
    pub params: Mutex<Vec<Box<ParamObj>>>,
    /// paramEditBegin/End calls, as "begin:LABEL" and "end".
    pub edit_log: Mutex<Vec<String>>,
}

impl ParamSetObj {
    /// A parameter by name.
    pub fn get(&self, name: &str) -> Option<*const ParamObj> {
        self.params.lock().iter().find(|p| p.name == name).map(|p| &**p as *const ParamObj)
    }
}

/// A parameter value.
#[derive(Debug, Clone, PartialEq)]
pub enum PValue {
    /// Numbers (ints are held as doubles).
    Num(Vec<f64>),
    /// A string.
    Str(String),
    /// No value (buttons, groups, pages).
    None,
}

/// A parameter.
#[repr(C)]
pub struct ParamObj {
    /// Its properties.
    pub props: PropSet,
    /// Name.
    pub name: String,
    /// kOfxParamType*.
    pub kind: String,
    /// Value when not animated.
    pub value: Mutex<PValue>,
    /// Keyframes, sorted by time.
    pub keys: Mutex<Vec<(f64, PValue)>>,
    /// Keeps the last string handed out to each thread alive.
    pub string_out: Mutex<std::collections::HashMap<std::thread::ThreadId, CString>>,
    /// Every set the plugin made: (time if keyed, value).
    pub plugin_sets: Mutex<Vec<(Option<f64>, PValue)>>,
}

/// Produces a clip's image at a time.
pub type ImageSource = Arc<dyn Fn(f64) -> HostImage + Send + Sync>;

/// A clip.
#[repr(C)]
pub struct ClipObj {
    /// Its properties.
    pub props: PropSet,
    /// Name.
    pub name: String,
    /// Where input images come from (None: unconnected or output).
    pub source: Mutex<Option<ImageSource>>,
    /// Output images being rendered, by the rendering thread and time bits (two threads may
    /// render the same frame at once, as a busy host does).
    pub outputs: Mutex<HashMap<(std::thread::ThreadId, u64), Box<ImageObj>>>,
    /// Images fetched and not yet released.
    pub outstanding: AtomicUsize,
    /// Canonical region of definition reported for the clip.
    pub rod: Mutex<[f64; 4]>,
}

/// An image handed to the plugin.
#[repr(C)]
pub struct ImageObj {
    /// Image properties (data, bounds, rowBytes, ...).
    pub props: PropSet,
    /// The pixels in plugin order.
    pub bytes: Mutex<Vec<u8>>,
    /// Output images stay with the host; input images are freed on release.
    pub host_owned: bool,
    /// The clip it came from (for release accounting).
    pub clip: *const ClipObj,
}

/// An interact.
#[repr(C)]
pub struct InteractObj {
    /// Its properties.
    pub props: PropSet,
    /// Redraw requests.
    pub redraws: AtomicUsize,
}
