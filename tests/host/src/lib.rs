//! A small OpenFX host for tests: loads a plugin bundle with `libloading` and drives it in a real
//! host's order (load, describe, describeInContext, createInstance, getClipPreferences,
//! beginSequenceRender, getRegionsOfInterest, render, endSequenceRender, destroyInstance, unload).
//!
//! It implements the property, image-effect, parameter (with keyframes and linear interpolation),
//! memory, multithread, message (v1 and v2) and interact suites. The variadic parameter and
//! message functions are defined in C (`src/shim.c`) and forward here.
//!
//! Each [`Host::load`] copies the binary to a temporary file first, so every loaded plugin has its
//! own statics: tests in one process do not share a plugin's suites or caches.

pub mod image;
mod objects;
pub mod props;
mod suites;

pub use image::{Comps, Depth, HostImage};
pub use objects::{ImageSource, Message, PValue};
pub use suites::{DrawCall, Recorder};

/// A Source clip: images by time, canonical RoD, depth, components.
pub type BackgroundSource = (ImageSource, [f64; 4], Depth, Comps);
use objects::*;
use ofx::sys;
use props::{PropSet, Value};
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::Path;
use std::sync::atomic::Ordering;
use std::sync::Arc;

/// Status code as returned by the plugin.
pub type Status = i32;
/// kOfxStatOK
pub const OK: Status = 0;
/// kOfxStatFailed
pub const FAILED: Status = 1;
/// kOfxStatReplyDefault
pub const REPLY_DEFAULT: Status = 14;

/// How the host presents itself.
#[derive(Debug, Clone)]
pub struct HostConfig {
    /// kOfxPropName of the host.
    pub name: String,
    /// Suites to withhold, as "OfxMessageSuite:2".
    pub missing_suites: Vec<String>,
    /// Project size in canonical pixels.
    pub project_size: [f64; 2],
    /// Project pixel aspect ratio.
    pub pixel_aspect: f64,
    /// CPUs the multithread suite reports.
    pub threads: u32,
}

impl Default for HostConfig {
    fn default() -> Self {
        HostConfig { name: "org.spritegraph.TestHost".into(), missing_suites: vec![], project_size: [640.0, 480.0], pixel_aspect: 1.0, threads: 4 }
    }
}

/// A host.
pub struct Host {
    obj: Box<HostObj>,
    config: HostConfig,
}

/// A loaded plugin.
pub struct Plugin {
    _lib: libloading::Library,
    plugin: *const sys::OfxPlugin,
    /// The plugin descriptor after Describe.
    pub descriptor: Option<Box<EffectObj>>,
    contexts: Vec<(String, Box<EffectObj>)>,
}

/// An effect instance.
pub struct Instance {
    effect: Box<EffectObj>,
    context: String,
    destroyed: bool,
}

/// What a render is asked for.
#[derive(Debug, Clone)]
pub struct RenderRequest {
    /// Frame time.
    pub time: f64,
    /// Render scale.
    pub scale: [f64; 2],
    /// Render window (pixels).
    pub window: [i32; 4],
    /// Output image bounds (pixels); usually the window or the scaled RoD.
    pub bounds: [i32; 4],
    /// Output depth.
    pub depth: Depth,
    /// Output components.
    pub comps: Comps,
    /// Hand the output over with negative rowBytes.
    pub negative_row_bytes: bool,
    /// Leave out the render scale property (as Resolve thumbnails do).
    pub omit_render_scale: bool,
}

impl RenderRequest {
    /// Full frame at scale 1.
    pub fn full(time: f64, w: i32, h: i32, depth: Depth, comps: Comps) -> Self {
        RenderRequest { time, scale: [1.0, 1.0], window: [0, 0, w, h], bounds: [0, 0, w, h], depth, comps, negative_row_bytes: false, omit_render_scale: false }
    }
}

fn c(s: &str) -> CString {
    CString::new(s).expect("no NUL")
}

