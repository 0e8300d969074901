//! Pictures of a graph for people: a contact sheet of sprites with node ids, and a plot of the
//! graph in the style of the paper's Fig. 2 (nodes in frame order, sequential edges blue,
//! crossover edges red).

use crate::core::format::GraphFile;
use crate::core::graph::EdgeKind;
use std::fmt::Write as _;

/// 3×5 bitmap digits, one row per byte (bit 2 = left column).
const DIGITS: [[u8; 5]; 10] = [
    [7, 5, 5, 5, 7],
    [2, 6, 2, 2, 7],
    [7, 1, 7, 4, 7],
    [7, 1, 7, 1, 7],
    [5, 5, 7, 1, 1],
    [7, 4, 7, 1, 7],
    [7, 4, 7, 5, 7],
    [7, 1, 1, 1, 1],
    [7, 5, 7, 5, 7],
    [7, 5, 7, 1, 7],
];

/// Draws `text` (digits; any other character as a gap, `m` as a small bar) at `(x, y)`, `scale`
/// pixels per font pixel.
fn draw_text(img: &mut image::RgbImage, x: u32, y: u32, text: &str, scale: u32, colour: [u8; 3]) {
    let mut cx = x;
    for ch in text.chars() {
        if let Some(d) = ch.to_digit(10) {
            for (row, bits) in DIGITS[d as usize].iter().enumerate() {
                for col in 0..3 {
                    if bits & (4 >> col) != 0 {
                        for dy in 0..scale {
                            for dx in 0..scale {
                                let (px, py) = (cx + col * scale + dx, y + row as u32 * scale + dy);
                                if px < img.width() && py < img.height() {
                                    img.put_pixel(px, py, image::Rgb(colour));
                                }
                            }
                        }
                    }
                }
            }
        } else if ch == 'm' || ch == 'i' {
            // "m" (mirrored) a red bar, "i" (in-between) a green one.
            let c = if ch == 'm' { [200, 40, 40] } else { [40, 200, 80] };
            for dx in 0..3 * scale {
                let (px, py) = (cx + dx, y + 2 * scale);
                if px < img.width() && py < img.height() {
                    img.put_pixel(px, py, image::Rgb(c));
                }
            }
        }
        cx += 4 * scale;
    }
}

/// A contact sheet: every `every`-th node as a thumbnail in a `cell × cell·4/3` box over a
/// checkerboard, labelled with its node id (and "m" for mirrored).
///
/// # Errors
/// A damaged sprite.
pub fn contact_sheet(g: &GraphFile, every: usize, columns: u32, cell: u32) -> Result<image::RgbImage, crate::core::format::FormatError> {
    contact_sheet_points(g, every, columns, cell, false)
}

fn line(img: &mut image::RgbImage, a: [f64; 2], b: [f64; 2], colour: [u8; 3]) {
    let n = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil() as usize).max(1);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let (x, y) = (a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t);
        if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
            img.put_pixel(x as u32, y as u32, image::Rgb(colour));
        }
    }
}

/// [`contact_sheet`], optionally with each sprite's feature points (green dots) and, where the
/// sequential edge to the next frame carries a correspondence, the point's flow there (yellow
/// segment), as the paper's Fig. 9.
///
/// # Errors
/// A damaged sprite.
pub fn contact_sheet_points(g: &GraphFile, every: usize, columns: u32, cell: u32, points: bool) -> Result<image::RgbImage, crate::core::format::FormatError> {
    contact_sheet_marks(g, every, columns, cell, points, false)
}

