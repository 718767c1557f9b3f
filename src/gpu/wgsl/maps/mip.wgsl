// lightmaps/pyramid.rs `reduce`: level l → l + 1 of the premultiplied
// pyramid, in place in one buffer (two vec4 per texel, channel order). Per
// axis the coarse index j gathers {2j, 2j+1}, {2j, 2j+1, 2j+2} at the last
// index of an odd fine size > 1, {0} when the fine size is 1; the sum runs
// in row-major order from the first texel, then one multiply by W[nx·ny].

struct MipParams {
    fine: vec4<u32>,    // first texel, width, height, 0
    coarse: vec4<u32>,  // first texel, width, height, 0
}

@group(0) @binding(0) var<storage, read> mp: MipParams;
@group(0) @binding(1) var<storage, read_write> pyramid: array<vec4<f32>>;

// The f32 nearest 1/n for n = 1, 2, 3, 4, 6, 9 (pyramid.rs `box_weight`).
fn box_weight(n: u32) -> f32 {
    switch n {
        case 1u: { return 1.0; }
        case 2u: { return 0.5; }
        case 3u: { return bitcast<f32>(0x3EAAAAABu); }
        case 4u: { return 0.25; }
        case 6u: { return bitcast<f32>(0x3E2AAAABu); }
        default: { return bitcast<f32>(0x3DE38E39u); }
    }
}

// (first fine index, count) of coarse index j on an axis of `fine` texels.
fn footprint(j: u32, fine: u32) -> vec2<u32> {
    if (fine <= 1u) {
        return vec2<u32>(0u, 1u);
    }
    if (j + 1u == fine / 2u && fine % 2u == 1u) {
        return vec2<u32>(2u * j, 3u);
    }
    return vec2<u32>(2u * j, 2u);
}

@compute @workgroup_size(64)
fn mip(@builtin(global_invocation_id) gid: vec3<u32>) {
    let k = gid.x;
    let cw = mp.coarse.y;
    if (k >= cw * mp.coarse.z) {
        return;
    }
    let i = k % cw;
    let j = k / cw;
    let fx = footprint(i, mp.fine.y);
    let fy = footprint(j, mp.fine.z);
    let fw = mp.fine.y;
    let first = 2u * (mp.fine.x + fy.x * fw + fx.x);
    var a = pyramid[first];
    var b = pyramid[first + 1u];
    for (var y = fy.x; y < fy.x + fy.y; y++) {
        for (var x = fx.x; x < fx.x + fx.y; x++) {
            if (y == fy.x && x == fx.x) {
                continue;
            }
            let t = 2u * (mp.fine.x + y * fw + x);
            a = a + pyramid[t];
            b = b + pyramid[t + 1u];
        }
    }
    let w = box_weight(fx.y * fy.y);
    let o = 2u * (mp.coarse.x + k);
    pyramid[o] = a * w;
    pyramid[o + 1u] = b * w;
}
