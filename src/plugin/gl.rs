//! OpenGL painting of overlay shapes for hosts without a DrawSuite (Natron draws overlays in its
//! own GL context: NatronGitHub/Natron#1035). libGL is opened at run time so the plugin binary has
//! no link-time dependency on it; without libGL nothing is drawn.

use crate::core::overlay::Shape;
use std::sync::OnceLock;

type Begin = unsafe extern "C" fn(u32);
type End = unsafe extern "C" fn();
type Vertex2d = unsafe extern "C" fn(f64, f64);
type Color4f = unsafe extern "C" fn(f32, f32, f32, f32);
type PointSize = unsafe extern "C" fn(f32);

const GL_POINTS: u32 = 0x0000;
const GL_LINES: u32 = 0x0001;

struct Gl {
    _lib: libloading::Library,
    begin: Begin,
    end: End,
    vertex: Vertex2d,
    colour: Color4f,
    point_size: PointSize,
}

fn gl() -> Option<&'static Gl> {
    static GL: OnceLock<Option<Gl>> = OnceLock::new();
    GL.get_or_init(|| {
        // SAFETY: loading the system OpenGL library; its initialisers are the host's own GL stack.
        let lib = unsafe { libloading::Library::new("libGL.so.1") }.ok()?;
        // SAFETY: the legacy GL 1.x entry points with these C signatures.
        unsafe {
            let begin = *lib.get::<Begin>(b"glBegin\0").ok()?;
            let end = *lib.get::<End>(b"glEnd\0").ok()?;
            let vertex = *lib.get::<Vertex2d>(b"glVertex2d\0").ok()?;
            let colour = *lib.get::<Color4f>(b"glColor4f\0").ok()?;
            let point_size = *lib.get::<PointSize>(b"glPointSize\0").ok()?;
            Some(Gl { _lib: lib, begin, end, vertex, colour, point_size })
        }
    })
    .as_ref()
}

/// Paints the shapes in the host's current GL context (canonical coordinates, as Natron sets up).
pub(crate) fn paint(list: &[Shape]) {
    let Some(g) = gl() else { return };
    // SAFETY: called from the host's Draw action, where the host has made its GL context current.
    unsafe {
        for s in list {
            match *s {
                Shape::Dot { at, radius, colour } => {
                    (g.point_size)((radius * 2.0).clamp(3.0, 9.0) as f32);
                    (g.colour)(colour[0], colour[1], colour[2], colour[3]);
                    (g.begin)(GL_POINTS);
                    (g.vertex)(at[0], at[1]);
                    (g.end)();
                }
                Shape::Line { from, to, colour } => {
                    (g.colour)(colour[0], colour[1], colour[2], colour[3]);
                    (g.begin)(GL_LINES);
                    (g.vertex)(from[0], from[1]);
                    (g.vertex)(to[0], to[1]);
                    (g.end)();
                }
            }
        }
    }
}
