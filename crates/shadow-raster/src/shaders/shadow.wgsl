// Batched shadow rendering and cost kernels: the WGSL twin of cpu.rs / fixed.rs / raster.rs.
//
// All arithmetic is integer. WGSL has no 64-bit integers, so the i64 steps of the CPU code
// (dot products, edge functions, the projective division) use vec2<u32> = (lo, hi) in two's
// complement. Entry points, in submission order:
//   skin_project  (candidate·actor, vertex)   -> verts
//   raster        (candidate·(actors+1), tri) -> image: actor bitmask, part lo/hi codes
//   reduce        (candidate, pixels)         -> counters: bit areas, union, ∩T, unique parts
//   cracks        (candidate, cells)          -> crack keys of the shadow contour
//   match_samples (candidate, sample)         -> nearest crack, owner, disc moments
//   mismatch      (candidate, pixels)         -> class | nearest part code << 2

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
    stride: u32,        // counters per candidate
    crack_cap: u32,     // crack slots per candidate
    flags: u32,         // 1: unique parts, 2: mismatch, 4: cull back faces, 8: track parts
    off_skin: u32,      // word offsets into statics
    off_tris: u32,
    off_props: u32,
    off_samples: u32,   // word offset into inputs
    off_mismatch: u32,  // word offset into outputs
    groups_x: u32,      // workgroups along x for grid-stride pixel kernels
    _pad0: u32,
    light: vec4<i32>,
    right: vec4<i32>,
    up: vec4<i32>,
    normal: vec4<i32>,
    dist: i32,
    x0: i32,
    y0: i32,
    kx: i32,
    ky: i32,
    _pad1: i32,
    _pad2: i32,
    _pad3: i32,
}

const WG: u32 = 64u;
const INVALID: i32 = -2147483647 - 1;
const POS_BITS: u32 = 12u;
const ROT_BITS: u32 = 14u;
const WEIGHT_BITS: u32 = 8u;
const DOT_SHIFT: u32 = 10u;
const B_MIN: i32 = 64;
const GUARD: i32 = 536870912; // 2^29
const SUB: u32 = 8u;          // subpixel bits
const ONE: i32 = 256;
const HALF: i32 = 128;
const Q4: i32 = 16;
const DISC_R: i32 = 80;
const MAX_PARTS: u32 = 32u;
const PROP_BIT: u32 = 31u;
const PROP_PART: u32 = 1023u;
const PART_CODE_BASE: u32 = 1024u;
const C_UNION: u32 = 32u;
const C_INTER: u32 = 33u;
const C_CRACKS: u32 = 34u;
const C_PARTS: u32 = 35u;
const NO_CRACK: u32 = 0xffffffffu;

@group(0) @binding(0) var<uniform> P: Params;
// rest (4 words/vertex) | skin (j01, j23, w01, w23 per vertex) | tris (i0, i1, i2, part) | props (x, y per corner)
@group(0) @binding(1) var<storage, read> statics: array<u32>;
// 12 words per bone: row-major rotation (Q14), translation (Q12); [candidate][actor][joint]
@group(0) @binding(2) var<storage, read> bones: array<i32>;
@group(0) @binding(3) var<storage, read_write> verts: array<vec2<i32>>;
// mask [B·pixels] | part lo codes [B·pixels] | part hi codes [B·pixels]
@group(0) @binding(4) var<storage, read_write> image: array<atomic<u32>>;
// target bits [pixels] | sample positions (x, y Q4)
@group(0) @binding(5) var<storage, read> inputs: array<u32>;
@group(0) @binding(6) var<storage, read_write> counters: array<atomic<u32>>;
@group(0) @binding(7) var<storage, read_write> cracks: array<u32>;
// sample matches [B·samples·7] | mismatch [B·pixels]
@group(0) @binding(8) var<storage, read_write> outputs: array<u32>;

// ---- 64-bit helpers: vec2<u32>(lo, hi), two's complement ----

fn i64_of(a: i32) -> vec2<u32> {
    return vec2<u32>(bitcast<u32>(a), select(0u, 0xffffffffu, a < 0));
}

fn add64(a: vec2<u32>, b: vec2<u32>) -> vec2<u32> {
    let lo = a.x + b.x;
    return vec2<u32>(lo, a.y + b.y + select(0u, 1u, lo < a.x));
}

fn neg64(a: vec2<u32>) -> vec2<u32> {
    let lo = ~a.x + 1u;
    return vec2<u32>(lo, ~a.y + select(0u, 1u, lo == 0u));
}