impl Host {
    /// A host.
    pub fn new(config: HostConfig) -> Host {
        let obj = Box::new(HostObj { props: PropSet::new(), missing: parking_lot::Mutex::new(config.missing_suites.iter().cloned().collect()), threads: config.threads, ofx: parking_lot::Mutex::new(None) });
        suites::THREADS.store(config.threads, Ordering::SeqCst);
        let p = &obj.props;
        p.set_str("OfxPropName", &config.name);
        p.set_str("OfxPropLabel", "SpriteGraph test host");
        p.set_ints("OfxPropAPIVersion", &[1, 4]);
        p.set_ints("OfxImageEffectHostPropIsBackground", &[0]);
        p.set_ints("OfxImageEffectPropSupportsOverlays", &[1]);
        p.set_ints("OfxImageEffectPropSupportsMultiResolution", &[1]);
        p.set_ints("OfxImageEffectPropSupportsTiles", &[1]);
        p.set_ints("OfxImageEffectPropTemporalClipAccess", &[1]);
        p.set_ints("OfxImageEffectPropSupportsMultipleClipDepths", &[0]);
        p.set_ints("OfxImageEffectPropSupportsMultipleClipPARs", &[0]);
        p.set_ints("OfxImageEffectPropSetableFrameRate", &[0]);
        p.set_ints("OfxImageEffectPropSetableFielding", &[0]);
        p.set_ints("OfxParamHostPropSupportsCustomInteract", &[0]);
        p.set_ints("OfxParamHostPropSupportsStringAnimation", &[0]);
        p.set_ints("OfxParamHostPropMaxParameters", &[-1]);
        p.set_ints("OfxParamHostPropMaxPages", &[0]);
        p.set("OfxImageEffectPropSupportedComponents", ["OfxImageComponentRGBA", "OfxImageComponentRGB", "OfxImageComponentAlpha"].iter().map(|s| Value::Str(c(s))).collect());
        p.set("OfxImageEffectPropSupportedContexts", ["OfxImageEffectContextFilter", "OfxImageEffectContextGeneral"].iter().map(|s| Value::Str(c(s))).collect());
        *obj.ofx.lock() = Some(Box::new(sys::OfxHost { host: obj.props.handle(), fetchSuite: Some(suites::fetch_suite) }));
        Host { obj, config }
    }

    fn ofx_host(&self) -> *mut sys::OfxHost {
        let g = self.obj.ofx.lock();
        &**g.as_ref().expect("set in new") as *const sys::OfxHost as *mut sys::OfxHost
    }

    /// Loads the plugin binary of a bundle (`X.ofx.bundle/Contents/Linux-x86-64/X.ofx`), checks
    /// its entry points, calls OfxSetHost and setHost, and sends kOfxActionLoad.
    pub fn load(&self, bundle: &Path) -> Result<Plugin, String> {
        let name = bundle.file_name().and_then(|n| n.to_str()).and_then(|n| n.strip_suffix(".bundle")).ok_or("not a .bundle")?;
        let binary = bundle.join("Contents/Linux-x86-64").join(name);
        let copy = std::env::temp_dir().join(format!("sg-host-{}-{}.ofx", std::process::id(), COUNTER.fetch_add(1, Ordering::SeqCst)));
        std::fs::copy(&binary, &copy).map_err(|e| format!("copy {}: {e}", binary.display()))?;
        // SAFETY: loading the plugin runs its initialisers; it is the code under test.
        let lib = unsafe { libloading::Library::new(&copy) };
        // The copy is mapped once loaded (or useless if not): unlinked now, so no run leaves
        // plugin copies behind in the temp folder.
        let _ = std::fs::remove_file(&copy);
        let lib = lib.map_err(|e| e.to_string())?;
        // SAFETY: OpenFX entry point signatures.
        let (count, get, set_host) = unsafe {
            let count: libloading::Symbol<unsafe extern "C" fn() -> c_int> = lib.get(b"OfxGetNumberOfPlugins\0").map_err(|e| e.to_string())?;
            let get: libloading::Symbol<unsafe extern "C" fn(c_int) -> *mut sys::OfxPlugin> = lib.get(b"OfxGetPlugin\0").map_err(|e| e.to_string())?;
            let set_host: Option<libloading::Symbol<unsafe extern "C" fn(*const sys::OfxHost) -> c_int>> = lib.get(b"OfxSetHost\0").ok();
            (*count, *get, set_host.map(|s| *s))
        };
        // SAFETY: calling the entry points.
        let n = unsafe { count() };
        if n != 1 {
            return Err(format!("OfxGetNumberOfPlugins = {n}"));
        }
        if let Some(sh) = set_host {
            // SAFETY: our OfxHost lives as long as the Host.
            let st = unsafe { sh(self.ofx_host()) };
            if st != OK {
                return Err(format!("OfxSetHost = {st}"));
            }
        }
        // SAFETY: entry point.
        let plugin = unsafe { get(0) };
        if plugin.is_null() {
            return Err("OfxGetPlugin(0) is null".into());
        }
        // SAFETY: the plugin struct is static in the plugin.
        let p = unsafe { &*plugin };
        // SAFETY: plugin strings are NUL-terminated.
        let api = unsafe { CStr::from_ptr(p.pluginApi) }.to_string_lossy();
        if api != "OfxImageEffectPluginAPI" {
            return Err(format!("plugin API {api}"));
        }
        if let Some(sh) = p.setHost {
            // SAFETY: as above.
            unsafe { sh(self.ofx_host()) };
        }
        let pl = Plugin { _lib: lib, plugin, descriptor: None, contexts: vec![] };
        let st = pl.call("OfxActionLoad", std::ptr::null(), None, None);
        if st != OK && st != REPLY_DEFAULT {
            return Err(format!("load action = {st}"));
        }
        Ok(pl)
    }

