//! The wgpu shadow backend: `shaders/shadow.wgsl` runs the whole pipeline of
//! [`crate::cpu::CpuBackend`] for every candidate of a batch in one submission and returns the
//! same integers. Buffers grow to the largest batch seen and are reused.

use crate::eval::{
    CostTarget, EvalRequest, RawEval, SAMPLE_WORDS, SampleMatch, ShadowBackend, ShadowError,
};
use crate::fixed::FixedBone;
use crate::gpu::{GpuContext, GpuError};
use crate::scene::{MAX_PARTS, PROP_BIT, PROP_PART, PoseBatch, ShadowScene};

const WG: u32 = 64;
/// Counters before the part histogram: 32 bit areas, union, intersection, crack count.
const C_PARTS: usize = 35;
const C_UNION: usize = 32;
const C_INTER: usize = 33;
const MAX_GROUPS_X: u32 = 1024;
/// Must equal `PART_CODE_BASE` in shadow.wgsl.
const PART_CODE_BASE: u32 = 1024;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    width: u32,
    height: u32,
    pixels: u32,
    vertices: u32,
    tris: u32,
    prop_tris: u32,
    actors: u32,
    candidates: u32,
    samples: u32,
    joints: u32,
    stride: u32,
    crack_cap: u32,
    flags: u32,
    off_skin: u32,
    off_tris: u32,
    off_props: u32,
    off_samples: u32,
    off_mismatch: u32,
    groups_x: u32,
    _pad0: u32,
    light: [i32; 4],
    right: [i32; 4],
    up: [i32; 4],
    normal: [i32; 4],
    dist: i32,
    x0: i32,
    y0: i32,
    kx: i32,
    ky: i32,
    _pad1: [i32; 3],
}

/// Part id + 1 from a raster "lo" code (`1024 − part`, 0 for none); props give 0.
fn part_code(lo: u32) -> u32 {
    match lo {
        0 => 0,
        lo => {
            let part = PART_CODE_BASE.saturating_sub(lo);
            if part == PROP_PART { 0 } else { part + 1 }
        }
    }
}

/// A storage buffer that grows (never shrinks) to the requested size.
struct Slot {
    label: &'static str,
    usage: wgpu::BufferUsages,
    buffer: Option<wgpu::Buffer>,
}

impl Slot {
    fn new(label: &'static str, usage: wgpu::BufferUsages) -> Self {
        Self {
            label,
            usage,
            buffer: None,
        }
    }

    /// The buffer, reallocated when smaller than `bytes`; `true` when it was.
    fn ensure(&mut self, device: &wgpu::Device, bytes: u64) -> (&wgpu::Buffer, bool) {
        let bytes = bytes.max(16).next_multiple_of(16);
        let grow = self.buffer.as_ref().is_none_or(|b| b.size() < bytes);
        if grow {
            self.buffer = None;
        }
        let (label, usage) = (self.label, self.usage);
        let buffer = self.buffer.get_or_insert_with(|| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes,
                usage,
                mapped_at_creation: false,
            })
        });
        (buffer, grow)
    }
}

struct Pipelines {
    skin: wgpu::ComputePipeline,
    raster: wgpu::ComputePipeline,
    reduce: wgpu::ComputePipeline,
    cracks: wgpu::ComputePipeline,
    samples: wgpu::ComputePipeline,
    mismatch: wgpu::ComputePipeline,
}

/// The GPU backend on one device.
pub struct GpuBackend {
    ctx: GpuContext,
    layout: wgpu::BindGroupLayout,
    pipelines: Pipelines,
    params: wgpu::Buffer,
    statics: Slot,
    bones: Slot,
    verts: Slot,
    image: Slot,
    inputs: Slot,
    counters: Slot,
    cracks: Slot,
    outputs: Slot,
    readback: Slot,
    /// Scene whose statics are uploaded, and the statics' word offsets.
    scene_id: u64,
    offsets: [u32; 3],
    bind_group: Option<wgpu::BindGroup>,
    /// Host staging, reused across calls.
    bone_words: Vec<i32>,
    input_words: Vec<u32>,
}

