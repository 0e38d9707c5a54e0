//! Area/coverage reduction over actor-ID bitmask images (CPU reference and wgpu kernel).
//!
//! A mask image holds one `u32` per pixel, bit `i` set where actor `i`'s shadow lands. For each
//! image of a batch the reduction returns every actor's area in pixels, the area of the union
//! and the area of the union XOR a target mask: the coverage mismatch `Area(T \ S) + Area(S \ T)`
//! of thesis Eq. 3.3. Both backends use integer arithmetic and give identical results.

use rayon::prelude::*;
use wgpu::util::DeviceExt;

use crate::gpu::{GpuContext, GpuError};

/// Actor ids one mask pixel can hold.
pub const ACTOR_BITS: usize = 32;
/// Counters per image: the actor bits, the union, the XOR.
const COUNTERS: usize = ACTOR_BITS + 2;
/// Must equal `WG` in `coverage.wgsl`.
const WORKGROUP_SIZE: u32 = 64;
/// Cap on workgroups per image; threads loop over the remaining pixels.
const MAX_GROUPS_X: u32 = 1024;

/// Pixel counts of one mask image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CoverageCounts {
    /// Pixels with bit `i` set, per actor id `i`.
    pub actor_area: [u32; ACTOR_BITS],
    /// Pixels with any bit set.
    pub union_area: u32,
    /// Pixels where "any bit set" differs from "target pixel set".
    pub xor_area: u32,
}

impl Default for CoverageCounts {
    fn default() -> Self {
        Self {
            actor_area: [0; ACTOR_BITS],
            union_area: 0,
            xor_area: 0,
        }
    }
}

impl CoverageCounts {
    fn from_counters(c: &[u32]) -> Self {
        let mut out = Self::default();
        for (dst, src) in out.actor_area.iter_mut().zip(c) {
            *dst = *src;
        }
        out.union_area = c.get(ACTOR_BITS).copied().unwrap_or(0);
        out.xor_area = c.get(ACTOR_BITS + 1).copied().unwrap_or(0);
        out
    }
}

/// Errors of the coverage reduction.
#[derive(Debug, thiserror::Error)]
pub enum ReduceError {
    #[error("mask image size {width}x{height} has no pixels")]
    EmptyImage { width: u32, height: u32 },
    #[error("mask image size {width}x{height} has more than 2^32-1 pixels")]
    TooManyPixels { width: u32, height: u32 },
    #[error(
        "mask batch has {len} pixels, not a multiple of the {pixels} pixels of one {width}x{height} image"
    )]
    BatchShape {
        len: usize,
        pixels: usize,
        width: u32,
        height: u32,
    },
    #[error("target mask has {len} pixels, expected {expected} ({width}x{height})")]
    TargetShape {
        len: usize,
        expected: usize,
        width: u32,
        height: u32,
    },
    #[error(transparent)]
    Gpu(#[from] GpuError),
}

/// Validated batch geometry: pixels per image and image count.
fn batch_shape(
    width: u32,
    height: u32,
    masks: &[u32],
    target: &[u32],
) -> Result<(usize, usize), ReduceError> {
    let pixels = u64::from(width) * u64::from(height);
    if pixels == 0 {
        return Err(ReduceError::EmptyImage { width, height });
    }
    if pixels > u64::from(u32::MAX) {
        return Err(ReduceError::TooManyPixels { width, height });
    }
    let pixels = pixels as usize;
    if !masks.len().is_multiple_of(pixels) {
        return Err(ReduceError::BatchShape {
            len: masks.len(),
            pixels,
            width,
            height,
        });
    }
    if target.len() != pixels {
        return Err(ReduceError::TargetShape {
            len: target.len(),
            expected: pixels,
            width,
            height,
        });
    }
    Ok((pixels, masks.len() / pixels))
}

fn accumulate(acc: &mut [u32; COUNTERS], mask: u32, target: u32) {
    let mut bits = mask;
    while bits != 0 {
        acc[bits.trailing_zeros() as usize] += 1;
        bits &= bits - 1;
    }
    let covered = mask != 0;
    acc[ACTOR_BITS] += u32::from(covered);
    acc[ACTOR_BITS + 1] += u32::from(covered != (target != 0));
}

/// CPU reference (rayon over row blocks of each image).
///
/// `masks` holds `n` images of `width * height` pixels back to back, row-major; `target` one
/// image (nonzero = set). Returns one [`CoverageCounts`] per image.
pub fn coverage_counts_cpu(
    width: u32,
    height: u32,
    masks: &[u32],
    target: &[u32],
) -> Result<Vec<CoverageCounts>, ReduceError> {
    let (pixels, _) = batch_shape(width, height, masks, target)?;
    const BLOCK: usize = 16 * 1024;
    Ok(masks
        .chunks(pixels)
        .map(|image| {
            let acc = image
                .par_chunks(BLOCK)
                .zip(target.par_chunks(BLOCK))
                .fold(
                    || [0u32; COUNTERS],
                    |mut acc, (m, t)| {
                        for (&m, &t) in m.iter().zip(t) {
                            accumulate(&mut acc, m, t);
                        }
                        acc
                    },
                )
                .reduce(
                    || [0u32; COUNTERS],
                    |mut a, b| {
                        for (x, y) in a.iter_mut().zip(b) {
                            *x += y;
                        }
                        a
                    },
                );
            CoverageCounts::from_counters(&acc)
        })
        .collect())
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    pixels: u32,
    images: u32,
    groups_x: u32,
    _pad: u32,
}

