//! What the viewer overlay shows (Fig. 7–8): the current sprite's feature points (green), the
//! points bound to handles (blue when moved, orange when fixed), the handles themselves, and yellow
//! arrows to where each bound point goes in the sprites reachable within the look-ahead. Plain
//! shapes in canonical coordinates; the plugin paints them with whatever the host offers.

use crate::core::composite::Placement;
use crate::core::format::GraphFile;
use crate::core::traversal::{reachable, screen, Adjacency, HandleMode};

/// Green: feature points.
pub const POINT: [f32; 4] = [0.1, 0.95, 0.2, 1.0];
/// Blue: points of moved handles.
pub const MOVED: [f32; 4] = [0.2, 0.45, 1.0, 1.0];
/// Orange: points of fixed handles.
pub const FIXED: [f32; 4] = [1.0, 0.55, 0.1, 1.0];
/// Yellow: transitions.
pub const TRANSITION: [f32; 4] = [1.0, 0.9, 0.1, 1.0];
/// White: the handles.
pub const HANDLE: [f32; 4] = [1.0, 1.0, 1.0, 1.0];

/// A shape to paint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A dot of `radius` canonical units.
    Dot {
        /// Centre.
        at: [f64; 2],
        /// Radius.
        radius: f64,
        /// Colour.
        colour: [f32; 4],
    },
    /// A line from `from` to `to` (an arrow's shaft; the head is two more lines).
    Line {
        /// Start.
        from: [f64; 2],
        /// End.
        to: [f64; 2],
        /// Colour.
        colour: [f32; 4],
    },
}

/// A handle as the overlay sees it on the current frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundHandle {
    /// Mode.
    pub mode: HandleMode,
    /// Its point in the sprite shown, if it still has one.
    pub point: Option<u16>,
    /// The handle's position.
    pub position: [f64; 2],
}

/// Options of the overlay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OverlayOptions {
    /// Draw all feature points.
    pub show_points: bool,
    /// Draw transitions within `look_ahead`.
    pub show_transitions: bool,
    /// The paper's L.
    pub look_ahead: usize,
    /// Canonical units per screen pixel (from the interact's pixel scale).
    pub pixel: f64,
}

fn arrow(out: &mut Vec<Shape>, from: [f64; 2], to: [f64; 2], colour: [f32; 4], head: f64) {
    out.push(Shape::Line { from, to, colour });
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    let l = (dx * dx + dy * dy).sqrt();
    if l < 1e-9 {
        return;
    }
    let (ux, uy) = (dx / l, dy / l);
    for side in [-1.0, 1.0] {
        let back = [to[0] - head * (ux + side * 0.5 * -uy), to[1] - head * (uy + side * 0.5 * ux)];
        out.push(Shape::Line { from: to, to: back, colour });
    }
}

/// The shapes for `node` placed at `pos`, `scale`, with `handles`; the transitions come from
/// `adj`, `g`'s [`Adjacency`] (built once per loaded graph, not per redraw).
#[must_use]
pub fn shapes(g: &GraphFile, adj: &Adjacency, node: u32, pos: [f64; 2], scale: f64, handles: &[BoundHandle], o: &OverlayOptions) -> Vec<Shape> {
    let nd = &g.nodes()[node as usize];
    let pts = g.points(node);
    let mut out = Vec::new();
    if o.show_points {
        for p in pts {
            out.push(Shape::Dot { at: screen(nd, *p, pos, scale), radius: 2.0 * o.pixel, colour: POINT });
        }
    }
    for h in handles.iter().filter(|h| h.mode != HandleMode::Off) {
        let colour = if h.mode == HandleMode::Fix { FIXED } else { MOVED };
        if let Some(p) = h.point.and_then(|k| pts.get(usize::from(k))) {
            let at = screen(nd, *p, pos, scale);
            out.push(Shape::Dot { at, radius: 4.0 * o.pixel, colour });
            if o.show_transitions {
                for to in reachable(g, adj, node, Placement { position: pos, scale }, h.point.unwrap_or(0), o.look_ahead, 24) {
                    arrow(&mut out, at, to, TRANSITION, 5.0 * o.pixel);
                }
            }
        }
        out.push(Shape::Dot { at: h.position, radius: 3.0 * o.pixel, colour: HANDLE });
    }
    out
}
