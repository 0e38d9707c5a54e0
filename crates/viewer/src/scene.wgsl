// 3D view: Lambert-shaded mesh, depth-tested lines (grid), overlay lines (skeleton),
// and the blit of the offscreen image into egui's render pass.

struct Camera {
    clip_from_world: mat4x4<f32>,
    eye: vec4<f32>,
    light_dir: vec4<f32>,   // towards the light, world space
    base_color: vec4<f32>,
};

@group(0) @binding(0) var<uniform> cam: Camera;

struct MeshOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
};

@vertex
fn vs_mesh(@location(0) pos: vec3<f32>, @location(1) normal: vec3<f32>) -> MeshOut {
    var out: MeshOut;
    out.clip = cam.clip_from_world * vec4<f32>(pos, 1.0);
    out.normal = normal;
    return out;
}

fn to_gamma(c: vec3<f32>) -> vec3<f32> {
    return pow(clamp(c, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(1.0 / 2.2));
}

@fragment
fn fs_mesh(in: MeshOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = normalize(in.normal);
    if (!front) {
        n = -n;
    }
    let lambert = max(dot(n, normalize(cam.light_dir.xyz)), 0.0);
    // Hemisphere ambient so faces away from the light keep their shape.
    let ambient = 0.18 + 0.12 * (0.5 + 0.5 * n.y);
    let c = cam.base_color.rgb * (ambient + 0.8 * lambert);
    return vec4<f32>(to_gamma(c), 1.0);
}

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_line(@location(0) pos: vec3<f32>, @location(1) color: vec4<f32>) -> LineOut {
    var out: LineOut;
    out.clip = cam.clip_from_world * vec4<f32>(pos, 1.0);
    out.color = color;
    return out;
}

@fragment
fn fs_line(in: LineOut) -> @location(0) vec4<f32> {
    return vec4<f32>(to_gamma(in.color.rgb), in.color.a);
}

// Blit: a full-viewport triangle sampling the offscreen (gamma-encoded) image.

@group(0) @binding(0) var blit_tex: texture_2d<f32>;
@group(0) @binding(1) var blit_sampler: sampler;

struct BlitOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_blit(@builtin(vertex_index) i: u32) -> BlitOut {
    let x = f32((i << 1u) & 2u);
    let y = f32(i & 2u);
    var out: BlitOut;
    out.clip = vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 0.0, 1.0);
    out.uv = vec2<f32>(x, y);
    return out;
}

@fragment
fn fs_blit_gamma_target(in: BlitOut) -> @location(0) vec4<f32> {
    return textureSample(blit_tex, blit_sampler, in.uv);
}

@fragment
fn fs_blit_linear_target(in: BlitOut) -> @location(0) vec4<f32> {
    let c = textureSample(blit_tex, blit_sampler, in.uv);
    return vec4<f32>(pow(c.rgb, vec3<f32>(2.2)), c.a);
}
