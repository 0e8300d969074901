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
    let n = layout.channels.count();
    let get = |i: usize| -> f32 {
        match layout.depth {
            Depth::U8 => f32::from(row[i]) / 255.0,
            Depth::U16 => f32::from(u16::from_ne_bytes([row[2 * i], row[2 * i + 1]])) / 65535.0,
            Depth::F32 => f32::from_ne_bytes([row[4 * i], row[4 * i + 1], row[4 * i + 2], row[4 * i + 3]]),
        }
    };
    for (k, px) in (from..to).zip(out.iter_mut()) {
        let base = k * n;
        *px = match layout.channels {
            Channels::Rgba => {
                let a = get(base + 3);
                let m = if premultiplied { 1.0 } else { a };
                [get(base) * m, get(base + 1) * m, get(base + 2) * m, a]
            }
            Channels::Rgb => [get(base), get(base + 1), get(base + 2), 1.0],
            Channels::Alpha => [0.0, 0.0, 0.0, get(base)],
        };
    }
}

/// Encodes premultiplied RGBA floats into pixels `from..` of a row; integer depths are clamped
/// to [0, 1] and rounded to the nearest code.
pub(crate) fn encode_row(row: &mut [u8], layout: &Layout, from: usize, px: &[[f32; 4]]) {
    let n = layout.channels.count();
    let mut put = |i: usize, v: f32| match layout.depth {
        Depth::U8 => row[i] = (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8,
        Depth::U16 => {
            let c = (v.clamp(0.0, 1.0) * 65535.0 + 0.5) as u16;
            row[2 * i..2 * i + 2].copy_from_slice(&c.to_ne_bytes());
        }
        Depth::F32 => row[4 * i..4 * i + 4].copy_from_slice(&v.to_ne_bytes()),
    };
    for (k, p) in px.iter().enumerate() {
        let base = (from + k) * n;
        match layout.channels {
            Channels::Rgba => {
                for (c, &v) in p.iter().enumerate() {
                    put(base + c, v);
                }
            }
            Channels::Rgb => {
                for (c, &v) in p.iter().take(3).enumerate() {
                    put(base + c, v);
                }
            }
            Channels::Alpha => put(base, p[3]),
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
