//! Parameters over OfxParameterSuiteV1: definition in describe, typed values at a time in actions.
//!
//! The suite's get/set functions are C-variadic; calling them from Rust is sound when the argument
//! types match the parameter type, which [`Param`] guarantees by checking [`ParamKind`] first.
//!
//! Spec: <https://openfx.readthedocs.io/en/main/Reference/ofxParameterSuite.html>

use crate::effect::cstring;
use crate::names;
use crate::property::PropertySet;
use crate::status::{Result, Status};
use crate::suites::Suites;
use crate::sys;
use std::ffi::{c_char, c_int, c_uint, CStr};

/// The parameter types SpriteGraph uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamKind {
    /// kOfxParamTypeInteger
    Integer,
    /// kOfxParamTypeDouble
    Double,
    /// kOfxParamTypeBoolean
    Boolean,
    /// kOfxParamTypeChoice
    Choice,
    /// kOfxParamTypeString
    String,
    /// kOfxParamTypeDouble2D
    Double2D,
    /// kOfxParamTypePushButton
    PushButton,
    /// kOfxParamTypeGroup
    Group,
    /// kOfxParamTypePage
    Page,
}

impl ParamKind {
    /// The OpenFX type name.
    #[must_use]
    pub fn name(self) -> &'static CStr {
        match self {
            ParamKind::Integer => names::PARAM_TYPE_INTEGER,
            ParamKind::Double => names::PARAM_TYPE_DOUBLE,
            ParamKind::Boolean => names::PARAM_TYPE_BOOLEAN,
            ParamKind::Choice => names::PARAM_TYPE_CHOICE,
            ParamKind::String => names::PARAM_TYPE_STRING,
            ParamKind::Double2D => names::PARAM_TYPE_DOUBLE_2D,
            ParamKind::PushButton => names::PARAM_TYPE_PUSH_BUTTON,
            ParamKind::Group => names::PARAM_TYPE_GROUP,
            ParamKind::Page => names::PARAM_TYPE_PAGE,
        }
    }

    /// Parses an OpenFX type name.
    #[must_use]
    pub fn parse(s: &str) -> Option<ParamKind> {
        [
            ParamKind::Integer,
            ParamKind::Double,
            ParamKind::Boolean,
            ParamKind::Choice,
            ParamKind::String,
            ParamKind::Double2D,
            ParamKind::PushButton,
            ParamKind::Group,
            ParamKind::Page,
        ]
        .into_iter()
        .find(|k| k.name().to_str().unwrap_or_default() == s)
    }
}

/// A parameter set (of a descriptor or an instance).
#[derive(Debug, Clone, Copy)]
pub struct ParamSet {
    handle: sys::OfxParamSetHandle,
    suites: &'static Suites,
}

impl ParamSet {
    /// Wraps a raw handle.
    #[must_use]
    pub fn new(handle: sys::OfxParamSetHandle, suites: &'static Suites) -> Self {
        ParamSet { handle, suites }
    }

    /// Defines a parameter and returns its descriptor properties.
    pub fn define(&self, kind: ParamKind, name: &CStr) -> Result<PropertySet> {
        let f = self.suites.parameter.paramDefine.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut props: sys::OfxPropertySetHandle = std::ptr::null_mut();
        // SAFETY: host function on a host handle; names are NUL-terminated and outlive the plugin
        // (they are 'static constants or strings kept in the plugin's shared state).
        Status(unsafe { f(self.handle, kind.name().as_ptr(), name.as_ptr(), &mut props) }).ok()?;
        Ok(PropertySet::new(props, self.suites.property))
    }

    /// Looks up an instance parameter by name and checks its type.
    pub fn get(&self, name: &CStr) -> Result<Param> {
        let f = self.suites.parameter.paramGetHandle.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut handle: sys::OfxParamHandle = std::ptr::null_mut();
        let mut props: sys::OfxPropertySetHandle = std::ptr::null_mut();
        // SAFETY: as above.
        Status(unsafe { f(self.handle, name.as_ptr(), &mut handle, &mut props) }).ok()?;
        if handle.is_null() {
            return Err(Status::ERR_BAD_HANDLE);
        }
        let props = PropertySet::new(props, self.suites.property);
        let kind = props
            .get_string(names::PARAM_PROP_TYPE, 0)
            .ok()
            .and_then(|s| ParamKind::parse(&s))
            .ok_or(Status::ERR_UNKNOWN)?;
        Ok(Param { handle, kind, props, set: *self })
    }

    /// Opens an undo block (paramEditBegin); pair with [`ParamSet::edit_end`].
    pub fn edit_begin(&self, label: &str) -> Result<()> {
        let f = self.suites.parameter.paramEditBegin.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let label = cstring(label)?;
        // SAFETY: host function on a host handle.
        Status(unsafe { f(self.handle, label.as_ptr()) }).ok()
    }

    /// Closes the undo block.
    pub fn edit_end(&self) -> Result<()> {
        let f = self.suites.parameter.paramEditEnd.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        // SAFETY: host function on a host handle.
        Status(unsafe { f(self.handle) }).ok()
    }

    /// The parameter set's own properties (page order lives here).
    pub fn properties(&self) -> Result<PropertySet> {
        let f = self.suites.parameter.paramSetGetPropertySet.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut props: sys::OfxPropertySetHandle = std::ptr::null_mut();
        // SAFETY: as above.
        Status(unsafe { f(self.handle, &mut props) }).ok()?;
        Ok(PropertySet::new(props, self.suites.property))
    }
}