fn sub64(a: vec2<u32>, b: vec2<u32>) -> vec2<u32> {
    return add64(a, neg64(b));
}

fn is_neg64(a: vec2<u32>) -> bool {
    return (a.y >> 31u) != 0u;
}

fn mulu32(a: u32, b: u32) -> vec2<u32> {
    let a0 = a & 0xffffu;
    let a1 = a >> 16u;
    let b0 = b & 0xffffu;
    let b1 = b >> 16u;
    let p00 = a0 * b0;
    let p01 = a0 * b1;
    let p10 = a1 * b0;
    let p11 = a1 * b1;
    let mid = p01 + p10;
    let mid_carry = select(0u, 0x10000u, mid < p01);
    let lo = p00 + (mid << 16u);
    let lo_carry = select(0u, 1u, lo < p00);
    return vec2<u32>(lo, p11 + (mid >> 16u) + mid_carry + lo_carry);
}

fn abs_u(a: i32) -> u32 {
    let u = bitcast<u32>(a);
    return select(u, 0u - u, a < 0);
}

fn mul64(a: i32, b: i32) -> vec2<u32> {
    let m = mulu32(abs_u(a), abs_u(b));
    return select(m, neg64(m), (a < 0) != (b < 0));
}

// Arithmetic shift right by 0 < k < 32.
fn shr64(a: vec2<u32>, k: u32) -> vec2<u32> {
    return vec2<u32>((a.x >> k) | (a.y << (32u - k)), bitcast<u32>(bitcast<i32>(a.y) >> k));
}

fn shl64(a: vec2<u32>, k: u32) -> vec2<u32> {
    return vec2<u32>(a.x << k, (a.y << k) | (a.x >> (32u - k)));
}

// ---- fixed.rs: skinning and projection ----

fn bone_apply(base: u32, p: vec3<i32>) -> vec3<i32> {
    var out: vec3<i32>;
    for (var k = 0u; k < 3u; k++) {
        let s = bones[base + 3u * k] * p.x + bones[base + 3u * k + 1u] * p.y
            + bones[base + 3u * k + 2u] * p.z + (bones[base + 9u + k] << ROT_BITS);
        out[k] = (s + (1 << (ROT_BITS - 1u))) >> ROT_BITS;
    }
    return out;
}

fn dot_q(v: vec3<i32>, u: vec4<i32>) -> i32 {
    var s = add64(add64(mul64(v.x, u.x), mul64(v.y, u.y)), mul64(v.z, u.z));
    s = add64(s, vec2<u32>(1u << (DOT_SHIFT - 1u), 0u));
    return bitcast<i32>(shr64(s, DOT_SHIFT).x);
}

// ⌊(2·k·a + b) / 2b⌋ for b > 0; INVALID when |quotient| ≥ 2^30.
fn round_div(k: i32, a: i32, b: i32) -> i32 {
    let num = add64(shl64(mul64(k, a), 1u), i64_of(b));
    let den = 2u * u32(b);
    let neg = is_neg64(num);
    let m = select(num, neg64(num), neg);
    // m < den · 2^30 ?
    let lim = vec2<u32>(den << 30u, den >> 2u);
    if (m.y > lim.y || (m.y == lim.y && m.x >= lim.x)) {
        return INVALID;
    }
    var rem = m.y;
    var q = 0u;
    for (var i = 31; i >= 0; i--) {
        rem = (rem << 1u) | ((m.x >> u32(i)) & 1u);
        if (rem >= den) {
            rem -= den;
            q |= 1u << u32(i);
        }
    }
    if (neg) {
        return -i32(q + select(0u, 1u, rem != 0u));
    }
    return i32(q);
}

fn project(p: vec3<i32>) -> vec2<i32> {
    let v = p - P.light.xyz;
    let b = -dot_q(v, P.normal);
    if (b < B_MIN || b > P.dist) {
        return vec2<i32>(INVALID, INVALID);
    }
    let qx = round_div(P.kx, dot_q(v, P.right), b);
    let qy = round_div(P.ky, dot_q(v, P.up), b);
    if (qx == INVALID || qy == INVALID) {
        return vec2<i32>(INVALID, INVALID);
    }
    let x = P.x0 + qx;
    let y = P.y0 - qy;
    if (abs(x) > GUARD || abs(y) > GUARD) {
        return vec2<i32>(INVALID, INVALID);
    }
    return vec2<i32>(x, y);
}