/// [`contact_sheet_points`], optionally with each sprite's body landmarks drawn as a skeleton
/// (the person's left side magenta, right side cyan, across the body white).
///
/// # Errors
/// A damaged sprite.
pub fn contact_sheet_marks(g: &GraphFile, every: usize, columns: u32, cell: u32, points: bool, skeleton: bool) -> Result<image::RgbImage, crate::core::format::FormatError> {
    let ids: Vec<usize> = (0..g.nodes().len()).step_by(every.max(1)).collect();
    let ch = cell * 4 / 3;
    let rows = (ids.len() as u32).div_ceil(columns).max(1);
    let mut img = image::RgbImage::new(columns * cell, rows * (ch + 12));
    for (k, &id) in ids.iter().enumerate() {
        let (ox, oy) = ((k as u32 % columns) * cell, (k as u32 / columns) * (ch + 12));
        let s = g.sprite(id as u32)?;
        let scale = (f64::from(cell - 4) / f64::from(s.width)).min(f64::from(ch - 4) / f64::from(s.height));
        for y in 0..ch {
            for x in 0..cell {
                let checker = if ((x / 8) + (y / 8)) % 2 == 0 { 70.0 } else { 95.0 };
                let (sx, sy) = ((f64::from(x) - 2.0) / scale, (f64::from(y) - 2.0) / scale);
                let mut c = [checker; 3];
                if sx >= 0.0 && sy >= 0.0 && (sx as u32) < s.width && (sy as u32) < s.height {
                    let i = ((sy as u32 * s.width + sx as u32) * 4) as usize;
                    let a = f64::from(s.rgba[i + 3]) / 255.0;
                    for (k, v) in c.iter_mut().enumerate() {
                        *v = f64::from(s.rgba[i + k]) * a + checker * (1.0 - a);
                    }
                }
                img.put_pixel(ox + x, oy + y, image::Rgb([c[0] as u8, c[1] as u8, c[2] as u8]));
            }
        }
        if points {
            let to_cell = |p: [f32; 2]| [f64::from(ox) + 2.0 + f64::from(p[0]) * scale, f64::from(oy) + 2.0 + f64::from(p[1]) * scale];
            let next = g.edges().iter().position(|e| e.from as usize == id && e.kind == EdgeKind::Sequential && g.nodes()[e.to as usize].source_frame == g.nodes()[id].source_frame + 1);
            if let Some(ei) = next {
                let e = g.edges()[ei];
                let (na, nb) = (&g.nodes()[id], &g.nodes()[e.to as usize]);
                for [k, k2] in g.matches(ei) {
                    let p = g.points(id as u32)[usize::from(*k)];
                    let q = g.points(e.to)[usize::from(*k2)];
                    // The point's position in the next frame, in this sprite's pixels.
                    let q_here = [q[0] - nb.anchor[0] + na.anchor[0] + e.d[0], q[1] - nb.anchor[1] + na.anchor[1] + e.d[1]];
                    let (a, b) = (to_cell(p), to_cell(q_here));
                    // Flow is small: draw it four times longer so it shows.
                    line(&mut img, a, [a[0] + (b[0] - a[0]) * 4.0, a[1] + (b[1] - a[1]) * 4.0], [250, 220, 40]);
                }
            }
            for p in g.points(id as u32) {
                let c = to_cell(*p);
                for dy in -1i32..=1 {
                    for dx in -1i32..=1 {
                        let (x, y) = (c[0] as i32 + dx, c[1] as i32 + dy);
                        if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
                            img.put_pixel(x as u32, y as u32, image::Rgb([40, 230, 60]));
                        }
                    }
                }
            }
        }
        if skeleton {
            let lm = g.landmarks(id as u32);
            let to_cell = |p: [f32; 3]| [f64::from(ox) + 2.0 + f64::from(p[0]) * scale, f64::from(oy) + 2.0 + f64::from(p[1]) * scale];
            for &(a, b) in &crate::core::graph::SKELETON {
                if let (Some(p), Some(q)) = (lm.get(a), lm.get(b)) {
                    if p[2] > 0.5 && q[2] > 0.5 {
                        // Left side magenta, right side cyan, the middle white.
                        let colour = if a % 2 == 1 && b % 2 == 1 { [240, 60, 220] } else if a % 2 == 0 && b % 2 == 0 { [60, 220, 240] } else { [240, 240, 240] };
                        line(&mut img, to_cell(*p), to_cell(*q), colour);
                    }
                }
            }
        }
        let label = format!("{id}{}{}", if g.nodes()[id].mirrored { "m" } else { "" }, if g.inbetween(id as u32).is_some() { "i" } else { "" });
        draw_text(&mut img, ox + 2, oy + ch + 3, &label, 1, [235, 235, 235]);
    }
    Ok(img)
}

