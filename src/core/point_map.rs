//! Feature points across edges (Sec. IV-A), the plain-Rust half: Eq. (5)'s nearest-point mapping
//! between a tracked set and a freshly detected one (both ways), and carrying points across an edge by its displacement and scale (Sec. III-C).
//!
//! Reference: J. Kobayashi, C. Bi, S. Takahashi, "Sophisticated Construction and Search of 2D
//! Motion Graphs for Synthesizing Videos", Sec. IV-A, Eq. (5).

/// Eq. (5): `M_j(t) = argmin_{u ∈ T_j^update} ‖u − t‖`, the index of the point of `update` nearest
/// to `t`, if any lies within `gate` (use `f32::INFINITY` for the paper's ungated rule).
#[must_use]
pub fn nearest(update: &[[f32; 2]], t: [f32; 2], gate: f32) -> Option<usize> {
    let mut best: Option<(usize, f32)> = None;
    for (i, u) in update.iter().enumerate() {
        let d2 = (u[0] - t[0]).powi(2) + (u[1] - t[1]).powi(2);
        if best.is_none_or(|(_, b)| d2 < b) {
            best = Some((i, d2));
        }
    }
    best.filter(|(_, d2)| d2.sqrt() <= gate).map(|(i, _)| i)
}

/// The bidirectional correspondence of Eq. (5) between tracked points (`tracked[k]` is where point
/// `k` of the previous set went, or `None` if it was lost) and the `update` set: forward pairs
/// `[k, k′]` mapping each surviving tracked point to its nearest update point, and backward pairs
/// `[k′, k]` mapping each update point to its nearest surviving tracked point.
#[must_use]
pub fn correspondences(tracked: &[Option<[f32; 2]>], update: &[[f32; 2]], gate: f32) -> (Vec<[u16; 2]>, Vec<[u16; 2]>) {
    let alive: Vec<(usize, [f32; 2])> = tracked.iter().enumerate().filter_map(|(k, p)| p.map(|p| (k, p))).collect();
    let forward = alive.iter().filter_map(|&(k, p)| nearest(update, p, gate).map(|k2| [k as u16, k2 as u16])).collect();
    let positions: Vec<[f32; 2]> = alive.iter().map(|a| a.1).collect();
    let backward = update.iter().enumerate().filter_map(|(k2, &u)| nearest(&positions, u, gate).map(|i| [k2 as u16, alive[i].0 as u16])).collect();
    (forward, backward)
}

/// Where a point `p` of `S_i` (sprite pixels) lands in `S_j`'s pixels when `S_j` is placed by an
/// edge `(d, s)`: the anchor of `S_j` at `A_i + d` in `S_i`'s pixels, one `S_j` pixel spanning `s`
/// of them (Sec. III-C): `p′ = (p − A_i − d) / s + A_j`.
#[must_use]
pub fn carry(p: [f32; 2], anchor_i: [f32; 2], d: [f32; 2], s: f32, anchor_j: [f32; 2]) -> [f32; 2] {
    [(p[0] - anchor_i[0] - d[0]) / s + anchor_j[0], (p[1] - anchor_i[1] - d[1]) / s + anchor_j[1]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq5_maps_to_the_nearest_and_back() {
        let update = [[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]];
        assert_eq!(nearest(&update, [9.0, 1.0], f32::INFINITY), Some(1));
        assert_eq!(nearest(&update, [9.0, 1.0], 0.5), None);
        assert_eq!(nearest(&[], [0.0, 0.0], 1.0), None);
        let tracked = [Some([1.0, 0.0]), None, Some([19.0, 0.5])];
        let (f, b) = correspondences(&tracked, &update, 5.0);
        assert_eq!(f, vec![[0, 0], [2, 2]]);
        // Update point 1 is 9 px from both survivors: over the gate, so it has no partner.
        assert_eq!(b, vec![[0, 0], [2, 2]]);
    }

    #[test]
    fn carry_inverts_placement() {
        // S_j twice as small (s = 2), anchor moved by d.
        let (ai, aj, d, s) = ([10.0, 20.0], [5.0, 10.0], [3.0, -1.0], 2.0);
        let p = [14.0, 12.0];
        let q = carry(p, ai, d, s, aj);
        // Back: p = A_i + d + s·(q − A_j).
        assert_eq!([ai[0] + d[0] + s * (q[0] - aj[0]), ai[1] + d[1] + s * (q[1] - aj[1])], p);
    }
}
