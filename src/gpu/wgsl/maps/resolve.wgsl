// lightmaps/texel.rs `resolve_texel` on the rasterised maps: the level-0
// texel (channel order: A·Zmin, A·Zmax, A·n, A, A·N, A) from the nearest
// entry (Zmin and its normal), the farthest exit (Zmax) and the fragment
// count; with a Hypertexture, Zmin is marched from the entry through the
// one interval [Zmin, Zmax] (caster.rs `Hypertexture`, its first interval).
//
// Uniforms: the kernel's words up to `albedo` (whose w is +∞, read by
// math.wgsl) and its Hypertexture words, then the map's own.

struct Params {
    head: array<vec4<u32>, 6>,
    k1: vec4<u32>,            // z: flags (FLAG_HYPER)
    mid: array<vec4<u32>, 2>,
    albedo: vec4<f32>,        // w: +inf
    ht0: vec4<f32>,           // 1/h, amplitude, frequency, sharpness
    ht1: vec4<f32>,           // offset, s_lo
    ht2: vec4<f32>,           // 1/(s_hi - s_lo), 0, 0, voxel
    ht3: vec4<f32>,           // field origin
    ht4: vec4<f32>,           // field clamp_hi (dims + 1)
    ht5: vec4<u32>,           // field dims, octaves
    ht6: vec4<u32>,           // bricks x, bricks y, first table word in ht_words
    origin: vec4<f32>,        // the frame's corner; w: texel size
    x_axis: vec4<f32>,        // w: rho0
    y_axis: vec4<f32>,        // w: march step
    z_axis: vec4<f32>,        // w: march reach (max_distance)
    to_sun: vec4<f32>,
    size: vec4<u32>,          // width, height, row pitch of `entries` (vec4), of `exits` (vec4)
    pitch: vec4<u32>,         // row pitch of `counts` (u32 words: two f16 each)
}

const FLAG_HYPER: u32 = 32u;
// The sentinels the two depth passes clear their targets to.
const NO_ENTRY: f32 = 3.0e38;
const NO_EXIT: f32 = -3.0e38;

@group(0) @binding(0) var<storage, read> prm: Params;
@group(0) @binding(1) var<storage, read> ht_words: array<u32>;
@group(0) @binding(2) var<storage, read> ht_data: array<f32>;
@group(0) @binding(3) var<storage, read> entries: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> exits: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> counts: array<u32>;
@group(0) @binding(6) var<storage, read_write> pyramid: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> crossings: array<u32>;

fn has_flag(f: u32) -> bool {
    return (prm.k1.z & f) != 0u;
}

// caster.rs `Hypertexture`: Zmin marched from the entry at depth `entry`
// (world point `entry_p`) through [entry, entry + len]; (1, z) when found,
// (0, 0) when not. The CPU marches each mesh interval from its own entry,
// the core rule (`z = entry + reach` once the band is exhausted) measured
// from that entry; here the intervals after the first are told by the
// distance field: the ray has left the cloud where D < −step and entered
// the next interval at the first sample after that with D > 0, from which
// the band is measured again. On a ray that crosses the surface twice this
// is the CPU's rule sample for sample.
fn march_zmin(entry_p: vec3<f32>, entry: f32, dir: vec3<f32>, len: f32) -> vec2<f32> {
    let rho0 = prm.x_axis.w;
    let step = prm.y_axis.w;
    let reach = prm.z_axis.w;
    var prev = 0.0;
    var k = 0u;
    // the offset of the current interval's entry from `entry`
    var start = 0.0;
    var inside = true;
    loop {
        let s = f32(k) * step;
        if (s > len) {
            break;
        }
        if (inside && s - start > reach) {
            return vec2<f32>(1.0, entry + (start + reach));
        }
        let p = entry_p + dir * s;
        let d = field_sample(p);
        if (inside && d < -step) {
            inside = false;
        } else if (!inside && d > 0.0) {
            inside = true;
            start = s;
        }
        let rho = ht_density_at(p, d);
        if (rho > rho0) {
            if (k == 0u) {
                return vec2<f32>(1.0, entry);
            }
            let s_prev = f32(k - 1u) * step;
            let frac0 = (rho0 - prev) / (rho - prev);
            // Rust's `if f >= 0 { f.min(1) } else { 0 }` (a NaN gives 0)
            var frac = 0.0;
            if (frac0 >= 0.0) {
                frac = select(frac0, 1.0, frac0 > 1.0);
            }
            return vec2<f32>(1.0, entry + (s_prev + step * frac));
        }
        prev = rho;
        k = k + 1u;
    }
    // the last interval outlasts the band between two samples
    if (inside && len - start > reach) {
        return vec2<f32>(1.0, entry + (start + reach));
    }
    return vec2<f32>(0.0, 0.0);
}

@compute @workgroup_size(64)
fn resolve(@builtin(global_invocation_id) gid: vec3<u32>) {
    let w = prm.size.x;
    let h = prm.size.y;
    let k = gid.x;
    if (k >= w * h) {
        return;
    }
    let i = k % w;
    let j = k / w;
    let e = entries[j * prm.size.z + i];
    let z_max = exits[j * prm.size.w + i].x;
    let word = counts[j * prm.pitch.x + i / 2u];
    let n = unpack2x16float(word)[i % 2u];
    crossings[k] = u32(n);
    let zero = vec4<f32>(0.0, 0.0, 0.0, 0.0);
    pyramid[2u * k] = zero;
    pyramid[2u * k + 1u] = zero;
    if (n < 2.0 || e.x >= NO_ENTRY || z_max <= NO_EXIT) {
        return;
    }
    var z_min = e.x;
    let dir = prm.z_axis.xyz;
    if (has_flag(FLAG_HYPER)) {
        // frame.rs `texel_ray_origin`: to_world((i + ½)·texel, (j + ½)·texel, 0)
        let x = (f32(i) + 0.5) * prm.origin.w;
        let y = (f32(j) + 0.5) * prm.origin.w;
        let o = prm.origin.xyz + prm.x_axis.xyz * x + prm.y_axis.xyz * y + dir * 0.0;
        let m = march_zmin(o + dir * z_min, z_min, dir, z_max - z_min);
        if (m.x == 0.0) {
            return;
        }
        z_min = m.y;
    }
    // glam's normalize_or(to_sun), then face the sun.
    let raw = e.yzw;
    let r = 1.0 / sqrt(dot3(raw, raw));
    var nrm = prm.to_sun.xyz;
    if (r > 0.0 && r <= 3.4028234663852886e38) {
        nrm = raw * r;
    }
    if (dot3(nrm, dir) > 0.0) {
        nrm = -nrm;
    }
    pyramid[2u * k] = vec4<f32>(z_min, z_max, n, 1.0);
    pyramid[2u * k + 1u] = vec4<f32>(nrm, 1.0);
}
