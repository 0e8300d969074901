//! Strided image views: the one description of image memory that front ends hand the core.
//!
//! A view covers the pixel rectangle `x1..x1+width × y1..y1+height` (bounds need not start at 0).
//! Row `y` starts at byte `origin + (y - y1) * row_stride` of the slice; `row_stride` may be
//! negative (rows stored top-down in memory while y goes up). Channels are interleaved; 16-bit and
//! float samples are in native byte order. Construction checks that every row lies inside the
//! slice, so the accessors cannot go out of bounds.

/// Bits per channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Depth {
    /// u8, 0..=255 maps to 0..=1.
    U8,
    /// u16, 0..=65535 maps to 0..=1.
    U16,
    /// f32, unclamped.
    F32,
}

impl Depth {
    /// Bytes per channel.
    #[must_use]
    pub fn bytes(self) -> usize {
        match self {
            Depth::U8 => 1,
            Depth::U16 => 2,
            Depth::F32 => 4,
        }
    }
}

/// Which channels a pixel holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channels {
    /// Red, green, blue, alpha (premultiplied unless told otherwise).
    Rgba,
    /// Red, green, blue; opaque.
    Rgb,
    /// Alpha only.
    Alpha,
}

impl Channels {
    /// Channels per pixel.
    #[must_use]
    pub fn count(self) -> usize {
        match self {
            Channels::Rgba => 4,
            Channels::Rgb => 3,
            Channels::Alpha => 1,
        }
    }
}

/// Geometry and encoding of a strided image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Left pixel column.
    pub x1: i32,
    /// Bottom (first) pixel row.
    pub y1: i32,
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Channel layout.
    pub channels: Channels,
    /// Channel depth.
    pub depth: Depth,
    /// Bytes from row `y` to row `y + 1`; may be negative.
    pub row_stride: isize,
    /// Byte offset of row `y1` in the slice.
    pub origin: usize,
}

/// Why a view could not be made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PixelError {
    /// Rows shorter than a row of pixels.
    #[error("row stride {stride} is shorter than a row of {need} bytes")]
    ShortRows {
        /// The stride.
        stride: isize,
        /// Bytes one row of pixels needs.
        need: usize,
    },
    /// A row falls outside the buffer.
    #[error("image rows run outside the {len}-byte buffer")]
    OutOfBuffer {
        /// Buffer length.
        len: usize,
    },
    /// Sizes overflow.
    #[error("image size overflows")]
    Overflow,
}

impl Layout {
    /// Bytes in one row of pixels.
    #[must_use]
    pub fn row_bytes(&self) -> usize {
        self.width * self.channels.count() * self.depth.bytes()
    }

    /// The byte range of row `y` (which must be inside the bounds).
    fn row_range(&self, y: i32) -> std::ops::Range<usize> {
        let r = (y - self.y1) as isize;
        let start = (self.origin as isize + r * self.row_stride) as usize;
        start..start + self.row_bytes()
    }

    /// The bytes of rows `y1..y2` when they are packed (`|row_stride|` is exactly a row of
    /// pixels) and inside the image: one run, in memory order (bottom row first for a positive
    /// stride, top row first for a negative one).
    fn rows_range(&self, y1: i32, y2: i32) -> Option<std::ops::Range<usize>> {
        if y1 >= y2 || !self.has_row(y1) || !self.has_row(y2 - 1) || self.row_stride.unsigned_abs() != self.row_bytes() {
            return None;
        }
        let (a, b) = (self.row_range(y1), self.row_range(y2 - 1));
        Some(a.start.min(b.start)..a.end.max(b.end))
    }

    /// Checks that every row lies in a buffer of `len` bytes.
    ///
    /// # Errors
    /// [`PixelError`] naming the problem.
    pub fn check(&self, len: usize) -> Result<(), PixelError> {
        if self.width == 0 || self.height == 0 {
            return Ok(());
        }
        let need = self.width.checked_mul(self.channels.count() * self.depth.bytes()).ok_or(PixelError::Overflow)?;
        if self.row_stride.unsigned_abs() < need {
            return Err(PixelError::ShortRows { stride: self.row_stride, need });
        }
        let last = isize::try_from(self.height - 1)
            .ok()
            .and_then(|h| h.checked_mul(self.row_stride))
            .ok_or(PixelError::Overflow)?;
        let first = self.origin as isize;
        let other = first.checked_add(last).ok_or(PixelError::Overflow)?;
        let lo = first.min(other);
        let hi = first.max(other).checked_add(need as isize).ok_or(PixelError::Overflow)?;
        if lo < 0 || hi as usize > len {
            return Err(PixelError::OutOfBuffer { len });
        }
        Ok(())
    }