    /// The config.
    pub fn config(&self) -> &HostConfig {
        &self.config
    }
}

static COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Sets a parameter value the way the host stores it: static, or as a key at `time`.
pub(crate) fn set_value(p: &ParamObj, time: Option<f64>, v: PValue) {
    match time {
        None => *p.value.lock() = v,
        Some(t) => {
            let mut keys = p.keys.lock();
            match keys.iter().position(|(kt, _)| *kt >= t) {
                Some(i) if keys[i].0 == t => keys[i].1 = v,
                Some(i) => keys.insert(i, (t, v)),
                None => keys.push((t, v)),
            }
        }
    }
}

impl Plugin {
    /// The plugin's identifier.
    pub fn identifier(&self) -> String {
        // SAFETY: static plugin struct and string.
        unsafe { CStr::from_ptr((*self.plugin).pluginIdentifier) }.to_string_lossy().into_owned()
    }

    /// (major, minor).
    pub fn version(&self) -> (u32, u32) {
        // SAFETY: static plugin struct.
        unsafe { ((*self.plugin).pluginVersionMajor, (*self.plugin).pluginVersionMinor) }
    }

    /// Calls the main entry point (`handle` goes to the plugin as is, never dereferenced here).
    #[allow(clippy::not_unsafe_ptr_arg_deref)]
    pub fn call(&self, action: &str, handle: *const c_void, in_args: Option<&PropSet>, out_args: Option<&PropSet>) -> Status {
        // SAFETY: static plugin struct.
        let entry = unsafe { (*self.plugin).mainEntry }.expect("mainEntry");
        let a = c(action);
        let i = in_args.map_or(std::ptr::null_mut(), |p| p.handle());
        let o = out_args.map_or(std::ptr::null_mut(), |p| p.handle());
        // SAFETY: calling the plugin as a host does.
        unsafe { entry(a.as_ptr(), handle, i, o) }
    }

    /// kOfxActionDescribe; returns the status.
    pub fn describe(&mut self) -> Status {
        let d = EffectObj::new();
        d.props.set_str("OfxPropType", "OfxTypeImageEffect");
        let st = self.call("OfxActionDescribe", &*d as *const EffectObj as *const c_void, None, None);
        self.descriptor = Some(d);
        st
    }

    /// kOfxImageEffectActionDescribeInContext; returns the status.
    pub fn describe_in_context(&mut self, context: &str) -> Status {
        let d = EffectObj::new();
        if let Some(desc) = &self.descriptor {
            d.props.copy_from(&desc.props);
        }
        d.props.set_str("OfxImageEffectPropContext", context);
        let inargs = PropSet::new();
        inargs.set_str("OfxImageEffectPropContext", context);
        let st = self.call("OfxImageEffectActionDescribeInContext", &*d as *const EffectObj as *const c_void, Some(&inargs), None);
        self.contexts.push((context.to_string(), d));
        st
    }

    /// The descriptor of a context (after describe_in_context).
    pub fn context_descriptor(&self, context: &str) -> Option<&EffectObj> {
        self.contexts.iter().find(|(c, _)| c == context).map(|(_, d)| &**d)
    }

    /// Names of the parameters defined in a context, in order.
    pub fn param_names(&self, context: &str) -> Vec<String> {
        self.context_descriptor(context).map(|d| d.params.params.lock().iter().map(|p| p.name.clone()).collect()).unwrap_or_default()
    }

