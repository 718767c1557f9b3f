// src/shader/math.rs: the floor, the clamp and the polynomial acos_f32,
// atan2_f32, ln_f32, log2_ge1, each in the CPU's order of f32 operations.
// `clamp` is `clamp_f32` here (WGSL's built-in has that name). The last
// section holds the transcendentals the kernel still takes from the
// platform (exp, exp_m1, ln_1p, acos): wrappers of the CPU's names around
// WGSL built-ins, not bit-equal to the CPU's libm (docs/gpu.md).

fn is_nan_f32(x: f32) -> bool {
    let b = bitcast<u32>(x);
    return (b & 0x7f800000u) == 0x7f800000u && (b & 0x007fffffu) != 0u;
}

fn is_finite_f32(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

fn floor_small(x: f32) -> f32 {
    let t = f32(i32(x));
    return t - select(0.0, 1.0, t > x);
}

fn clamp_f32(x: f32, lo: f32, hi: f32) -> f32 {
    let y = select(x, lo, x < lo);
    return select(y, hi, y > hi);
}

fn acos_f32(x: f32) -> f32 {
    let a = abs(x);
    var p = ACOS_C7;
    p = p * a + ACOS_C6;
    p = p * a + ACOS_C5;
    p = p * a + ACOS_C4;
    p = p * a + ACOS_C3;
    p = p * a + ACOS_C2;
    p = p * a + ACOS_C1;
    p = p * a + ACOS_C0;
    let r = sqrt(1.0 - a) * p;
    return select(r, PI - r, x < 0.0);
}

fn atan2_f32(y: f32, x: f32) -> f32 {
    let ax = abs(x);
    let ay = abs(y);
    let mx = max(ax, ay);
    let mn = min(ax, ay);
    let big = mn > mx * TAN_PI_8;
    let num = select(mn, mn - mx, big);
    let den = select(mx, mn + mx, big);
    let t = select(0.0, num / den, den > 0.0);
    let z = t * t;
    let p = ((z * ATAN_C3 + ATAN_C2) * z + ATAN_C1) * z + ATAN_C0;
    var r = select(0.0, FRAC_PI_4, big) + ((p * z) * t + t);
    r = select(r, FRAC_PI_2 - r, ay > ax);
    r = select(r, PI - r, x < 0.0);
    return select(r, -r, y < 0.0);
}

// (e, m) with x = 2^e m, m in [sqrt(1/2), sqrt(2)].
fn split_exponent(x: f32) -> vec2<f32> {
    let b = bitcast<u32>(x);
    let e = f32(i32((b >> 23u) & 0xffu) - 127);
    let m = bitcast<f32>((b & 0x007fffffu) | 0x3f800000u);
    let big = m > SQRT_2;
    return vec2<f32>(select(e, e + 1.0, big), select(m, m * 0.5, big));
}

fn ln_f32(x: f32) -> f32 {
    let em = split_exponent(x);
    let e = em.x;
    let m = em.y;
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    return e * LN_2 + s * (LN_C0 + s2 * (s2 * (s2 * (s2 * LN_C4 + LN_C3) + LN_C2) + LN_C1));
}

fn log2_ge1(r: f32) -> f32 {
    let em = split_exponent(r);
    let e = em.x;
    let m = em.y;
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let v = e + s * (LOG2_C0 + s2 * (s2 * (s2 * (s2 * LOG2_C4 + LOG2_C3) + LOG2_C2) + LOG2_C1));
    return select(v, prm.albedo.w, r >= prm.albedo.w);
}

// The platform transcendentals of the kernel (f32::exp, exp_m1, ln_1p, acos).
fn exp_f32(x: f32) -> f32 {
    return exp(x);
}

fn exp_m1_f32(x: f32) -> f32 {
    // e^x − 1 without cancellation for small |x| (Taylor to x⁴ below 2⁻⁷).
    let small = x + x * x * (0.5 + x * (0.16666667 + x * 0.041666668));
    return select(exp(x) - 1.0, small, abs(x) < 0.0078125);
}

fn ln_1p_f32(x: f32) -> f32 {
    // ln(1 + x) without cancellation: ln(u)·x/(u − 1), u = 1 + x (Goldberg).
    let u = 1.0 + x;
    return select(log(u) * (x / (u - 1.0)), x, u == 1.0);
}

fn acos_platform(x: f32) -> f32 {
    return acos(x);
}