@compute @workgroup_size(64)
fn skin_project(@builtin(global_invocation_id) gid: vec3<u32>) {
    let v = gid.x;
    let ca = gid.y; // candidate · actors + actor
    if (v >= P.vertices) {
        return;
    }
    let p = vec3<i32>(bitcast<i32>(statics[4u * v]), bitcast<i32>(statics[4u * v + 1u]),
        bitcast<i32>(statics[4u * v + 2u]));
    let s = P.off_skin + 4u * v;
    let j = array<u32, 4>(statics[s] & 0xffffu, statics[s] >> 16u,
        statics[s + 1u] & 0xffffu, statics[s + 1u] >> 16u);
    let w = array<i32, 4>(i32(statics[s + 2u] & 0xffffu), i32(statics[s + 2u] >> 16u),
        i32(statics[s + 3u] & 0xffffu), i32(statics[s + 3u] >> 16u));
    var acc = vec3<i32>(0);
    for (var k = 0u; k < 4u; k++) {
        if (w[k] == 0 || j[k] >= P.joints) {
            continue;
        }
        acc += w[k] * bone_apply(12u * (ca * P.joints + j[k]), p);
    }
    let world = (acc + vec3<i32>(1 << (WEIGHT_BITS - 1u))) >> vec3<u32>(WEIGHT_BITS);
    verts[ca * P.vertices + v] = project(world);
}

// ---- raster.rs: fixed-point triangles, top-left rule ----

fn centre_lo(m: i32) -> i32 {
    return (m - HALF + ONE - 1) >> SUB;
}

fn centre_hi(m: i32) -> i32 {
    return (m - HALF) >> SUB;
}

// E(px, py) = dx·(py − ay) − dy·(px − ax) + bias
fn edge_at(a: vec2<i32>, b: vec2<i32>, px: i32, py: i32) -> vec2<u32> {
    let dx = b.x - a.x;
    let dy = b.y - a.y;
    let top_left = dy < 0 || (dy == 0 && dx > 0);
    let e = sub64(mul64(dx, py - a.y), mul64(dy, px - a.x));
    return add64(e, i64_of(select(-1, 0, top_left)));
}

fn plot(c: u32, k: u32, bit: u32, part: u32) {
    let base = c * P.pixels + k;
    atomicOr(&image[base], bit);
    if ((P.flags & 8u) != 0u) {
        let n = P.candidates * P.pixels;
        atomicMax(&image[n + base], PART_CODE_BASE - part);
        atomicMax(&image[2u * n + base], part + 1u);
    }
}

@compute @workgroup_size(64)
fn raster(@builtin(global_invocation_id) gid: vec3<u32>) {
    let t = gid.x;
    let slot = gid.y % (P.actors + 1u);
    let c = gid.y / (P.actors + 1u);
    var a: vec2<i32>;
    var b: vec2<i32>;
    var d: vec2<i32>;
    var bit: u32;
    var part: u32;
    if (slot < P.actors) {
        if (t >= P.tris) {
            return;
        }
        let o = P.off_tris + 4u * t;
        let vb = (c * P.actors + slot) * P.vertices;
        a = verts[vb + statics[o]];
        b = verts[vb + statics[o + 1u]];
        d = verts[vb + statics[o + 2u]];
        bit = 1u << slot;
        part = slot * MAX_PARTS + statics[o + 3u];
    } else {
        if (t >= P.prop_tris) {
            return;
        }
        let o = P.off_props + 6u * t;
        a = vec2<i32>(bitcast<i32>(statics[o]), bitcast<i32>(statics[o + 1u]));
        b = vec2<i32>(bitcast<i32>(statics[o + 2u]), bitcast<i32>(statics[o + 3u]));
        d = vec2<i32>(bitcast<i32>(statics[o + 4u]), bitcast<i32>(statics[o + 5u]));
        bit = 1u << PROP_BIT;
        part = PROP_PART;
    }
    if (a.x == INVALID || b.x == INVALID || d.x == INVALID) {
        return;
    }
    let area2 = sub64(mul64(b.x - a.x, d.y - a.y), mul64(b.y - a.y, d.x - a.x));
    if (area2.x == 0u && area2.y == 0u) {
        return;
    }
    if ((P.flags & 4u) != 0u && !is_neg64(area2)) {
        return; // clockwise in y-down pixels: facing away from the light
    }
    if (is_neg64(area2)) {
        let tmp = b;
        b = d;
        d = tmp;
    }
    let i0 = max(centre_lo(min(a.x, min(b.x, d.x))), 0);
    let i1 = min(centre_hi(max(a.x, max(b.x, d.x))), i32(P.width) - 1);
    let j0 = max(centre_lo(min(a.y, min(b.y, d.y))), 0);
    let j1 = min(centre_hi(max(a.y, max(b.y, d.y))), i32(P.height) - 1);
    if (i0 > i1 || j0 > j1) {
        return;
    }
    let step0 = shl64(i64_of(b.y - a.y), SUB);
    let step1 = shl64(i64_of(d.y - b.y), SUB);
    let step2 = shl64(i64_of(a.y - d.y), SUB);
    for (var j = j0; j <= j1; j++) {
        let py = j * ONE + HALF;
        let px = i0 * ONE + HALF;
        var e0 = edge_at(a, b, px, py);
        var e1 = edge_at(b, d, px, py);
        var e2 = edge_at(d, a, px, py);
        for (var i = i0; i <= i1; i++) {
            if (((e0.y | e1.y | e2.y) >> 31u) == 0u) {
                plot(c, u32(j) * P.width + u32(i), bit, part);
            }
            e0 = sub64(e0, step0);
            e1 = sub64(e1, step1);
            e2 = sub64(e2, step2);
        }
    }
}

