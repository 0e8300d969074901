//! The viewer overlay (Fig. 7): feature points, bound points, transitions, and pen editing that
//! binds the nearest feature point to the next free handle and keys the handle's position at the
//! current time. Shapes come from [`crate::core::overlay`]; they are painted through the host's
//! DrawSuite when it offers one, else with OpenGL as Natron expects (libGL loaded at run time, so
//! the plugin binary does not link it).
//!
//! The pen follows openfx-supportext's point interact: penDown hit-tests within a tolerance of
//! screen pixels times the pixel scale and picks, penMotion moves the picked handle (a keyframe at
//! the current time inside an edit block), penUp releases, loseFocus resets.
//! Spec: <https://openfx.readthedocs.io/en/main/Reference/ofxInteractActions.html>

use super::instance::instance;
use super::render::scene;
use crate::core::overlay::{shapes, BoundHandle, OverlayOptions, Shape};
use crate::core::traversal::{carry_ids, screen, start_point_of, HandleMode};
use ofx::interact::{DrawContext, Interact};
use ofx::names::interact as ni;
use ofx::plugin::ActionArgs;
use ofx::{names, ImageEffect, PropertySet, Result, Status};
use parking_lot::Mutex;
use std::collections::HashMap;
use std::ffi::CStr;
use std::sync::LazyLock;

/// Screen pixels within which the pen picks a point or a handle.
const TOLERANCE_PX: f64 = 8.0;

/// The handle each interact has picked (keyed by interact handle).
static PICKED: LazyLock<Mutex<HashMap<usize, usize>>> = LazyLock::new(|| Mutex::new(HashMap::new()));

fn mode_of(v: i32) -> HandleMode {
    match v {
        1 => HandleMode::Move,
        2 => HandleMode::Fix,
        _ => HandleMode::Off,
    }
}