    /// A descriptor parameter's properties.
    pub fn param_props(&self, context: &str, name: &str) -> Option<&PropSet> {
        let d = self.context_descriptor(context)?;
        // SAFETY: params live with the descriptor.
        d.params.get(name).map(|p| unsafe { &(*p).props })
    }

    /// A descriptor clip's properties.
    pub fn clip_props(&self, context: &str, name: &str) -> Option<&PropSet> {
        let d = self.context_descriptor(context)?;
        // SAFETY: clips live with the descriptor.
        d.clip(name).map(|c| unsafe { &(*c).props })
    }

    /// Makes an instance of a described context and sends kOfxActionCreateInstance. The Source
    /// clip gets `background` (None: unconnected) with the given canonical RoD.
    pub fn create_instance(&self, host: &Host, context: &str, background: Option<BackgroundSource>) -> Result<Instance, Status> {
        let desc = self.context_descriptor(context).ok_or(FAILED)?;
        let e = EffectObj::new();
        e.props.copy_from(&desc.props);
        e.props.set_str("OfxPropType", "OfxTypeImageEffectInstance");
        e.props.set_str("OfxImageEffectPropContext", context);
        e.props.set("OfxPropInstanceData", vec![Value::Ptr(0)]);
        let cfg = host.config();
        e.props.set_doubles("OfxImageEffectPropProjectSize", &cfg.project_size);
        e.props.set_doubles("OfxImageEffectPropProjectExtent", &cfg.project_size);
        e.props.set_doubles("OfxImageEffectPropProjectOffset", &[0.0, 0.0]);
        e.props.set_doubles("OfxImageEffectPropProjectPixelAspectRatio", &[cfg.pixel_aspect]);
        e.props.set_doubles("OfxImageEffectInstancePropEffectDuration", &[100.0]);
        e.props.set_doubles("OfxImageEffectPropFrameRate", &[25.0]);
        e.props.set_doubles("OfxImageEffectPropFrameRange", &[0.0, 99.0]);
        e.props.set_ints("OfxPropIsInteractive", &[0]);
        for p in desc.params.params.lock().iter() {
            let q = Box::new(ParamObj {
                props: PropSet::new(),
                name: p.name.clone(),
                kind: p.kind.clone(),
                value: parking_lot::Mutex::new(PValue::None),
                keys: parking_lot::Mutex::new(vec![]),
                string_out: parking_lot::Mutex::new(Default::default()),
                plugin_sets: parking_lot::Mutex::new(vec![]),
            });
            q.props.copy_from(&p.props);
            let (kind, dims) = suites::shape(&p.kind);
            let default = match kind {
                0 | 1 => {
                    let mut d: Vec<f64> = (0..dims as usize).map(|i| p.props.get_double("OfxParamPropDefault", i).unwrap_or(0.0)).collect();
                    if p.props.get_str("OfxParamPropDefaultCoordinateSystem").as_deref() == Some("OfxParamCoordinatesNormalised") {
                        for (k, v) in d.iter_mut().enumerate() {
                            *v *= cfg.project_size[k.min(1)];
                        }
                    }
                    PValue::Num(d)
                }
                2 => PValue::Str(p.props.get_str("OfxParamPropDefault").unwrap_or_default()),
                _ => PValue::None,
            };
            *q.value.lock() = default;
            e.params.params.lock().push(q);
        }
        e.params.props.copy_from(&desc.params.props);
        for cl in desc.clips.lock().iter() {
            let k = Box::new(ClipObj {
                props: PropSet::new(),
                name: cl.name.clone(),
                source: parking_lot::Mutex::new(None),
                outputs: parking_lot::Mutex::new(Default::default()),
                outstanding: Default::default(),
                rod: parking_lot::Mutex::new([0.0, 0.0, cfg.project_size[0], cfg.project_size[1]]),
            });
            k.props.copy_from(&cl.props);
            k.props.set_doubles("OfxImagePropPixelAspectRatio", &[cfg.pixel_aspect]);
            k.props.set_doubles("OfxImageEffectPropFrameRange", &[0.0, 99.0]);
            k.props.set_doubles("OfxImageEffectPropFrameRate", &[25.0]);
            k.props.set_str("OfxImageClipPropFieldOrder", "OfxImageFieldNone");
            k.props.set_ints("OfxImageClipPropContinuousSamples", &[0]);
            if cl.name == "Source" {
                connect_source(&k, background.as_ref());
            } else {
                k.props.set_ints("OfxImageClipPropConnected", &[1]);
                let (d, c) = background.as_ref().map_or((Depth::Float, Comps::Rgba), |b| (b.2, b.3));
                k.props.set_str("OfxImageEffectPropPixelDepth", d.name());
                k.props.set_str("OfxImageEffectPropComponents", c.name());
                k.props.set_str("OfxImageEffectPropPreMultiplication", "OfxImageAlphaPremultiplied");
            }
            e.clips.lock().push(k);
        }
        let inst = Instance { effect: e, context: context.to_string(), destroyed: false };
        let st = self.call("OfxActionCreateInstance", inst.handle(), None, None);
        if st != OK && st != REPLY_DEFAULT {
            return Err(st);
        }
        Ok(inst)
    }

