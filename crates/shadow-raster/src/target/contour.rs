//! Ordered contour samples of a binary mask by marching squares (8-connected foreground), for
//! the contour term of Eq. 3.2 (positions, normals, curvature) and the ordered walk of Eq. 3.4.

use super::Mask;
use glam::Vec2;
use std::collections::{HashMap, HashSet};

/// Whether a loop bounds a component from outside or a hole inside it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContourKind {
    Outer,
    Hole,
}

/// One sample on a contour. Coordinates are pixels, x right, y down; pixel `(x, y)` covers
/// `[x, x+1] × [y, y+1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContourSample {
    pub position: Vec2,
    /// Unit normal pointing from the shape into the background.
    pub normal: Vec2,
    /// Signed curvature (1/pixels): positive where the shape is convex.
    pub curvature: f32,
}

/// A closed, ordered loop of samples (foreground on the left when walking in screen space).
#[derive(Clone, Debug)]
pub struct Contour {
    pub kind: ContourKind,
    /// 8-connected foreground component (0-based) that this loop bounds.
    pub component: u32,
    pub length: f32,
    pub samples: Vec<ContourSample>,
}

/// Traces every boundary loop of `mask` and resamples it every `spacing` pixels of arc length.
pub fn extract_contours(mask: &Mask, spacing: f32) -> Vec<Contour> {
    let (labels, _) = mask.components();
    let spacing = if spacing.is_finite() && spacing > 0.0 {
        spacing
    } else {
        1.0
    };
    trace_loops(mask)
        .into_iter()
        .filter_map(|polyline| {
            let area2 = shoelace(&polyline);
            let kind = if area2 < 0.0 {
                ContourKind::Outer
            } else {
                ContourKind::Hole
            };
            let component = left_component(mask, &labels, &polyline)?;
            let (length, samples) = resample(&polyline, spacing);
            Some(Contour {
                kind,
                component,
                length,
                samples,
            })
        })
        .collect()
}

/// Marching squares over the mask padded by one background pixel. Points are stored doubled
/// (integer keys) so that shared cell edges meet exactly.
fn trace_loops(mask: &Mask) -> Vec<Vec<Vec2>> {
    let (w, h) = (mask.width as i64, mask.height as i64);
    let mut next: HashMap<(i64, i64), (i64, i64)> = HashMap::new();
    for cy in 0..=h {
        for cx in 0..=w {
            let corners = [
                mask.get(cx - 1, cy - 1),
                mask.get(cx, cy - 1),
                mask.get(cx, cy),
                mask.get(cx - 1, cy),
            ];
            // Midpoints of edges top, right, bottom, left (clockwise on screen), doubled.
            let mid = [
                (2 * cx, 2 * cy - 1),
                (2 * cx + 1, 2 * cy),
                (2 * cx, 2 * cy + 1),
                (2 * cx - 1, 2 * cy),
            ];
            let is_exit = |e: usize| corners[e] && !corners[(e + 1) % 4];
            for entry in (0..4).filter(|&e| !corners[e] && corners[(e + 1) % 4]) {
                // Pairing each entry with the nearest exit counter-clockwise joins diagonal
                // foreground corners (8-connectivity) at saddles.
                if let Some(exit) = (1..4).map(|k| (entry + 4 - k) % 4).find(|&e| is_exit(e)) {
                    next.insert(mid[entry], mid[exit]);
                }
            }
        }
    }
    let mut starts: Vec<(i64, i64)> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut visited: HashSet<(i64, i64)> = HashSet::with_capacity(next.len());
    let mut loops = Vec::new();
    for start in starts {
        if visited.contains(&start) {
            continue;
        }
        let mut polyline = Vec::new();
        let mut cursor = start;
        while visited.insert(cursor) {
            polyline.push(Vec2::new(cursor.0 as f32 * 0.5, cursor.1 as f32 * 0.5));
            match next.get(&cursor) {
                Some(&n) => cursor = n,
                None => break,
            }
        }
        if polyline.len() >= 3 {
            loops.push(polyline);
        }
    }
    loops
}

