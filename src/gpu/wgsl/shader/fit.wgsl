// transport/fit/mod.rs `FitModel::inputs`, `eval` and the functions they call: the
// compact canonical transport function, read from the `quads` buffer as
// scalars (gpu/fit.rs `fit_words` writes it: a header of words, then the
// tables). Header words: 0 form (0 paper, 1 extended, 2 tapered), 1 interp (1: nodes),
// 2, 3 the t range (f32), 4–15 the axes φ_V, φ_L, ln t, θ as (lo, span, n),
// 16 groups, 17 first t node, 18 first group record, 19 record words; a
// group record holds 21 table offsets (A B1 C D X B2 P E F G H I J K L M N
// C2 O_v S_v Y) then the 5 σ constants.

fn fw(k: u32) -> f32 {
    return quads[k >> 2u][k & 3u];
}

fn fu(k: u32) -> u32 {
    return bitcast<u32>(fw(k));
}

// The lower sample and the weight of the upper one on fit axis `a`
// (0 φ_V, 1 φ_L, 2 ln t, 3 θ): `locate`'s rule.
fn fit_locate(a: u32, x: f32) -> vec2<f32> {
    let n = fu(6u + 3u * a);
    if (n < 2u) {
        return vec2<f32>(0.0, 0.0);
    }
    let nm1 = f32(n - 1u);
    var f = clamp_f32((x - fw(4u + 3u * a)) / fw(5u + 3u * a) * nm1, 0.0, nm1);
    f = select(f, 0.0, is_nan_f32(f));
    let i0 = min(floor_small(f), f32(n - 2u));
    return vec2<f32>(i0, f - i0);
}

fn fit_n(a: u32) -> u32 {
    return fu(6u + 3u * a);
}

// The first word of table `tab` of group `g`.
fn fit_table(g: u32, tab: u32) -> u32 {
    return fu(fu(18u) + g * fu(19u) + tab);
}

fn fit_sigma(g: u32, k: u32) -> f32 {
    return fw(fu(18u) + g * fu(19u) + 21u + k);
}

fn lin1(a: u32, v: u32, x: f32) -> f32 {
    let l = fit_locate(a, x);
    let i = u32(l.x);
    let j = min(i + 1u, fit_n(a) - 1u);
    return (1.0 - l.y) * fw(v + i) + l.y * fw(v + j);
}

fn lin2(ax: u32, ay: u32, v: u32, x: f32, y: f32) -> f32 {
    let li = fit_locate(ax, x);
    let lj = fit_locate(ay, y);
    let i = u32(li.x);
    let j = u32(lj.x);
    let wi = li.y;
    let wj = lj.y;
    let i1 = min(i + 1u, fit_n(ax) - 1u);
    let j1 = min(j + 1u, fit_n(ay) - 1u);
    let n = fit_n(ax);
    return (1.0 - wj) * ((1.0 - wi) * fw(v + j * n + i) + wi * fw(v + j * n + i1))
        + wj * ((1.0 - wi) * fw(v + j1 * n + i) + wi * fw(v + j1 * n + i1));
}

struct FitInputs {
    phi_v: f32,
    psi: f32,
    phi_l: f32,
    mu_l: f32,
    d: f32,
    t: f32,
    ln_t: f32,
    theta: f32,
}

fn fit_inputs(mu_v_in: f32, psi_v: f32, mu_l_in: f32, d_tau: f32, t_tau: f32) -> FitInputs {
    let mu_v = select(clamp_f32(mu_v_in, -1.0, 1.0), 1.0, is_nan_f32(mu_v_in));
    let mu_l = select(clamp_f32(mu_l_in, 0.0, 1.0), 1.0, is_nan_f32(mu_l_in));
    var psi = 0.0;
    if (is_finite_f32(psi_v)) {
        let sc = sin_cos_f32(psi_v);
        psi = atan2_f32(sc.x, sc.y);
    }
    let t0 = fw(2u);
    let t1 = fw(3u);
    let t = select(clamp_f32(t_tau, t0, t1), t0, is_nan_f32(t_tau));
    let d = select(clamp_f32(d_tau, 0.0, t), 0.0, is_nan_f32(d_tau));
    let phi_v = acos_f32(mu_v);
    let phi_l = acos_f32(mu_l);
    let sv = sqrt(max(1.0 - mu_v * mu_v, 0.0));
    let sl = sqrt(max(1.0 - mu_l * mu_l, 0.0));
    let cos_theta = clamp_f32(-(mu_l * mu_v + sl * sv * sin_cos_f32(psi).y), -1.0, 1.0);
    return FitInputs(phi_v, psi, phi_l, mu_l, d, t, log_f32(t), acos_f32(cos_theta));
}