    /// kOfxActionDestroyInstance (idempotent on our side: a second call is sent too, as Natron does).
    pub fn destroy_instance(&self, inst: &mut Instance) -> Status {
        inst.destroyed = true;
        self.call("OfxActionDestroyInstance", inst.handle(), None, None)
    }

    /// kOfxActionUnload.
    pub fn unload(self) -> Status {
        self.call("OfxActionUnload", std::ptr::null(), None, None)
    }

    /// Sets a parameter as the editor would and sends Begin/InstanceChanged/End (reason user edit).
    pub fn set_param(&self, inst: &Instance, name: &str, time: Option<f64>, v: PValue) -> Status {
        let Some(p) = inst.effect.params.get(name) else { return suites::ERR_UNKNOWN };
        // SAFETY: the param lives with the instance.
        set_value(unsafe { &*p }, time, v);
        self.changed(inst, "OfxTypeParameter", name, time.unwrap_or(0.0))
    }

    /// Sends the instance-changed sequence for one parameter or clip.
    pub fn changed(&self, inst: &Instance, kind: &str, name: &str, time: f64) -> Status {
        let begin = PropSet::new();
        begin.set_str("OfxPropChangeReason", "OfxChangeUserEdited");
        let st = self.call("OfxActionBeginInstanceChanged", inst.handle(), Some(&begin), None);
        if st != OK && st != REPLY_DEFAULT {
            return st;
        }
        let a = PropSet::new();
        a.set_str("OfxPropType", kind);
        a.set_str("OfxPropName", name);
        a.set_str("OfxPropChangeReason", "OfxChangeUserEdited");
        a.set_doubles("OfxPropTime", &[time]);
        a.set_doubles("OfxImageEffectPropRenderScale", &[1.0, 1.0]);
        let st = self.call("OfxActionInstanceChanged", inst.handle(), Some(&a), None);
        let st2 = self.call("OfxActionEndInstanceChanged", inst.handle(), Some(&begin), None);
        for s in [st, st2] {
            if s != OK && s != REPLY_DEFAULT {
                return s;
            }
        }
        OK
    }

    /// getClipPreferences: the outArgs the plugin set. Applies the output components it asks for.
    pub fn clip_preferences(&self, inst: &Instance) -> (Status, PropSet) {
        let out = PropSet::new();
        let st = self.call("OfxImageEffectActionGetClipPreferences", inst.handle(), None, Some(&out));
        if let (Some(c), Some(clip)) = (out.get_str("OfxImageClipPropComponents_Output"), inst.effect.clip("Output")) {
            // SAFETY: the clip lives with the instance.
            unsafe { (*clip).props.set_str("OfxImageEffectPropComponents", &c) };
        }
        (st, out)
    }

    /// getRegionOfDefinition at a time and scale.
    pub fn region_of_definition(&self, inst: &Instance, time: f64, scale: [f64; 2]) -> (Status, Option<[f64; 4]>) {
        let a = PropSet::new();
        a.set_doubles("OfxPropTime", &[time]);
        a.set_doubles("OfxImageEffectPropRenderScale", &scale);
        let out = PropSet::new();
        let st = self.call("OfxImageEffectActionGetRegionOfDefinition", inst.handle(), Some(&a), Some(&out));
        let r = out.get_doubles("OfxImageEffectPropRegionOfDefinition");
        (st, (r.len() == 4).then(|| [r[0], r[1], r[2], r[3]]))
    }