/// Twice the signed area in screen coordinates (negative for outer loops).
fn shoelace(polyline: &[Vec2]) -> f32 {
    polyline
        .iter()
        .zip(polyline.iter().cycle().skip(1))
        .map(|(a, b)| a.perp_dot(*b))
        .sum()
}

fn left_component(mask: &Mask, labels: &[u32], polyline: &[Vec2]) -> Option<u32> {
    let (a, b) = (*polyline.first()?, *polyline.get(1)?);
    let d = b - a;
    let left = Vec2::new(d.y, -d.x).normalize_or_zero();
    let probe = (a + b) * 0.5 + left * 0.5;
    let (x, y) = (probe.x.floor() as i64, probe.y.floor() as i64);
    if !mask.get(x, y) {
        return None;
    }
    let label = *labels.get(y as usize * mask.width + x as usize)?;
    label.checked_sub(1)
}

/// Uniform arc-length samples; normals and curvature from a Gaussian-smoothed copy, which
/// removes the staircase of the pixel grid.
fn resample(polyline: &[Vec2], spacing: f32) -> (f32, Vec<ContourSample>) {
    let n = polyline.len();
    let mut cumulative = Vec::with_capacity(n + 1);
    cumulative.push(0.0f32);
    for i in 0..n {
        let step = polyline[(i + 1) % n].distance(polyline[i]);
        cumulative.push(cumulative[i] + step);
    }
    let length = cumulative[n];
    let count = ((length / spacing).round() as usize).max(4);
    let mut positions = Vec::with_capacity(count);
    let mut segment = 0usize;
    for k in 0..count {
        let s = length * k as f32 / count as f32;
        while segment + 1 < n && cumulative[segment + 1] < s {
            segment += 1;
        }
        let (a, b) = (polyline[segment], polyline[(segment + 1) % n]);
        let span = (cumulative[segment + 1] - cumulative[segment]).max(1e-12);
        positions.push(a.lerp(b, ((s - cumulative[segment]) / span).clamp(0.0, 1.0)));
    }
    let step = length / count as f32;
    let smoothed = gaussian_smooth(&positions, (2.0 / step).max(1.0));
    let window = ((3.0 / step).round() as usize).clamp(1, count / 4);
    let samples = (0..count)
        .map(|i| {
            let prev = smoothed[(i + count - window) % count];
            let next = smoothed[(i + window) % count];
            let here = smoothed[i];
            let tangent = (next - prev).normalize_or_zero();
            let (t1, t2) = (
                (here - prev).normalize_or_zero(),
                (next - here).normalize_or_zero(),
            );
            // Screen y points down, so a visual left turn has a negative cross product.
            let turn = -t1.perp_dot(t2).atan2(t1.dot(t2));
            ContourSample {
                position: positions[i],
                normal: Vec2::new(-tangent.y, tangent.x),
                // The turn happens over half of each neighbouring chord.
                curvature: 2.0 * turn / (here.distance(prev) + next.distance(here)).max(1e-6),
            }
        })
        .collect();
    (length, samples)
}