    /// Whether pixel row `y` is inside the bounds.
    #[must_use]
    pub fn has_row(&self, y: i32) -> bool {
        y >= self.y1 && (i64::from(y) - i64::from(self.y1)) < self.height as i64
    }

    /// Right edge (exclusive).
    #[must_use]
    pub fn x2(&self) -> i32 {
        self.x1 + self.width as i32
    }

    /// Top edge (exclusive).
    #[must_use]
    pub fn y2(&self) -> i32 {
        self.y1 + self.height as i32
    }
}

/// A read-only strided image.
#[derive(Debug, Clone, Copy)]
pub struct ImageRef<'a> {
    layout: Layout,
    bytes: &'a [u8],
}

/// A writable strided image.
#[derive(Debug)]
pub struct ImageMut<'a> {
    layout: Layout,
    bytes: &'a mut [u8],
}

impl<'a> ImageRef<'a> {
    /// Makes a view after checking the layout against the buffer.
    ///
    /// # Errors
    /// As [`Layout::check`].
    pub fn new(layout: Layout, bytes: &'a [u8]) -> Result<Self, PixelError> {
        layout.check(bytes.len())?;
        Ok(ImageRef { layout, bytes })
    }

    /// The layout.
    #[must_use]
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Row `y`'s bytes (`None` outside the bounds).
    #[must_use]
    pub fn row(&self, y: i32) -> Option<&'a [u8]> {
        self.layout.has_row(y).then(|| &self.bytes[self.layout.row_range(y)])
    }

    /// Rows `y1..y2` as one run of bytes, when the rows are packed (no padding between them) and
    /// all inside the image; `None` otherwise.
    #[must_use]
    pub fn rows(&self, y1: i32, y2: i32) -> Option<&'a [u8]> {
        self.layout.rows_range(y1, y2).map(|r| &self.bytes[r])
    }
}

impl<'a> ImageMut<'a> {
    /// Makes a view after checking the layout against the buffer.
    ///
    /// # Errors
    /// As [`Layout::check`].
    pub fn new(layout: Layout, bytes: &'a mut [u8]) -> Result<Self, PixelError> {
        layout.check(bytes.len())?;
        Ok(ImageMut { layout, bytes })
    }

    /// The layout.
    #[must_use]
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Rows `y1..y2` as one run of bytes, writable (see [`ImageRef::rows`]).
    pub fn rows_mut(&mut self, y1: i32, y2: i32) -> Option<&mut [u8]> {
        self.layout.rows_range(y1, y2).map(|r| &mut self.bytes[r])
    }

    /// Row `y`'s bytes, writable (`None` outside the bounds).
    pub fn row_mut(&mut self, y: i32) -> Option<&mut [u8]> {
        if self.layout.has_row(y) {
            let r = self.layout.row_range(y);
            Some(&mut self.bytes[r])
        } else {
            None
        }
    }
}

/// Decodes pixels `from..to` (indices within the row) of a row into premultiplied RGBA floats.
/// RGB is opaque; Alpha-only puts the alpha in all four lanes' alpha (colour 0).
pub(crate) fn decode_row(row: &[u8], layout: &Layout, from: usize, to: usize, premultiplied: bool, out: &mut [[f32; 4]]) {
    // One loop per depth, the channel layout decided per pixel by a branch the loop hoists: this
    // runs over every pixel a sprite touches, every frame.
    let n = layout.channels.count();
    let ch = layout.channels;
    let px_of = |v: [f32; 4]| -> [f32; 4] {
        match ch {
            Channels::Rgba => {
                let m = if premultiplied { 1.0 } else { v[3] };
                [v[0] * m, v[1] * m, v[2] * m, v[3]]
            }
            Channels::Rgb => [v[0], v[1], v[2], 1.0],
            Channels::Alpha => [0.0, 0.0, 0.0, v[0]],
        }
    };
    match layout.depth {
        Depth::U8 => {
            for (src, px) in row[from * n..to * n].chunks_exact(n).zip(out.iter_mut()) {
                let mut v = [0.0f32; 4];
                for (d, &b) in v.iter_mut().zip(src) {
                    *d = f32::from(b) / 255.0;
                }
                *px = px_of(v);
            }
        }
        Depth::U16 => {
            for (src, px) in row[2 * from * n..2 * to * n].chunks_exact(2 * n).zip(out.iter_mut()) {
                let mut v = [0.0f32; 4];
                for (d, b) in v.iter_mut().zip(src.chunks_exact(2)) {
                    *d = f32::from(u16::from_ne_bytes([b[0], b[1]])) / 65535.0;
                }
                *px = px_of(v);
            }
        }
        Depth::F32 => {
            for (src, px) in row[4 * from * n..4 * to * n].chunks_exact(4 * n).zip(out.iter_mut()) {
                let mut v = [0.0f32; 4];
                for (d, b) in v.iter_mut().zip(src.chunks_exact(4)) {
                    *d = f32::from_ne_bytes([b[0], b[1], b[2], b[3]]);
                }
                *px = px_of(v);
            }
        }
    }
}

