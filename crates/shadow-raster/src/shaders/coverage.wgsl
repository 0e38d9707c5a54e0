// Coverage reduction over actor-ID bitmask images.
//
// Each pixel holds a u32 whose bit i is set when actor i's shadow covers it.
// Per image this counts: the pixels of every actor bit (32 counters), the pixels
// covered by any actor (union) and the pixels where the union differs from the
// target mask (XOR). Reduction: per-thread grid-stride accumulation in private
// memory, a shared-memory tree within the workgroup, one atomic add per counter
// and workgroup into the global result.

const WG: u32 = 64u;
const NC: u32 = 34u;      // 32 actor bits + union + xor
const UNION: u32 = 32u;
const XOR: u32 = 33u;

struct Params {
    pixels: u32,    // pixels per image
    images: u32,    // images in the batch (dispatch y)
    groups_x: u32,  // workgroups per image (dispatch x)
    _pad: u32,
}

@group(0) @binding(0) var<storage, read> masks: array<u32>;
@group(0) @binding(1) var<storage, read> target_px: array<u32>;
@group(0) @binding(2) var<storage, read_write> counts: array<atomic<u32>>;
@group(0) @binding(3) var<uniform> params: Params;

var<workgroup> partial: array<u32, 2176>; // WG * NC

@compute @workgroup_size(64)
fn coverage(
    @builtin(local_invocation_id) lid: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
) {
    let image = wid.y;
    let base = image * params.pixels;
    var acc: array<u32, 34>;
    for (var c = 0u; c < NC; c++) {
        acc[c] = 0u;
    }

    let stride = params.groups_x * WG;
    for (var p = wid.x * WG + lid.x; p < params.pixels; p += stride) {
        let m = masks[base + p];
        var bits = m;
        while (bits != 0u) {
            acc[firstTrailingBit(bits)] += 1u;
            bits &= bits - 1u;
        }
        let covered = select(0u, 1u, m != 0u);
        let wanted = select(0u, 1u, target_px[p] != 0u);
        acc[UNION] += covered;
        acc[XOR] += covered ^ wanted;
    }

    let row = lid.x * NC;
    for (var c = 0u; c < NC; c++) {
        partial[row + c] = acc[c];
    }
    workgroupBarrier();

    for (var s = WG / 2u; s > 0u; s >>= 1u) {
        if (lid.x < s) {
            let other = (lid.x + s) * NC;
            for (var c = 0u; c < NC; c++) {
                partial[row + c] += partial[other + c];
            }
        }
        workgroupBarrier();
    }

    if (lid.x < NC) {
        let v = partial[lid.x];
        if (v != 0u) {
            atomicAdd(&counts[image * NC + lid.x], v);
        }
    }
}
