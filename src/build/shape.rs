//! Shape comparison for crossover edges, the coarse stages of Sec. III-B: the bounding-box aspect
//! ratio (Eq. 1) and shape contexts on points sampled along the sprite's contours (Eq. 2–3): its
//! outer contour and the inner ones around holes (a gap between an arm and the body).
//!
//! Reference: J. Kobayashi, C. Bi, S. Takahashi, "Sophisticated Construction and Search of 2D
//! Motion Graphs for Synthesizing Videos", Sec. III-B; S. Belongie, J. Malik, J. Puzicha, "Shape
//! matching and object recognition using shape contexts", IEEE TPAMI 24(4), 2002,
//! doi:10.1109/34.993558.

/// Radial bins of a shape context (Belongie et al.'s usual choice).
pub const RADIAL_BINS: usize = 5;
/// Angular bins of a shape context.
pub const ANGULAR_BINS: usize = 12;
/// Length of one shape-context histogram.
pub const BINS: usize = RADIAL_BINS * ANGULAR_BINS;

/// Eq. (1): aspect-ratio dissimilarity `D_a = |a_i − a_j| / a_i + |a_i − a_j| / a_j`, `a = w / h`.
#[must_use]
pub fn aspect_dissimilarity(a_i: f64, a_j: f64) -> f64 {
    let d = (a_i - a_j).abs();
    d / a_i + d / a_j
}

/// The outer contour of the largest blob of a mask (`w × h`, non-zero = inside), traced with
/// Moore-neighbour tracing from the first inside pixel in raster order, as pixel centres in order.
/// Empty for an empty mask.
#[must_use]
pub fn outer_contour(mask: &[u8], w: usize, h: usize) -> Vec<[f32; 2]> {
    let inside = |x: i64, y: i64| x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h && mask[y as usize * w + x as usize] != 0;
    let Some(start) = (0..w * h).find(|&i| mask[i] != 0) else { return Vec::new() };
    let (sx, sy) = ((start % w) as i64, (start / w) as i64);
    // Clockwise neighbours starting west.
    const N: [(i64, i64); 8] = [(-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1), (0, 1), (-1, 1)];
    let mut out = vec![[sx as f32 + 0.5, sy as f32 + 0.5]];
    let (mut cx, mut cy) = (sx, sy);
    // We entered the start pixel from the west (its west neighbour is outside by raster order).
    let mut back = 0usize;
    let limit = 4 * w * h + 8;
    for _ in 0..limit {
        let mut found = None;
        for k in 1..=8 {
            let d = (back + k) % 8;
            let (nx, ny) = (cx + N[d].0, cy + N[d].1);
            if inside(nx, ny) {
                found = Some((nx, ny, d));
                break;
            }
        }
        let Some((nx, ny, d)) = found else { break }; // isolated pixel
        // The new backtrack direction points from the new pixel to the previous neighbour checked.
        back = (d + 4 + 1) % 8;
        cx = nx;
        cy = ny;
        if cx == sx && cy == sy {
            break;
        }
        out.push([cx as f32 + 0.5, cy as f32 + 0.5]);
    }
    out
}

/// `n` points spaced uniformly by arc length along a closed contour.
#[must_use]
pub fn resample(contour: &[[f32; 2]], n: usize) -> Vec<[f32; 2]> {
    if contour.is_empty() || n == 0 {
        return Vec::new();
    }
    let m = contour.len();
    let seg = |i: usize| {
        let (a, b) = (contour[i], contour[(i + 1) % m]);
        ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt()
    };
    let total: f32 = (0..m).map(seg).sum();
    if total <= 0.0 {
        return vec![contour[0]; n];
    }
    let step = total / n as f32;
    let mut out = Vec::with_capacity(n);
    let (mut i, mut acc) = (0usize, 0.0f32);
    for k in 0..n {
        let target = k as f32 * step;
        while acc + seg(i) < target && i < m - 1 {
            acc += seg(i);
            i += 1;
        }
        let l = seg(i).max(1e-6);
        let t = ((target - acc) / l).clamp(0.0, 1.0);
        let (a, b) = (contour[i], contour[(i + 1) % m]);
        out.push([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]);
    }
    out
}

