// render/post.rs: Hoffman–Preetham aerial perspective.

fn safe_div(a: f32, b: f32) -> f32 {
    return select(0.0, a / b, b > 0.0);
}

fn aerial_perspective(l0: vec3<f32>, distance: f32, view_dir: vec3<f32>, to_sun: vec3<f32>, e_sun: vec3<f32>) -> vec3<f32> {
    let s = select(0.0, distance, is_finite_f32(distance) && distance > 0.0);
    let br = prm.beta_r.xyz;
    let bm = prm.beta_m.xyz;
    let beta = br + bm;
    let tau = beta * s;
    let f_ex = vec3<f32>(exp_f32(-tau.x), exp_f32(-tau.y), exp_f32(-tau.z));
    let one_minus = vec3<f32>(-exp_m1_f32(-tau.x), -exp_m1_f32(-tau.y), -exp_m1_f32(-tau.z));
    let c = clamp_f32(dot3(view_dir, to_sun), -1.0, 1.0);
    let ray = AP_RAY * (1.0 + c * c);
    let g = clamp_f32(prm.beta_r.w, -C_0_999, C_0_999);
    let denom = max(1.0 + g * g - 2.0 * g * c, C_1EM12);
    let mie = (1.0 - g) * (1.0 - g) / (FOUR_PI * denom * sqrt(denom));
    let pw = br * ray + bm * mie;
    let ratio = vec3<f32>(safe_div(pw.x, beta.x), safe_div(pw.y, beta.y), safe_div(pw.z, beta.z));
    return l0 * f_ex + ratio * e_sun * one_minus;
}