// ---- reductions ----

var<workgroup> partial: array<u32, 2176>; // WG · 34

@compute @workgroup_size(64)
fn reduce(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let c = wid.y;
    let base = c * P.pixels;
    let n = P.candidates * P.pixels;
    let parts = (P.flags & 1u) != 0u;
    var acc: array<u32, 34>;
    for (var k = 0u; k < 34u; k++) {
        acc[k] = 0u;
    }
    for (var p = wid.x * WG + lid.x; p < P.pixels; p += P.groups_x * WG) {
        let m = atomicLoad(&image[base + p]);
        if (m == 0u) {
            continue;
        }
        var bits = m;
        while (bits != 0u) {
            acc[firstTrailingBit(bits)] += 1u;
            bits &= bits - 1u;
        }
        acc[C_UNION] += 1u;
        acc[C_INTER] += select(0u, 1u, inputs[p] != 0u);
        if (parts) {
            let lo = atomicLoad(&image[n + base + p]);
            let hi = atomicLoad(&image[2u * n + base + p]);
            if (lo != 0u && PART_CODE_BASE - lo == hi - 1u && hi - 1u < P.actors * MAX_PARTS) {
                atomicAdd(&counters[c * P.stride + C_PARTS + hi - 1u], 1u);
            }
        }
    }
    let row = lid.x * 34u;
    for (var k = 0u; k < 34u; k++) {
        partial[row + k] = acc[k];
    }
    workgroupBarrier();
    for (var s = WG / 2u; s > 0u; s >>= 1u) {
        if (lid.x < s) {
            let other = (lid.x + s) * 34u;
            for (var k = 0u; k < 34u; k++) {
                partial[row + k] += partial[other + k];
            }
        }
        workgroupBarrier();
    }
    if (lid.x < 34u) {
        let v = partial[lid.x];
        if (v != 0u) {
            atomicAdd(&counters[c * P.stride + lid.x], v);
        }
    }
}

fn shadow_at(c: u32, x: i32, y: i32) -> bool {
    if (x < 0 || y < 0 || x >= i32(P.width) || y >= i32(P.height)) {
        return false;
    }
    return atomicLoad(&image[c * P.pixels + u32(y) * P.width + u32(x)]) != 0u;
}

fn push_crack(c: u32, x: i32, y: i32) {
    let slot = atomicAdd(&counters[c * P.stride + C_CRACKS], 1u);
    if (slot < P.crack_cap) {
        cracks[c * P.crack_cap + slot] = (u32(y) << 16u) | u32(x);
    }
}

@compute @workgroup_size(64)
fn find_cracks(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = gid.y;
    let cells = (P.width + 1u) * (P.height + 1u);
    for (var cell = gid.x; cell < cells; cell += P.groups_x * WG) {
        let x = i32(cell % (P.width + 1u)) - 1;
        let y = i32(cell / (P.width + 1u)) - 1;
        let here = shadow_at(c, x, y);
        if (y >= 0 && here != shadow_at(c, x + 1, y)) {
            push_crack(c, Q4 * (x + 1), Q4 * y + Q4 / 2);
        }
        if (x >= 0 && here != shadow_at(c, x, y + 1)) {
            push_crack(c, Q4 * x + Q4 / 2, Q4 * (y + 1));
        }
    }
}

