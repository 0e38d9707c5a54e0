//! A consistently triangulated target sequence (thesis §3.4.1): every frame moves the same
//! vertices of one triangulation, so a joint's barycentric coordinates in the generalized cone
//! of frame 0 carry over to every other frame (Alg. 1, line 7).

use super::MorphError;
use super::arap::{ArapDeformer, triangle_distortion};
use super::keyframes::HandleKeyframes;
use super::mesh::{MeshOptions, MeshStats, Triangulation};
use glam::DVec2;
use serde::{Deserialize, Serialize};
use shadow_raster::target::{Mask, Target, TargetOptions};
use std::path::Path;

pub const FORMAT: &str = "choreo-target-sequence";
pub const VERSION: u32 = 1;
const FILE: &str = "sequence.json";

/// A handle as stored: the mesh vertex it was snapped to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SequenceHandle {
    pub name: String,
    pub vertex: u32,
    /// Where the keyframes file put it on the rest shape.
    pub rest: DVec2,
}

/// One frame: the deformed positions of every triangulation vertex.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SequenceFrame {
    pub index: usize,
    /// Seconds.
    pub time: f64,
    /// PNG file name of the rasterized mask, beside `sequence.json`.
    pub mask: String,
    pub vertices: Vec<DVec2>,
}

/// Target shapes over time on one triangulation (what `choreo shadow animate` reads).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetSequence {
    pub format: String,
    pub version: u32,
    pub width: usize,
    pub height: usize,
    pub fps: f64,
    /// The silhouette it was made from.
    pub source: String,
    /// Rest vertices and triangles.
    pub triangulation: Triangulation,
    pub handles: Vec<SequenceHandle>,
    pub frames: Vec<SequenceFrame>,
}

/// Measurements of one frame against the rest shape.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FrameReport {
    pub index: usize,
    pub time: f64,
    /// Signed mesh area / rest mesh area.
    pub area_ratio: f64,
    /// Foreground pixels of the frame mask / of the rest mesh's mask.
    pub mask_area_ratio: f64,
    /// Largest per-triangle max(σ₁, 1/σ₂) (1 = rigid; infinite if a triangle flipped).
    pub max_distortion: f64,
    /// Mean per-triangle distortion over finite values.
    pub mean_distortion: f64,
    pub flipped_triangles: usize,
}

/// Options of [`morph_sequence`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MorphOptions {
    pub mesh: MeshOptions,
    /// A handle farther than this (pixels) from every mesh vertex is an error.
    pub max_snap_distance: f64,
}

impl Default for MorphOptions {
    fn default() -> Self {
        Self {
            mesh: MeshOptions::default(),
            max_snap_distance: 8.0,
        }
    }
}

/// What [`morph_sequence`] makes.
#[derive(Clone, Debug)]
pub struct MorphOutcome {
    pub sequence: TargetSequence,
    pub mesh: MeshStats,
    /// IoU of the rasterized rest mesh against the input mask's largest component.
    pub rest_iou: f64,
    pub frames: Vec<FrameReport>,
}