// A·X · ln(d + D)/ln(B + D) · exp(−(d − B)²/(2C²)) with the CPU's guards.
fn depth_profile(a_in: f32, b1: f32, c: f32, dd_in: f32, xx_in: f32, b2: f32, d: f32) -> f32 {
    let a = max(a_in, 0.0);
    let dd = max(dd_in, 1.0);
    let xx = max(xx_in, 0.0);
    let b = b1 - b2;
    let num = log_f32(d + dd);
    let den = log_f32(max(b + dd, FIT_DEN_MIN));
    let two_c2 = max(2.0 * c * c, C_1EM6);
    let gauss = exp_f32(-(d - b) * (d - b) / two_c2);
    return a * xx * (num / den) * gauss;
}

// The tapered form's far-face factor (1 − d/t)^Y (1 for Y ≤ 0).
fn taper(y: f32, rel: f32) -> f32 {
    if (y > 0.0) {
        return exp_f32(y * log_f32(max(1.0 - rel, C_1EM12)));
    }
    return 1.0;
}

fn profile_params(g: u32, x: FitInputs, ext: bool) -> f32 {
    let a = lin2(0u, 2u, fit_table(g, 0u), x.phi_v, x.ln_t);
    let b1 = lin2(0u, 2u, fit_table(g, 1u), x.phi_v, x.ln_t);
    var c = lin2(0u, 2u, fit_table(g, 2u), x.phi_v, x.ln_t);
    if (ext) {
        c = c * lin2(1u, 2u, fit_table(g, 17u), x.phi_l, x.ln_t);
    }
    let dd = lin2(0u, 2u, fit_table(g, 3u), x.phi_v, x.ln_t);
    let xx = lin2(1u, 2u, fit_table(g, 4u), x.phi_l, x.ln_t);
    let b2 = lin2(1u, 2u, fit_table(g, 5u), x.phi_l, x.ln_t);
    let prof = depth_profile(a, b1, c, dd, xx, b2, x.d);
    if (fu(0u) == 2u) {
        return prof * taper(lin2(0u, 2u, fit_table(g, 20u), x.phi_v, x.ln_t), x.d / x.t);
    }
    return prof;
}

// One node's profile of `profile_nodes` (row: the φ_L blend at node jt).
fn profile_node(g: u32, x: FitInputs, ext: bool, jv: u32, jt: u32, il: u32, il1: u32, wl: f32, rel: f32) -> f32 {
    let nv = fit_n(0u);
    let nl = fit_n(1u);
    let k = jt * nv + jv;
    let r0 = jt * nl + il;
    let r1 = jt * nl + il1;
    let tx = fit_table(g, 4u);
    let tb2 = fit_table(g, 5u);
    let row_x = (1.0 - wl) * fw(tx + r0) + wl * fw(tx + r1);
    let row_b2 = (1.0 - wl) * fw(tb2 + r0) + wl * fw(tb2 + r1);
    var c = fw(fit_table(g, 2u) + k);
    if (ext) {
        let tc2 = fit_table(g, 17u);
        c = c * ((1.0 - wl) * fw(tc2 + r0) + wl * fw(tc2 + r1));
    }
    let tn = fw(fu(17u) + jt);
    let d = min(rel * tn, tn);
    let prof = depth_profile(fw(fit_table(g, 0u) + k), fw(fit_table(g, 1u) + k), c, fw(fit_table(g, 3u) + k), row_x, row_b2, d);
    if (fu(0u) == 2u) {
        return prof * taper(fw(fit_table(g, 20u) + k), rel);
    }
    return prof;
}

