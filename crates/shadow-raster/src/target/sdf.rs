use super::Mask;

/// Exact Euclidean signed distance field (Felzenszwalb & Huttenlocher 2012, two 1-D passes of
/// the squared distance transform): distance in pixels from each pixel centre to the boundary
/// between foreground and background, negative inside. The boundary sits half a pixel from the
/// nearest pixel centre of the other class.
pub fn signed_distance_field(mask: &Mask) -> Vec<f32> {
    let to_fg = distance_transform(mask, true);
    let to_bg = distance_transform(mask, false);
    mask.data
        .iter()
        .zip(to_fg.iter().zip(&to_bg))
        .map(|(&inside, (&dfg, &dbg))| {
            if inside {
                -(dbg.sqrt() - 0.5) as f32
            } else {
                (dfg.sqrt() - 0.5) as f32
            }
        })
        .collect()
}

/// Squared distance from every pixel to the nearest pixel whose value is `feature`.
/// Pixels outside the image never count as features; with no feature at all the result is
/// a large finite value.
fn distance_transform(mask: &Mask, feature: bool) -> Vec<f64> {
    let (w, h) = (mask.width, mask.height);
    let far = ((w * w + h * h) as f64) * 4.0 + 1.0;
    let mut grid: Vec<f64> = mask
        .data
        .iter()
        .map(|&v| if v == feature { 0.0 } else { far })
        .collect();
    let mut line = Vec::new();
    let mut out = Vec::new();
    for x in 0..w {
        line.clear();
        line.extend((0..h).map(|y| grid[y * w + x]));
        transform_1d(&line, &mut out);
        for y in 0..h {
            grid[y * w + x] = out[y];
        }
    }
    for y in 0..h {
        line.clear();
        line.extend_from_slice(&grid[y * w..(y + 1) * w]);
        transform_1d(&line, &mut out);
        grid[y * w..(y + 1) * w].copy_from_slice(&out);
    }
    grid
}

/// 1-D squared distance transform of sampled function `f` (lower envelope of parabolas).
fn transform_1d(f: &[f64], out: &mut Vec<f64>) {
    let n = f.len();
    out.clear();
    out.resize(n, 0.0);
    if n == 0 {
        return;
    }
    let mut v = vec![0usize; n];
    let mut z = vec![0f64; n + 1];
    let mut k = 0usize;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        let parabola_meet = |p: usize| {
            ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64))
        };
        let mut s = parabola_meet(v[k]);
        // z[0] = −∞, so this stops at k = 0 at the latest.
        while s <= z[k] {
            k -= 1;
            s = parabola_meet(v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    let mut k = 0usize;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let d = q as f64 - v[k] as f64;
        *o = d * d + f[v[k]];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_force(mask: &Mask) -> Vec<f32> {
        let (w, h) = (mask.width as i64, mask.height as i64);
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                let inside = mask.get(x, y);
                let mut best = f64::INFINITY;
                for yy in 0..h {
                    for xx in 0..w {
                        if mask.get(xx, yy) != inside {
                            let d = (((xx - x).pow(2) + (yy - y).pow(2)) as f64).sqrt();
                            best = best.min(d);
                        }
                    }
                }
                let d = (best - 0.5) as f32;
                if inside { -d } else { d }
            })
            .collect()
    }

    #[test]
    fn matches_brute_force_on_an_irregular_shape() {
        let mask = Mask::from_fn(23, 17, |x, y| {
            let (fx, fy) = (x as f64 - 9.0, y as f64 - 8.0);
            (fx * fx / 30.0 + fy * fy / 12.0 < 1.0) || (x > 15 && y % 5 < 2)
        });
        let fast = signed_distance_field(&mask);
        let slow = brute_force(&mask);
        for (i, (a, b)) in fast.iter().zip(&slow).enumerate() {
            assert!((a - b).abs() < 1e-4, "pixel {i}: {a} vs {b}");
        }
    }

    #[test]
    fn a_single_pixel_has_the_half_pixel_boundary() {
        let mask = Mask::from_fn(5, 5, |x, y| x == 2 && y == 2);
        let sdf = signed_distance_field(&mask);
        assert_eq!(sdf[12], -0.5);
        assert_eq!(sdf[13], 0.5);
        assert!((sdf[0] - (8f32.sqrt() - 0.5)).abs() < 1e-6);
    }
}