/// Meshes `mask`, snaps the handles, runs ARAP for every frame's handle positions.
pub fn morph_sequence(
    mask: &Mask,
    source: &str,
    keyframes: &HandleKeyframes,
    options: &MorphOptions,
    mut progress: impl FnMut(usize, usize),
) -> Result<MorphOutcome, MorphError> {
    let triangulation = Triangulation::from_mask(mask, &options.mesh)?;
    let mut handles = Vec::with_capacity(keyframes.handles.len());
    for (k, h) in keyframes.handles.iter().enumerate() {
        let (vertex, distance) = triangulation
            .nearest_vertex(h.rest)
            .ok_or(MorphError::EmptyShape)?;
        if distance > options.max_snap_distance {
            return Err(MorphError::Handles(format!(
                "$.handles[{k}] (\"{}\") at {:?} is {distance:.1} px from the nearest mesh vertex (at most {} allowed): put it on the shape",
                h.name,
                h.rest.to_array(),
                options.max_snap_distance
            )));
        }
        if let Some(other) = handles
            .iter()
            .position(|o: &SequenceHandle| o.vertex as usize == vertex)
        {
            return Err(MorphError::Handles(format!(
                "$.handles[{k}] (\"{}\") snaps to the same mesh vertex {vertex} as $.handles[{other}] (\"{}\"): move them apart",
                h.name, keyframes.handles[other].name
            )));
        }
        handles.push(SequenceHandle {
            name: h.name.clone(),
            vertex: vertex as u32,
            rest: h.rest,
        });
    }
    let handle_vertices: Vec<usize> = handles.iter().map(|h| h.vertex as usize).collect();
    let deformer = ArapDeformer::new(&triangulation, &handle_vertices)?;
    // Targets move the snapped vertex by the handle's displacement from its `at` point.
    let snapped: Vec<DVec2> = handle_vertices
        .iter()
        .map(|&v| triangulation.vertices[v])
        .collect();
    let mut frames = Vec::with_capacity(keyframes.frames);
    for i in 0..keyframes.frames {
        let time = keyframes.frame_time(i);
        let targets: Vec<DVec2> = keyframes
            .positions_at(time)
            .iter()
            .zip(&keyframes.handles)
            .zip(&snapped)
            .map(|((p, h), s)| *s + (*p - h.rest))
            .collect();
        let vertices = deformer.deform(&targets)?;
        frames.push(SequenceFrame {
            index: i,
            time,
            mask: format!("frame_{i:03}.png"),
            vertices: vertices.into_iter().map(quantize).collect(),
        });
        progress(i + 1, keyframes.frames);
    }
    let triangulation = Triangulation {
        vertices: triangulation.vertices.into_iter().map(quantize).collect(),
        triangles: triangulation.triangles,
    };
    let sequence = TargetSequence {
        format: FORMAT.into(),
        version: VERSION,
        width: mask.width,
        height: mask.height,
        fps: keyframes.fps,
        source: source.into(),
        triangulation,
        handles,
        frames,
    };
    let (labels, _) = mask.components();
    let rest_mask = sequence.rest_mask();
    let largest = largest_label(&labels);
    let component = Mask {
        width: mask.width,
        height: mask.height,
        data: labels.iter().map(|&l| l != 0 && l == largest).collect(),
    };
    let rest_iou = mask_iou(&rest_mask, &component);
    let reports = sequence.reports();
    Ok(MorphOutcome {
        mesh: sequence.triangulation.stats(),
        sequence,
        rest_iou,
        frames: reports,
    })
}

fn largest_label(labels: &[u32]) -> u32 {
    let max = labels.iter().copied().max().unwrap_or(0) as usize;
    let mut sizes = vec![0u64; max + 1];
    for &l in labels {
        sizes[l as usize] += 1;
    }
    (1..=max)
        .max_by_key(|&l| (sizes[l], std::cmp::Reverse(l)))
        .unwrap_or(0) as u32
}

fn quantize(v: DVec2) -> DVec2 {
    DVec2::new(
        (v.x * 1000.0).round() / 1000.0,
        (v.y * 1000.0).round() / 1000.0,
    )
}

impl TargetSequence {
    /// The rest mesh rasterized.
    pub fn rest_mask(&self) -> Mask {
        rasterize_triangles(
            &self.triangulation.triangles,
            &self.triangulation.vertices,
            self.width,
            self.height,
        )
    }

    /// Frame `i` rasterized (empty for an index out of range).
    pub fn frame_mask(&self, i: usize) -> Mask {
        match self.frames.get(i) {
            Some(f) => rasterize_triangles(
                &self.triangulation.triangles,
                &f.vertices,
                self.width,
                self.height,
            ),
            None => Mask::new(self.width, self.height),
        }
    }

    /// Every frame as a scoring target (mask, SDF, contours), from its rasterized triangles.
    pub fn targets(&self, options: &TargetOptions) -> Vec<Target> {
        (0..self.frames.len())
            .map(|i| Target::from_mask(self.frame_mask(i), options))
            .collect()
    }

    /// The triangle of frame `frame` that contains screen point `p` and its barycentric
    /// coordinates there (the 2D half of Alg. 1, line 3); the first such triangle in index
    /// order, `None` outside the frame's shape.
    pub fn locate(&self, frame: usize, p: DVec2) -> Option<(usize, [f64; 3])> {
        let vertices = &self.frames.get(frame)?.vertices;
        self.triangulation
            .triangles
            .iter()
            .enumerate()
            .find_map(|(k, t)| {
                let [a, b, c] = t.map(|i| vertices.get(i as usize).copied());
                let w = barycentric(p, [a?, b?, c?])?;
                (w.iter().all(|&x| x >= -1e-12)).then_some((k, w))
            })
    }

