//! Per-instance state: parameter handles fetched once in CreateInstance, and the graph cache.
//!
//! Graphs are cached twice, as gyroflow does for its stabilisation managers: each instance keeps
//! the graph it uses, and a small plugin-wide LRU shares a graph between instances that name the
//! same file. The key holds the path and the file's identity (device, inode, size, modification
//! time), so a rebuilt file is picked up; `reload` forces a fresh read. A miss is opened outside
//! every lock and inserted afterwards: a rare double open beats holding a lock during I/O. A cached
//! graph carries its adjacency, built once when the file is read, for every solve and redraw.
//!
//! The host's instance-data property holds a number, not a pointer: the instance lives in
//! [`INSTANCES`] behind an `Arc`, and each action takes its own reference. A render still running
//! when the host destroys the instance (a host bug, but one seen under stress) finishes on its own
//! reference; an action that starts afterwards finds no instance (kOfxStatErrBadHandle) instead of
//! freed memory.

use super::{clear_error, show_error};
use crate::core::colour::ColourMode;
use crate::core::composite::Placement;
use crate::core::format::GraphFile;
use crate::core::params as p;
use crate::core::traversal::{Adjacency, Path, Start};
use lru::LruCache;
use ofx::plugin::ActionArgs;
use ofx::{names, Param, Result, Status};

use parking_lot::Mutex;
use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, LazyLock};

/// Live instances by the number stored as the host's instance data (never 0, never reused).
static INSTANCES: LazyLock<Mutex<HashMap<usize, Arc<Instance>>>> = LazyLock::new(|| Mutex::new(HashMap::new()));
static NEXT_INSTANCE: AtomicUsize = AtomicUsize::new(1);

/// Identity of a graph file on disk.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) struct GraphKey {
    path: PathBuf,
    dev: u64,
    ino: u64,
    len: u64,
    mtime_ns: i128,
}

impl GraphKey {
    fn of(path: &str) -> std::io::Result<GraphKey> {
        use std::os::unix::fs::MetadataExt;
        let m = std::fs::metadata(path)?;
        Ok(GraphKey {
            path: PathBuf::from(path),
            dev: m.dev(),
            ino: m.ino(),
            len: m.len(),
            mtime_ns: i128::from(m.mtime()) * 1_000_000_000 + i128::from(m.mtime_nsec()),
        })
    }
}

const SHARED_CAPACITY: usize = 4;
static SHARED: LazyLock<Mutex<LruCache<GraphKey, Arc<LoadedGraph>>>> =
    LazyLock::new(|| Mutex::new(LruCache::new(NonZeroUsize::new(SHARED_CAPACITY).expect("capacity is not zero"))));

/// A graph as the caches hold it: the file, and its adjacency, built once when the file is read
/// and shared by every solve and overlay redraw.
#[derive(Debug)]
pub(crate) struct LoadedGraph {
    pub file: GraphFile,
    pub adjacency: Adjacency,
    /// The file's identity when it was read: the paths solved on this graph are cached under it,
    /// whatever the instance has loaded since (a reload or purge on another thread).
    key: GraphKey,
}

impl LoadedGraph {
    fn new(file: GraphFile, key: GraphKey) -> LoadedGraph {
        let adjacency = Adjacency::new(&file);
        LoadedGraph { file, adjacency, key }
    }
}

/// What the instance can render from.
#[derive(Debug, Clone)]
pub(crate) enum GraphState {
    /// No graph file set.
    Unset,
    /// A valid graph.
    Ready(Arc<LoadedGraph>),
    /// The file could not be used; the text names it and the problem.
    Failed(String),
}

/// The parameter values that decide a frame, read at the action's time.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Values {
    pub graph_file: String,
    pub start_node: i32,
    pub placement: Placement,
    pub colour: ColourMode,
    /// `harmonise` and `harmoniseStrength` (the graph's recorded light is added at render).
    pub harmonise: crate::core::harmonise::Harmonise,
    pub start_frame: i32,
    pub look_ahead: i32,
    pub morph_frames: i32,
    pub global: bool,
    pub burn_in: bool,
    /// The contact shadow when `shadow` is on.
    pub shadow: Option<crate::core::shadow::Shadow>,
    pub show_points: bool,
    pub show_transitions: bool,
    /// `followCamera`: the motion family, `None` when off.
    pub follow: Option<crate::core::camera::Model>,
    /// `handleSpace` is Screen.
    pub screen_handles: bool,
    /// `horizon` when `depth` is on.
    pub horizon: Option<f64>,
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct HandleParams {
    pub mode: Param,
    pub point: Param,
    pub joint: Param,
    pub position: Param,
}