    /// getRegionsOfInterest for a canonical region.
    pub fn regions_of_interest(&self, inst: &Instance, time: f64, scale: [f64; 2], roi: [f64; 4]) -> (Status, Option<[f64; 4]>) {
        let a = PropSet::new();
        a.set_doubles("OfxPropTime", &[time]);
        a.set_doubles("OfxImageEffectPropRenderScale", &scale);
        a.set_doubles("OfxImageEffectPropRegionOfInterest", &roi);
        let out = PropSet::new();
        let st = self.call("OfxImageEffectActionGetRegionsOfInterest", inst.handle(), Some(&a), Some(&out));
        let r = out.get_doubles("OfxImageClipPropRoI_Source");
        (st, (r.len() == 4).then(|| [r[0], r[1], r[2], r[3]]))
    }

    /// getFramesNeeded at a time: the Source frame range the plugin asks for (`None`: the default,
    /// the frame itself).
    pub fn frames_needed(&self, inst: &Instance, time: f64) -> (Status, Option<[f64; 2]>) {
        let a = PropSet::new();
        a.set_doubles("OfxPropTime", &[time]);
        let out = PropSet::new();
        let st = self.call("OfxImageEffectActionGetFramesNeeded", inst.handle(), Some(&a), Some(&out));
        let r = out.get_doubles("OfxImageClipPropFrameRange_Source");
        (st, (r.len() == 2).then(|| [r[0], r[1]]))
    }

    /// isIdentity: Some((clip, time)) when the plugin says so.
    pub fn is_identity(&self, inst: &Instance, time: f64, scale: [f64; 2], window: [i32; 4]) -> (Status, Option<(String, f64)>) {
        let a = PropSet::new();
        a.set_doubles("OfxPropTime", &[time]);
        a.set_doubles("OfxImageEffectPropRenderScale", &scale);
        a.set_ints("OfxImageEffectPropRenderWindow", &window);
        a.set_str("OfxImageEffectPropFieldToRender", "OfxImageFieldNone");
        let out = PropSet::new();
        let st = self.call("OfxImageEffectActionIsIdentity", inst.handle(), Some(&a), Some(&out));
        let r = if st == OK { Some((out.get_str("OfxPropName").unwrap_or_default(), out.get_double("OfxPropTime", 0).unwrap_or(f64::NAN))) } else { None };
        (st, r)
    }

    /// begin/endSequenceRender.
    pub fn sequence(&self, inst: &Instance, begin: bool, range: [f64; 2], scale: [f64; 2]) -> Status {
        let a = PropSet::new();
        a.set_doubles("OfxImageEffectPropFrameRange", &range);
        a.set_doubles("OfxImageEffectPropFrameStep", &[1.0]);
        a.set_ints("OfxPropIsInteractive", &[0]);
        a.set_doubles("OfxImageEffectPropRenderScale", &scale);
        a.set_ints("OfxImageEffectPropSequentialRenderStatus", &[1]);
        a.set_ints("OfxImageEffectPropInteractiveRenderStatus", &[0]);
        let action = if begin { "OfxImageEffectActionBeginSequenceRender" } else { "OfxImageEffectActionEndSequenceRender" };
        self.call(action, inst.handle(), Some(&a), None)
    }

    /// Renders one request; returns the status and the output image.
    pub fn render(&self, inst: &Instance, r: &RenderRequest) -> (Status, HostImage) {
        let mut img = HostImage::new(r.bounds, r.depth, r.comps);
        img.negative_row_bytes = r.negative_row_bytes;
        img.pixel_aspect = self_par(inst);
        let out_clip = inst.effect.clip("Output").expect("Output clip");
        let obj = Box::new(ImageObj { props: PropSet::new(), bytes: parking_lot::Mutex::new(img.to_host_order()), host_owned: true, clip: out_clip });
        suites::image_props(&img, &obj);
        // SAFETY: the clip lives with the instance.
        let clip = unsafe { &*out_clip };
        let key = (std::thread::current().id(), r.time.to_bits());
        clip.outputs.lock().insert(key, obj);
        let a = PropSet::new();
        a.set_doubles("OfxPropTime", &[r.time]);
        a.set_str("OfxImageEffectPropFieldToRender", "OfxImageFieldNone");
        a.set_ints("OfxImageEffectPropRenderWindow", &r.window);
        if !r.omit_render_scale {
            a.set_doubles("OfxImageEffectPropRenderScale", &r.scale);
        }
        a.set_ints("OfxImageEffectPropSequentialRenderStatus", &[0]);
        a.set_ints("OfxImageEffectPropInteractiveRenderStatus", &[0]);
        a.set_ints("OfxImageEffectPropRenderQualityDraft", &[0]);
        let st = self.call("OfxImageEffectActionRender", inst.handle(), Some(&a), None);
        let obj = clip.outputs.lock().remove(&key).expect("inserted above");
        img.fill_from_host_order(&obj.bytes.lock());
        (st, img)
    }
}