    /// [`Self::locate`], or outside the shape the triangle nearest in barycentric terms (the
    /// largest smallest weight) with its extrapolated coordinates, so points just outside the
    /// silhouette (a foot below it) still move with the shape.
    pub fn locate_nearest(&self, frame: usize, p: DVec2) -> Option<(usize, [f64; 3])> {
        if let Some(hit) = self.locate(frame, p) {
            return Some(hit);
        }
        let vertices = &self.frames.get(frame)?.vertices;
        self.triangulation
            .triangles
            .iter()
            .enumerate()
            .filter_map(|(k, t)| {
                let [a, b, c] = t.map(|i| vertices.get(i as usize).copied());
                let (a, b, c) = (a?, b?, c?);
                let w = barycentric(p, [a, b, c])?;
                // Distance to the triangle: 0 inside, else to its nearest edge.
                let d = [(a, b), (b, c), (c, a)]
                    .iter()
                    .map(|&(u, v)| segment_distance(p, u, v))
                    .fold(f64::INFINITY, f64::min);
                Some((k, w, d))
            })
            .min_by(|x, y| x.2.total_cmp(&y.2))
            .map(|(k, w, _)| (k, w))
    }

    /// The point with barycentric coordinates `w` in triangle `triangle` of frame `frame`
    /// (Alg. 1, line 7 on the screen plane).
    pub fn point_at(&self, frame: usize, triangle: usize, w: [f64; 3]) -> Option<DVec2> {
        let vertices = &self.frames.get(frame)?.vertices;
        let t = self.triangulation.triangles.get(triangle)?;
        let [a, b, c] = t.map(|i| vertices.get(i as usize).copied());
        Some(a? * w[0] + b? * w[1] + c? * w[2])
    }

    /// Area ratio and distortion of every frame.
    pub fn reports(&self) -> Vec<FrameReport> {
        let rest = &self.triangulation;
        let rest_area = rest.area_with(&rest.vertices);
        let rest_pixels = self.rest_mask().count().max(1) as f64;
        self.frames
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let mut max_d = 1.0f64;
                let (mut sum, mut finite, mut flipped) = (0.0, 0usize, 0usize);
                for t in &rest.triangles {
                    let deformed =
                        t.map(|v| f.vertices.get(v as usize).copied().unwrap_or_default());
                    let d = triangle_distortion(rest.corners(t), deformed);
                    if d.is_finite() {
                        sum += d;
                        finite += 1;
                    } else {
                        flipped += 1;
                    }
                    max_d = max_d.max(d);
                }
                FrameReport {
                    index: f.index,
                    time: f.time,
                    area_ratio: rest.area_with(&f.vertices) / rest_area,
                    mask_area_ratio: self.frame_mask(i).count() as f64 / rest_pixels,
                    max_distortion: max_d,
                    mean_distortion: if finite > 0 {
                        sum / finite as f64
                    } else {
                        f64::INFINITY
                    },
                    flipped_triangles: flipped,
                }
            })
            .collect()
    }

    /// Writes every frame mask (white foreground, 8-bit grey PNG) and `sequence.json` into
    /// `dir` (created if missing), each file atomically.
    pub fn write(&self, dir: &Path) -> Result<(), MorphError> {
        let io = |path: &Path, message: String| MorphError::Io {
            path: path.display().to_string(),
            message,
        };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e.to_string()))?;
        for (i, frame) in self.frames.iter().enumerate() {
            let path = dir.join(&frame.mask);
            let image = mask_image(&self.frame_mask(i));
            skeleton::atomic::write_png_atomic(&path, &image).map_err(|m| io(&path, m))?;
        }
        let path = dir.join(FILE);
        let json = serde_json::to_vec(self).map_err(|e| io(&path, e.to_string()))?;
        skeleton::atomic::write_atomic(&path, &json).map_err(|e| io(&path, e.to_string()))
    }

    /// Reads `dir/sequence.json` and checks that every frame fits the triangulation.
    pub fn read(dir: &Path) -> Result<Self, MorphError> {
        let path = dir.join(FILE);
        let name = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|e| MorphError::Io {
            path: name.clone(),
            message: e.to_string(),
        })?;
        let err = |place: String, message: String| MorphError::Sequence {
            path: name.clone(),
            place,
            message,
        };
        let sequence: Self = serde_json::from_str(&text).map_err(|e| {
            err(
                format!("line {} column {}", e.line(), e.column()),
                e.to_string(),
            )
        })?;
        if sequence.format != FORMAT {
            return Err(err(
                "$.format".into(),
                format!("expected \"{FORMAT}\", found \"{}\"", sequence.format),
            ));
        }
        if sequence.version != VERSION {
            return Err(err(
                "$.version".into(),
                format!("expected {VERSION}, found {}", sequence.version),
            ));
        }
        if sequence.width == 0 || sequence.height == 0 {
            return Err(err("$.width".into(), "image size must be positive".into()));
        }
        sequence
            .triangulation
            .validate()
            .map_err(|m| err("$.triangulation".into(), m))?;
        let n = sequence.triangulation.vertices.len();
        for (k, h) in sequence.handles.iter().enumerate() {
            if h.vertex as usize >= n {
                return Err(err(
                    format!("$.handles[{k}].vertex"),
                    format!("{} out of range (0..{n})", h.vertex),
                ));
            }
        }
        for (k, f) in sequence.frames.iter().enumerate() {
            if f.vertices.len() != n {
                return Err(err(
                    format!("$.frames[{k}].vertices"),
                    format!(
                        "expected {n} vertices like the triangulation, found {}",
                        f.vertices.len()
                    ),
                ));
            }
            if let Some(v) = f.vertices.iter().position(|p| !p.is_finite()) {
                return Err(err(
                    format!("$.frames[{k}].vertices[{v}]"),
                    "not finite".into(),
                ));
            }
            if f.mask.contains('/') || f.mask.contains('\\') || f.mask.is_empty() {
                return Err(err(
                    format!("$.frames[{k}].mask"),
                    format!("expected a file name, found \"{}\"", f.mask),
                ));
            }
        }
        Ok(sequence)
    }
}