#[derive(Debug)]
struct Params {
    graph_file: Param,
    start_node: Param,
    start_position: Param,
    start_scale: Param,
    depth: Param,
    horizon: Param,
    sprite_colour: Param,
    harmonise: Param,
    harmonise_strength: Param,
    start_frame: Param,
    look_ahead: Param,
    morph_frames: Param,
    search: Param,
    show_points: Param,
    show_transitions: Param,
    burn_in: Param,
    shadow: [Param; 5],
    follow_camera: Param,
    handle_space: Param,
    handles: Vec<HandleParams>,
}

/// Everything a solved path depends on; equal keys give the same path.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) struct PathKey {
    graph: GraphKey,
    start_node: u32,
    start: [u64; 3],
    /// The horizon's bits when `depth` is on.
    horizon: Option<u64>,
    start_frame: i32,
    frames: usize,
    look_ahead: i32,
    global: bool,
    handles: Vec<(u8, i32, i32, Vec<[u64; 2]>)>,
}

const PATH_CACHE: usize = 4;
/// Motion tracks kept per instance (keys differ by model, startFrame and render scale).
const MOTION_CACHE: usize = 4;

/// One effect instance.
#[derive(Debug)]
pub(crate) struct Instance {
    params: Params,
    graph: Mutex<Option<(GraphKey, Arc<LoadedGraph>)>>,
    shown_message: Mutex<Option<String>>,
    paths: Mutex<LruCache<PathKey, Arc<Path>>>,
    /// The Source clip's camera motion per key (see [`super::camera`]).
    motion: super::camera::MotionCache,
    /// Bumped when the Source clip is rewired or caches are purged: part of every motion key.
    source_generation: std::sync::atomic::AtomicU64,
}

// SAFETY: the parameter handles are host handles valid for the instance's life; the OpenFX spec
// allows reading parameter values from any render thread of a fully-safe plugin. All mutable
// state is behind locks.
unsafe impl Send for Instance {}
// SAFETY: as above.
unsafe impl Sync for Instance {}

fn cname(s: &str) -> std::ffi::CString {
    std::ffi::CString::new(s).expect("parameter names have no NUL")
}

pub(crate) fn action_create_instance(args: ActionArgs) -> Result<()> {
    let set = args.effect.params()?;
    let get = |n: &str| set.get(&cname(n));
    let handles = (1..=p::HANDLES)
        .map(|n| {
            let [m, k, pos] = p::handle_names(n);
            Ok(HandleParams { mode: get(&m)?, point: get(&k)?, joint: get(&p::handle_joint_name(n))?, position: get(&pos)? })
        })
        .collect::<Result<Vec<_>>>()?;
    let params = Params {
        graph_file: get(p::GRAPH_FILE)?,
        start_node: get(p::START_NODE)?,
        start_position: get(p::START_POSITION)?,
        start_scale: get(p::START_SCALE)?,
        depth: get(p::DEPTH)?,
        horizon: get(p::HORIZON)?,
        sprite_colour: get(p::SPRITE_COLOUR)?,
        harmonise: get(p::HARMONISE)?,
        harmonise_strength: get(p::HARMONISE_STRENGTH)?,
        start_frame: get(p::START_FRAME)?,
        look_ahead: get(p::LOOK_AHEAD)?,
        morph_frames: get(p::MORPH_FRAMES)?,
        search: get(p::SEARCH)?,
        show_points: get(p::SHOW_POINTS)?,
        show_transitions: get(p::SHOW_TRANSITIONS)?,
        burn_in: get(p::BURN_IN)?,
        shadow: [get(p::SHADOW)?, get(p::SHADOW_ANGLE)?, get(p::SHADOW_LENGTH)?, get(p::SHADOW_SOFTNESS)?, get(p::SHADOW_OPACITY)?],
        follow_camera: get(p::FOLLOW_CAMERA)?,
        handle_space: get(p::HANDLE_SPACE)?,
        handles,
    };
    let paths = Mutex::new(LruCache::new(NonZeroUsize::new(PATH_CACHE).expect("capacity is not zero")));
    let motion = Mutex::new(LruCache::new(NonZeroUsize::new(MOTION_CACHE).expect("capacity is not zero")));
    let inst = Arc::new(Instance { params, graph: Mutex::new(None), shown_message: Mutex::new(None), paths, motion, source_generation: std::sync::atomic::AtomicU64::new(0) });
    let id = NEXT_INSTANCE.fetch_add(1, Ordering::Relaxed);
    INSTANCES.lock().insert(id, inst);
    if let Err(e) = args.effect.set_instance_data(id as *mut std::ffi::c_void) {
        INSTANCES.lock().remove(&id);
        return Err(e);
    }
    if let Ok(inst) = instance(&args) {
        let values = inst.values_at(0.0);
        if let Ok(v) = values {
            inst.report(&args, &inst.graph_state(&v.graph_file, false));
        }
    }
    Ok(())
}

