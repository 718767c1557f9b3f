// render/post.rs `tonemap_reinhard` (Reinhard et al. 2002, global) and the
// exposure-and-clamp operator, per pixel: f32, the CPU's order of
// operations. The log-average luminance L̄ is the CPU's
// (`log_average_luminance`, a sequential f64 sum over the image).

fn luminance(c: vec3<f32>) -> f32 {
    return LUM_R * c.x + LUM_G * c.y + LUM_B * c.z;
}

fn clamp01(c: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(clamp_f32(c.x, 0.0, 1.0), clamp_f32(c.y, 0.0, 1.0), clamp_f32(c.z, 0.0, 1.0));
}

fn tonemap_reinhard(rgb: vec3<f32>, l_avg: f32, key: f32, white: f32, exposure: f32) -> vec3<f32> {
    let c = rgb * exposure;
    let y = luminance(c);
    // NaN fails both `is_finite` and `> 0`: black, never NaN.
    if (!is_finite_f32(y) || !(y > 0.0) || !is_finite_f32(l_avg) || !(l_avg > 0.0)) {
        return vec3<f32>(0.0, 0.0, 0.0);
    }
    let l = key / l_avg * y;
    let w2 = white * white;
    var ld = l / (1.0 + l);
    if (is_finite_f32(w2)) {
        ld = l * (1.0 + l / w2) / (1.0 + l);
    }
    return clamp01(c * (ld / y));
}
