//! sRGB transfer functions (IEC 61966-2-1), for the `spriteColour` choice: sprites are stored as
//! filmed (sRGB-encoded); hosts with a linear working space (Natron) want them decoded.

/// How sprite colours are handed to the host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ColourMode {
    /// Decode the stored sRGB values to linear light (Natron's linear float working space).
    SrgbToLinear,
    /// Pass the stored values through as filmed (Resolve, or any display-referred host).
    AsFilmed,
}

/// The sRGB decoding function: encoded value in [0, 1] to linear light.
///
/// Reference: IEC 61966-2-1:1999, the piecewise sRGB electro-optical transfer function.
#[must_use]
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// The sRGB encoding function: linear light in [0, 1] to the encoded value.
#[must_use]
pub fn linear_to_srgb(v: f32) -> f32 {
    if v <= 0.003_130_8 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// A 256-entry table from an 8-bit code to the value the compositor uses in `mode`.
#[must_use]
pub fn decode_table(mode: ColourMode) -> [f32; 256] {
    let mut t = [0.0f32; 256];
    for (i, v) in t.iter_mut().enumerate() {
        let e = i as f32 / 255.0;
        *v = match mode {
            ColourMode::SrgbToLinear => srgb_to_linear(e),
            ColourMode::AsFilmed => e,
        };
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_known_points() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        // sRGB 0.5 is about 21.4% linear light.
        assert!((srgb_to_linear(0.5) - 0.214_041).abs() < 1e-5);
        for i in 0..=100 {
            let v = i as f32 / 100.0;
            assert!((linear_to_srgb(srgb_to_linear(v)) - v).abs() < 1e-5, "{v}");
        }
    }

    #[test]
    fn tables_differ_by_mode() {
        let lin = decode_table(ColourMode::SrgbToLinear);
        let raw = decode_table(ColourMode::AsFilmed);
        assert_eq!(raw[255], 1.0);
        assert!((raw[128] - 128.0 / 255.0).abs() < 1e-7);
        assert!(lin[128] < raw[128]);
    }
}
