//! The CPU shadow backend: the pipeline of [`crate::fixed`] and [`crate::raster`] followed by
//! the cost kernels of [`crate::eval`], candidate-parallel on rayon. The WGSL backend
//! reproduces every integer it returns.

use rayon::prelude::*;

use crate::eval::{
    CostTarget, DISC_RADIUS_Q4, EvalRequest, MISMATCH_NONE, MISMATCH_SHADOW_ONLY,
    MISMATCH_TARGET_ONLY, NO_CRACK, Q4, RawEval, SampleMatch, ShadowBackend, ShadowError,
    crack_key, owner_of,
};
use crate::fixed::skin_vertex;
use crate::raster::{Setup, for_each_covered, setup};
use crate::scene::{MAX_PARTS, PROP_BIT, PROP_PART, PoseBatch, ShadowScene};

/// Grid cell side of the crack search, pixels.
const CELL_PX: i32 = 8;
const CELL_Q4: i32 = CELL_PX * Q4;

/// A crack on the shadow contour.
#[derive(Clone, Copy, Debug)]
struct Crack {
    id: u32,
    x: i32,
    y: i32,
    /// Index of its shadow pixel.
    inside: u32,
}

/// Per-thread working memory, reused across candidates.
#[derive(Default)]
struct Scratch {
    verts: Vec<Option<[i32; 2]>>,
    mask: Vec<u32>,
    part_min: Vec<u32>,
    part_max: Vec<u32>,
    cracks: Vec<Crack>,
    cell_start: Vec<u32>,
    /// Next free slot of each cell while bucketing.
    cell_fill: Vec<u32>,
    cell_cracks: Vec<Crack>,
    /// Row prefix sums of shadow pixels and of their column indices, `(W + 1)` per row.
    row_count: Vec<u32>,
    row_xsum: Vec<u32>,
    /// Pixel bounds `(i0, i1, j0, j1)` of everything drawn (the passes below stay inside).
    bbox: Option<[i32; 4]>,
}

/// Column spans `(row, first, last)` of the disc's pixel centres relative to the pixel holding
/// a crack, for the two crack kinds (x ≡ 0, y ≡ 8 and x ≡ 8, y ≡ 0 in Q4).
fn disc_spans(frac_x: i32, frac_y: i32) -> Vec<(i32, i32, i32)> {
    let reach = DISC_RADIUS_Q4 / Q4 + 1;
    let r2 = DISC_RADIUS_Q4 * DISC_RADIUS_Q4;
    (-reach..=reach)
        .filter_map(|dj| {
            let inside: Vec<i32> = (-reach..=reach)
                .filter(|&di| {
                    let dx = Q4 * di + Q4 / 2 - frac_x;
                    let dy = Q4 * dj + Q4 / 2 - frac_y;
                    dx * dx + dy * dy <= r2
                })
                .collect();
            Some((dj, *inside.first()?, *inside.last()?))
        })
        .collect()
}

/// Rayon over candidates; `threads: None` uses the global pool.
pub struct CpuBackend {
    pool: Option<rayon::ThreadPool>,
    /// Disc spans of horizontal- and vertical-neighbour cracks.
    spans: [Vec<(i32, i32, i32)>; 2],
}

impl CpuBackend {
    /// On the global rayon pool.
    pub fn new() -> Self {
        Self {
            pool: None,
            spans: [disc_spans(0, Q4 / 2), disc_spans(Q4 / 2, 0)],
        }
    }

    /// On a private pool of `threads` threads.
    pub fn with_threads(threads: usize) -> Result<Self, rayon::ThreadPoolBuildError> {
        Ok(Self {
            pool: Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads.max(1))
                    .build()?,
            ),
            ..Self::new()
        })
    }

    fn threads(&self) -> usize {
        self.pool
            .as_ref()
            .map_or_else(rayon::current_num_threads, |p| p.current_num_threads())
    }
}

impl Default for CpuBackend {
    fn default() -> Self {
        Self::new()
    }
}

impl ShadowBackend for CpuBackend {
    fn name(&self) -> String {
        format!("cpu ({} threads)", self.threads())
    }

    fn evaluate(
        &mut self,
        scene: &ShadowScene,
        batch: &PoseBatch,
        target: &CostTarget,
        request: &EvalRequest,
    ) -> Result<Vec<RawEval>, ShadowError> {
        target.check_size(scene.width(), scene.height())?;
        let spans = &self.spans;
        let run = || {
            (0..batch.candidates())
                .into_par_iter()
                .map_init(Scratch::default, |s, c| {
                    evaluate_candidate(scene, batch, c, target, request, spans, s)
                })
                .collect()
        };
        Ok(match &self.pool {
            Some(pool) => pool.install(run),
            None => run(),
        })
    }
}