/// Shape contexts of contour points already normalised by the sprite height: for each point, a
/// log-polar histogram (radius from 1/16 to 2 heights in [`RADIAL_BINS`] log steps, clamped at
/// both ends; [`ANGULAR_BINS`] angles) of where the other points fall, normalised to sum 1.
/// These are the feature vectors `f_{i,k}` of Eq. (2).
#[must_use]
pub fn shape_contexts(points: &[[f32; 2]]) -> Vec<[f32; BINS]> {
    contexts_against(points, points)
}

/// Shape contexts of `centres` counting the points of `others` (a centre that is also among the
/// others is skipped by distance 0). With `others` the dense contour, a descriptor barely depends
/// on where along the contour the uniform samples happen to start.
#[must_use]
pub fn contexts_against(centres: &[[f32; 2]], others: &[[f32; 2]]) -> Vec<[f32; BINS]> {
    let points = centres;
    let n = others.len();
    let (r_min, r_max) = (1.0f32 / 16.0, 2.0f32);
    let log_span = (r_max / r_min).ln();
    points
        .iter()
        .map(|p| {
            let mut hist = [0.0f32; BINS];
            let mut counted = 0usize;
            for q in others {
                if q == p {
                    continue;
                }
                counted += 1;
                let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
                let r = (dx * dx + dy * dy).sqrt().max(r_min);
                let rb = (((r / r_min).ln() / log_span) * RADIAL_BINS as f32).floor().clamp(0.0, RADIAL_BINS as f32 - 1.0) as usize;
                let a = dy.atan2(dx) + std::f32::consts::PI;
                let ab = ((a / std::f32::consts::TAU) * ANGULAR_BINS as f32).floor().clamp(0.0, ANGULAR_BINS as f32 - 1.0) as usize;
                hist[rb * ANGULAR_BINS + ab] += 1.0;
            }
            let s = counted.max(1).min(n.max(1)) as f32;
            hist.iter_mut().for_each(|v| *v /= s);
            hist
        })
        .collect()
}

/// Lanes [`distance_sq`] sums in: the histogram's length is a multiple, and the sum vectorises.
const LANES: usize = 4;
const _: () = assert!(BINS % LANES == 0);

/// The squared Euclidean distance between two shape-context histograms.
fn distance_sq(a: &[f32; BINS], b: &[f32; BINS]) -> f32 {
    let mut lanes = [0f32; LANES];
    for (x, y) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
        for k in 0..LANES {
            let d = x[k] - y[k];
            lanes[k] += d * d;
        }
    }
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3])
}

/// Eq. (2)–(3): `D_c = Σ_k ‖f_{i,k} − f_{j,m*}‖ / N_i + Σ_k ‖f_{j,k} − f_{i,n*}‖ / N_j`, each
/// descriptor matched to its nearest descriptor of the other sprite, both ways.
#[must_use]
pub fn shape_context_dissimilarity(fi: &[[f32; BINS]], fj: &[[f32; BINS]]) -> f64 {
    if fi.is_empty() || fj.is_empty() {
        return f64::INFINITY;
    }
    // Each pair's distance once, for both ways: the nearest of `fj` to each of `fi` (by row) and
    // of `fi` to each of `fj` (by column); squared until the nearest is found.
    let (mut by_row, mut by_column) = (vec![f32::MAX; fi.len()], vec![f32::MAX; fj.len()]);
    for (x, row) in fi.iter().zip(by_row.iter_mut()) {
        for (y, column) in fj.iter().zip(by_column.iter_mut()) {
            let d = distance_sq(x, y);
            *row = row.min(d);
            *column = column.min(d);
        }
    }
    let mean = |nearest: &[f32]| nearest.iter().map(|&d| f64::from(d.sqrt())).sum::<f64>() / nearest.len() as f64;
    mean(&by_row) + mean(&by_column)
}

/// Fewest pixels a hole needs, as a share of the sprite's height squared, for its contour to count
/// in [`contours`]: `(h / 24)²`, a gap about as wide as a wrist; smaller holes are noise of the matte.
pub const MIN_HOLE_SHARE: f64 = 1.0 / 576.0;