fn profile_nodes(g: u32, x: FitInputs, ext: bool) -> f32 {
    let nv = fit_n(0u);
    let lv = fit_locate(0u, x.phi_v);
    let lt = fit_locate(2u, x.ln_t);
    let ll = fit_locate(1u, x.phi_l);
    let iv = u32(lv.x);
    let it = u32(lt.x);
    let il = u32(ll.x);
    let iv1 = min(iv + 1u, nv - 1u);
    let it1 = min(it + 1u, fit_n(2u) - 1u);
    let il1 = min(il + 1u, fit_n(1u) - 1u);
    let wv = lv.y;
    let wt = lt.y;
    let rel = x.d / x.t;
    // the t blend is the table's: t_log (lookup.wgsl)
    let lo = (1.0 - wv) * profile_node(g, x, ext, iv, it, il, il1, ll.y, rel)
        + wv * profile_node(g, x, ext, iv1, it, il, il1, ll.y, rel);
    let hi = (1.0 - wv) * profile_node(g, x, ext, iv, it1, il, il1, ll.y, rel)
        + wv * profile_node(g, x, ext, iv1, it1, il, il1, ll.y, rel);
    return t_log(lo, hi, wt);
}

// FitModel::eval of group `g` (an invalid group gives zeros).
fn fit_eval(g: u32, x: FitInputs) -> Canonical {
    if (g >= fu(16u)) {
        return Canonical(0.0, 0.0, 0.0, 0.0);
    }
    let ext = fu(0u) == 1u;
    let p = max(lin1(3u, fit_table(g, 6u), x.theta), 0.0);
    var profile = 0.0;
    if (fu(1u) == 1u) {
        profile = profile_nodes(g, x, ext);
    } else {
        profile = profile_params(g, x, ext);
    }
    let t0 = p * x.mu_l * profile;
    let t = select(0.0, max(t0, 0.0), is_finite_f32(t0));
    let e = max(lin1(0u, fit_table(g, 7u), x.phi_v), 0.0);
    let ff = lin1(0u, fit_table(g, 8u), x.phi_v);
    let gg = lin1(0u, fit_table(g, 9u), x.phi_v);
    let h = lin1(0u, fit_table(g, 10u), x.phi_v);
    let i = lin1(0u, fit_table(g, 11u), x.phi_v);
    let j = lin1(0u, fit_table(g, 12u), x.phi_v);
    let kk = lin1(0u, fit_table(g, 13u), x.phi_v);
    let l = lin1(0u, fit_table(g, 14u), x.phi_v);
    let m = lin1(0u, fit_table(g, 15u), x.phi_v);
    let n = lin2(0u, 1u, fit_table(g, 16u), x.phi_v, x.phi_l);
    let lg = ln_1p_f32(e * x.d);
    let scp = sin_cos_f32(x.psi);
    let sp = scp.x;
    let cp = scp.y;
    let cx = ff * sp * sin_cos_f32(gg * x.phi_l).x * lg + h * sp * sin_cos_f32(x.phi_l).x;
    let cz = (i + j * (cp * sin_cos_f32(kk * x.phi_l).x + l * x.phi_l)) * lg + m + n * cp;
    var o = fit_sigma(g, 0u);
    var ss = fit_sigma(g, 3u);
    if (ext) {
        o = o + lin1(0u, fit_table(g, 18u), x.phi_v);
        ss = ss + lin1(0u, fit_table(g, 19u), x.phi_v);
    }
    let sigma = o + fit_sigma(g, 1u) * x.t * ln_1p_f32(max(fit_sigma(g, 2u), 0.0) * x.d)
        + ss * ln_1p_f32(max(fit_sigma(g, 4u), 0.0) * x.t);
    return Canonical(t, cx, cz, max(sigma, 0.0));
}

// The kernel's lookup of the canonical function: the fit or the table.
fn model_lookup(group: u32, mu_v: f32, psi: f32, mu_l: f32, d_tau: f32, t_tau: f32) -> Canonical {
    if (has_flag(FLAG_FIT)) {
        return fit_eval(group, fit_inputs(mu_v, psi, mu_l, d_tau, t_tau));
    }
    return table_lookup(group, mu_v, psi, mu_l, d_tau, t_tau);
}