/// An overlay interact of an instance, driven with pen events and draws.
pub struct Overlay {
    obj: Box<InteractObj>,
    entry: unsafe extern "C" fn(*const c_char, *const c_void, sys::OfxPropertySetHandle, sys::OfxPropertySetHandle) -> c_int,
    effect: usize,
}

impl Plugin {
    /// Creates the instance's overlay interact (Describe then CreateInstance on it), if the plugin
    /// describes one.
    pub fn overlay(&self, inst: &Instance) -> Option<Overlay> {
        let ptr = self.descriptor.as_ref()?.props.get_ptr("OfxImageEffectPluginPropOverlayInteractV1")?;
        if ptr == 0 {
            return None;
        }
        // SAFETY: the plugin stored an OfxPluginEntryPoint there.
        let entry: unsafe extern "C" fn(*const c_char, *const c_void, sys::OfxPropertySetHandle, sys::OfxPropertySetHandle) -> c_int = unsafe { std::mem::transmute(ptr) };
        let obj = Box::new(InteractObj { props: PropSet::new(), redraws: Default::default() });
        obj.props.set("OfxPropEffectInstance", vec![Value::Ptr(inst.handle() as usize)]);
        obj.props.set_doubles("OfxInteractPropPixelScale", &[1.0, 1.0]);
        obj.props.set_ints("OfxInteractPropBitDepth", &[8]);
        obj.props.set_ints("OfxInteractPropHasAlpha", &[0]);
        let o = Overlay { obj, entry, effect: inst.handle() as usize };
        assert_eq!(o.call("OfxActionDescribe", None), OK);
        assert_eq!(o.call("OfxActionCreateInstance", None), OK);
        Some(o)
    }
}

impl Overlay {
    fn call(&self, action: &str, in_args: Option<&PropSet>) -> Status {
        let a = c(action);
        let h = &*self.obj as *const InteractObj as *const c_void;
        // SAFETY: calling the plugin's overlay entry as a host does.
        unsafe { (self.entry)(a.as_ptr(), h, in_args.map_or(std::ptr::null_mut(), |p| p.handle()), std::ptr::null_mut()) }
    }

    fn args(&self, time: f64) -> PropSet {
        let a = PropSet::new();
        a.set("OfxPropEffectInstance", vec![Value::Ptr(self.effect)]);
        a.set_doubles("OfxPropTime", &[time]);
        a.set_doubles("OfxImageEffectPropRenderScale", &[1.0, 1.0]);
        a.set_doubles("OfxInteractPropPixelScale", &[1.0, 1.0]);
        a.set_doubles("OfxInteractPropBackgroundColour", &[0.0, 0.0, 0.0]);
        a
    }

    /// Sends a pen action ("Down", "Motion" or "Up") at canonical `pos`.
    pub fn pen(&self, which: &str, time: f64, pos: [f64; 2]) -> Status {
        let a = self.args(time);
        a.set_doubles("OfxInteractPropPenPosition", &pos);
        a.set_ints("OfxInteractPropPenViewportPosition", &[pos[0] as i32, pos[1] as i32]);
        a.set_doubles("OfxInteractPropPenPressure", &[1.0]);
        self.call(&format!("OfxInteractActionPen{which}"), Some(&a))
    }

    /// Sends Draw with a recording DrawSuite context; returns the status and the calls.
    pub fn draw(&self, time: f64) -> (Status, Vec<DrawCall>) {
        let rec = Box::new(Recorder::default());
        let a = self.args(time);
        a.set("OfxInteractPropDrawContext", vec![Value::Ptr(&*rec as *const Recorder as usize)]);
        a.set_doubles("OfxInteractPropViewportSize", &[640.0, 480.0]);
        let st = self.call("OfxInteractActionDraw", Some(&a));
        let calls = rec.calls.lock().clone();
        (st, calls)
    }

    /// Redraw requests the plugin made.
    pub fn redraws(&self) -> usize {
        self.obj.redraws.load(Ordering::SeqCst)
    }
}

impl Drop for Overlay {
    fn drop(&mut self) {
        let _ = self.call("OfxActionDestroyInstance", None);
    }
}