impl GpuBackend {
    pub fn new(ctx: GpuContext) -> Self {
        let device = &ctx.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shadow.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shaders/shadow.wgsl").into()),
        });
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let ro = wgpu::BufferBindingType::Storage { read_only: true };
        let rw = wgpu::BufferBindingType::Storage { read_only: false };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow bindings"),
            entries: &[
                entry(0, wgpu::BufferBindingType::Uniform),
                entry(1, ro),
                entry(2, ro),
                entry(3, rw),
                entry(4, rw),
                entry(5, ro),
                entry(6, rw),
                entry(7, rw),
                entry(8, rw),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("shadow layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = |entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&pipeline_layout),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let pipelines = Pipelines {
            skin: pipeline("skin_project"),
            raster: pipeline("raster"),
            reduce: pipeline("reduce"),
            cracks: pipeline("find_cracks"),
            samples: pipeline("match_samples"),
            mismatch: pipeline("mismatch"),
        };
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("shadow params"),
            size: std::mem::size_of::<Params>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        use wgpu::BufferUsages as U;
        let storage = U::STORAGE | U::COPY_DST | U::COPY_SRC;
        Self {
            layout,
            pipelines,
            params,
            statics: Slot::new("shadow statics", storage),
            bones: Slot::new("shadow bones", storage),
            verts: Slot::new("shadow verts", storage),
            image: Slot::new("shadow image", storage),
            inputs: Slot::new("shadow inputs", storage),
            counters: Slot::new("shadow counters", storage),
            cracks: Slot::new("shadow cracks", storage),
            outputs: Slot::new("shadow outputs", storage),
            readback: Slot::new("shadow readback", U::MAP_READ | U::COPY_DST),
            scene_id: 0,
            offsets: [0; 3],
            bind_group: None,
            bone_words: Vec::new(),
            input_words: Vec::new(),
            ctx,
        }
    }

    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// Rest positions, skin, triangles and prop corners as one word array.
    fn statics_words(scene: &ShadowScene) -> (Vec<u32>, [u32; 3]) {
        let rig = &scene.rig;
        let mut words = Vec::with_capacity(8 * rig.vertex_count() + 4 * rig.triangle_count());
        for p in &rig.rest {
            words.extend(p.map(|c| c as u32));
            words.push(0);
        }
        let off_skin = words.len() as u32;
        for (j, w) in rig.joints.iter().zip(&rig.weights) {
            let pack = |a: u16, b: u16| u32::from(a) | (u32::from(b) << 16);
            words.extend([
                pack(j[0], j[1]),
                pack(j[2], j[3]),
                pack(w[0], w[1]),
                pack(w[2], w[3]),
            ]);
        }
        let off_tris = words.len() as u32;
        for (tri, &part) in rig.indices.chunks_exact(3).zip(&rig.triangle_part) {
            words.extend([tri[0], tri[1], tri[2], u32::from(part)]);
        }
        let off_props = words.len() as u32;
        let invalid = i32::MIN as u32;
        for tri in &scene.prop_triangles {
            for v in tri {
                match v {
                    Some([x, y]) => words.extend([*x as u32, *y as u32]),
                    None => words.extend([invalid, invalid]),
                }
            }
        }
        (words, [off_skin, off_tris, off_props])
    }

    fn check_limits(&self, what: &'static str, bytes: u64) -> Result<(), GpuError> {
        let limit = self.ctx.device.limits().max_storage_buffer_binding_size;
        if bytes > limit {
            return Err(GpuError::Limit {
                what,
                requested: bytes,
                limit,
            });
        }
        Ok(())
    }
}

