// src/shader/math.rs: the floor, the clamp and the polynomial acos_f32,
// atan2_f32, ln_f32, log2_ge1, each in the CPU's order of f32 operations.
// `clamp` is `clamp_f32` here (WGSL's built-in has that name). No WGSL
// built-in transcendental is used: lavapipe's exp, log and atan2 are not
// the CPU's bits and change between Mesa versions (docs/gpu.md).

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

// The f32 transcendentals (exp_f32, exp_m1_f32, ln_1p_f32 and their
// reductions), in the CPU's order; ±∞ and NaN results are formed at run
// time from `prm.albedo.w` (+∞), as WGSL has no constant for them.

fn pow2i(k: f32) -> f32 {
    return bitcast<f32>(u32(i32(k) + 127) << 23u);
}

// (n, r, q) with e^r − 1 ≈ r + q.
fn exp_reduce(x_in: f32) -> vec3<f32> {
    let x = clamp_f32(x_in, EXP_ARG_MIN, EXP_ARG_MAX);
    let n = floor_small(x * LOG2_E + 0.5);
    let r = (x - n * EXP_LN2_HI) - n * EXP_LN2_LO;
    let p = ((((EXP_C0 * r + EXP_C1) * r + EXP_C2) * r + EXP_C3) * r + EXP_C4) * r + EXP_C5;
    return vec3<f32>(n, r, p * (r * r));
}

fn exp_f32(x: f32) -> f32 {
    let nrq = exp_reduce(x);
    let n = nrq.x;
    let p = (nrq.z + nrq.y) + 1.0;
    let n1 = floor_small(n * 0.5);
    let n2 = n - n1;
    return (p * pow2i(n1)) * pow2i(n2);
}

fn exp_m1_f32(x: f32) -> f32 {
    let nrq = exp_reduce(x);
    let n = nrq.x;
    let p = nrq.y + nrq.z;
    let nc = max(n, -125.0);
    let h = pow2i(nc - 1.0);
    let s = h * 2.0;
    let v = select((h * p + h) * 2.0, s * p + (s - 1.0), n < 25.0);
    return select(v, x, x == 0.0);
}

fn log_core(k: f32, f: f32, c: f32) -> f32 {
    let s = f / (2.0 + f);
    let z = s * s;
    let r = z * (LOG_C0 + z * (LOG_C1 + z * (LOG_C2 + z * LOG_C3)));
    let hfsq = 0.5 * f * f;
    return k * LOG_LN2_HI - ((hfsq - (s * (hfsq + r) + (k * LOG_LN2_LO + c))) - f);
}

fn ln_1p_f32(x: f32) -> f32 {
    let inf = prm.albedo.w;
    let u = 1.0 + x;
    let km = split_exponent(u);
    let k = km.x;
    let f = select(km.y - 1.0, x, k == 0.0);
    let c = select((x - (u - 1.0)) / u, 0.0, k == 0.0 || k >= 25.0);
    let v = log_core(k, f, c);
    if (x == 0.0) {
        return x;
    } else if (x == -1.0) {
        return -inf;
    } else if (x == inf) {
        return inf;
    } else if (x > -1.0) {
        return v;
    }
    return inf - inf;
}

// `log_f32`: ln(x) to 1 ULP, subnormals included (the fit's logarithm).
fn log_f32(x: f32) -> f32 {
    let inf = prm.albedo.w;
    let sub = x < MIN_POSITIVE;
    let xs = select(x, x * 33554432.0, sub);
    let km = split_exponent(xs);
    let k = select(km.x, km.x - 25.0, sub);
    let v = log_core(k, km.y - 1.0, 0.0);
    if (x == 0.0) {
        return -inf;
    } else if (x == inf) {
        return inf;
    } else if (x > 0.0) {
        return v;
    }
    return inf - inf;
}

// `sin_cos_f32`: (sin x, cos x), Cephes' reduction by π/4 in four parts.
fn sin_cos_f32(x: f32) -> vec2<f32> {
    let inf = prm.albedo.w;
    let a = min(abs(x), 16777216.0);
    let j = floor_small(a * FOUR_OVER_PI);
    let y = j + (j - 2.0 * floor_small(j * 0.5));
    let q = y * 0.5 - 4.0 * floor_small(y * 0.125);
    let r = (((a - y * SIN_PI4_0) - y * SIN_PI4_1) - y * SIN_PI4_2) - y * SIN_PI4_3;
    let z = r * r;
    let sp = ((SIN_C0 * z + SIN_C1) * z + SIN_C2) * z * r + r;
    let cp = ((COS_C0 * z + COS_C1) * z + COS_C2) * z * z - 0.5 * z + 1.0;
    var sa = -cp;
    var ca = sp;
    if (q == 0.0) {
        sa = sp;
        ca = cp;
    } else if (q == 1.0) {
        sa = cp;
        ca = -sp;
    } else if (q == 2.0) {
        sa = -sp;
        ca = -cp;
    }
    if (!is_finite_f32(x)) {
        return vec2<f32>(inf - inf, inf - inf);
    }
    var s = sa;
    if (x == 0.0) {
        s = x;
    } else if (x < 0.0) {
        s = -sa;
    }
    return vec2<f32>(s, ca);
}

// math.rs `mean_received_depth`: m(y) = 1 − y/(e^y − 1).
fn mean_received_depth(y: f32) -> f32 {
    if (y < 0.25) {
        let y2 = y * y;
        return y * (0.5 - y * (1.0 / 12.0 - y2 * (1.0 / 720.0 - y2 * (1.0 / 30240.0))));
    }
    if (y < 64.0) {
        return 1.0 - y / exp_m1_f32(y);
    }
    return 1.0;
}