impl Instance {
    /// The edit blocks the plugin opened and closed.
    pub fn edit_log(&self) -> Vec<String> {
        self.effect.params.edit_log.lock().clone()
    }
}

fn self_par(inst: &Instance) -> f64 {
    inst.effect.props.get_double("OfxImageEffectPropProjectPixelAspectRatio", 0).unwrap_or(1.0)
}

/// Connects the Source clip to `background` (its image, RoD, depth and components) or, with
/// `None`, disconnects it.
fn connect_source(k: &ClipObj, background: Option<&BackgroundSource>) {
    match background {
        Some((src, rod, depth, comps)) => {
            *k.source.lock() = Some(Arc::clone(src));
            *k.rod.lock() = *rod;
            k.props.set_ints("OfxImageClipPropConnected", &[1]);
            k.props.set_str("OfxImageEffectPropPixelDepth", depth.name());
            k.props.set_str("OfxImageEffectPropComponents", comps.name());
            k.props.set_str("OfxImageClipPropUnmappedPixelDepth", depth.name());
            k.props.set_str("OfxImageClipPropUnmappedComponents", comps.name());
            k.props.set_str("OfxImageEffectPropPreMultiplication", if *comps == Comps::Rgb { "OfxImageOpaque" } else { "OfxImageAlphaPremultiplied" });
        }
        None => {
            k.props.set_ints("OfxImageClipPropConnected", &[0]);
            *k.rod.lock() = [0.0; 4];
            k.props.set_str("OfxImageEffectPropPixelDepth", "OfxBitDepthNone");
            k.props.set_str("OfxImageEffectPropComponents", "OfxImageComponentNone");
        }
    }
}

impl Instance {
    /// Reconnects the Source clip between renders, as a host does when the user rewires the
    /// node graph: another image, depth or component count, or nothing (`None`).
    pub fn set_source(&self, background: Option<BackgroundSource>) {
        if let Some(c) = self.effect.clip("Source") {
            // SAFETY: the clip lives with the instance; its fields are internally locked.
            connect_source(unsafe { &*c }, background.as_ref());
        }
    }

    /// The effect handle.
    pub fn handle(&self) -> *const c_void {
        &*self.effect as *const EffectObj as *const c_void
    }

    /// The context.
    pub fn context(&self) -> &str {
        &self.context
    }

    /// The persistent message, if any.
    pub fn persistent_message(&self) -> Option<Message> {
        self.effect.persistent.lock().clone()
    }

    /// Every persistent message set so far, cleared or not.
    pub fn persistent_log(&self) -> Vec<Message> {
        self.effect.persistent_log.lock().clone()
    }

    /// One-off messages so far.
    pub fn messages(&self) -> Vec<Message> {
        self.effect.messages.lock().clone()
    }

    /// A parameter's value at a time.
    pub fn param_value(&self, name: &str, time: f64) -> Option<PValue> {
        // SAFETY: the param lives with the instance.
        self.effect.params.get(name).map(|p| suites::value_at(unsafe { &*p }, Some(time)))
    }

    /// A parameter's keyframes.
    pub fn param_keys(&self, name: &str) -> Vec<(f64, PValue)> {
        // SAFETY: the param lives with the instance.
        self.effect.params.get(name).map(|p| unsafe { (*p).keys.lock().clone() }).unwrap_or_default()
    }

    /// Source images fetched and not yet released.
    pub fn outstanding_source_images(&self) -> usize {
        // SAFETY: the clip lives with the instance.
        self.effect.clip("Source").map_or(0, |c| unsafe { (*c).outstanding.load(Ordering::SeqCst) })
    }

    /// Makes `abort` answer `yes`.
    pub fn set_abort(&self, yes: bool) {
        self.effect.abort.store(yes, Ordering::SeqCst);
    }

    /// The instance's own properties.
    pub fn props(&self) -> &PropSet {
        &self.effect.props
    }

    /// Whether DestroyInstance was sent.
    pub fn destroyed(&self) -> bool {
        self.destroyed
    }
}

// SAFETY: the host objects are internally locked; raw pointers inside point at objects owned by
// the same Instance or Plugin, which outlive every use.
unsafe impl Send for Instance {}
// SAFETY: as above.
unsafe impl Sync for Instance {}
// SAFETY: as above.
unsafe impl Send for Plugin {}
// SAFETY: as above.
unsafe impl Sync for Plugin {}
