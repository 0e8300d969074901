//! Burn-in text as in the paper's Fig. 11: "Node n" (the source frame of the sprite shown, with
//! "m" when it is mirrored) and "Back f" (the background frame), drawn with a built-in 5×7 bitmap
//! font into the bottom-left corner of the output.

use crate::core::pixels::{encode_row, ImageMut};

/// Glyph rows, 5 bits each (bit 4 = left column), top row first.
fn glyph(c: char) -> Option<[u8; 7]> {
    Some(match c {
        '0' => [14, 17, 19, 21, 25, 17, 14],
        '1' => [4, 12, 4, 4, 4, 4, 14],
        '2' => [14, 17, 1, 2, 4, 8, 31],
        '3' => [30, 1, 1, 14, 1, 1, 30],
        '4' => [2, 6, 10, 18, 31, 2, 2],
        '5' => [31, 16, 30, 1, 1, 17, 14],
        '6' => [6, 8, 16, 30, 17, 17, 14],
        '7' => [31, 1, 2, 4, 8, 8, 8],
        '8' => [14, 17, 17, 14, 17, 17, 14],
        '9' => [14, 17, 17, 15, 1, 2, 12],
        'N' => [17, 25, 21, 19, 17, 17, 17],
        'o' => [0, 0, 14, 17, 17, 17, 14],
        'd' => [1, 1, 13, 19, 17, 19, 13],
        'e' => [0, 0, 14, 17, 31, 16, 14],
        'B' => [30, 17, 17, 30, 17, 17, 30],
        'a' => [0, 0, 14, 1, 15, 17, 15],
        'c' => [0, 0, 14, 16, 16, 17, 14],
        'k' => [16, 16, 18, 20, 24, 20, 18],
        'm' => [0, 0, 26, 21, 21, 21, 21],
        ' ' => [0; 7],
        _ => return None,
    })
}

/// The two burn-in lines for a frame.
#[must_use]
pub fn lines(source_frame: u32, mirrored: bool, background_frame: i64) -> [String; 2] {
    [format!("Node {source_frame}{}", if mirrored { " m" } else { "" }), format!("Back {background_frame}")]
}

/// Draws `lines` bottom-up from pixel `(x0, y0)` (the lowest line first, y up), `scale` output
/// pixels per font pixel, white with a black shadow, clipped to the image.
pub fn draw(out: &mut ImageMut<'_>, lines: &[String], x0: i32, y0: i32, scale: i32) {
    let l = *out.layout();
    let scale = scale.max(1);
    let mut put = |x: i32, y: i32, v: f32| {
        if x < l.x1 || x >= l.x2() {
            return;
        }
        if let Some(row) = out.row_mut(y) {
            encode_row(row, &l, (x - l.x1) as usize, &[[v, v, v, 1.0]]);
        }
    };
    for (li, text) in lines.iter().rev().enumerate() {
        let base = y0 + li as i32 * 9 * scale;
        for (ci, ch) in text.chars().enumerate() {
            let Some(g) = glyph(ch) else { continue };
            let gx = x0 + ci as i32 * 6 * scale;
            for pass in [0.0f32, 1.0] {
                let off = if pass == 0.0 { scale.max(1) / 2 + 1 } else { 0 };
                for (r, bits) in g.iter().enumerate() {
                    for col in 0..5 {
                        if bits & (16 >> col) == 0 {
                            continue;
                        }
                        for dy in 0..scale {
                            for dx in 0..scale {
                                // Row 0 of the glyph is its top: y up means the highest y.
                                put(gx + col * scale + dx + off, base + (6 - r as i32) * scale + dy - off, pass);
                            }
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::pixels::{Channels, Depth, Layout};

    #[test]
    fn draws_white_text_inside_the_image() {
        let l = Layout { x1: 0, y1: 0, width: 120, height: 40, channels: Channels::Rgba, depth: Depth::U8, row_stride: 480, origin: 0 };
        let mut buf = vec![0u8; 480 * 40];
        let mut img = ImageMut::new(l, &mut buf).unwrap();
        draw(&mut img, &lines(42, true, 7), 2, 2, 1);
        let white = buf.chunks(4).filter(|p| p == &[255, 255, 255, 255]).count();
        assert!(white > 60, "{white} white pixels");
        assert_eq!(lines(3, false, 9), ["Node 3".to_string(), "Back 9".to_string()]);
    }
}