/// [`MIN_HOLE_SHARE`] of a figure `h` pixels high, in pixels.
#[must_use]
pub fn min_hole(h: usize) -> usize {
    (MIN_HOLE_SHARE * (h * h) as f64).ceil() as usize
}

/// The contours of the largest blob of a mask (`w × h`, non-zero = inside): its outer contour
/// first, then one inner contour per hole of at least `min_hole` pixels (background enclosed by
/// the blob, 8-connected), each traced around the hole's own pixels, in raster order of the holes.
#[must_use]
pub fn contours(mask: &[u8], w: usize, h: usize, min_hole: usize) -> Vec<Vec<[f32; 2]>> {
    let (labels, comps) = crate::build::segment::components(mask, w, h);
    let Some(blob) = comps.iter().max_by_key(|c| (c.area, std::cmp::Reverse(c.label))) else { return Vec::new() };
    let body: Vec<u8> = labels.iter().map(|&l| if l == blob.label { 255 } else { 0 }).collect();
    let mut out = vec![outer_contour(&body, w, h)];
    // Holes: 4-connected background not reaching the border (4-connected, so a diagonal gap in
    // the 8-connected blob does not let the outside in).
    let outside: Vec<u8> = body.iter().map(|&m| if m == 0 { 255 } else { 0 }).collect();
    let (hole_labels, holes) = crate::build::segment::components4(&outside, w, h);
    for hole in holes {
        let [x, y, hw, hh] = hole.bbox;
        if hole.area < min_hole.max(1) || x == 0 || y == 0 || x + hw == w || y + hh == h {
            continue;
        }
        let m: Vec<u8> = hole_labels.iter().map(|&l| if l == hole.label { 255 } else { 0 }).collect();
        out.push(outer_contour(&m, w, h));
    }
    out
}

fn length(c: &[[f32; 2]]) -> f32 {
    (0..c.len()).map(|i| { let (a, b) = (c[i], c[(i + 1) % c.len()]); (b[0] - a[0]).hypot(b[1] - a[1]) }).sum()
}

/// `n` points spread over closed contours by arc length: each contour gets its share of `n` by
/// its length (largest remainders first, so the counts sum to `n`), spaced uniformly along it.
#[must_use]
pub fn sample_contours(contours: &[Vec<[f32; 2]>], n: usize) -> Vec<[f32; 2]> {
    let lengths: Vec<f32> = contours.iter().map(|c| length(c)).collect();
    let total: f32 = lengths.iter().sum();
    if total <= 0.0 || n == 0 {
        return contours.first().map(|c| resample(c, n)).unwrap_or_default();
    }
    let exact: Vec<f32> = lengths.iter().map(|l| l / total * n as f32).collect();
    let mut counts: Vec<usize> = exact.iter().map(|e| e.floor() as usize).collect();
    let mut order: Vec<usize> = (0..contours.len()).collect();
    order.sort_by(|&i, &j| (exact[j] - exact[j].floor()).total_cmp(&(exact[i] - exact[i].floor())).then(i.cmp(&j)));
    let short = n - counts.iter().sum::<usize>();
    for &i in order.iter().take(short) {
        counts[i] += 1;
    }
    contours.iter().zip(counts).flat_map(|(c, k)| resample(c, k)).collect()
}

/// The contour descriptor of a sprite mask (Eq. 2–3 as the paper defines it): `n` points sampled
/// uniformly by arc length over the outer contour and the inner contours of holes of at least
/// [`MIN_HOLE_SHARE`] of `h²` pixels ([`contours`], [`sample_contours`]), normalised by the mask's
/// box height (Fig. 3(b)), and the shape context of each point over the other sampled points.
#[must_use]
pub fn describe(mask: &[u8], w: usize, h: usize, n: usize) -> (Vec<[f32; 2]>, Vec<[f32; BINS]>) {
    let hn = h.max(1) as f32;
    let pts: Vec<[f32; 2]> = sample_contours(&contours(mask, w, h, min_hole(h)), n).into_iter().map(|p| [p[0] / hn, p[1] / hn]).collect();
    let sc = shape_contexts(&pts);
    (pts, sc)
}