/// A sheet of in-between chains, as the paper's Fig. 10: one row per chain, `S_i`, its in-between
/// sprites `I_1 … I_k` (labels marked green) and `S_j`, each in a cell of its own with its anchor
/// at the cell's foot and drawn at its scale along the chain (Sec. III-C). At most `limit` chains,
/// evenly spread.
///
/// # Errors
/// A damaged sprite.
pub fn inbetween_sheet(g: &GraphFile, limit: usize, cell: u32) -> Result<image::RgbImage, crate::core::format::FormatError> {
    let mut chains: Vec<(u32, u32, u16)> = g.meta().inbetweens.iter().map(|r| (r.from, r.to, r.steps)).collect();
    chains.sort_unstable();
    chains.dedup();
    let step = chains.len().div_ceil(limit.max(1)).max(1);
    let shown: Vec<_> = chains.iter().step_by(step).collect();
    let most = shown.iter().map(|c| u32::from(c.2)).max().unwrap_or(1) + 2;
    let ch = cell * 4 / 3;
    let th = ch + 12;
    let mut img = image::RgbImage::new(most * cell, (shown.len() as u32).max(1) * th);
    for (row, &&(from, to, steps)) in shown.iter().enumerate() {
        let oy = row as u32 * th;
        for y in 0..ch {
            for x in 0..most * cell {
                let c = if ((x / 8) + (y / 8)) % 2 == 0 { 70 } else { 95 };
                img.put_pixel(x, oy + y, image::Rgb([c, c, c]));
            }
        }
        // Walk the chain from S_i: each node's place (S_i's pixels) and scale.
        let mut nodes = vec![(from, [0.0f64, 0.0], 1.0f64)];
        for m in 1..=u32::from(steps) + 1 {
            let (at, pos, scale) = *nodes.last().unwrap_or(&(from, [0.0, 0.0], 1.0));
            let next = g.edges().iter().find(|e| e.from == at && e.kind == EdgeKind::Inbetween && g.inbetween(e.to).map_or(m == u32::from(steps) + 1 && e.to == to, |r| r.from == from && r.to == to && u32::from(r.step) == m));
            let Some(e) = next else { break };
            nodes.push((e.to, [pos[0] + scale * f64::from(e.d[0]), pos[1] + scale * f64::from(e.d[1])], scale * f64::from(e.s)));
        }
        // One scale for the row: every node fits its cell.
        let k0 = nodes.iter().map(|&(id, _, sc)| { let n = &g.nodes()[id as usize]; (f64::from(cell - 6) / (f64::from(n.bbox.w) * sc)).min(f64::from(ch - 6) / (f64::from(n.bbox.h) * sc)) }).fold(f64::INFINITY, f64::min);
        for (col, &(id, _, sc)) in nodes.iter().enumerate() {
            let ox = col as u32 * cell;
            let foot = [f64::from(ox) + f64::from(cell) / 2.0, f64::from(oy + ch) - 3.0];
            blit(&mut img, g, id, foot, k0 * sc, [ox, oy, cell, ch], [1.0; 3])?;
            let n = &g.nodes()[id as usize];
            let label = format!("{id}{}{}", if n.mirrored { "m" } else { "" }, if g.inbetween(id).is_some() { "i" } else { "" });
            draw_text(&mut img, ox + 2, oy + ch + 3, &label, 1, [235, 235, 235]);
        }
    }
    Ok(img)
}