fn gaussian_smooth(points: &[Vec2], sigma: f32) -> Vec<Vec2> {
    let n = points.len();
    let radius = ((3.0 * sigma).ceil() as usize).min(n / 2);
    let weights: Vec<f32> = (0..=radius)
        .map(|k| (-(k as f32).powi(2) / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f32 = weights[0] + 2.0 * weights[1..].iter().sum::<f32>();
    (0..n)
        .map(|i| {
            let mut acc = points[i] * weights[0];
            for (k, w) in weights.iter().enumerate().skip(1) {
                acc += (points[(i + k) % n] + points[(i + n - k) % n]) * *w;
            }
            acc / total
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(size: usize, cx: f32, cy: f32, r: f32) -> Mask {
        Mask::from_fn(size, size, |x, y| {
            Vec2::new(x as f32 + 0.5 - cx, y as f32 + 0.5 - cy).length() < r
        })
    }

    #[test]
    fn a_disc_has_one_outer_loop_with_outward_normals_and_curvature_one_over_r() {
        let (c, r) = (Vec2::new(64.0, 60.0), 40.0);
        let contours = extract_contours(&disc(128, c.x, c.y, r), 1.0);
        assert_eq!(contours.len(), 1);
        let loop0 = &contours[0];
        assert_eq!(loop0.kind, ContourKind::Outer);
        assert_eq!(loop0.component, 0);
        let circumference = std::f32::consts::TAU * r;
        assert!(
            (loop0.length / circumference - 1.0).abs() < 0.1,
            "{}",
            loop0.length
        );
        let mean_k: f32 =
            loop0.samples.iter().map(|s| s.curvature).sum::<f32>() / loop0.samples.len() as f32;
        assert!((mean_k * r - 1.0).abs() < 0.05, "mean curvature {mean_k}");
        for s in &loop0.samples {
            let radial = (s.position - c).normalize();
            assert!(s.normal.dot(radial) > 0.95, "{s:?}");
            assert!(((s.position - c).length() - r).abs() < 0.8, "{s:?}");
        }
    }

    #[test]
    fn a_ring_has_a_hole_with_negative_curvature_until_filled() {
        let outer = disc(100, 50.0, 50.0, 40.0);
        let inner = disc(100, 50.0, 50.0, 20.0);
        let ring = Mask {
            data: outer
                .data
                .iter()
                .zip(&inner.data)
                .map(|(&o, &i)| o && !i)
                .collect(),
            ..outer.clone()
        };
        let contours = extract_contours(&ring, 1.0);
        assert_eq!(contours.len(), 2);
        let hole = contours
            .iter()
            .find(|c| c.kind == ContourKind::Hole)
            .unwrap();
        let mean_k: f32 =
            hole.samples.iter().map(|s| s.curvature).sum::<f32>() / hole.samples.len() as f32;
        assert!((mean_k * 20.0 + 1.0).abs() < 0.1, "hole curvature {mean_k}");
        for s in &hole.samples {
            let toward_centre = (Vec2::splat(50.0) - s.position).normalize();
            assert!(
                s.normal.dot(toward_centre) > 0.9,
                "hole normals point into the hole"
            );
        }
        let filled = extract_contours(&ring.with_holes_filled(), 1.0);
        assert_eq!(filled.len(), 1);
        assert_eq!(ring.with_holes_filled().count(), outer.count());
    }

    #[test]
    fn diagonal_pixels_are_one_component_with_one_loop() {
        let mask = Mask::from_fn(4, 4, |x, y| (x, y) == (1, 1) || (x, y) == (2, 2));
        let contours = extract_contours(&mask, 0.5);
        assert_eq!(contours.len(), 1, "8-connected diagonal pair is one shape");
        assert_eq!(mask.components().1, 1);
    }

    #[test]
    fn two_separate_squares_give_two_components() {
        let mask = Mask::from_fn(20, 10, |x, y| {
            (2..6).contains(&y) && ((1..5).contains(&x) || (10..18).contains(&x))
        });
        let contours = extract_contours(&mask, 1.0);
        let mut components: Vec<u32> = contours.iter().map(|c| c.component).collect();
        components.sort_unstable();
        assert_eq!(components, vec![0, 1]);
        let lengths: Vec<f32> = contours.iter().map(|c| c.length).collect();
        // Marching squares cuts the square's corners: perimeter 2(w+h) − (4 − 2√2).
        let cut = 4.0 - 2.0 * std::f32::consts::SQRT_2;
        assert!(
            lengths.iter().any(|&l| (l - (16.0 - cut)).abs() < 1e-3),
            "{lengths:?}"
        );
        assert!(
            lengths.iter().any(|&l| (l - (24.0 - cut)).abs() < 1e-3),
            "{lengths:?}"
        );
    }
}
