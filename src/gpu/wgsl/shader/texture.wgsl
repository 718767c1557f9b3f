// src/shader/texture.rs: texel taps (clamp-to-edge), bilinear, lod,
// trilinear, by hand on `maps` (two vec4 per texel: channels 0-3, 4-7).

struct Texel {
    a: vec4<f32>,
    b: vec4<f32>,
}

struct Taps {
    i0: f32,
    i1: f32,
    f: f32,
}

fn lerp_f(a: f32, b: f32, f: f32) -> f32 {
    return a + f * (b - a);
}

fn lerp_texel(a: Texel, b: Texel, f: f32) -> Texel {
    return Texel(a.a + f * (b.a - a.a), a.b + f * (b.b - a.b));
}

fn axis_taps(u: f32, n: f32) -> Taps {
    let x = min(max(u * n - 0.5, -1.0), n);
    let i = floor_small(x);
    let last = n - 1.0;
    return Taps(min(max(i, 0.0), last), min(max(i + 1.0, 0.0), last), x - i);
}

fn texel_at(first: u32, width: u32, i: u32, j: u32) -> Texel {
    let k = 2u * (first + j * width + i);
    return Texel(maps[k], maps[k + 1u]);
}

// Level `lv` = (first texel, width, height) of one light.
fn bilinear_at(lv: vec4<u32>, tx: Taps, ty: Taps) -> Texel {
    let i0 = u32(i32(tx.i0));
    let i1 = u32(i32(tx.i1));
    let j0 = u32(i32(ty.i0));
    let j1 = u32(i32(ty.i1));
    let top = lerp_texel(texel_at(lv.x, lv.y, i0, j0), texel_at(lv.x, lv.y, i1, j0), tx.f);
    let bot = lerp_texel(texel_at(lv.x, lv.y, i0, j1), texel_at(lv.x, lv.y, i1, j1), tx.f);
    return lerp_texel(top, bot, ty.f);
}

fn lod(sigma: f32, inv_texel: f32, levels: u32) -> f32 {
    let r = max(sigma * inv_texel, 1.0);
    return min(log2_ge1(r), f32(levels - 1u));
}

fn trilinear(li: u32, u: f32, v: f32, lambda: f32) -> Texel {
    let levels = u32(prm.lights[li].irradiance.w);
    let last = f32(levels - 1u);
    let lm = min(max(lambda, 0.0), last);
    let l0 = floor_small(lm);
    let l1 = min(l0 + 1.0, last);
    let f = lm - l0;
    let lv0 = prm.lights[li].level[u32(i32(l0))];
    let lv1 = prm.lights[li].level[u32(i32(l1))];
    let tx0 = axis_taps(u, f32(lv0.y));
    let ty0 = axis_taps(v, f32(lv0.z));
    let a = bilinear_at(lv0, tx0, ty0);
    if (f == 0.0) {
        return a;
    }
    let tx1 = axis_taps(u, f32(lv1.y));
    let ty1 = axis_taps(v, f32(lv1.z));
    let b = bilinear_at(lv1, tx1, ty1);
    return lerp_texel(a, b, f);
}