pub(crate) fn action(name: &CStr, interact: Interact, in_args: PropertySet, out_args: PropertySet) -> Result<Status> {
    let key = interact.raw() as usize;
    if name == names::ACTION_DESCRIBE || name == names::ACTION_CREATE_INSTANCE {
        return Ok(Status::OK);
    }
    if name == names::ACTION_DESTROY_INSTANCE || name == ni::ACTION_LOSE_FOCUS {
        PICKED.lock().remove(&key);
        return Ok(Status::OK);
    }
    let effect = interact.properties()?.get_pointer(ni::PROP_EFFECT_INSTANCE, 0)?;
    let args = ActionArgs { effect: ImageEffect::new(effect as ofx::sys::OfxImageEffectHandle, interact.suites()), in_args, out_args };
    let inst = instance(&args)?;
    let time = in_args.get_double(names::PROP_TIME, 0).unwrap_or(0.0);
    let pixel = in_args.get_doubles::<2>(ni::PROP_PIXEL_SCALE).map(|p| p[0].abs().max(1e-6)).unwrap_or(1.0);
    let Some(sc) = scene(&args, inst, time)? else { return Ok(Status::REPLY_DEFAULT) };
    let hp = inst.handles();
    // Each handle's point in the sprite shown now.
    let ids0: Vec<Option<u16>> = hp.iter().map(|h| h.point.int_at(time).ok().and_then(|k| u16::try_from(k).ok())).collect();
    let ids = match &sc.path {
        Some((path, start, k)) => carry_ids(&sc.graph, start, &ids0, path, *k),
        None => ids0.clone(),
    };
    let bound: Vec<BoundHandle> = hp
        .iter()
        .zip(&ids)
        .map(|(h, id)| BoundHandle { mode: mode_of(h.mode.int_at(time).unwrap_or(0)), point: *id, position: h.position.double2_at(time).unwrap_or([0.0; 2]) })
        .collect();
    let pen = in_args.get_doubles::<2>(ni::PROP_PEN_POSITION).ok();
    let tol = TOLERANCE_PX * pixel;
    let near = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() <= tol;

    if name == ni::ACTION_DRAW {
        let o = OverlayOptions { show_points: sc.values.show_points, show_transitions: sc.values.show_transitions, look_ahead: sc.values.look_ahead.clamp(1, 64) as usize, pixel };
        let list = shapes(&sc.graph, sc.node, sc.placement.position, sc.placement.scale, &bound, &o);
        match DrawContext::from_args(interact.suites(), &in_args) {
            Some(dc) => paint_draw_suite(&dc, &list)?,
            None => super::gl::paint(&list),
        }
        return Ok(Status::OK);
    }
    let Some(pen) = pen else { return Ok(Status::REPLY_DEFAULT) };
    let params = args.effect.params()?;
    let set_key = |h: usize, at: [f64; 2]| -> Result<()> {
        params.edit_begin("Move SpriteGraph handle")?;
        let r = hp[h].position.set_double2_at(time, at);
        params.edit_end()?;
        r
    };
    if name == ni::ACTION_PEN_DOWN {
        // A handle under the pen is picked as it is.
        if let Some(h) = bound.iter().position(|b| b.mode != HandleMode::Off && near(b.position, pen)) {
            PICKED.lock().insert(key, h);
            return Ok(Status::OK);
        }
        // Else the nearest feature point of the sprite shown binds to the next free handle.
        let nd = &sc.graph.nodes()[sc.node as usize];
        let pts = sc.graph.points(sc.node);
        let best = (0..pts.len()).map(|i| (i, screen(nd, pts[i], sc.placement.position, sc.placement.scale))).filter(|(_, q)| near(*q, pen)).min_by(|a, b| {
            let d = |q: [f64; 2]| (q[0] - pen[0]).powi(2) + (q[1] - pen[1]).powi(2);
            d(a.1).total_cmp(&d(b.1))
        });
        let Some((k, at)) = best else { return Ok(Status::REPLY_DEFAULT) };
        let start_k = match &sc.path {
            Some((path, start, step)) => start_point_of(&sc.graph, start, path, *step, k as u16),
            None => Some(k),
        };
        let Some(start_k) = start_k else { return Ok(Status::REPLY_DEFAULT) };
        // The next free handle: switched off, or bound to no point.
        let Some(free) = (0..bound.len()).find(|&h| bound[h].mode == HandleMode::Off || ids0[h].is_none()) else {
            return Ok(Status::REPLY_DEFAULT);
        };
        params.edit_begin("Bind SpriteGraph handle")?;
        let r = hp[free].mode.set_int(1).and(hp[free].point.set_int(start_k as i32)).and(hp[free].position.set_double2_at(time, at));
        params.edit_end()?;
        r?;
        PICKED.lock().insert(key, free);
        let _ = interact.redraw();
        return Ok(Status::OK);
    }
    let picked = PICKED.lock().get(&key).copied();
    if name == ni::ACTION_PEN_MOTION {
        let Some(h) = picked else { return Ok(Status::REPLY_DEFAULT) };
        set_key(h, pen)?;
        let _ = interact.redraw();
        return Ok(Status::OK);
    }
    if name == ni::ACTION_PEN_UP {
        let Some(h) = picked else { return Ok(Status::REPLY_DEFAULT) };
        set_key(h, pen)?;
        PICKED.lock().remove(&key);
        return Ok(Status::OK);
    }
    Ok(Status::REPLY_DEFAULT)
}

fn paint_draw_suite(dc: &DrawContext, list: &[Shape]) -> Result<()> {
    dc.line_width(1.5)?;
    for s in list {
        match *s {
            Shape::Dot { at, radius, colour } => {
                dc.colour(colour)?;
                dc.ellipse([[at[0] - radius, at[1] - radius], [at[0] + radius, at[1] + radius]])?;
            }
            Shape::Line { from, to, colour } => {
                dc.colour(colour)?;
                dc.lines(&[from, to])?;
            }
        }
    }
    Ok(())
}
