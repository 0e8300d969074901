//! Property sets as the host keeps them, and the property suite over them.

use ofx::sys;
use parking_lot::Mutex;
use std::collections::HashMap;
use std::ffi::{c_char, c_int, c_void, CStr, CString};

/// A property value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// int
    Int(i32),
    /// double
    Double(f64),
    /// string
    Str(CString),
    /// pointer
    Ptr(usize),
}

impl Value {
    /// As a Rust string, if a string.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => s.to_str().ok(),
            _ => None,
        }
    }
}

/// A property set. Always the first field of the `#[repr(C)]` objects whose handles are property
/// set handles, so a handle can be cast back to its owner.
#[derive(Debug, Default)]
pub struct PropSet {
    props: Mutex<HashMap<String, Vec<Value>>>,
}

impl PropSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// The raw handle.
    pub fn handle(&self) -> sys::OfxPropertySetHandle {
        self as *const PropSet as sys::OfxPropertySetHandle
    }

    /// Sets every value of a property.
    pub fn set(&self, name: &str, values: Vec<Value>) {
        self.props.lock().insert(name.to_string(), values);
    }

    /// Sets a single string.
    pub fn set_str(&self, name: &str, v: &str) {
        self.set(name, vec![Value::Str(CString::new(v).expect("no NUL"))]);
    }

    /// Sets ints.
    pub fn set_ints(&self, name: &str, v: &[i32]) {
        self.set(name, v.iter().map(|x| Value::Int(*x)).collect());
    }

    /// Sets doubles.
    pub fn set_doubles(&self, name: &str, v: &[f64]) {
        self.set(name, v.iter().map(|x| Value::Double(*x)).collect());
    }

    /// Every value of a property.
    pub fn get(&self, name: &str) -> Option<Vec<Value>> {
        self.props.lock().get(name).cloned()
    }

    /// The first string of a property.
    pub fn get_str(&self, name: &str) -> Option<String> {
        self.get(name)?.first()?.as_str().map(str::to_string)
    }

    /// Every string of a property.
    pub fn get_strs(&self, name: &str) -> Vec<String> {
        self.get(name).unwrap_or_default().iter().filter_map(|v| v.as_str().map(str::to_string)).collect()
    }

    /// The int at `i`.
    pub fn get_int(&self, name: &str, i: usize) -> Option<i32> {
        match self.get(name)?.get(i)? {
            Value::Int(v) => Some(*v),
            _ => None,
        }
    }

    /// The double at `i`.
    pub fn get_double(&self, name: &str, i: usize) -> Option<f64> {
        match self.get(name)?.get(i)? {
            Value::Double(v) => Some(*v),
            Value::Int(v) => Some(f64::from(*v)),
            _ => None,
        }
    }

    /// All doubles.
    pub fn get_doubles(&self, name: &str) -> Vec<f64> {
        self.get(name).unwrap_or_default().iter().filter_map(|v| if let Value::Double(d) = v { Some(*d) } else { None }).collect()
    }

    /// The pointer at 0.
    pub fn get_ptr(&self, name: &str) -> Option<usize> {
        match self.get(name)?.first()? {
            Value::Ptr(p) => Some(*p),
            _ => None,
        }
    }

    /// Copies every property of `other` in.
    pub fn copy_from(&self, other: &PropSet) {
        let src = other.props.lock().clone();
        self.props.lock().extend(src);
    }

    /// Names of all properties.
    pub fn names(&self) -> Vec<String> {
        self.props.lock().keys().cloned().collect()
    }
}

const OK: c_int = 0;
const ERR_BAD_HANDLE: c_int = 9;
const ERR_BAD_INDEX: c_int = 10;
const ERR_UNKNOWN: c_int = 3;
const ERR_VALUE: c_int = 11;

/// # Safety
/// `h` is a handle this host made.
unsafe fn set_of<'a>(h: sys::OfxPropertySetHandle) -> Option<&'a PropSet> {
    // SAFETY: every property handle this host gives out points at a live PropSet.
    unsafe { (h as *const PropSet).as_ref() }
}