/// The whole pipeline for candidate `c` of `batch`.
fn evaluate_candidate(
    scene: &ShadowScene,
    batch: &PoseBatch,
    c: usize,
    target: &CostTarget,
    request: &EvalRequest,
    spans: &[Vec<(i32, i32, i32)>; 2],
    s: &mut Scratch,
) -> RawEval {
    let (w, h) = (scene.width(), scene.height());
    let pixels = scene.pixels();
    let parts = request.tracks_parts();
    s.mask.clear();
    s.mask.resize(pixels, 0);
    s.bbox = None;
    if parts {
        s.part_min.clear();
        s.part_min.resize(pixels, u32::MAX);
        s.part_max.clear();
        s.part_max.resize(pixels, 0);
    }
    let rig = &scene.rig;
    for a in 0..batch.actors {
        let bones = batch.actor_bones(c, a);
        s.verts.clear();
        s.verts.extend(
            rig.rest
                .iter()
                .zip(&rig.joints)
                .zip(&rig.weights)
                .map(|((&p, &j), &wt)| scene.projector.project(skin_vertex(bones, p, j, wt))),
        );
        for (tri, &part) in rig.indices.chunks_exact(3).zip(&rig.triangle_part) {
            let v = [tri[0], tri[1], tri[2]].map(|i| s.verts.get(i as usize).copied().flatten());
            let global = (a * MAX_PARTS) as u32 + u32::from(part);
            plot_triangle(v, 1 << a, global, (w, h, scene.cull_back_faces), parts, s);
        }
    }
    for &v in &scene.prop_triangles {
        plot_triangle(
            v,
            1 << PROP_BIT,
            PROP_PART,
            (w, h, scene.cull_back_faces),
            parts,
            s,
        );
    }

    let mut raw = reduce(batch.actors, target, parts && request.parts, s);
    if !request.shadows_only || request.mismatch {
        extract_cracks(w, h, &s.mask, s.bbox, &mut s.cracks);
        build_grid(w, h, s);
        build_row_sums(w, s);
    }
    if !request.shadows_only {
        raw.samples = target
            .samples
            .iter()
            .map(|&[x, y]| match_sample(x, y, w, h, spans, s))
            .collect();
    }
    if request.mismatch {
        raw.mismatch = mismatch_map(w, target, s);
    }
    if request.images {
        raw.image = s.mask.clone();
    }
    if request.part_ids {
        raw.part_ids = (0..pixels).map(|k| part_code(&s.part_min, k)).collect();
    }
    raw
}

fn plot_triangle(
    v: [Option<[i32; 2]>; 3],
    bit: u32,
    part: u32,
    (w, h, cull): (u32, u32, bool),
    parts: bool,
    s: &mut Scratch,
) {
    let Setup::Ready(t) = setup(v, bit, w, h, cull) else {
        return;
    };
    let tb = [t.i0, t.i1, t.j0, t.j1].map(|v| v as i32);
    s.bbox = Some(match s.bbox {
        None => tb,
        Some(b) => [
            b[0].min(tb[0]),
            b[1].max(tb[1]),
            b[2].min(tb[2]),
            b[3].max(tb[3]),
        ],
    });
    let last = i64::from(h) - 1;
    let (mask, part_min, part_max) = (&mut s.mask, &mut s.part_min, &mut s.part_max);
    for_each_covered(&t, 0, last, w as usize, |k| {
        if let Some(m) = mask.get_mut(k) {
            *m |= bit;
        }
        if parts {
            if let Some(m) = part_min.get_mut(k) {
                *m = (*m).min(part);
            }
            if let Some(m) = part_max.get_mut(k) {
                *m = (*m).max(part);
            }
        }
    });
}