/// Encodes premultiplied RGBA floats into pixels `from..` of a row; integer depths are clamped
/// to [0, 1] and rounded to the nearest code.
pub(crate) fn encode_row(row: &mut [u8], layout: &Layout, from: usize, px: &[[f32; 4]]) {
    let n = layout.channels.count();
    // The channels a pixel stores, in order: all four, the colour, or the alpha alone.
    let pick = |p: &[f32; 4]| -> ([f32; 4], usize) {
        match layout.channels {
            Channels::Rgba => (*p, 4),
            Channels::Rgb => ([p[0], p[1], p[2], 0.0], 3),
            Channels::Alpha => ([p[3], 0.0, 0.0, 0.0], 1),
        }
    };
    let b = layout.depth.bytes();
    let dst = &mut row[from * n * b..(from + px.len()) * n * b];
    match layout.depth {
        Depth::U8 => {
            for (d, p) in dst.chunks_exact_mut(n).zip(px) {
                let (v, k) = pick(p);
                for (o, &c) in d.iter_mut().zip(&v[..k]) {
                    *o = (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
                }
            }
        }
        Depth::U16 => {
            for (d, p) in dst.chunks_exact_mut(2 * n).zip(px) {
                let (v, k) = pick(p);
                for (o, &c) in d.chunks_exact_mut(2).zip(&v[..k]) {
                    o.copy_from_slice(&((c.clamp(0.0, 1.0) * 65535.0 + 0.5) as u16).to_ne_bytes());
                }
            }
        }
        Depth::F32 => {
            for (d, p) in dst.chunks_exact_mut(4 * n).zip(px) {
                let (v, k) = pick(p);
                for (o, &c) in d.chunks_exact_mut(4).zip(&v[..k]) {
                    o.copy_from_slice(&c.to_ne_bytes());
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout(stride: isize, origin: usize) -> Layout {
        Layout { x1: 5, y1: -2, width: 3, height: 4, channels: Channels::Rgba, depth: Depth::U8, row_stride: stride, origin }
    }

    #[test]
    fn checks_rows_inside_buffer() {
        assert!(layout(12, 0).check(48).is_ok());
        assert_eq!(layout(12, 0).check(47), Err(PixelError::OutOfBuffer { len: 47 }));
        assert_eq!(layout(8, 0).check(100), Err(PixelError::ShortRows { stride: 8, need: 12 }));
        // Negative stride: row y1 is the last in memory.
        assert!(layout(-12, 36).check(48).is_ok());
        assert!(layout(-12, 35).check(48).is_err());
    }

    #[test]
    fn negative_stride_rows_address_memory_backwards() {
        let mut buf: Vec<u8> = (0..48).collect();
        let img = ImageRef::new(layout(-12, 36), &buf).unwrap();
        assert_eq!(img.row(-2).unwrap()[0], 36);
        assert_eq!(img.row(1).unwrap()[0], 0);
        assert!(img.row(2).is_none());
        let mut m = ImageMut::new(layout(-12, 36), &mut buf).unwrap();
        m.row_mut(-1).unwrap()[0] = 200;
        assert_eq!(buf[24], 200);
    }

    #[test]
    fn decode_encode_round_trip_all_depths() {
        for depth in [Depth::U8, Depth::U16, Depth::F32] {
            for ch in [Channels::Rgba, Channels::Rgb, Channels::Alpha] {
                let l = Layout { x1: 0, y1: 0, width: 2, height: 1, channels: ch, depth, row_stride: 64, origin: 0 };
                let mut row = vec![0u8; l.row_bytes()];
                let px = [[0.25, 0.5, 0.75, 1.0], [0.0, 0.2, 0.4, 0.6]];
                encode_row(&mut row, &l, 0, &px);
                let mut back = [[0.0; 4]; 2];
                decode_row(&row, &l, 0, 2, true, &mut back);
                for (a, b) in px.iter().zip(&back) {
                    let tol = if depth == Depth::U8 { 0.5 / 255.0 + 1e-6 } else { 1e-4 };
                    match ch {
                        Channels::Rgba => (0..4).for_each(|c| assert!((a[c] - b[c]).abs() <= tol)),
                        Channels::Rgb => (0..3).for_each(|c| assert!((a[c] - b[c]).abs() <= tol)),
                        Channels::Alpha => assert!((a[3] - b[3]).abs() <= tol),
                    }
                }
            }
        }
    }
}