/// Barycentric coordinates of `p` in a triangle (`None` if it is degenerate).
fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
    (a + ab * t).distance(p)
}

fn barycentric(p: DVec2, [a, b, c]: [DVec2; 3]) -> Option<[f64; 3]> {
    let area = (b - a).perp_dot(c - a);
    if area == 0.0 || !area.is_finite() {
        return None;
    }
    let wa = (b - p).perp_dot(c - p) / area;
    let wb = (c - p).perp_dot(a - p) / area;
    Some([wa, wb, 1.0 - wa - wb])
}

/// A mask as an 8-bit grey image (foreground 255).
pub(crate) fn mask_image(mask: &Mask) -> image::GrayImage {
    image::GrayImage::from_fn(mask.width as u32, mask.height as u32, |x, y| {
        image::Luma([if mask.get(i64::from(x), i64::from(y)) {
            255
        } else {
            0
        }])
    })
}

/// Rasterizes triangles at pixel centres (x + ½, y + ½). Each triangle is walked so that its
/// interior lies where (v − u) × (p − u) > 0 for every edge u → v; a centre exactly on an edge
/// is drawn when v − u points down (dy > 0) or, if horizontal, right (dx > 0). A centre on an
/// edge shared by two triangles is thus drawn by exactly one of them. Flipped triangles are
/// drawn too.
pub fn rasterize_triangles(
    triangles: &[[u32; 3]],
    vertices: &[DVec2],
    width: usize,
    height: usize,
) -> Mask {
    let mut mask = Mask::new(width, height);
    for t in triangles {
        let [Some(a), Some(b), Some(c)] = t.map(|i| vertices.get(i as usize).copied()) else {
            continue;
        };
        let (a, b, c) = if (b - a).perp_dot(c - a) < 0.0 {
            (a, c, b)
        } else {
            (a, b, c)
        };
        if (b - a).perp_dot(c - a) == 0.0 || !(a.is_finite() && b.is_finite() && c.is_finite()) {
            continue;
        }
        let lo = a.min(b).min(c);
        let hi = a.max(b).max(c);
        let x0 = (lo.x - 0.5).ceil().max(0.0) as usize;
        let y0 = (lo.y - 0.5).ceil().max(0.0) as usize;
        let x1 = ((hi.x - 0.5).floor() + 1.0).clamp(0.0, width as f64) as usize;
        let y1 = ((hi.y - 0.5).floor() + 1.0).clamp(0.0, height as f64) as usize;
        let edges = [(a, b), (b, c), (c, a)];
        for y in y0..y1 {
            for x in x0..x1 {
                let p = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                let inside = edges.iter().all(|&(u, v)| {
                    let d = v - u;
                    let w = d.perp_dot(p - u);
                    w > 0.0 || (w == 0.0 && (d.y > 0.0 || (d.y == 0.0 && d.x > 0.0)))
                });
                if inside {
                    mask.data[y * width + x] = true;
                }
            }
        }
    }
    mask
}

/// Intersection over union of two masks of one size (1 for two empty masks).
pub fn mask_iou(a: &Mask, b: &Mask) -> f64 {
    let (mut inter, mut union) = (0u64, 0u64);
    for y in 0..a.height.max(b.height) as i64 {
        for x in 0..a.width.max(b.width) as i64 {
            let (p, q) = (a.get(x, y), b.get(x, y));
            inter += u64::from(p && q);
            union += u64::from(p || q);
        }
    }
    if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    }
}