/// Areas, intersection with the target and unique-part counts.
fn reduce(actors: usize, target: &CostTarget, parts: bool, s: &Scratch) -> RawEval {
    let mut bit_area = [0u32; 32];
    let (mut union, mut inter) = (0u32, 0u32);
    let mut part_unique = if parts {
        vec![0u32; actors * MAX_PARTS]
    } else {
        Vec::new()
    };
    let [i0, i1, j0, j1] = s.bbox.unwrap_or([0, -1, 0, -1]);
    let w = target.width as usize;
    let pixels = (j0..=j1).flat_map(|j| (i0..=i1).map(move |i| j as usize * w + i as usize));
    for k in pixels {
        let (Some(&m), Some(&t)) = (s.mask.get(k), target.bits.get(k)) else {
            continue;
        };
        if m == 0 {
            continue;
        }
        union += 1;
        inter += u32::from(t != 0);
        let mut bits = m;
        while bits != 0 {
            if let Some(a) = bit_area.get_mut(bits.trailing_zeros() as usize) {
                *a += 1;
            }
            bits &= bits - 1;
        }
        if parts {
            let (Some(&lo), Some(&hi)) = (s.part_min.get(k), s.part_max.get(k)) else {
                continue;
            };
            if lo == hi
                && let Some(slot) = part_unique.get_mut(lo as usize)
            {
                *slot += 1;
            }
        }
    }
    RawEval {
        actor_area: bit_area.iter().take(actors).copied().collect(),
        prop_area: bit_area[PROP_BIT as usize],
        union_area: union,
        intersection_area: inter,
        part_unique,
        ..RawEval::default()
    }
}

/// Every crack of the shadow (including the image border).
fn extract_cracks(w: u32, h: u32, mask: &[u32], bbox: Option<[i32; 4]>, out: &mut Vec<Crack>) {
    out.clear();
    let Some([i0, i1, j0, j1]) = bbox else {
        return;
    };
    let (wi, hi) = (w as i32, h as i32);
    let at = |x: i32, y: i32| -> bool {
        x >= 0
            && y >= 0
            && x < wi
            && y < hi
            && mask.get((y * wi + x) as usize).is_some_and(|&m| m != 0)
    };
    let index = |x: i32, y: i32| (y * wi + x) as u32;
    for y in j0 - 1..=j1 {
        for x in i0 - 1..=i1 {
            let here = at(x, y);
            if y >= 0 && here != at(x + 1, y) {
                let inside = if here { index(x, y) } else { index(x + 1, y) };
                let (cx, cy) = (Q4 * (x + 1), Q4 * y + Q4 / 2);
                out.push(Crack {
                    id: crack_key(cx, cy),
                    x: cx,
                    y: cy,
                    inside,
                });
            }
            if x >= 0 && here != at(x, y + 1) {
                let inside = if here { index(x, y) } else { index(x, y + 1) };
                let (cx, cy) = (Q4 * x + Q4 / 2, Q4 * (y + 1));
                out.push(Crack {
                    id: crack_key(cx, cy),
                    x: cx,
                    y: cy,
                    inside,
                });
            }
        }
    }
}

fn grid_dims(w: u32, h: u32) -> (i32, i32) {
    let cells = |n: u32| (n as i32 + CELL_PX) / CELL_PX + 1;
    (cells(w), cells(h))
}

fn cell_of(v: i32, cells: i32) -> i32 {
    (v.div_euclid(CELL_Q4)).clamp(0, cells - 1)
}

/// Buckets the cracks by grid cell (counting sort).
fn build_grid(w: u32, h: u32, s: &mut Scratch) {
    let (gx, gy) = grid_dims(w, h);
    let n = (gx * gy) as usize;
    s.cell_start.clear();
    s.cell_start.resize(n + 1, 0);
    for c in &s.cracks {
        let k = (cell_of(c.y, gy) * gx + cell_of(c.x, gx)) as usize;
        if let Some(v) = s.cell_start.get_mut(k + 1) {
            *v += 1;
        }
    }
    for k in 0..n {
        let prev = s.cell_start.get(k).copied().unwrap_or(0);
        if let Some(v) = s.cell_start.get_mut(k + 1) {
            *v += prev;
        }
    }
    s.cell_cracks.clear();
    s.cell_cracks.resize(
        s.cracks.len(),
        Crack {
            id: 0,
            x: 0,
            y: 0,
            inside: 0,
        },
    );
    s.cell_fill.clear();
    s.cell_fill.extend(s.cell_start.iter().take(n));
    for c in &s.cracks {
        let k = (cell_of(c.y, gy) * gx + cell_of(c.x, gx)) as usize;
        if let Some(slot) = s.cell_fill.get_mut(k) {
            if let Some(dst) = s.cell_cracks.get_mut(*slot as usize) {
                *dst = *c;
            }
            *slot += 1;
        }
    }
}