pub(crate) fn action_destroy_instance(args: ActionArgs) -> Result<()> {
    // Natron was seen calling DestroyInstance twice on one handle: the first call removes the
    // instance, the second finds nothing. Renders in flight keep their own reference.
    let id = args.effect.instance_data().unwrap_or(std::ptr::null_mut()) as usize;
    if id != 0 {
        args.effect.set_instance_data(std::ptr::null_mut())?;
        let gone = INSTANCES.lock().remove(&id);
        drop(gone);
        evict_unused();
    }
    Ok(())
}

/// The instance behind an action's effect handle: a reference of the action's own, so that the
/// instance outlives the action even if the host destroys it meanwhile.
pub(crate) fn instance(args: &ActionArgs) -> Result<Arc<Instance>> {
    let id = args.effect.instance_data()? as usize;
    INSTANCES.lock().get(&id).cloned().ok_or(Status::ERR_BAD_HANDLE)
}

fn evict_unused() {
    let mut shared = SHARED.lock();
    let unused: Vec<GraphKey> = shared.iter().filter(|(_, g)| Arc::strong_count(g) == 1).map(|(k, _)| k.clone()).collect();
    for k in unused {
        shared.pop(&k);
    }
}

pub(crate) fn action_instance_changed(args: ActionArgs) -> Result<Status> {
    let name = args.in_args.get_string(names::PROP_NAME, 0).unwrap_or_default();
    let inst = instance(&args)?;
    let time = super::time_of(&args);
    match name.as_str() {
        p::RELOAD => {
            let v = inst.values_at(time)?;
            let state = inst.graph_state(&v.graph_file, true);
            inst.report(&args, &state);
            Ok(Status::OK)
        }
        // The Source clip was rewired: its frames are other frames now.
        n if n == super::SOURCE_CLIP.to_str().unwrap_or_default() => {
            inst.forget_motion();
            Ok(Status::OK)
        }
        p::GRAPH_FILE => {
            let v = inst.values_at(time)?;
            let state = inst.graph_state(&v.graph_file, false);
            inst.report(&args, &state);
            Ok(Status::OK)
        }
        _ => Ok(Status::REPLY_DEFAULT),
    }
}

pub(crate) fn action_purge_caches(args: ActionArgs) -> Result<Status> {
    if let Ok(inst) = instance(&args) {
        *inst.graph.lock() = None;
        inst.paths.lock().clear();
        inst.forget_motion();
    }
    evict_unused();
    Ok(Status::OK)
}

impl Instance {
    /// Drops every motion track and bumps the Source generation, so no later key matches them.
    pub(crate) fn forget_motion(&self) {
        self.source_generation.fetch_add(1, Ordering::SeqCst);
        self.motion.lock().clear();
    }

    /// The motion track for `model`, `start_frame`, render scale `scale` and pixel aspect `par`
    /// under the current Source generation.
    pub(crate) fn motion_track(&self, model: crate::core::camera::Model, start_frame: i32, scale: [f64; 2], par: f64) -> Arc<super::camera::ClipMotion> {
        let key = super::camera::MotionKey { model, start_frame, scale: [scale[0].to_bits(), scale[1].to_bits()], par: par.to_bits(), generation: self.source_generation.load(Ordering::SeqCst) };
        super::camera::track(&self.motion, key)
    }

    /// The handle parameters.
    pub(crate) fn handles(&self) -> &[HandleParams] {
        &self.params.handles
    }

    /// The contact shadow's parameters at `time`, `None` when it is off.
    fn shadow_at(&self, time: f64) -> Result<Option<crate::core::shadow::Shadow>> {
        let [on, angle, length, softness, opacity] = &self.params.shadow;
        if !on.bool_at(time)? {
            return Ok(None);
        }
        let (a, l) = (angle.double_at(time)?.to_radians(), length.double_at(time)?);
        Ok(Some(crate::core::shadow::Shadow { offset: [l * a.cos(), l * a.sin()], softness: softness.double_at(time)?, opacity: opacity.double_at(time)? }))
    }

