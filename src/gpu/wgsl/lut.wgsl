// optics/lut.rs: the RGB phase texture, p(cos θ) (`eval_cos`, `eval_theta`).

fn eval_theta(theta_in: f32) -> vec3<f32> {
    let n = prm.size.w;
    let theta = select(theta_in, 0.0, is_nan_f32(theta_in));
    let u = sqrt(clamp_f32(theta, 0.0, PI) / PI);
    let s = u * f32(n) - 0.5;
    let i0f = floor(s);
    let f = s - i0f;
    let i0 = i32(i0f);
    let last = i32(n) - 1;
    let a = phase_lut[clamp(i0, 0, last)].xyz;
    let b = phase_lut[clamp(i0 + 1, 0, last)].xyz;
    return a + f * (b - a);
}

fn eval_cos(cos_theta: f32) -> vec3<f32> {
    return eval_theta(acos_f32(clamp_f32(cos_theta, -1.0, 1.0)));
}