/// A cheap whole-sprite summary for the shortlist: the mean of its shape contexts.
#[must_use]
pub fn summary(sc: &[[f32; BINS]]) -> [f32; BINS] {
    let mut m = [0.0f32; BINS];
    for h in sc {
        for (a, b) in m.iter_mut().zip(h) {
            *a += b;
        }
    }
    let n = sc.len().max(1) as f32;
    m.iter_mut().for_each(|v| *v /= n);
    m
}

/// Mirrors shape contexts left-right (angle θ ↦ π − θ), so a mirrored sprite's descriptors come
/// without re-tracing it.
#[must_use]
pub fn mirror_contexts(sc: &[[f32; BINS]]) -> Vec<[f32; BINS]> {
    sc.iter()
        .map(|h| {
            let mut out = [0.0f32; BINS];
            for r in 0..RADIAL_BINS {
                for a in 0..ANGULAR_BINS {
                    // Bin a covers angles [a, a+1)·30° − 180°; mirroring x maps angle φ to π − φ.
                    let m = (ANGULAR_BINS + ANGULAR_BINS / 2 - 1 - a) % ANGULAR_BINS;
                    out[r * ANGULAR_BINS + m] = h[r * ANGULAR_BINS + a];
                }
            }
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect_mask(w: usize, h: usize, x0: usize, y0: usize, x1: usize, y1: usize) -> Vec<u8> {
        (0..w * h).map(|i| if (x0..x1).contains(&(i % w)) && (y0..y1).contains(&(i / w)) { 255 } else { 0 }).collect()
    }

    #[test]
    fn aspect_is_symmetric_and_zero_on_equal() {
        assert_eq!(aspect_dissimilarity(0.5, 0.5), 0.0);
        assert!((aspect_dissimilarity(0.5, 1.0) - aspect_dissimilarity(1.0, 0.5)).abs() < 1e-12);
        assert!((aspect_dissimilarity(0.5, 1.0) - 1.5).abs() < 1e-12);
    }

    #[test]
    fn contour_of_a_rectangle_walks_its_border() {
        let m = rect_mask(10, 8, 2, 1, 7, 6);
        let c = outer_contour(&m, 10, 8);
        // The border of a 5×5 square has 16 pixels.
        assert_eq!(c.len(), 16);
        assert!(c.iter().all(|p| p[0] == 2.5 || p[0] == 6.5 || p[1] == 1.5 || p[1] == 5.5));
        let r = resample(&c, 32);
        assert_eq!(r.len(), 32);
    }

    #[test]
    fn shape_contexts_tell_shapes_apart() {
        let tall = rect_mask(20, 40, 5, 2, 15, 38);
        let tall2 = rect_mask(22, 40, 6, 3, 16, 39);
        let wide = rect_mask(40, 20, 2, 5, 38, 15);
        let (_, a) = describe(&tall, 20, 40, 48);
        let (_, b) = describe(&tall2, 22, 40, 48);
        let (_, c) = describe(&wide, 40, 20, 48);
        let same = shape_context_dissimilarity(&a, &b);
        let other = shape_context_dissimilarity(&a, &c);
        assert!(same < other * 0.5, "same {same} other {other}");
        assert!((shape_context_dissimilarity(&a, &c) - shape_context_dissimilarity(&c, &a)).abs() < 1e-9);
        assert!(a.iter().all(|h| (h.iter().sum::<f32>() - 1.0).abs() < 1e-4));
    }

    #[test]
    fn shape_context_dissimilarity_is_eq_2_and_3_taken_directly() {
        // Eq. 2–3 written out in f64 (each way's nearest by its own loop) on an arm loop against
        // a block and a wide bar, sprites of different descriptor counts.
        let direct = |fi: &[[f32; BINS]], fj: &[[f32; BINS]]| {
            let near = |x: &[f32; BINS], b: &[[f32; BINS]]| b.iter().map(|y| x.iter().zip(y).map(|(p, q)| (f64::from(*p) - f64::from(*q)).powi(2)).sum::<f64>().sqrt()).fold(f64::MAX, f64::min);
            fi.iter().map(|x| near(x, fj)).sum::<f64>() / fi.len() as f64 + fj.iter().map(|y| near(y, fi)).sum::<f64>() / fj.len() as f64
        };
        let (_, a) = describe(&rect_mask(20, 40, 5, 2, 15, 38), 20, 40, 48);
        let (_, b) = describe(&rect_mask(40, 20, 2, 5, 38, 15), 40, 20, 60);
        let mut looped = rect_mask(40, 50, 5, 5, 35, 45);
        (10..22).for_each(|y| (10..20).for_each(|x| looped[y * 40 + x] = 0));
        let (_, c) = describe(&looped, 40, 50, 96);
        for (x, y) in [(&a, &b), (&b, &c), (&c, &a), (&a, &a)] {
            let (got, want) = (shape_context_dissimilarity(x, y), direct(x, y));
            assert!((got - want).abs() < 1e-5 * want.max(1.0), "{got} against {want}");
            assert_eq!(got, shape_context_dissimilarity(y, x));
        }
        assert_eq!(shape_context_dissimilarity(&a, &[]), f64::INFINITY);
    }

    #[test]
    fn holes_give_inner_contours_and_share_the_samples_by_length() {
        // A 30×40 block with a 10×12 hole (an arm loop) and a 1-pixel hole (matte noise).
        let (w, h) = (40, 50);
        let mut m = rect_mask(w, h, 5, 5, 35, 45);
        for y in 10..22 {
            for x in 10..20 {
                m[y * w + x] = 0;
            }
        }
        m[40 * w + 30] = 0;
        let c = contours(&m, w, h, 4);
        assert_eq!(c.len(), 2, "outer contour and the arm loop, not the speck");
        assert_eq!(c[1].len(), 2 * 10 + 2 * 12 - 4, "the hole's contour walks round its own pixels");
        assert!(c[1].iter().all(|p| (10.0..20.0).contains(&p[0]) && (10.0..22.0).contains(&p[1])));
        assert_eq!(contours(&m, w, h, 200).len(), 1, "holes under the size do not count");
        let s = sample_contours(&c, 100);
        assert_eq!(s.len(), 100);
        let inner = s.iter().filter(|p| (10.0..20.0).contains(&p[0]) && (10.0..22.0).contains(&p[1])).count();
        // Lengths 136 and 40 (pixel centres): the hole gets 100 · 40 / 176 ≈ 23 points.
        assert!((22..=24).contains(&inner), "{inner} samples on the hole");
        // The loop changes the descriptor: the block without it is further away than a copy.
        let solid = rect_mask(w, h, 5, 5, 35, 45);
        let (_, a) = describe(&m, w, h, 96);
        let (_, b) = describe(&solid, w, h, 96);
        assert!(shape_context_dissimilarity(&a, &b) > 0.05, "{}", shape_context_dissimilarity(&a, &b));
        assert_eq!(shape_context_dissimilarity(&a, &a), 0.0);
        assert!(contours(&vec![0; w * h], w, h, 4).is_empty());
    }

    #[test]
    fn mirrored_contexts_match_a_mirrored_shape() {
        // An L shape and its mirror image.
        let (w, h) = (20, 30);
        let l: Vec<u8> = (0..w * h).map(|i| { let (x, y) = (i % w, i / w); if (2..8).contains(&x) && (2..28).contains(&y) || (2..18).contains(&x) && (22..28).contains(&y) { 255 } else { 0 } }).collect();
        let flipped: Vec<u8> = (0..w * h).map(|i| l[(i / w) * w + (w - 1 - i % w)]).collect();
        let (_, a) = describe(&l, w, h, 64);
        let (_, b) = describe(&flipped, w, h, 64);
        let direct = shape_context_dissimilarity(&a, &b);
        let via_mirror = shape_context_dissimilarity(&mirror_contexts(&a), &b);
        assert!(via_mirror < direct * 0.5, "mirror {via_mirror} direct {direct}");
    }
}