/// Offers every crack of grid cell `k` to `best` (smaller (d², key) wins).
#[inline(always)]
fn scan_cell(s: &Scratch, k: usize, qx: i32, qy: i32, best: &mut Option<(Crack, u32)>) {
    let (Some(&a), Some(&b)) = (s.cell_start.get(k), s.cell_start.get(k + 1)) else {
        return;
    };
    let (mut bk, mut bd) = best.map_or((u32::MAX, u32::MAX), |(c, d)| (c.id, d));
    let mut found = None;
    for c in s.cell_cracks.get(a as usize..b as usize).unwrap_or(&[]) {
        let (dx, dy) = (c.x - qx, c.y - qy);
        let d2 = (dx * dx) as u32 + (dy * dy) as u32;
        if d2 < bd || (d2 == bd && c.id < bk) {
            bd = d2;
            bk = c.id;
            found = Some(*c);
        }
    }
    if let Some(c) = found {
        *best = Some((c, bd));
    }
}

/// The crack minimizing (squared distance, key) to the Q4 point, by rings of grid cells.
fn nearest_crack(qx: i32, qy: i32, w: u32, h: u32, s: &Scratch) -> Option<(Crack, u32)> {
    let ([i0, i1, j0, j1], false) = (s.bbox?, s.cracks.is_empty()) else {
        return None;
    };
    let (gx, gy) = grid_dims(w, h);
    let (cx, cy) = (cell_of(qx, gx), cell_of(qy, gy));
    // Cells that can hold cracks: those of the drawn pixels' bounding box.
    let (ci0, ci1) = (cell_of(Q4 * i0, gx), cell_of(Q4 * (i1 + 1), gx));
    let (cj0, cj1) = (cell_of(Q4 * j0, gy), cell_of(Q4 * (j1 + 1), gy));
    let first = (ci0 - cx).max(cx - ci1).max(cj0 - cy).max(cy - cj1).max(0);
    let last = (cx - ci0).max(ci1 - cx).max(cy - cj0).max(cj1 - cy);
    let mut best: Option<(Crack, u32)> = None;
    for r in first..=last {
        let (ilo, ihi) = ((cx - r).max(ci0), (cx + r).min(ci1));
        for j in (cy - r).max(cj0)..=(cy + r).min(cj1) {
            if j == cy - r || j == cy + r {
                for i in ilo..=ihi {
                    scan_cell(s, (j * gx + i) as usize, qx, qy, &mut best);
                }
            } else {
                if cx - r >= ci0 {
                    scan_cell(s, (j * gx + cx - r) as usize, qx, qy, &mut best);
                }
                if r > 0 && cx + r <= ci1 {
                    scan_cell(s, (j * gx + cx + r) as usize, qx, qy, &mut best);
                }
            }
        }
        if let Some((_, bd)) = best {
            let reach = i64::from(r) * i64::from(CELL_Q4) + 1;
            if i64::from(bd) < reach * reach {
                break;
            }
        }
    }
    best
}

/// Row prefix sums for the disc moments.
fn build_row_sums(w: u32, s: &mut Scratch) {
    let w = w as usize;
    let rows = s.mask.len() / w.max(1);
    s.row_count.clear();
    s.row_count.resize(rows * (w + 1), 0);
    s.row_xsum.clear();
    s.row_xsum.resize(rows * (w + 1), 0);
    let Some([_, _, j0, j1]) = s.bbox else {
        return;
    };
    for j in j0.max(0) as usize..=(j1.max(0) as usize).min(rows.saturating_sub(1)) {
        let (Some(row), Some(counts), Some(xsums)) = (
            s.mask.get(j * w..(j + 1) * w),
            s.row_count.get_mut(j * (w + 1)..(j + 1) * (w + 1)),
            s.row_xsum.get_mut(j * (w + 1)..(j + 1) * (w + 1)),
        ) else {
            continue;
        };
        let (mut c, mut x) = (0u32, 0u32);
        for (i, (&m, (dc, dx))) in row
            .iter()
            .zip(counts.iter_mut().skip(1).zip(xsums.iter_mut().skip(1)))
            .enumerate()
        {
            if m != 0 {
                c += 1;
                x += i as u32;
            }
            *dc = c;
            *dx = x;
        }
    }
}