// The crack minimizing (d², key) to the Q4 point q; key NO_CRACK when there is none.
fn nearest_crack(c: u32, q: vec2<i32>) -> vec2<u32> {
    let count = min(atomicLoad(&counters[c * P.stride + C_CRACKS]), P.crack_cap);
    var best = vec2<u32>(NO_CRACK, 0xffffffffu); // (key, d2)
    for (var i = 0u; i < count; i++) {
        let key = cracks[c * P.crack_cap + i];
        let dx = i32(key & 0xffffu) - q.x;
        let dy = i32(key >> 16u) - q.y;
        let d2 = u32(dx * dx) + u32(dy * dy);
        if (d2 < best.y || (d2 == best.y && key < best.x)) {
            best = vec2<u32>(key, d2);
        }
    }
    return best;
}

// Index of the shadow pixel beside a crack.
fn crack_inside(c: u32, key: u32) -> u32 {
    let x = i32(key & 0xffffu);
    let y = i32(key >> 16u);
    var first: vec2<i32>;
    var second: vec2<i32>;
    if ((x & 15) == 0) {
        first = vec2<i32>(x / Q4 - 1, y >> 4u);
        second = vec2<i32>(x / Q4, y >> 4u);
    } else {
        first = vec2<i32>(x >> 4u, y / Q4 - 1);
        second = vec2<i32>(x >> 4u, y / Q4);
    }
    let pick = select(second, first, shadow_at(c, first.x, first.y));
    return u32(pick.y) * P.width + u32(pick.x);
}

@compute @workgroup_size(64)
fn match_samples(@builtin(global_invocation_id) gid: vec3<u32>) {
    let s = gid.x;
    let c = gid.y;
    if (s >= P.samples) {
        return;
    }
    let q = vec2<i32>(bitcast<i32>(inputs[P.off_samples + 2u * s]),
        bitcast<i32>(inputs[P.off_samples + 2u * s + 1u]));
    let best = nearest_crack(c, q);
    let o = 7u * (c * P.samples + s);
    if (best.x == NO_CRACK) {
        outputs[o] = NO_CRACK;
        outputs[o + 1u] = 0u;
        outputs[o + 2u] = PROP_BIT + 1u;
        for (var k = 3u; k < 7u; k++) {
            outputs[o + k] = 0u;
        }
        return;
    }
    let m = atomicLoad(&image[c * P.pixels + crack_inside(c, best.x)]);
    let cx = i32(best.x & 0xffffu);
    let cy = i32(best.x >> 16u);
    var total = 0u;
    var inside = 0u;
    var sx = 0;
    var sy = 0;
    let reach = DISC_R / Q4 + 1;
    let bx = cx >> 4u;
    let by = cy >> 4u;
    for (var j = by - reach; j <= by + reach; j++) {
        for (var i = bx - reach; i <= bx + reach; i++) {
            let dx = Q4 * i + Q4 / 2 - cx;
            let dy = Q4 * j + Q4 / 2 - cy;
            if (dx * dx + dy * dy > DISC_R * DISC_R) {
                continue;
            }
            total += 1u;
            if (shadow_at(c, i, j)) {
                inside += 1u;
                sx += dx;
                sy += dy;
            }
        }
    }
    outputs[o] = best.x;
    outputs[o + 1u] = best.y;
    outputs[o + 2u] = select(PROP_BIT + 1u, firstTrailingBit(m), m != 0u);
    outputs[o + 3u] = total;
    outputs[o + 4u] = inside;
    outputs[o + 5u] = bitcast<u32>(sx);
    outputs[o + 6u] = bitcast<u32>(sy);
}

// Nearest part + 1 of a pixel (0: none or a prop).
fn part_code(c: u32, k: u32) -> u32 {
    let lo = atomicLoad(&image[P.candidates * P.pixels + c * P.pixels + k]);
    if (lo == 0u) {
        return 0u;
    }
    let part = PART_CODE_BASE - lo;
    return select(part + 1u, 0u, part == PROP_PART);
}

@compute @workgroup_size(64)
fn mismatch(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = gid.y;
    for (var k = gid.x; k < P.pixels; k += P.groups_x * WG) {
        let s = atomicLoad(&image[c * P.pixels + k]) != 0u;
        let t = inputs[k] != 0u;
        var v = 0u;
        if (s && !t) {
            v = 2u | (part_code(c, k) << 2u);
        } else if (t && !s) {
            let x = i32(k % P.width);
            let y = i32(k / P.width);
            let best = nearest_crack(c, vec2<i32>(Q4 * x + Q4 / 2, Q4 * y + Q4 / 2));
            var code = 0u;
            if (best.x != NO_CRACK) {
                code = part_code(c, crack_inside(c, best.x));
            }
            v = 1u | (code << 2u);
        }
        outputs[P.off_mismatch + c * P.pixels + k] = v;
    }
}