/// The compiled WGSL coverage kernel.
pub struct GpuCoverage {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
}

impl GpuCoverage {
    /// Compiles the kernel on `ctx`'s device.
    pub fn new(ctx: &GpuContext) -> Self {
        let device = &ctx.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("coverage.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shaders/coverage.wgsl").into()),
        });
        let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("coverage bindings"),
            entries: &[
                storage(0, true),
                storage(1, true),
                storage(2, false),
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("coverage layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("coverage"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("coverage"),
            compilation_options: Default::default(),
            cache: None,
        });
        Self { pipeline, layout }
    }

    /// GPU version of [`coverage_counts_cpu`]; same inputs, identical results.
    pub fn counts(
        &self,
        ctx: &GpuContext,
        width: u32,
        height: u32,
        masks: &[u32],
        target: &[u32],
    ) -> Result<Vec<CoverageCounts>, ReduceError> {
        let (pixels, images) = batch_shape(width, height, masks, target)?;
        if images == 0 {
            return Ok(Vec::new());
        }
        let limits = ctx.device.limits();
        let max_images = u64::from(limits.max_compute_workgroups_per_dimension);
        if images as u64 > max_images {
            return Err(GpuError::Limit {
                what: "images per batch",
                requested: images as u64,
                limit: max_images,
            }
            .into());
        }
        let mask_bytes = std::mem::size_of_val(masks) as u64;
        let max_binding = limits.max_storage_buffer_binding_size;
        if mask_bytes > max_binding {
            return Err(GpuError::Limit {
                what: "mask batch bytes",
                requested: mask_bytes,
                limit: max_binding,
            }
            .into());
        }
        let pixels32 = pixels as u32; // batch_shape checked pixels <= u32::MAX
        let groups_x = pixels32.div_ceil(WORKGROUP_SIZE).min(MAX_GROUPS_X);
        let params = Params {
            pixels: pixels32,
            images: images as u32,
            groups_x,
            _pad: 0,
        };

        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mask_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("coverage masks"),
            contents: bytemuck::cast_slice(masks),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let target_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("coverage target"),
            contents: bytemuck::cast_slice(target),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let params_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("coverage params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let counts_size = (images * COUNTERS * std::mem::size_of::<u32>()) as u64;
        // create_buffer_init zero-fills, which the atomic accumulation relies on.
        let counts_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("coverage counts"),
            contents: &vec![0u8; counts_size as usize],
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("coverage readback"),
            size: counts_size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("coverage bind group"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: mask_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: target_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: counts_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: params_buf.as_entire_binding(),
                },
            ],
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("coverage"),
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("coverage"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(groups_x, images as u32, 1);
        }
        encoder.copy_buffer_to_buffer(&counts_buf, 0, &readback, 0, counts_size);
        ctx.queue.submit([encoder.finish()]);
        if let Some(err) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Wgpu {
                during: "coverage dispatch",
                reason: err.to_string(),
            }
            .into());
        }

        let slice = readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            // The receiver outlives the poll below; a send error cannot happen.
            let _ = tx.send(r);
        });
        ctx.wait_idle()?;
        match rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                return Err(GpuError::Map {
                    buffer: "coverage readback",
                    reason: e.to_string(),
                }
                .into());
            }
            Err(e) => {
                return Err(GpuError::Map {
                    buffer: "coverage readback",
                    reason: e.to_string(),
                }
                .into());
            }
        }
        let counters: Vec<u32> = {
            let view = slice.get_mapped_range().map_err(|e| GpuError::Map {
                buffer: "coverage readback",
                reason: e.to_string(),
            })?;
            bytemuck::cast_slice(&view).to_vec()
        };
        readback.unmap();
        Ok(counters
            .chunks_exact(COUNTERS)
            .map(CoverageCounts::from_counters)
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_counts_small_image_by_hand() {
        // 2x2: actor 0 on pixel 0, actors 0+3 on pixel 1, nothing, actor 31 on pixel 3.
        let masks = [1u32, 1 | 8, 0, 1 << 31];
        let target = [1u32, 0, 1, 1];
        let c = coverage_counts_cpu(2, 2, &masks, &target).unwrap();
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].actor_area[0], 2);
        assert_eq!(c[0].actor_area[3], 1);
        assert_eq!(c[0].actor_area[31], 1);
        assert_eq!(c[0].actor_area.iter().sum::<u32>(), 4);
        assert_eq!(c[0].union_area, 3);
        // union = {0,1,3}, target = {0,2,3}: differ on 1 and 2.
        assert_eq!(c[0].xor_area, 2);
    }

    #[test]
    fn shape_errors_are_reported() {
        assert!(matches!(
            coverage_counts_cpu(0, 4, &[], &[]),
            Err(ReduceError::EmptyImage { .. })
        ));
        assert!(matches!(
            coverage_counts_cpu(2, 2, &[0; 5], &[0; 4]),
            Err(ReduceError::BatchShape { len: 5, .. })
        ));
        assert!(matches!(
            coverage_counts_cpu(2, 2, &[0; 8], &[0; 3]),
            Err(ReduceError::TargetShape { len: 3, .. })
        ));
    }
}