/// # Safety
/// `p` is NUL-terminated.
unsafe fn name_of(p: *const c_char) -> Option<String> {
    if p.is_null() {
        return None;
    }
    // SAFETY: callers pass NUL-terminated names.
    Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

unsafe fn set_one(h: sys::OfxPropertySetHandle, p: *const c_char, index: c_int, v: Value) -> c_int {
    // SAFETY: forwarded from the suite entry point.
    let (Some(set), Some(name)) = (unsafe { set_of(h) }, unsafe { name_of(p) }) else { return ERR_BAD_HANDLE };
    if index < 0 {
        return ERR_BAD_INDEX;
    }
    let mut props = set.props.lock();
    let vals = props.entry(name).or_default();
    let i = index as usize;
    if vals.len() <= i {
        let fill = match &v {
            Value::Int(_) => Value::Int(0),
            Value::Double(_) => Value::Double(0.0),
            Value::Str(_) => Value::Str(CString::default()),
            Value::Ptr(_) => Value::Ptr(0),
        };
        vals.resize(i + 1, fill);
    }
    vals[i] = v;
    OK
}

unsafe fn get_one(h: sys::OfxPropertySetHandle, p: *const c_char, index: c_int) -> Result<Value, c_int> {
    // SAFETY: forwarded from the suite entry point.
    let (Some(set), Some(name)) = (unsafe { set_of(h) }, unsafe { name_of(p) }) else { return Err(ERR_BAD_HANDLE) };
    let props = set.props.lock();
    let vals = props.get(&name).ok_or(ERR_UNKNOWN)?;
    vals.get(usize::try_from(index).map_err(|_| ERR_BAD_INDEX)?).cloned().ok_or(ERR_BAD_INDEX)
}

unsafe extern "C" fn prop_set_pointer(h: sys::OfxPropertySetHandle, p: *const c_char, i: c_int, v: *mut c_void) -> c_int {
    unsafe { set_one(h, p, i, Value::Ptr(v as usize)) }
}
unsafe extern "C" fn prop_set_string(h: sys::OfxPropertySetHandle, p: *const c_char, i: c_int, v: *const c_char) -> c_int {
    if v.is_null() {
        return ERR_VALUE;
    }
    // SAFETY: plugin passes a NUL-terminated string.
    let s = unsafe { CStr::from_ptr(v) }.to_owned();
    unsafe { set_one(h, p, i, Value::Str(s)) }
}
unsafe extern "C" fn prop_set_double(h: sys::OfxPropertySetHandle, p: *const c_char, i: c_int, v: f64) -> c_int {
    unsafe { set_one(h, p, i, Value::Double(v)) }
}
unsafe extern "C" fn prop_set_int(h: sys::OfxPropertySetHandle, p: *const c_char, i: c_int, v: c_int) -> c_int {
    unsafe { set_one(h, p, i, Value::Int(v)) }
}
unsafe extern "C" fn prop_set_pointer_n(h: sys::OfxPropertySetHandle, p: *const c_char, n: c_int, v: *const *mut c_void) -> c_int {
    for k in 0..n.max(0) {
        // SAFETY: `v` has `n` entries.
        let st = unsafe { set_one(h, p, k, Value::Ptr(*v.add(k as usize) as usize)) };
        if st != OK {
            return st;
        }
    }
    OK
}
unsafe extern "C" fn prop_set_string_n(h: sys::OfxPropertySetHandle, p: *const c_char, n: c_int, v: *const *const c_char) -> c_int {
    for k in 0..n.max(0) {
        // SAFETY: `v` has `n` entries.
        let st = unsafe { prop_set_string(h, p, k, *v.add(k as usize)) };
        if st != OK {
            return st;
        }
    }
    OK
}
unsafe extern "C" fn prop_set_double_n(h: sys::OfxPropertySetHandle, p: *const c_char, n: c_int, v: *const f64) -> c_int {
    for k in 0..n.max(0) {
        // SAFETY: `v` has `n` entries.
        let st = unsafe { set_one(h, p, k, Value::Double(*v.add(k as usize))) };
        if st != OK {
            return st;
        }
    }
    OK
}
unsafe extern "C" fn prop_set_int_n(h: sys::OfxPropertySetHandle, p: *const c_char, n: c_int, v: *const c_int) -> c_int {
    for k in 0..n.max(0) {
        // SAFETY: `v` has `n` entries.
        let st = unsafe { set_one(h, p, k, Value::Int(*v.add(k as usize))) };
        if st != OK {
            return st;
        }
    }
    OK
}
unsafe extern "C" fn prop_get_pointer(h: sys::OfxPropertySetHandle, p: *const c_char, i: c_int, out: *mut *mut c_void) -> c_int {
    match unsafe { get_one(h, p, i) } {
        // SAFETY: `out` is the plugin's out-pointer.
        Ok(Value::Ptr(v)) => unsafe { *out = v as *mut c_void; OK },
        Ok(_) => ERR_VALUE,
        Err(e) => e,
    }
}
unsafe extern "C" fn prop_get_string(h: sys::OfxPropertySetHandle, p: *const c_char, i: c_int, out: *mut *mut c_char) -> c_int {
    // SAFETY: forwarded.
    let (Some(set), Some(name)) = (unsafe { set_of(h) }, unsafe { name_of(p) }) else { return ERR_BAD_HANDLE };
    let props = set.props.lock();
    let Some(vals) = props.get(&name) else { return ERR_UNKNOWN };
    match vals.get(i.max(0) as usize) {
        // The pointer stays valid while the property is not overwritten, as hosts promise.
        // SAFETY: `out` is the plugin's out-pointer.
        Some(Value::Str(s)) => unsafe { *out = s.as_ptr() as *mut c_char; OK },
        Some(_) => ERR_VALUE,
        None => ERR_BAD_INDEX,
    }
}
unsafe extern "C" fn prop_get_double(h: sys::OfxPropertySetHandle, p: *const c_char, i: c_int, out: *mut f64) -> c_int {
    match unsafe { get_one(h, p, i) } {
        // SAFETY: out-pointer.
        Ok(Value::Double(v)) => unsafe { *out = v; OK },
        Ok(_) => ERR_VALUE,
        Err(e) => e,
    }
}
unsafe extern "C" fn prop_get_int(h: sys::OfxPropertySetHandle, p: *const c_char, i: c_int, out: *mut c_int) -> c_int {
    match unsafe { get_one(h, p, i) } {
        // SAFETY: out-pointer.
        Ok(Value::Int(v)) => unsafe { *out = v; OK },
        Ok(_) => ERR_VALUE,
        Err(e) => e,
    }
}
unsafe extern "C" fn prop_get_pointer_n(h: sys::OfxPropertySetHandle, p: *const c_char, n: c_int, out: *mut *mut c_void) -> c_int {
    for k in 0..n.max(0) {
        // SAFETY: `out` has `n` slots.
        let st = unsafe { prop_get_pointer(h, p, k, out.add(k as usize)) };
        if st != OK {
            return st;
        }
    }
    OK
}
unsafe extern "C" fn prop_get_string_n(h: sys::OfxPropertySetHandle, p: *const c_char, n: c_int, out: *mut *mut c_char) -> c_int {
    for k in 0..n.max(0) {
        // SAFETY: `out` has `n` slots.
        let st = unsafe { prop_get_string(h, p, k, out.add(k as usize)) };
        if st != OK {
            return st;
        }
    }
    OK
}
unsafe extern "C" fn prop_get_double_n(h: sys::OfxPropertySetHandle, p: *const c_char, n: c_int, out: *mut f64) -> c_int {
    for k in 0..n.max(0) {
        // SAFETY: `out` has `n` slots.
        let st = unsafe { prop_get_double(h, p, k, out.add(k as usize)) };
        if st != OK {
            return st;
        }
    }
    OK
}
unsafe extern "C" fn prop_get_int_n(h: sys::OfxPropertySetHandle, p: *const c_char, n: c_int, out: *mut c_int) -> c_int {
    for k in 0..n.max(0) {
        // SAFETY: `out` has `n` slots.
        let st = unsafe { prop_get_int(h, p, k, out.add(k as usize)) };
        if st != OK {
            return st;
        }
    }
    OK
}
unsafe extern "C" fn prop_reset(h: sys::OfxPropertySetHandle, p: *const c_char) -> c_int {
    // SAFETY: forwarded.
    let (Some(set), Some(name)) = (unsafe { set_of(h) }, unsafe { name_of(p) }) else { return ERR_BAD_HANDLE };
    set.props.lock().remove(&name);
    OK
}
unsafe extern "C" fn prop_get_dimension(h: sys::OfxPropertySetHandle, p: *const c_char, out: *mut c_int) -> c_int {
    // SAFETY: forwarded.
    let (Some(set), Some(name)) = (unsafe { set_of(h) }, unsafe { name_of(p) }) else { return ERR_BAD_HANDLE };
    match set.props.lock().get(&name) {
        // SAFETY: out-pointer.
        Some(v) => unsafe { *out = v.len() as c_int; OK },
        None => ERR_UNKNOWN,
    }
}

/// The property suite.
pub static PROPERTY_SUITE: sys::OfxPropertySuiteV1 = sys::OfxPropertySuiteV1 {
    propSetPointer: Some(prop_set_pointer),
    propSetString: Some(prop_set_string),
    propSetDouble: Some(prop_set_double),
    propSetInt: Some(prop_set_int),
    propSetPointerN: Some(prop_set_pointer_n),
    propSetStringN: Some(prop_set_string_n),
    propSetDoubleN: Some(prop_set_double_n),
    propSetIntN: Some(prop_set_int_n),
    propGetPointer: Some(prop_get_pointer),
    propGetString: Some(prop_get_string),
    propGetDouble: Some(prop_get_double),
    propGetInt: Some(prop_get_int),
    propGetPointerN: Some(prop_get_pointer_n),
    propGetStringN: Some(prop_get_string_n),
    propGetDoubleN: Some(prop_get_double_n),
    propGetIntN: Some(prop_get_int_n),
    propReset: Some(prop_reset),
    propGetDimension: Some(prop_get_dimension),
};
