//! The host side of the image-effect, parameter, memory, multithread, message and interact suites.

use crate::objects::*;
use crate::props::{Value, PROPERTY_SUITE};
use ofx::sys;
use std::cell::Cell;
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::sync::atomic::Ordering;

pub(crate) const OK: c_int = 0;
pub(crate) const FAILED: c_int = 1;
pub(crate) const ERR_UNKNOWN: c_int = 3;
pub(crate) const ERR_BAD_HANDLE: c_int = 9;
pub(crate) const ERR_BAD_INDEX: c_int = 10;
pub(crate) const ERR_MEMORY: c_int = 8;

fn cstr(p: *const c_char) -> Option<String> {
    if p.is_null() {
        None
    } else {
        // SAFETY: plugins pass NUL-terminated strings.
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}

fn effect<'a>(h: sys::OfxImageEffectHandle) -> Option<&'a EffectObj> {
    // SAFETY: effect handles this host gives out point at live EffectObj.
    unsafe { (h as *const EffectObj).as_ref() }
}

// ------------------------------------------------------------------ image effect suite

unsafe extern "C" fn get_property_set(h: sys::OfxImageEffectHandle, out: *mut sys::OfxPropertySetHandle) -> c_int {
    let Some(e) = effect(h) else { return ERR_BAD_HANDLE };
    // SAFETY: out-pointer.
    unsafe { *out = e.props.handle() };
    OK
}

unsafe extern "C" fn get_param_set(h: sys::OfxImageEffectHandle, out: *mut sys::OfxParamSetHandle) -> c_int {
    let Some(e) = effect(h) else { return ERR_BAD_HANDLE };
    // SAFETY: out-pointer.
    unsafe { *out = &*e.params as *const ParamSetObj as sys::OfxParamSetHandle };
    OK
}

unsafe extern "C" fn clip_define(h: sys::OfxImageEffectHandle, name: *const c_char, out: *mut sys::OfxPropertySetHandle) -> c_int {
    let (Some(e), Some(name)) = (effect(h), cstr(name)) else { return ERR_BAD_HANDLE };
    let clip = Box::new(ClipObj {
        props: crate::props::PropSet::new(),
        name: name.clone(),
        source: parking_lot::Mutex::new(None),
        outputs: parking_lot::Mutex::new(Default::default()),
        outstanding: Default::default(),
        rod: parking_lot::Mutex::new([0.0; 4]),
    });
    clip.props.set_str("OfxPropName", &name);
    clip.props.set_str("OfxPropType", "OfxTypeClip");
    let handle = clip.props.handle();
    e.clips.lock().push(clip);
    if !out.is_null() {
        // SAFETY: out-pointer.
        unsafe { *out = handle };
    }
    OK
}

unsafe extern "C" fn clip_get_handle(h: sys::OfxImageEffectHandle, name: *const c_char, clip: *mut sys::OfxImageClipHandle, props: *mut sys::OfxPropertySetHandle) -> c_int {
    let (Some(e), Some(name)) = (effect(h), cstr(name)) else { return ERR_BAD_HANDLE };
    let Some(c) = e.clip(&name) else { return ERR_UNKNOWN };
    // SAFETY: out-pointers; `c` points into the effect's clip list, which lives with the effect.
    unsafe {
        *clip = c as sys::OfxImageClipHandle;
        if !props.is_null() {
            *props = (*c).props.handle();
        }
    }
    OK
}

fn clip<'a>(h: sys::OfxImageClipHandle) -> Option<&'a ClipObj> {
    // SAFETY: clip handles point at live ClipObj.
    unsafe { (h as *const ClipObj).as_ref() }
}

unsafe extern "C" fn clip_get_property_set(h: sys::OfxImageClipHandle, out: *mut sys::OfxPropertySetHandle) -> c_int {
    let Some(c) = clip(h) else { return ERR_BAD_HANDLE };
    // SAFETY: out-pointer.
    unsafe { *out = c.props.handle() };
    OK
}

/// Fills an image's property set from a host image and hands out the handle.
pub(crate) fn image_props(img: &crate::image::HostImage, obj: &ImageObj) {
    let p = &obj.props;
    let bytes = obj.bytes.lock();
    let row = img.row_len() as isize;
    let (data, rb) = if img.negative_row_bytes && img.height() > 0 {
        // Row y1 is the last in memory.
        // SAFETY: inside the buffer.
        (unsafe { bytes.as_ptr().add((img.height() - 1) * img.row_len()) }, -row)
    } else {
        (bytes.as_ptr(), row)
    };
    p.set("OfxImagePropData", vec![Value::Ptr(data as usize)]);
    p.set_ints("OfxImagePropBounds", &img.bounds);
    p.set_ints("OfxImagePropRegionOfDefinition", &img.bounds);
    p.set_ints("OfxImagePropRowBytes", &[rb as i32]);
    p.set_str("OfxImageEffectPropPixelDepth", img.depth.name());
    p.set_str("OfxImageEffectPropComponents", img.comps.name());
    p.set_str("OfxImageEffectPropPreMultiplication", if img.comps == crate::image::Comps::Rgb { "OfxImageOpaque" } else { "OfxImageAlphaPremultiplied" });
    p.set_doubles("OfxImagePropPixelAspectRatio", &[img.pixel_aspect]);
    p.set_str("OfxImagePropField", "OfxImageFieldNone");
    p.set_str("OfxImagePropUniqueIdentifier", &format!("{:p}", data));
    p.set_str("OfxPropType", "OfxTypeImage");
}

unsafe extern "C" fn clip_get_image(h: sys::OfxImageClipHandle, time: f64, _region: *const sys::OfxRectD, out: *mut sys::OfxPropertySetHandle) -> c_int {
    let Some(c) = clip(h) else { return ERR_BAD_HANDLE };
    if let Some(img) = c.outputs.lock().get(&(std::thread::current().id(), time.to_bits())) {
        // SAFETY: out-pointer; the output image lives until the render returns.
        unsafe { *out = img.props.handle() };
        return OK;
    }
    let Some(src) = c.source.lock().clone() else { return FAILED };
    let img = src(time);
    let obj = Box::new(ImageObj { props: crate::props::PropSet::new(), bytes: parking_lot::Mutex::new(img.to_host_order()), host_owned: false, clip: c });
    image_props(&img, &obj);
    c.outstanding.fetch_add(1, Ordering::SeqCst);
    // SAFETY: out-pointer; freed in clipReleaseImage.
    unsafe { *out = Box::into_raw(obj) as sys::OfxPropertySetHandle };
    OK
}

unsafe extern "C" fn clip_release_image(h: sys::OfxPropertySetHandle) -> c_int {
    if h.is_null() {
        return ERR_BAD_HANDLE;
    }
    // SAFETY: image handles point at ImageObj.
    let obj = unsafe { &*(h as *const ImageObj) };
    if obj.host_owned {
        return OK;
    }
    // SAFETY: `clip` outlives its images.
    unsafe { (*obj.clip).outstanding.fetch_sub(1, Ordering::SeqCst) };
    // SAFETY: this Box was leaked in clipGetImage and is released once.
    drop(unsafe { Box::from_raw(h as *mut ImageObj) });
    OK
}

unsafe extern "C" fn clip_get_rod(h: sys::OfxImageClipHandle, _time: f64, out: *mut sys::OfxRectD) -> c_int {
    let Some(c) = clip(h) else { return ERR_BAD_HANDLE };
    let r = *c.rod.lock();
    // SAFETY: out-pointer.
    unsafe { *out = sys::OfxRectD { x1: r[0], y1: r[1], x2: r[2], y2: r[3] } };
    OK
}

unsafe extern "C" fn abort(h: sys::OfxImageEffectHandle) -> c_int {
    effect(h).map_or(0, |e| i32::from(e.abort.load(Ordering::SeqCst)))
}

unsafe extern "C" fn image_memory_alloc(_h: sys::OfxImageEffectHandle, n: usize, out: *mut sys::OfxImageMemoryHandle) -> c_int {
    let b = vec![0u8; n].into_boxed_slice();
    let p = Box::into_raw(Box::new(b));
    // SAFETY: out-pointer.
    unsafe { *out = p as sys::OfxImageMemoryHandle };
    OK
}

unsafe extern "C" fn image_memory_free(h: sys::OfxImageMemoryHandle) -> c_int {
    // SAFETY: handle from image_memory_alloc, freed once.
    drop(unsafe { Box::from_raw(h as *mut Box<[u8]>) });
    OK
}

unsafe extern "C" fn image_memory_lock(h: sys::OfxImageMemoryHandle, out: *mut *mut c_void) -> c_int {
    // SAFETY: handle from image_memory_alloc.
    let b = unsafe { &mut *(h as *mut Box<[u8]>) };
    // SAFETY: out-pointer.
    unsafe { *out = b.as_mut_ptr() as *mut c_void };
    OK
}

unsafe extern "C" fn image_memory_unlock(_h: sys::OfxImageMemoryHandle) -> c_int {
    OK
}

/// The image-effect suite.
pub static IMAGE_EFFECT_SUITE: sys::OfxImageEffectSuiteV1 = sys::OfxImageEffectSuiteV1 {
    getPropertySet: Some(get_property_set),
    getParamSet: Some(get_param_set),
    clipDefine: Some(clip_define),
    clipGetHandle: Some(clip_get_handle),
    clipGetPropertySet: Some(clip_get_property_set),
    clipGetImage: Some(clip_get_image),
    clipReleaseImage: Some(clip_release_image),
    clipGetRegionOfDefinition: Some(clip_get_rod),
    abort: Some(abort),
    imageMemoryAlloc: Some(image_memory_alloc),
    imageMemoryFree: Some(image_memory_free),
    imageMemoryLock: Some(image_memory_lock),
    imageMemoryUnlock: Some(image_memory_unlock),
};

// ------------------------------------------------------------------ parameter suite

fn param_set<'a>(h: sys::OfxParamSetHandle) -> Option<&'a ParamSetObj> {
    // SAFETY: param set handles point at live ParamSetObj.
    unsafe { (h as *const ParamSetObj).as_ref() }
}

fn param<'a>(h: *mut c_void) -> Option<&'a ParamObj> {
    // SAFETY: param handles point at live ParamObj.
    unsafe { (h as *const ParamObj).as_ref() }
}

/// Kind (0 int-valued, 1 double-valued, 2 string, 3 none) and dimension of a parameter type.
pub(crate) fn shape(kind: &str) -> (c_int, c_int) {
    match kind {
        "OfxParamTypeInteger" | "OfxParamTypeBoolean" | "OfxParamTypeChoice" => (0, 1),
        "OfxParamTypeInteger2D" => (0, 2),
        "OfxParamTypeInteger3D" => (0, 3),
        "OfxParamTypeDouble" => (1, 1),
        "OfxParamTypeDouble2D" => (1, 2),
        "OfxParamTypeDouble3D" | "OfxParamTypeRGB" => (1, 3),
        "OfxParamTypeRGBA" => (1, 4),
        "OfxParamTypeString" | "OfxParamTypeCustom" => (2, 1),
        _ => (3, 0),
    }
}

unsafe extern "C" fn param_define(h: sys::OfxParamSetHandle, kind: *const c_char, name: *const c_char, out: *mut sys::OfxPropertySetHandle) -> c_int {
    let (Some(set), Some(kind), Some(name)) = (param_set(h), cstr(kind), cstr(name)) else { return ERR_BAD_HANDLE };
    if set.get(&name).is_some() {
        return 6; // kOfxStatErrExists
    }
    let p = Box::new(ParamObj {
        props: crate::props::PropSet::new(),
        name: name.clone(),
        kind: kind.clone(),
        value: parking_lot::Mutex::new(PValue::None),
        keys: parking_lot::Mutex::new(Vec::new()),
        string_out: parking_lot::Mutex::new(Default::default()),
        plugin_sets: parking_lot::Mutex::new(Vec::new()),
    });
    p.props.set_str("OfxParamPropType", &kind);
    p.props.set_str("OfxPropName", &name);
    p.props.set_str("OfxPropLabel", &name);
    p.props.set_str("OfxPropType", "OfxTypeParameter");
    let handle = p.props.handle();
    set.params.lock().push(p);
    if !out.is_null() {
        // SAFETY: out-pointer.
        unsafe { *out = handle };
    }
    OK
}

unsafe extern "C" fn param_get_handle(h: sys::OfxParamSetHandle, name: *const c_char, out: *mut sys::OfxParamHandle, props: *mut sys::OfxPropertySetHandle) -> c_int {
    let (Some(set), Some(name)) = (param_set(h), cstr(name)) else { return ERR_BAD_HANDLE };
    let Some(p) = set.get(&name) else { return ERR_UNKNOWN };
    // SAFETY: out-pointers; `p` lives with the set.
    unsafe {
        *out = p as sys::OfxParamHandle;
        if !props.is_null() {
            *props = (*p).props.handle();
        }
    }
    OK
}

unsafe extern "C" fn param_set_get_property_set(h: sys::OfxParamSetHandle, out: *mut sys::OfxPropertySetHandle) -> c_int {
    let Some(set) = param_set(h) else { return ERR_BAD_HANDLE };
    // SAFETY: out-pointer.
    unsafe { *out = set.props.handle() };
    OK
}

unsafe extern "C" fn param_get_property_set(h: sys::OfxParamHandle, out: *mut sys::OfxPropertySetHandle) -> c_int {
    let Some(p) = param(h as *mut c_void) else { return ERR_BAD_HANDLE };
    // SAFETY: out-pointer.
    unsafe { *out = p.props.handle() };
    OK
}

/// The value of a parameter at `time`: keys interpolated linearly, held outside the keyed range.
pub(crate) fn value_at(p: &ParamObj, time: Option<f64>) -> PValue {
    let keys = p.keys.lock();
    if keys.is_empty() || time.is_none() && keys.is_empty() {
        return p.value.lock().clone();
    }
    let t = time.unwrap_or(keys[0].0);
    if t <= keys[0].0 {
        return keys[0].1.clone();
    }
    if t >= keys[keys.len() - 1].0 {
        return keys[keys.len() - 1].1.clone();
    }
    let i = keys.iter().position(|(kt, _)| *kt > t).expect("t is inside the keyed range");
    let (t0, v0) = &keys[i - 1];
    let (t1, v1) = &keys[i];
    match (v0, v1) {
        (PValue::Num(a), PValue::Num(b)) => {
            let u = (t - t0) / (t1 - t0);
            PValue::Num(a.iter().zip(b).map(|(x, y)| x + (y - x) * u).collect())
        }
        _ => v0.clone(),
    }
}

#[no_mangle]
extern "C" fn sg_rust_param_shape(h: *mut c_void, kind: *mut c_int, dims: *mut c_int) -> c_int {
    let Some(p) = param(h) else { return ERR_BAD_HANDLE };
    let (k, d) = shape(&p.kind);
    // SAFETY: out-pointers from the shim.
    unsafe {
        *kind = k;
        *dims = d;
    }
    OK
}

#[no_mangle]
extern "C" fn sg_rust_param_get(h: *mut c_void, has_time: c_int, time: f64, d: *mut f64, i: *mut c_int, s: *mut *const c_char) -> c_int {
    let Some(p) = param(h) else { return ERR_BAD_HANDLE };
    let v = value_at(p, (has_time != 0).then_some(time));
    match v {
        PValue::Num(vals) => {
            for (k, x) in vals.iter().enumerate().take(4) {
                // SAFETY: the shim passes 4-element arrays.
                unsafe {
                    *d.add(k) = *x;
                    *i.add(k) = x.round() as c_int;
                }
            }
            OK
        }
        PValue::Str(text) => {
            // Per calling thread, as a host keeps it: another thread's get must not free it.
            let mut outs = p.string_out.lock();
            let out = outs.entry(std::thread::current().id()).or_default();
            *out = CString::new(text).unwrap_or_default();
            // SAFETY: out-pointer; the string lives in the param until this thread's next get.
            unsafe { *s = out.as_ptr() };
            OK
        }
        PValue::None => ERR_UNKNOWN,
    }
}

#[no_mangle]
extern "C" fn sg_rust_param_set(h: *mut c_void, has_time: c_int, time: f64, d: *const f64, i: *const c_int, s: *const c_char) -> c_int {
    let Some(p) = param(h) else { return ERR_BAD_HANDLE };
    let (kind, dims) = shape(&p.kind);
    let v = match kind {
        // SAFETY: the shim passes 4-element arrays.
        0 => PValue::Num((0..dims as usize).map(|k| f64::from(unsafe { *i.add(k) })).collect()),
        // SAFETY: as above.
        1 => PValue::Num((0..dims as usize).map(|k| unsafe { *d.add(k) }).collect()),
        2 => PValue::Str(cstr(s).unwrap_or_default()),
        _ => return ERR_UNKNOWN,
    };
    let t = (has_time != 0).then_some(time);
    p.plugin_sets.lock().push((t, v.clone()));
    crate::set_value(p, t, v);
    OK
}

#[no_mangle]
extern "C" fn sg_rust_param_derivative(h: *mut c_void, time: f64, d: *mut f64) -> c_int {
    let Some(p) = param(h) else { return ERR_BAD_HANDLE };
    let (PValue::Num(a), PValue::Num(b)) = (value_at(p, Some(time - 0.5)), value_at(p, Some(time + 0.5))) else { return ERR_UNKNOWN };
    for (k, (x, y)) in a.iter().zip(&b).enumerate().take(4) {
        // SAFETY: 4-element array.
        unsafe { *d.add(k) = y - x };
    }
    OK
}

#[no_mangle]
extern "C" fn sg_rust_param_integral(h: *mut c_void, t1: f64, t2: f64, d: *mut f64) -> c_int {
    let Some(p) = param(h) else { return ERR_BAD_HANDLE };
    let steps = 64;
    let dt = (t2 - t1) / f64::from(steps);
    let mut acc = [0.0; 4];
    for k in 0..steps {
        if let PValue::Num(v) = value_at(p, Some(t1 + dt * (f64::from(k) + 0.5))) {
            for (a, x) in acc.iter_mut().zip(&v) {
                *a += x * dt;
            }
        }
    }
    for (k, a) in acc.iter().enumerate() {
        // SAFETY: 4-element array.
        unsafe { *d.add(k) = *a };
    }
    OK
}

unsafe extern "C" fn param_get_num_keys(h: sys::OfxParamHandle, out: *mut c_uint) -> c_int {
    let Some(p) = param(h as *mut c_void) else { return ERR_BAD_HANDLE };
    // SAFETY: out-pointer.
    unsafe { *out = p.keys.lock().len() as c_uint };
    OK
}

unsafe extern "C" fn param_get_key_time(h: sys::OfxParamHandle, nth: c_uint, out: *mut f64) -> c_int {
    let Some(p) = param(h as *mut c_void) else { return ERR_BAD_HANDLE };
    match p.keys.lock().get(nth as usize) {
        // SAFETY: out-pointer.
        Some((t, _)) => unsafe { *out = *t; OK },
        None => ERR_BAD_INDEX,
    }
}

unsafe extern "C" fn param_get_key_index(h: sys::OfxParamHandle, time: f64, dir: c_int, out: *mut c_int) -> c_int {
    let Some(p) = param(h as *mut c_void) else { return ERR_BAD_HANDLE };
    let keys = p.keys.lock();
    let found = match dir {
        0 => keys.iter().position(|(t, _)| *t == time),
        d if d < 0 => keys.iter().rposition(|(t, _)| *t < time),
        _ => keys.iter().position(|(t, _)| *t > time),
    };
    match found {
        // SAFETY: out-pointer.
        Some(i) => unsafe { *out = i as c_int; OK },
        None => FAILED,
    }
}

unsafe extern "C" fn param_delete_key(h: sys::OfxParamHandle, time: f64) -> c_int {
    let Some(p) = param(h as *mut c_void) else { return ERR_BAD_HANDLE };
    let mut keys = p.keys.lock();
    match keys.iter().position(|(t, _)| *t == time) {
        Some(i) => {
            keys.remove(i);
            OK
        }
        None => ERR_BAD_INDEX,
    }
}

unsafe extern "C" fn param_delete_all_keys(h: sys::OfxParamHandle) -> c_int {
    let Some(p) = param(h as *mut c_void) else { return ERR_BAD_HANDLE };
    p.keys.lock().clear();
    OK
}

unsafe extern "C" fn param_copy(to: sys::OfxParamHandle, from: sys::OfxParamHandle, _offset: f64, _range: *const sys::OfxRangeD) -> c_int {
    let (Some(a), Some(b)) = (param(to as *mut c_void), param(from as *mut c_void)) else { return ERR_BAD_HANDLE };
    *a.value.lock() = b.value.lock().clone();
    *a.keys.lock() = b.keys.lock().clone();
    OK
}

unsafe extern "C" fn param_edit_begin(h: sys::OfxParamSetHandle, name: *const c_char) -> c_int {
    let Some(set) = param_set(h) else { return ERR_BAD_HANDLE };
    set.edit_log.lock().push(format!("begin:{}", cstr(name).unwrap_or_default()));
    OK
}

unsafe extern "C" fn param_edit_end(h: sys::OfxParamSetHandle) -> c_int {
    let Some(set) = param_set(h) else { return ERR_BAD_HANDLE };
    set.edit_log.lock().push("end".into());
    OK
}

extern "C" {
    fn sg_param_get_value(p: sys::OfxParamHandle, ...) -> c_int;
    fn sg_param_get_value_at_time(p: sys::OfxParamHandle, t: f64, ...) -> c_int;
    fn sg_param_get_derivative(p: sys::OfxParamHandle, t: f64, ...) -> c_int;
    fn sg_param_get_integral(p: sys::OfxParamHandle, t1: f64, t2: f64, ...) -> c_int;
    fn sg_param_set_value(p: sys::OfxParamHandle, ...) -> c_int;
    fn sg_param_set_value_at_time(p: sys::OfxParamHandle, t: f64, ...) -> c_int;
    fn sg_message(h: *mut c_void, kind: *const c_char, id: *const c_char, fmt: *const c_char, ...) -> c_int;
    fn sg_set_persistent_message(h: *mut c_void, kind: *const c_char, id: *const c_char, fmt: *const c_char, ...) -> c_int;
}

/// The parameter suite.
pub static PARAMETER_SUITE: sys::OfxParameterSuiteV1 = sys::OfxParameterSuiteV1 {
    paramDefine: Some(param_define),
    paramGetHandle: Some(param_get_handle),
    paramSetGetPropertySet: Some(param_set_get_property_set),
    paramGetPropertySet: Some(param_get_property_set),
    paramGetValue: Some(sg_param_get_value),
    paramGetValueAtTime: Some(sg_param_get_value_at_time),
    paramGetDerivative: Some(sg_param_get_derivative),
    paramGetIntegral: Some(sg_param_get_integral),
    paramSetValue: Some(sg_param_set_value),
    paramSetValueAtTime: Some(sg_param_set_value_at_time),
    paramGetNumKeys: Some(param_get_num_keys),
    paramGetKeyTime: Some(param_get_key_time),
    paramGetKeyIndex: Some(param_get_key_index),
    paramDeleteKey: Some(param_delete_key),
    paramDeleteAllKeys: Some(param_delete_all_keys),
    paramCopy: Some(param_copy),
    paramEditBegin: Some(param_edit_begin),
    paramEditEnd: Some(param_edit_end),
};

// ------------------------------------------------------------------ message suites

#[no_mangle]
extern "C" fn sg_rust_message(h: *mut c_void, kind: *const c_char, id: *const c_char, text: *const c_char, persistent: c_int) -> c_int {
    let Some(e) = effect(h as sys::OfxImageEffectHandle) else { return ERR_BAD_HANDLE };
    let m = Message { kind: cstr(kind).unwrap_or_default(), id: cstr(id).unwrap_or_default(), text: cstr(text).unwrap_or_default() };
    if persistent != 0 {
        e.persistent_log.lock().push(m.clone());
        *e.persistent.lock() = Some(m);
    } else {
        e.messages.lock().push(m);
    }
    OK
}

unsafe extern "C" fn clear_persistent_message(h: *mut c_void) -> c_int {
    let Some(e) = effect(h as sys::OfxImageEffectHandle) else { return ERR_BAD_HANDLE };
    *e.persistent.lock() = None;
    OK
}

/// Message suite v1.
pub static MESSAGE_SUITE_V1: sys::OfxMessageSuiteV1 = sys::OfxMessageSuiteV1 { message: Some(sg_message) };
/// Message suite v2.
pub static MESSAGE_SUITE_V2: sys::OfxMessageSuiteV2 = sys::OfxMessageSuiteV2 {
    message: Some(sg_message),
    setPersistentMessage: Some(sg_set_persistent_message),
    clearPersistentMessage: Some(clear_persistent_message),
};

// ------------------------------------------------------------------ memory suite

unsafe extern "C" fn memory_alloc(_h: *mut c_void, n: usize, out: *mut *mut c_void) -> c_int {
    // A length header in front of the block lets memoryFree rebuild the allocation.
    let Ok(layout) = std::alloc::Layout::from_size_align(n + 16, 16) else { return ERR_MEMORY };
    // SAFETY: non-zero size.
    let p = unsafe { std::alloc::alloc(layout) };
    if p.is_null() {
        return ERR_MEMORY;
    }
    // SAFETY: the block has room for the header.
    unsafe {
        (p as *mut usize).write(n);
        *out = p.add(16) as *mut c_void;
    }
    OK
}

unsafe extern "C" fn memory_free(p: *mut c_void) -> c_int {
    if p.is_null() {
        return ERR_BAD_HANDLE;
    }
    // SAFETY: `p` came from memory_alloc, 16 bytes past the header.
    unsafe {
        let base = (p as *mut u8).sub(16);
        let n = (base as *const usize).read();
        std::alloc::dealloc(base, std::alloc::Layout::from_size_align_unchecked(n + 16, 16));
    }
    OK
}

/// Memory suite.
pub static MEMORY_SUITE: sys::OfxMemorySuiteV1 = sys::OfxMemorySuiteV1 { memoryAlloc: Some(memory_alloc), memoryFree: Some(memory_free) };

// ------------------------------------------------------------------ multithread suite

thread_local! {
    static THREAD_INDEX: Cell<Option<u32>> = const { Cell::new(None) };
}

pub(crate) static THREADS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(4);

unsafe extern "C" fn multi_thread(f: sys::OfxThreadFunctionV1, n: c_uint, arg: *mut c_void) -> c_int {
    let Some(f) = f else { return ERR_BAD_HANDLE };
    let arg = arg as usize;
    std::thread::scope(|s| {
        let workers: Vec<_> = (0..n)
            .map(|i| {
                s.spawn(move || {
                    THREAD_INDEX.with(|t| t.set(Some(i)));
                    // SAFETY: the plugin's thread function with its own argument.
                    unsafe { f(i, n, arg as *mut c_void) };
                })
            })
            .collect();
        // Joined one by one (pthread_join), not only by the scope's end: ThreadSanitizer sees
        // the join, so it knows the workers' writes happen before the caller reads them.
        for w in workers {
            let _ = w.join();
        }
    });
    OK
}

unsafe extern "C" fn multi_thread_num_cpus(out: *mut c_uint) -> c_int {
    // SAFETY: out-pointer.
    unsafe { *out = THREADS.load(Ordering::SeqCst) };
    OK
}

unsafe extern "C" fn multi_thread_index(out: *mut c_uint) -> c_int {
    // SAFETY: out-pointer.
    unsafe { *out = THREAD_INDEX.with(|t| t.get()).unwrap_or(0) };
    OK
}

unsafe extern "C" fn multi_thread_is_spawned() -> c_int {
    i32::from(THREAD_INDEX.with(|t| t.get()).is_some())
}

type RawMutex = parking_lot::RawMutex;

unsafe extern "C" fn mutex_create(out: *mut sys::OfxMutexHandle, _count: c_int) -> c_int {
    use lock_api::RawMutex as _;
    let m = Box::new(RawMutex::INIT);
    // SAFETY: out-pointer.
    unsafe { *out = Box::into_raw(m) as sys::OfxMutexHandle };
    OK
}

unsafe extern "C" fn mutex_destroy(m: sys::OfxMutexHandle) -> c_int {
    // SAFETY: handle from mutex_create, destroyed once.
    drop(unsafe { Box::from_raw(m as *mut RawMutex) });
    OK
}

unsafe extern "C" fn mutex_lock(m: sys::OfxMutexHandle) -> c_int {
    use lock_api::RawMutex as _;
    // SAFETY: live mutex.
    unsafe { &*(m as *const RawMutex) }.lock();
    OK
}

unsafe extern "C" fn mutex_unlock(m: sys::OfxMutexHandle) -> c_int {
    use lock_api::RawMutex as _;
    // SAFETY: live mutex held by this thread.
    unsafe { (*(m as *const RawMutex)).unlock() };
    OK
}

unsafe extern "C" fn mutex_try_lock(m: sys::OfxMutexHandle) -> c_int {
    use lock_api::RawMutex as _;
    // SAFETY: live mutex.
    if unsafe { &*(m as *const RawMutex) }.try_lock() {
        OK
    } else {
        FAILED
    }
}

/// Multithread suite.
pub static MULTI_THREAD_SUITE: sys::OfxMultiThreadSuiteV1 = sys::OfxMultiThreadSuiteV1 {
    multiThread: Some(multi_thread),
    multiThreadNumCPUs: Some(multi_thread_num_cpus),
    multiThreadIndex: Some(multi_thread_index),
    multiThreadIsSpawnedThread: Some(multi_thread_is_spawned),
    mutexCreate: Some(mutex_create),
    mutexDestroy: Some(mutex_destroy),
    mutexLock: Some(mutex_lock),
    mutexUnLock: Some(mutex_unlock),
    mutexTryLock: Some(mutex_try_lock),
};

// ------------------------------------------------------------------ interact suite

unsafe extern "C" fn interact_swap_buffers(_h: sys::OfxInteractHandle) -> c_int {
    OK
}

unsafe extern "C" fn interact_redraw(h: sys::OfxInteractHandle) -> c_int {
    // SAFETY: interact handles point at InteractObj.
    match unsafe { (h as *const InteractObj).as_ref() } {
        Some(i) => {
            i.redraws.fetch_add(1, Ordering::SeqCst);
            OK
        }
        None => ERR_BAD_HANDLE,
    }
}

unsafe extern "C" fn interact_get_property_set(h: sys::OfxInteractHandle, out: *mut sys::OfxPropertySetHandle) -> c_int {
    // SAFETY: interact handles point at InteractObj.
    match unsafe { (h as *const InteractObj).as_ref() } {
        // SAFETY: out-pointer.
        Some(i) => unsafe { *out = i.props.handle(); OK },
        None => ERR_BAD_HANDLE,
    }
}

/// Interact suite.
pub static INTERACT_SUITE: sys::OfxInteractSuiteV1 = sys::OfxInteractSuiteV1 {
    interactSwapBuffers: Some(interact_swap_buffers),
    interactRedraw: Some(interact_redraw),
    interactGetPropertySet: Some(interact_get_property_set),
};

// ------------------------------------------------------------------ fetchSuite

pub(crate) unsafe extern "C" fn fetch_suite(host: sys::OfxPropertySetHandle, name: *const c_char, version: c_int) -> *const c_void {
    // SAFETY: the host handle is the HostObj's property set, its first field.
    let Some(h) = (unsafe { (host as *const HostObj).as_ref() }) else { return std::ptr::null() };
    let Some(name) = cstr(name) else { return std::ptr::null() };
    if h.missing.lock().contains(&format!("{name}:{version}")) {
        return std::ptr::null();
    }
    let p: *const c_void = match (name.as_str(), version) {
        ("OfxPropertySuite", 1) => &PROPERTY_SUITE as *const _ as _,
        ("OfxImageEffectSuite", 1) => &IMAGE_EFFECT_SUITE as *const _ as _,
        ("OfxParameterSuite", 1) => &PARAMETER_SUITE as *const _ as _,
        ("OfxMemorySuite", 1) => &MEMORY_SUITE as *const _ as _,
        ("OfxMultiThreadSuite", 1) => &MULTI_THREAD_SUITE as *const _ as _,
        ("OfxMessageSuite", 1) => &MESSAGE_SUITE_V1 as *const _ as _,
        ("OfxMessageSuite", 2) => &MESSAGE_SUITE_V2 as *const _ as _,
        ("OfxInteractSuite", 1) => &INTERACT_SUITE as *const _ as _,
        ("OfxDrawSuite", 1) => &DRAW_SUITE as *const _ as _,
        _ => std::ptr::null(),
    };
    p
}


// ------------------------------------------------------------------ draw suite (recording)

/// One recorded draw call.
#[derive(Debug, Clone, PartialEq)]
pub enum DrawCall {
    /// setColour
    Colour([f32; 4]),
    /// draw(primitive, points)
    Draw(u32, Vec<[f64; 2]>),
}

/// A draw context that records what the plugin paints.
#[derive(Debug, Default)]
pub struct Recorder {
    /// The calls, in order.
    pub calls: parking_lot::Mutex<Vec<DrawCall>>,
}

unsafe extern "C" fn draw_get_colour(_c: sys::OfxDrawContextHandle, _s: sys::OfxStandardColour, out: *mut sys::OfxRGBAColourF) -> c_int {
    // SAFETY: out-pointer.
    unsafe { *out = sys::OfxRGBAColourF { r: 1.0, g: 1.0, b: 1.0, a: 1.0 } };
    OK
}

unsafe extern "C" fn draw_set_colour(c: sys::OfxDrawContextHandle, colour: *const sys::OfxRGBAColourF) -> c_int {
    // SAFETY: the context is a Recorder; the colour a live struct.
    let (Some(r), Some(col)) = (unsafe { (c as *const Recorder).as_ref() }, unsafe { colour.as_ref() }) else { return ERR_BAD_HANDLE };
    r.calls.lock().push(DrawCall::Colour([col.r, col.g, col.b, col.a]));
    OK
}

unsafe extern "C" fn draw_set_line_width(_c: sys::OfxDrawContextHandle, _w: f32) -> c_int {
    OK
}

unsafe extern "C" fn draw_set_line_stipple(_c: sys::OfxDrawContextHandle, _p: sys::OfxDrawLineStipplePattern) -> c_int {
    OK
}

unsafe extern "C" fn draw_draw(c: sys::OfxDrawContextHandle, prim: sys::OfxDrawPrimitive, pts: *const sys::OfxPointD, n: c_int) -> c_int {
    // SAFETY: the context is a Recorder; `pts` has `n` points.
    let Some(r) = (unsafe { (c as *const Recorder).as_ref() }) else { return ERR_BAD_HANDLE };
    let v = (0..n.max(0) as usize).map(|i| unsafe { let p = *pts.add(i); [p.x, p.y] }).collect();
    r.calls.lock().push(DrawCall::Draw(prim, v));
    OK
}

unsafe extern "C" fn draw_text(_c: sys::OfxDrawContextHandle, _t: *const c_char, _p: *const sys::OfxPointD, _a: c_int) -> c_int {
    OK
}

/// The recording draw suite.
pub static DRAW_SUITE: sys::OfxDrawSuiteV1 = sys::OfxDrawSuiteV1 {
    getColour: Some(draw_get_colour),
    setColour: Some(draw_set_colour),
    setLineWidth: Some(draw_set_line_width),
    setLineStipple: Some(draw_set_line_stipple),
    draw: Some(draw_draw),
    drawText: Some(draw_text),
};