impl ShadowBackend for GpuBackend {
    fn name(&self) -> String {
        format!("gpu: {}", self.ctx.adapter_summary())
    }

    fn evaluate(
        &mut self,
        scene: &ShadowScene,
        batch: &PoseBatch,
        target: &CostTarget,
        request: &EvalRequest,
    ) -> Result<Vec<RawEval>, ShadowError> {
        target.check_size(scene.width(), scene.height())?;
        let candidates = batch.candidates();
        if candidates == 0 {
            return Ok(Vec::new());
        }
        let device = self.ctx.device.clone();
        let queue = self.ctx.queue.clone();
        let (w, h) = (scene.width(), scene.height());
        let pixels = scene.pixels();
        let actors = batch.actors;
        let rig = &scene.rig;
        let stride = C_PARTS + actors * MAX_PARTS;
        let crack_cap = 2 * (w as usize + 1) * (h as usize + 1);
        let samples = if request.shadows_only {
            0
        } else {
            target.samples.len()
        };
        let image_words = 3 * candidates * pixels;
        let out_words = candidates * samples * SAMPLE_WORDS
            + if request.mismatch {
                candidates * pixels
            } else {
                0
            };
        let max_y = u64::from(device.limits().max_compute_workgroups_per_dimension);
        let rows = (candidates * (actors + 1)) as u64;
        if rows > max_y {
            return Err(GpuError::Limit {
                what: "candidates × (actors + 1) per batch",
                requested: rows,
                limit: max_y,
            }
            .into());
        }
        for (what, words) in [
            ("shadow image buffer", image_words),
            (
                "vertex buffer",
                2 * candidates * actors * rig.vertex_count(),
            ),
            ("crack buffer", candidates * crack_cap),
            ("output buffer", out_words),
        ] {
            self.check_limits(what, 4 * words as u64)?;
        }

        let mut rebind = false;
        if self.scene_id != scene.id {
            let (words, offsets) = Self::statics_words(scene);
            let (buf, grown) = self.statics.ensure(&device, 4 * words.len() as u64);
            queue.write_buffer(buf, 0, bytemuck::cast_slice(&words));
            self.scene_id = scene.id;
            self.offsets = offsets;
            rebind |= grown;
        }
        let mut bone_words = std::mem::take(&mut self.bone_words);
        bone_words.clear();
        bone_words.extend(
            batch
                .bones
                .iter()
                .flat_map(|b: &FixedBone| b.rotation.into_iter().chain(b.translation)),
        );
        let mut input_words = std::mem::take(&mut self.input_words);
        input_words.clear();
        input_words.extend_from_slice(&target.bits);
        let off_samples = input_words.len() as u32;
        for s in &target.samples {
            input_words.extend([s[0] as u32, s[1] as u32]);
        }
        {
            let (buf, grown) = self.bones.ensure(&device, 4 * bone_words.len() as u64);
            queue.write_buffer(buf, 0, bytemuck::cast_slice(&bone_words));
            rebind |= grown;
            let (buf, grown) = self.inputs.ensure(&device, 4 * input_words.len() as u64);
            queue.write_buffer(buf, 0, bytemuck::cast_slice(&input_words));
            rebind |= grown;
        }
        self.bone_words = bone_words;
        self.input_words = input_words;
        rebind |= self
            .verts
            .ensure(
                &device,
                8 * (candidates * actors * rig.vertex_count()) as u64,
            )
            .1;
        rebind |= self.image.ensure(&device, 4 * image_words as u64).1;
        rebind |= self
            .counters
            .ensure(&device, 4 * (candidates * stride) as u64)
            .1;
        rebind |= self
            .cracks
            .ensure(&device, 4 * (candidates * crack_cap) as u64)
            .1;
        rebind |= self.outputs.ensure(&device, 4 * out_words as u64).1;

        let proj = &scene.projector;
        let v4 = |v: [i32; 3]| [v[0], v[1], v[2], 0];
        let groups_x = (pixels as u32).div_ceil(WG).clamp(1, MAX_GROUPS_X);
        let params = Params {
            width: w,
            height: h,
            pixels: pixels as u32,
            vertices: rig.vertex_count() as u32,
            tris: rig.triangle_count() as u32,
            prop_tris: scene.prop_triangles.len() as u32,
            actors: actors as u32,
            candidates: candidates as u32,
            samples: samples as u32,
            joints: batch.joints as u32,
            stride: stride as u32,
            crack_cap: crack_cap as u32,
            flags: u32::from(request.parts)
                | (u32::from(request.mismatch) << 1)
                | (u32::from(scene.cull_back_faces) << 2)
                | (u32::from(request.tracks_parts()) << 3),
            off_skin: self.offsets[0],
            off_tris: self.offsets[1],
            off_props: self.offsets[2],
            off_samples,
            off_mismatch: (candidates * samples * SAMPLE_WORDS) as u32,
            groups_x,
            light: v4(proj.light),
            right: v4(proj.right),
            up: v4(proj.up),
            normal: v4(proj.normal),
            dist: proj.dist,
            x0: proj.x0,
            y0: proj.y0,
            kx: proj.kx,
            ky: proj.ky,
            ..Params::default()
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&params));