/// An instance parameter, its checked type and its properties.
#[derive(Debug, Clone, Copy)]
pub struct Param {
    handle: sys::OfxParamHandle,
    kind: ParamKind,
    props: PropertySet,
    set: ParamSet,
}

impl Param {
    /// The parameter's type.
    #[must_use]
    pub fn kind(&self) -> ParamKind {
        self.kind
    }

    /// The parameter's properties.
    #[must_use]
    pub fn properties(&self) -> PropertySet {
        self.props
    }

    fn expect(&self, kinds: &[ParamKind]) -> Result<()> {
        if kinds.contains(&self.kind) {
            Ok(())
        } else {
            Err(Status::ERR_BAD_HANDLE)
        }
    }

    fn suite(&self) -> &'static sys::OfxParameterSuiteV1 {
        self.set.suites.parameter
    }

    /// A Double param's value at `time`.
    pub fn double_at(&self, time: f64) -> Result<f64> {
        self.expect(&[ParamKind::Double])?;
        let f = self.suite().paramGetValueAtTime.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut v: f64 = 0.0;
        // SAFETY: a Double param takes one `double*` vararg.
        Status(unsafe { f(self.handle, time, &mut v as *mut f64) }).ok()?;
        Ok(v)
    }

    /// A Double2D param's value at `time`.
    pub fn double2_at(&self, time: f64) -> Result<[f64; 2]> {
        self.expect(&[ParamKind::Double2D])?;
        let f = self.suite().paramGetValueAtTime.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let (mut x, mut y) = (0.0f64, 0.0f64);
        // SAFETY: a Double2D param takes two `double*` varargs.
        Status(unsafe { f(self.handle, time, &mut x as *mut f64, &mut y as *mut f64) }).ok()?;
        Ok([x, y])
    }

    /// An Integer, Boolean or Choice param's value at `time`.
    pub fn int_at(&self, time: f64) -> Result<i32> {
        self.expect(&[ParamKind::Integer, ParamKind::Boolean, ParamKind::Choice])?;
        let f = self.suite().paramGetValueAtTime.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut v: c_int = 0;
        // SAFETY: Integer, Boolean and Choice params take one `int*` vararg.
        Status(unsafe { f(self.handle, time, &mut v as *mut c_int) }).ok()?;
        Ok(v)
    }

    /// A Boolean param's value at `time`.
    pub fn bool_at(&self, time: f64) -> Result<bool> {
        self.expect(&[ParamKind::Boolean])?;
        self.int_at(time).map(|v| v != 0)
    }

    /// A String param's value at `time`, copied out.
    pub fn string_at(&self, time: f64) -> Result<String> {
        self.expect(&[ParamKind::String])?;
        let f = self.suite().paramGetValueAtTime.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut v: *const c_char = std::ptr::null();
        // SAFETY: a String param takes one `char**` vararg; the host keeps the string alive until
        // the next call on this param, and we copy it at once.
        Status(unsafe { f(self.handle, time, &mut v as *mut *const c_char) }).ok()?;
        if v.is_null() {
            return Ok(String::new());
        }
        // SAFETY: non-null NUL-terminated host string.
        Ok(unsafe { CStr::from_ptr(v) }.to_string_lossy().into_owned())
    }

    /// Sets a Double2D value at `time` as a keyframe (paramSetValueAtTime).
    pub fn set_double2_at(&self, time: f64, v: [f64; 2]) -> Result<()> {
        self.expect(&[ParamKind::Double2D])?;
        let f = self.suite().paramSetValueAtTime.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        // SAFETY: a Double2D param takes two `double` varargs.
        Status(unsafe { f(self.handle, time, v[0], v[1]) }).ok()
    }

    /// Sets an Integer, Boolean or Choice value (not keyed).
    pub fn set_int(&self, v: i32) -> Result<()> {
        self.expect(&[ParamKind::Integer, ParamKind::Boolean, ParamKind::Choice])?;
        let f = self.suite().paramSetValue.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        // SAFETY: these params take one `int` vararg.
        Status(unsafe { f(self.handle, v as c_int) }).ok()
    }

    /// Sets a String value (not keyed).
    pub fn set_string(&self, v: &str) -> Result<()> {
        self.expect(&[ParamKind::String])?;
        let f = self.suite().paramSetValue.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let v = cstring(v)?;
        // SAFETY: a String param takes one `char*` vararg, copied by the host.
        Status(unsafe { f(self.handle, v.as_ptr()) }).ok()
    }

    /// The number of keyframes.
    pub fn num_keys(&self) -> Result<u32> {
        let f = self.suite().paramGetNumKeys.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut n: c_uint = 0;
        // SAFETY: host function on a host handle.
        Status(unsafe { f(self.handle, &mut n) }).ok()?;
        Ok(n)
    }

    /// The time of the `nth` keyframe.
    pub fn key_time(&self, nth: u32) -> Result<f64> {
        let f = self.suite().paramGetKeyTime.ok_or(Status::ERR_MISSING_HOST_FEATURE)?;
        let mut t = 0.0;
        // SAFETY: host function on a host handle.
        Status(unsafe { f(self.handle, nth, &mut t) }).ok()?;
        Ok(t)
    }

    /// Shows or hides the parameter (kOfxParamPropSecret).
    pub fn set_secret(&self, secret: bool) -> Result<()> {
        self.props.set_bool(names::PARAM_PROP_SECRET, secret)
    }
}