/// Draws sprite `id` into `img` with its anchor at `at` (image pixels) and `scale` image pixels
/// per sprite pixel, inside the clip rectangle `clip = [x, y, w, h]`; `tint` multiplies its colour
/// (1 = as is), and `over` = false paints over the checkerboard, true alpha-blends on what is
/// there.
fn blit(img: &mut image::RgbImage, g: &GraphFile, id: u32, at: [f64; 2], scale: f64, clip: [u32; 4], tint: [f64; 3]) -> Result<(), crate::core::format::FormatError> {
    let s = g.sprite(id)?;
    let a = g.nodes()[id as usize].anchor;
    let [cx, cy, cw, ch] = clip;
    for y in cy..cy + ch {
        for x in cx..cx + cw {
            let sx = (f64::from(x) + 0.5 - at[0]) / scale + f64::from(a[0]);
            let sy = (f64::from(y) + 0.5 - at[1]) / scale + f64::from(a[1]);
            if sx < 0.0 || sy < 0.0 || sx as u32 >= s.width || sy as u32 >= s.height {
                continue;
            }
            let i = ((sy as u32 * s.width + sx as u32) * 4) as usize;
            let al = f64::from(s.rgba[i + 3]) / 255.0;
            let px = img.get_pixel_mut(x, y);
            for k in 0..3 {
                let v = f64::from(s.rgba[i + k]) * tint[k];
                px.0[k] = (v * al + f64::from(px.0[k]) * (1.0 - al)).round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    Ok(())
}

/// Whether edge `e` joins an original to a mirror (or back): it turns the figure round.
#[must_use]
pub fn turns(nodes: &[crate::core::graph::Node], e: &crate::core::graph::Edge) -> bool {
    nodes.get(e.from as usize).map(|n| n.mirrored) != nodes.get(e.to as usize).map(|n| n.mirrored)
}

/// A sheet of crossover transitions, one per row-cell: the sprite the edge leaves (`from`), the
/// sprite it enters (`to`), and the two overlaid as the synthesis places them (`to` at `from`'s
/// anchor plus `d`, scaled by `s`, Sec. III-C) with `from` in red and `to` in cyan, so a good
/// transition looks grey and a pop shows as colour fringes. Each unordered pair of sprites is
/// shown once; at most `limit` transitions, evenly spread over the graph's crossover edges (with
/// `only_turns`, over those that [`turns`]).
///
/// # Errors
/// A damaged sprite.
pub fn crossover_sheet(g: &GraphFile, limit: usize, columns: u32, cell: u32, only_turns: bool) -> Result<image::RgbImage, crate::core::format::FormatError> {
    let mut seen = std::collections::HashSet::new();
    let nodes = g.nodes();
    let edges: Vec<crate::core::graph::Edge> = g.edges().iter().filter(|e| e.kind == EdgeKind::Crossover && (!only_turns || turns(nodes, e)) && seen.insert((e.from.min(e.to), e.from.max(e.to)))).copied().collect();
    let step = edges.len().div_ceil(limit.max(1)).max(1);
    let shown: Vec<_> = edges.iter().step_by(step).collect();
    let ch = cell * 4 / 3;
    let per_row = columns.max(1);
    let rows = (shown.len() as u32).div_ceil(per_row).max(1);
    let (tw, th) = (3 * cell + 8, ch + 12);
    let mut img = image::RgbImage::new(per_row * tw, rows * th);
    for (k, e) in shown.iter().enumerate() {
        let (ox, oy) = ((k as u32 % per_row) * tw, (k as u32 / per_row) * th);
        for y in 0..ch {
            for x in 0..3 * cell {
                let c = if x >= 2 * cell { 40 } else if ((x / 8) + (y / 8)) % 2 == 0 { 70 } else { 95 };
                img.put_pixel(ox + x, oy + y, image::Rgb([c, c, c]));
            }
        }
        let (a, b) = (&nodes[e.from as usize], &nodes[e.to as usize]);
        let (fs, ts) = (g.sprite(e.from)?, g.sprite(e.to)?);
        // One scale for the cell: `from` at k, `to` at k·s, both fitting.
        let s = f64::from(e.s);
        let fit = |w: u32, h: u32, m: f64| (f64::from(cell - 6) / (f64::from(w) * m)).min(f64::from(ch - 6) / (f64::from(h) * m));
        let k0 = fit(fs.width, fs.height, 1.0).min(fit(ts.width, ts.height, s));
        let foot = |col: u32| [f64::from(ox + col * cell) + f64::from(cell) / 2.0, f64::from(oy + ch) - 3.0];
        blit(&mut img, g, e.from, foot(0), k0, [ox, oy, cell, ch], [1.0; 3])?;
        blit(&mut img, g, e.to, foot(1), k0 * s, [ox + cell, oy, cell, ch], [1.0; 3])?;
        // Overlay: `from`'s anchor at the foot, `to`'s at the foot plus d (from's pixels).
        let at = foot(2);
        let at_to = [at[0] + f64::from(e.d[0]) * k0, at[1] + f64::from(e.d[1]) * k0];
        let clip = [ox + 2 * cell, oy, cell, ch];
        blit(&mut img, g, e.from, at, k0, clip, [1.0, 0.0, 0.0])?;
        // Cyan on top at half strength so both show.
        let before = img.clone();
        blit(&mut img, g, e.to, at_to, k0 * s, clip, [0.0, 1.0, 1.0])?;
        for y in oy..oy + ch {
            for x in ox + 2 * cell..ox + 3 * cell {
                let (p, q) = (before.get_pixel(x, y).0, img.get_pixel(x, y).0);
                img.put_pixel(x, y, image::Rgb([p[0].max(q[0]), q[1].max(p[1]), q[2].max(p[2])]));
            }
        }
        let label = format!("{}{} {}{}", e.from, if a.mirrored { "m" } else { "" }, e.to, if b.mirrored { "m" } else { "" });
        draw_text(&mut img, ox + 2, oy + ch + 3, &label, 1, [235, 235, 235]);
    }
    Ok(img)
}

/// An SVG of the graph: originals on one row, mirrors on another, x by source frame; sequential
/// edges blue, crossover edges red arcs (Fig. 2).
#[must_use]
pub fn plot_svg(g: &GraphFile) -> String {
    let nodes = g.nodes();
    let max_frame = nodes.iter().map(|n| n.source_frame).max().unwrap_or(0).max(1) as f64;
    let (w, h) = (1600.0, 520.0);
    let pos = |i: usize| {
        let n = &nodes[i];
        let x: f64 = 40.0 + (w - 80.0) * f64::from(n.source_frame) / max_frame;
        let y: f64 = if n.mirrored { 360.0 } else { 160.0 };
        (x, y)
    };
    let mut s = String::new();
    let _ = writeln!(s, r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">"#);
    let _ = writeln!(s, r##"<rect width="100%" height="100%" fill="#fbfbf8"/>"##);
    let _ = writeln!(s, r##"<text x="40" y="30" font-family="sans-serif" font-size="16">{} nodes: originals (top) and mirrors (bottom) by source frame; sequential edges blue, crossover edges red, in-between chains green</text>"##, nodes.len());
    for e in g.edges() {
        let (a, b) = (pos(e.from as usize), pos(e.to as usize));
        match e.kind {
            EdgeKind::Sequential => {
                let _ = writeln!(s, r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#2f6fdb" stroke-width="2"/>"##, a.0, a.1, b.0, b.1);
            }
            EdgeKind::Crossover | EdgeKind::Inbetween => {
                let colour = if e.kind == EdgeKind::Crossover { "#d8362f" } else { "#1a9a4a" };
                let lift = if (a.1 - b.1).abs() < 1.0 { -(a.0 - b.0).abs().min(300.0) * 0.35 } else { 0.0 };
                let (mx, my) = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0 + if a.1 > 200.0 && b.1 > 200.0 { -lift } else { lift });
                let _ = writeln!(s, r##"<path d="M{:.1},{:.1} Q{:.1},{:.1} {:.1},{:.1}" fill="none" stroke="{colour}" stroke-opacity="0.35" stroke-width="1"/>"##, a.0, a.1, mx, my, b.0, b.1);
            }
        }
    }
    for i in 0..nodes.len() {
        let (x, y) = pos(i);
        let _ = writeln!(s, r##"<circle cx="{x:.1}" cy="{y:.1}" r="2.2" fill="#222"/>"##);
    }
    s.push_str("</svg>\n");
    s
}
/// `pictures` in rows of `columns`, each in a cell as large as the largest, 4 px apart on dark
/// grey.
#[must_use]
pub fn montage(pictures: &[image::RgbImage], columns: usize) -> image::RgbImage {
    let columns = columns.clamp(1, pictures.len().max(1));
    let (cw, ch) = pictures.iter().fold((0, 0), |(w, h), p| (w.max(p.width()), h.max(p.height())));
    let rows = pictures.len().div_ceil(columns);
    let gap = 4;
    let (w, h) = (columns as u32 * (cw + gap) + gap, rows as u32 * (ch + gap) + gap);
    let mut out = image::RgbImage::from_pixel(if cw == 0 { 0 } else { w }, if ch == 0 { 0 } else { h }, image::Rgb([40, 40, 40]));
    for (k, p) in pictures.iter().enumerate() {
        let (x, y) = (gap + (k % columns) as u32 * (cw + gap), gap + (k / columns) as u32 * (ch + gap));
        image::imageops::replace(&mut out, p, i64::from(x), i64::from(y));
    }
    out
}