        let buffers = [
            &self.statics,
            &self.bones,
            &self.verts,
            &self.image,
            &self.inputs,
            &self.counters,
            &self.cracks,
            &self.outputs,
        ];
        if rebind || self.bind_group.is_none() {
            let mut entries = vec![wgpu::BindGroupEntry {
                binding: 0,
                resource: self.params.as_entire_binding(),
            }];
            for (k, slot) in buffers.iter().enumerate() {
                let Some(buffer) = slot.buffer.as_ref() else {
                    return Err(GpuError::Poll(format!("{} was not allocated", slot.label)).into());
                };
                entries.push(wgpu::BindGroupEntry {
                    binding: k as u32 + 1,
                    resource: buffer.as_entire_binding(),
                });
            }
            self.bind_group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("shadow bind group"),
                layout: &self.layout,
                entries: &entries,
            }));
        }
        let (Some(bind_group), Some(image), Some(counters), Some(outputs)) = (
            self.bind_group.as_ref(),
            self.image.buffer.as_ref(),
            self.counters.buffer.as_ref(),
            self.outputs.buffer.as_ref(),
        ) else {
            return Err(GpuError::Poll("shadow buffers missing".into()).into());
        };

        let counter_bytes = 4 * (candidates * stride) as u64;
        let out_bytes = 4 * out_words as u64;
        let image_bytes = |on: bool| {
            if on {
                4 * (candidates * pixels) as u64
            } else {
                0
            }
        };
        let mask_bytes = image_bytes(request.images);
        let part_bytes = image_bytes(request.part_ids);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("shadow batch"),
        });
        encoder.clear_buffer(image, 0, Some(4 * image_words as u64));
        encoder.clear_buffer(counters, 0, Some(counter_bytes));
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("shadow kernels"),
                timestamp_writes: None,
            });
            pass.set_bind_group(0, bind_group, &[]);
            let ca = (candidates * actors) as u32;
            let c = candidates as u32;
            let tri_groups = (rig.triangle_count().max(scene.prop_triangles.len()) as u32)
                .div_ceil(WG)
                .max(1);
            let cells = (w + 1) * (h + 1);
            let steps: [(&wgpu::ComputePipeline, u32, u32, bool); 6] = [
                (
                    &self.pipelines.skin,
                    (rig.vertex_count() as u32).div_ceil(WG).max(1),
                    ca,
                    true,
                ),
                (&self.pipelines.raster, tri_groups, rows as u32, true),
                (&self.pipelines.reduce, groups_x, c, true),
                (
                    &self.pipelines.cracks,
                    cells.div_ceil(WG).clamp(1, MAX_GROUPS_X),
                    c,
                    true,
                ),
                (
                    &self.pipelines.samples,
                    (samples as u32).div_ceil(WG).max(1),
                    c,
                    samples > 0,
                ),
                (&self.pipelines.mismatch, groups_x, c, request.mismatch),
            ];
            for (pipeline, x, y, on) in steps {
                if on {
                    pass.set_pipeline(pipeline);
                    pass.dispatch_workgroups(x, y, 1);
                }
            }
        }
        let total = counter_bytes + out_bytes + mask_bytes + part_bytes;
        let (readback, _) = self.readback.ensure(&device, total);
        encoder.copy_buffer_to_buffer(counters, 0, readback, 0, counter_bytes);
        if out_bytes > 0 {
            encoder.copy_buffer_to_buffer(outputs, 0, readback, counter_bytes, out_bytes);
        }
        if mask_bytes > 0 {
            encoder.copy_buffer_to_buffer(
                image,
                0,
                readback,
                counter_bytes + out_bytes,
                mask_bytes,
            );
        }
        if part_bytes > 0 {
            // The lo codes follow the masks in the image buffer.
            encoder.copy_buffer_to_buffer(
                image,
                4 * (candidates * pixels) as u64,
                readback,
                counter_bytes + out_bytes + mask_bytes,
                part_bytes,
            );
        }
        queue.submit([encoder.finish()]);

        let slice = readback.slice(..total);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.ctx.wait_idle()?;
        rx.recv()
            .map_err(|e| GpuError::Poll(e.to_string()))?
            .map_err(|e| GpuError::Poll(e.to_string()))?;
        let words: Vec<u32> = {
            let view = slice.get_mapped_range().map_err(|e| GpuError::Map {
                buffer: "shadow readback",
                reason: e.to_string(),
            })?;
            bytemuck::cast_slice(&view).to_vec()
        };
        readback.unmap();

        let split = |start: usize, len: usize| words.get(start..start + len).unwrap_or(&[]);
        let counter_words = candidates * stride;
        let mask_words = if request.images {
            candidates * pixels
        } else {
            0
        };
        let out_start = counter_words;
        Ok((0..candidates)
            .map(|c| {
                let cnt = split(c * stride, stride);
                let get = |k: usize| cnt.get(k).copied().unwrap_or(0);
                let sample_words = split(
                    out_start + c * samples * SAMPLE_WORDS,
                    samples * SAMPLE_WORDS,
                );
                RawEval {
                    actor_area: (0..actors).map(get).collect(),
                    prop_area: get(PROP_BIT as usize),
                    union_area: get(C_UNION),
                    intersection_area: get(C_INTER),
                    samples: sample_words
                        .chunks_exact(SAMPLE_WORDS)
                        .map(|s| SampleMatch {
                            crack: s[0],
                            d2: s[1],
                            owner: s[2],
                            disc_total: s[3],
                            disc_inside: s[4],
                            disc_dx: s[5] as i32,
                            disc_dy: s[6] as i32,
                        })
                        .collect(),
                    part_unique: if request.parts {
                        cnt.get(C_PARTS..).unwrap_or(&[]).to_vec()
                    } else {
                        Vec::new()
                    },
                    mismatch: if request.mismatch {
                        split(
                            out_start + candidates * samples * SAMPLE_WORDS + c * pixels,
                            pixels,
                        )
                        .to_vec()
                    } else {
                        Vec::new()
                    },
                    image: if request.images {
                        split(out_start + out_words + c * pixels, pixels).to_vec()
                    } else {
                        Vec::new()
                    },
                    part_ids: if request.part_ids {
                        let start = out_start + out_words + mask_words + c * pixels;
                        split(start, pixels)
                            .iter()
                            .map(|&lo| part_code(lo))
                            .collect()
                    } else {
                        Vec::new()
                    },
                }
            })
            .collect())
    }
}