    /// Reads every parameter at `time`.
    pub(crate) fn values_at(&self, time: f64) -> Result<Values> {
        let pos = self.params.start_position.double2_at(time)?;
        let colour = match self.params.sprite_colour.int_at(time)? {
            1 => ColourMode::AsFilmed,
            _ => ColourMode::SrgbToLinear,
        };
        Ok(Values {
            graph_file: self.params.graph_file.string_at(time)?,
            start_node: self.params.start_node.int_at(time)?,
            placement: Placement { position: pos, scale: self.params.start_scale.double_at(time)? },
            colour,
            harmonise: crate::core::harmonise::Harmonise {
                mode: match self.params.harmonise.int_at(time)? {
                    1 => crate::core::harmonise::HarmoniseMode::ColourStatistics,
                    2 => crate::core::harmonise::HarmoniseMode::BoundaryBlending,
                    3 => crate::core::harmonise::HarmoniseMode::Illuminant,
                    _ => crate::core::harmonise::HarmoniseMode::Off,
                },
                strength: self.params.harmonise_strength.double_at(time)?.clamp(0.0, 1.0) as f32,
                reference: None,
            },
            start_frame: self.params.start_frame.int_at(time)?,
            look_ahead: self.params.look_ahead.int_at(time)?,
            morph_frames: self.params.morph_frames.int_at(time)?,
            global: self.params.search.int_at(time)? == 1,
            burn_in: self.params.burn_in.bool_at(time)?,
            shadow: self.shadow_at(time)?,
            show_points: self.params.show_points.bool_at(time)?,
            show_transitions: self.params.show_transitions.bool_at(time)?,
            follow: match self.params.follow_camera.int_at(time)? {
                1 => Some(crate::core::camera::Model::Translation),
                2 => Some(crate::core::camera::Model::Similarity),
                _ => None,
            },
            screen_handles: self.params.handle_space.int_at(time)? == 1,
            horizon: if self.params.depth.bool_at(time)? { Some(self.params.horizon.double_at(time)?) } else { None },
        })
    }

    /// The solved path for the current parameters (cached by every value it depends on), the
    /// start it was solved from, and the first frame it covers. `frames` is how many frames from
    /// `startFrame` it spans. With `camera` (screen-space handles under `followCamera`: frame
    /// `startFrame + k`'s canonical map to the start frame at `k`), each handle position is mapped
    /// from the screen into the scene before the search, and the key holds the mapped positions.
    ///
    /// # Errors
    /// A parameter that cannot be read, or a handle bound to a point the start sprite lacks
    /// (the text says which).
    pub(crate) fn path(&self, loaded: &LoadedGraph, values: &Values, frames: usize, camera: Option<&[crate::core::camera::Affine]>) -> std::result::Result<(Arc<Path>, Start), String> {
        use crate::core::traversal::{solve, Handle, HandleMode, Search};
        let graph = &loaded.file;
        let read = |e: Status| format!("SpriteGraph: cannot read a parameter ({e:?})");
        if values.global && frames > crate::core::traversal::GLOBAL_MAX_FRAMES {
            return Err(format!("SpriteGraph: the global search is limited to {} frames (its memory bound) but this effect spans {frames}; use the greedy search, or a shorter range", crate::core::traversal::GLOBAL_MAX_FRAMES));
        }
        let t0 = f64::from(values.start_frame);
        let node = values.start_node as u32;
        let pos = self.params.start_position.double2_at(t0).map_err(read)?;
        let scale = self.params.start_scale.double_at(t0).map_err(read)?;
        let depth = if self.params.depth.bool_at(t0).map_err(read)? { Some(crate::core::traversal::Depth { horizon: self.params.horizon.double_at(t0).map_err(read)? }) } else { None };
        if let Some(d) = depth {
            d.check(pos[1]).map_err(|e| format!("SpriteGraph: Scale with depth: {e}"))?;
        }
        let start = Start { node, position: pos, scale, depth };
        let mut handles = Vec::new();
        let mut key_handles = Vec::new();
        for (n, h) in self.params.handles.iter().enumerate() {
            let mode = match h.mode.int_at(t0).map_err(read)? {
                1 => HandleMode::Move,
                2 => HandleMode::Fix,
                _ => HandleMode::Off,
            };
            let point = h.point.int_at(t0).map_err(read)?;
            // Option 0 is "none"; option j + 1 is landmark j.
            let joint = usize::try_from(h.joint.int_at(t0).map_err(read)?).ok().and_then(|c| c.checked_sub(1)).filter(|&j| j < crate::core::graph::LANDMARKS);
            if mode == HandleMode::Off || (point < 0 && joint.is_none()) {
                continue;
            }
            if let Some(j) = joint {
                if !graph.has_landmarks() {
                    return Err(format!("SpriteGraph: handle{} is bound to the joint \"{}\", but this graph has no body landmarks (build it with the learned segmenter, or bind a feature point)", n + 1, crate::core::graph::LANDMARK_NAMES[j]));
                }
            } else {
                let available = graph.points(node).len();
                if point as usize >= available {
                    return Err(format!("SpriteGraph: handle{} binds point {point}, but start node {node} has {available} feature points", n + 1));
                }
            }
            let mut positions: Vec<[f64; 2]> = (0..frames).map(|k| h.position.double2_at(t0 + k as f64)).collect::<Result<_>>().map_err(read)?;
            if let Some(c) = camera {
                for (k, p) in positions.iter_mut().enumerate() {
                    if let Some(m) = c.get(k).or(c.last()) {
                        *p = m.apply(*p);
                    }
                }
            }
            let point = if joint.is_some() { -1 } else { point };
            key_handles.push((mode as u8, point, joint.map_or(-1, |j| j as i32), positions.iter().map(|p| [p[0].to_bits(), p[1].to_bits()]).collect()));
            handles.push(Handle { mode, point: point.max(0) as usize, joint, positions });
        }
        let key = PathKey {
            graph: loaded.key.clone(),
            start_node: node,
            start: [pos[0].to_bits(), pos[1].to_bits(), scale.to_bits()],
            horizon: depth.map(|d| d.horizon.to_bits()),
            start_frame: values.start_frame,
            frames,
            look_ahead: values.look_ahead,
            global: values.global,
            handles: key_handles,
        };
        if let Some(p) = self.paths.lock().get(&key) {
            return Ok((Arc::clone(p), start));
        }
        // Solved outside the lock: a rare double solve beats stalling other render threads.
        let search = Search { global: values.global, look_ahead: values.look_ahead.clamp(1, 64) as usize, ..Search::default() };
        let path = Arc::new(solve(graph, &loaded.adjacency, &start, &handles, frames, &search));
        self.paths.lock().put(key, Arc::clone(&path));
        Ok((path, start))
    }