/// [`disc_moments`] of the shadow around a crack from the row prefix sums: the same integers.
fn crack_disc(
    cx: i32,
    cy: i32,
    w: u32,
    h: u32,
    spans: &[(i32, i32, i32)],
    s: &Scratch,
) -> (u32, u32, i32, i32) {
    let (bx, by) = (cx >> 4, cy >> 4);
    let (wi, hi) = (w as i32, h as i32);
    let stride = w as usize + 1;
    let (mut total, mut inside, mut sx, mut sy) = (0u32, 0u32, 0i32, 0i32);
    for &(dj, d0, d1) in spans {
        let j = by + dj;
        total += (d1 - d0 + 1) as u32;
        let (i0, i1) = ((bx + d0).max(0), (bx + d1).min(wi - 1));
        if j < 0 || j >= hi || i0 > i1 {
            continue;
        }
        let row = j as usize * stride;
        let at = |v: &Vec<u32>, i: i32| v.get(row + i as usize).copied().unwrap_or(0);
        let count = at(&s.row_count, i1 + 1) - at(&s.row_count, i0);
        let xsum = at(&s.row_xsum, i1 + 1) - at(&s.row_xsum, i0);
        inside += count;
        sx += Q4 * xsum as i32 + (Q4 / 2 - cx) * count as i32;
        sy += (Q4 * j + Q4 / 2 - cy) * count as i32;
    }
    (total, inside, sx, sy)
}

fn match_sample(
    x: i32,
    y: i32,
    w: u32,
    h: u32,
    spans: &[Vec<(i32, i32, i32)>; 2],
    s: &Scratch,
) -> SampleMatch {
    let Some((crack, d2)) = nearest_crack(x, y, w, h, s) else {
        return SampleMatch {
            crack: NO_CRACK,
            owner: PROP_BIT + 1,
            ..SampleMatch::default()
        };
    };
    let owner = owner_of(s.mask.get(crack.inside as usize).copied().unwrap_or(0));
    let kind = usize::from(crack.x & (Q4 - 1) != 0);
    let (total, inside, dx, dy) = crack_disc(crack.x, crack.y, w, h, &spans[kind], s);
    SampleMatch {
        crack: crack.id,
        d2,
        owner,
        disc_total: total,
        disc_inside: inside,
        disc_dx: dx,
        disc_dy: dy,
    }
}

/// Lowest part + 1 at pixel `k` (0: none or a prop).
fn part_code(part_min: &[u32], k: usize) -> u32 {
    match part_min.get(k) {
        Some(&p) if p != u32::MAX && p != PROP_PART => p + 1,
        _ => 0,
    }
}

/// Mismatch class and nearest part of every pixel.
fn mismatch_map(w: u32, target: &CostTarget, s: &Scratch) -> Vec<u32> {
    let h = target.height;
    let part_code = |k: usize| part_code(&s.part_min, k);
    s.mask
        .iter()
        .zip(&target.bits)
        .enumerate()
        .map(|(k, (&m, &t))| match (m != 0, t != 0) {
            (true, false) => MISMATCH_SHADOW_ONLY | (part_code(k) << 2),
            (false, true) => {
                let (x, y) = ((k as u32 % w) as i32, (k as u32 / w) as i32);
                let q = [Q4 * x + Q4 / 2, Q4 * y + Q4 / 2];
                let code = nearest_crack(q[0], q[1], w, h, s)
                    .map_or(0, |(c, _)| part_code(c.inside as usize));
                MISMATCH_TARGET_ONLY | (code << 2)
            }
            _ => MISMATCH_NONE,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::disc_moments;

    #[test]
    fn prefix_sum_disc_equals_the_brute_force_disc() {
        let (w, h) = (23u32, 17u32);
        // A pseudo-random blob touching the borders.
        let mut s = Scratch {
            mask: (0..w * h)
                .map(|k| u32::from(k.wrapping_mul(2654435761u32) >> 29 < 5))
                .collect(),
            ..Scratch::default()
        };
        s.bbox = Some([0, w as i32 - 1, 0, h as i32 - 1]);
        extract_cracks(w, h, &s.mask.clone(), s.bbox, &mut s.cracks);
        build_row_sums(w, &mut s);
        let spans = [disc_spans(0, Q4 / 2), disc_spans(Q4 / 2, 0)];
        assert!(s.cracks.len() > 50);
        let mask = s.mask.clone();
        for c in &s.cracks {
            let kind = usize::from(c.x & (Q4 - 1) != 0);
            let fast = crack_disc(c.x, c.y, w, h, &spans[kind], &s);
            let slow = disc_moments(c.x, c.y, |i, j| {
                i >= 0
                    && j >= 0
                    && i < w as i32
                    && j < h as i32
                    && mask[(j * w as i32 + i) as usize] != 0
            });
            assert_eq!(fast, slow, "crack at {}, {}", c.x, c.y);
        }
    }
}
