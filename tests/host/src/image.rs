//! Host-side images: what tests build as backgrounds and read back from renders.

/// Channel depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Depth {
    /// 8-bit.
    Byte,
    /// 16-bit.
    Short,
    /// 16-bit half float (the plugin must refuse it).
    Half,
    /// 32-bit float.
    Float,
}

impl Depth {
    /// OpenFX name.
    pub fn name(self) -> &'static str {
        match self {
            Depth::Byte => "OfxBitDepthByte",
            Depth::Short => "OfxBitDepthShort",
            Depth::Half => "OfxBitDepthHalf",
            Depth::Float => "OfxBitDepthFloat",
        }
    }
    /// Bytes per channel.
    pub fn bytes(self) -> usize {
        match self {
            Depth::Byte => 1,
            Depth::Short | Depth::Half => 2,
            Depth::Float => 4,
        }
    }
    /// Largest code (1 for float).
    pub fn max_code(self) -> f64 {
        match self {
            Depth::Byte => 255.0,
            Depth::Short => 65535.0,
            Depth::Half | Depth::Float => 1.0,
        }
    }
}

/// Components.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Comps {
    /// RGBA
    Rgba,
    /// RGB
    Rgb,
    /// Alpha
    Alpha,
}

impl Comps {
    /// OpenFX name.
    pub fn name(self) -> &'static str {
        match self {
            Comps::Rgba => "OfxImageComponentRGBA",
            Comps::Rgb => "OfxImageComponentRGB",
            Comps::Alpha => "OfxImageComponentAlpha",
        }
    }
    /// Parses an OpenFX name.
    pub fn parse(s: &str) -> Option<Comps> {
        [Comps::Rgba, Comps::Rgb, Comps::Alpha].into_iter().find(|c| c.name() == s)
    }
    /// Channels.
    pub fn count(self) -> usize {
        match self {
            Comps::Rgba => 4,
            Comps::Rgb => 3,
            Comps::Alpha => 1,
        }
    }
}

/// An image as the host holds it: rows from `bounds.y1` upwards, no padding, native byte order.
/// `negative_row_bytes` makes the host hand it to the plugin top row first with negative rowBytes.
#[derive(Debug, Clone, PartialEq)]
pub struct HostImage {
    /// x1, y1, x2, y2 (pixels).
    pub bounds: [i32; 4],
    /// Depth.
    pub depth: Depth,
    /// Components.
    pub comps: Comps,
    /// Hand over with negative rowBytes.
    pub negative_row_bytes: bool,
    /// Pixel aspect ratio.
    pub pixel_aspect: f64,
    /// Pixel bytes.
    pub data: Vec<u8>,
}

impl HostImage {
    /// A zeroed image.
    pub fn new(bounds: [i32; 4], depth: Depth, comps: Comps) -> Self {
        let w = (bounds[2] - bounds[0]).max(0) as usize;
        let h = (bounds[3] - bounds[1]).max(0) as usize;
        HostImage { bounds, depth, comps, negative_row_bytes: false, pixel_aspect: 1.0, data: vec![0; w * h * comps.count() * depth.bytes()] }
    }

    /// Width.
    pub fn width(&self) -> usize {
        (self.bounds[2] - self.bounds[0]) as usize
    }

    /// Height.
    pub fn height(&self) -> usize {
        (self.bounds[3] - self.bounds[1]) as usize
    }

    /// Bytes per row.
    pub fn row_len(&self) -> usize {
        self.width() * self.comps.count() * self.depth.bytes()
    }

    fn index(&self, x: i32, y: i32, c: usize) -> usize {
        let (ix, iy) = ((x - self.bounds[0]) as usize, (y - self.bounds[1]) as usize);
        (iy * self.width() + ix) * self.comps.count() * self.depth.bytes() + c * self.depth.bytes()
    }

    /// Raw code of channel `c` at (x, y) (float value for float images).
    pub fn code(&self, x: i32, y: i32, c: usize) -> f64 {
        let i = self.index(x, y, c);
        match self.depth {
            Depth::Byte => f64::from(self.data[i]),
            Depth::Short | Depth::Half => f64::from(u16::from_ne_bytes([self.data[i], self.data[i + 1]])),
            Depth::Float => f64::from(f32::from_ne_bytes(self.data[i..i + 4].try_into().expect("4 bytes"))),
        }
    }

    /// Sets channel `c` at (x, y) from a value in 0..1 (rounded for integer depths).
    pub fn set(&mut self, x: i32, y: i32, c: usize, v: f64) {
        let i = self.index(x, y, c);
        match self.depth {
            Depth::Byte => self.data[i] = (v.clamp(0.0, 1.0) * 255.0).round() as u8,
            Depth::Short | Depth::Half => self.data[i..i + 2].copy_from_slice(&((v.clamp(0.0, 1.0) * 65535.0).round() as u16).to_ne_bytes()),
            Depth::Float => self.data[i..i + 4].copy_from_slice(&(v as f32).to_ne_bytes()),
        }
    }

    /// Channel `c` at (x, y) in 0..1.
    pub fn value(&self, x: i32, y: i32, c: usize) -> f64 {
        self.code(x, y, c) / self.depth.max_code()
    }

    /// Whether (x, y) is inside.
    pub fn contains(&self, x: i32, y: i32) -> bool {
        x >= self.bounds[0] && x < self.bounds[2] && y >= self.bounds[1] && y < self.bounds[3]
    }

    /// The bytes as handed to the plugin (rows reversed for negative rowBytes).
    pub(crate) fn to_host_order(&self) -> Vec<u8> {
        if !self.negative_row_bytes || self.height() == 0 {
            return self.data.clone();
        }
        self.data.chunks(self.row_len()).rev().flatten().copied().collect()
    }

    /// Takes bytes back from plugin order.
    pub(crate) fn fill_from_host_order(&mut self, bytes: &[u8]) {
        if !self.negative_row_bytes || self.height() == 0 {
            self.data.copy_from_slice(bytes);
        } else {
            self.data = bytes.chunks(self.row_len()).rev().flatten().copied().collect();
        }
    }
}