    /// The graph for `path`, from the caches when the file is unchanged. `force` re-reads it.
    pub(crate) fn graph_state(&self, path: &str, force: bool) -> GraphState {
        let path = path.trim();
        if path.is_empty() {
            *self.graph.lock() = None;
            return GraphState::Unset;
        }
        let key = match GraphKey::of(path) {
            Ok(k) => k,
            Err(e) => {
                *self.graph.lock() = None;
                return GraphState::Failed(format!("SpriteGraph: cannot open graph file '{path}': {e}"));
            }
        };
        if force {
            *self.graph.lock() = None;
            SHARED.lock().pop(&key);
        }
        if let Some((k, g)) = &*self.graph.lock() {
            if *k == key {
                return GraphState::Ready(Arc::clone(g));
            }
        }
        let shared = SHARED.lock().get(&key).cloned();
        let graph = match shared {
            Some(g) => g,
            None => match crate::storage::open_graph(std::path::Path::new(path)) {
                Ok(g) => {
                    let g = Arc::new(LoadedGraph::new(g, key.clone()));
                    SHARED.lock().put(key.clone(), Arc::clone(&g));
                    g
                }
                Err(e) => {
                    *self.graph.lock() = None;
                    return GraphState::Failed(format!("SpriteGraph: cannot use graph file '{path}': {e}"));
                }
            },
        };
        *self.graph.lock() = Some((key, Arc::clone(&graph)));
        GraphState::Ready(graph)
    }

    /// Shows the state's problem as the persistent message, or clears it; only talks to the host
    /// when the message changes.
    pub(crate) fn report(&self, args: &ActionArgs, state: &GraphState) {
        let text = match state {
            GraphState::Failed(t) => Some(t.clone()),
            _ => None,
        };
        self.report_text(args, text);
    }

    /// Shows `text` (or clears the message for `None`) if it differs from what is shown.
    pub(crate) fn report_text(&self, args: &ActionArgs, text: Option<String>) {
        let mut shown = self.shown_message.lock();
        if *shown == text {
            return;
        }
        match &text {
            Some(t) => show_error(args, t),
            None => clear_error(args),
        }
        *shown = text;
    }
}
