// src/shader/lookup.rs and transport/table/lookup.rs: the five texel
// coordinates, `locate`, the 2⁵ corner weights and the blend over the
// table's quads ([t][d][phi_l][psi][phi_v][group], one vec4 per group).

struct Canonical {
    t: f32,
    cx: f32,
    cz: f32,
    sigma: f32,
}

// The lower sample and the weight of the upper one on axis `a`.
fn locate(a: u32, x: f32) -> vec2<f32> {
    let n = prm.ax_n[a];
    if (n < 2u) {
        return vec2<f32>(0.0, 0.0);
    }
    let nm1 = f32(n - 1u);
    var f = clamp_f32((x - prm.ax_lo[a]) / prm.ax_span[a] * nm1, 0.0, nm1);
    f = select(f, 0.0, is_nan_f32(f));
    let i0 = min(floor_small(f), f32(n - 2u));
    return vec2<f32>(i0, f - i0);
}

// TransportTable::lookup of table group `group` (psi_v in [−π, π], as
// atan2_f32 gives it: the CPU's wrap_psi is the identity there).
fn table_lookup(group: u32, mu_v: f32, psi: f32, mu_l: f32, d_tau: f32, t_tau: f32) -> Canonical {
    // coords
    let phi_v = acos_f32(clamp_f32(mu_v, -1.0, 1.0));
    let flip = select(1.0, -1.0, psi < 0.0);
    let phi_l = acos_f32(clamp_f32(mu_l, 0.0, 1.0));
    let t = max(t_tau, C_1EM30);
    let q = acos_f32(clamp_f32(1.0 - (d_tau / t) * 2.0, -1.0, 1.0)) * FRAC_1_PI;
    // locate per axis, the lower corner's quad
    let l0 = locate(0u, phi_v);
    let l1 = locate(1u, abs(psi));
    let l2 = locate(2u, phi_l);
    let l3 = locate(3u, q);
    let l4 = locate(4u, ln_f32(t));
    let base = group + u32(i32(l0.x)) * prm.stride[0] + u32(i32(l1.x)) * prm.stride[1]
        + u32(i32(l2.x)) * prm.stride[2] + u32(i32(l3.x)) * prm.stride[3]
        + u32(i32(l4.x)) * prm.stride[4];
    // the two t nodes' four-axis blends: corner k's weight is the CPU's
    // expansion 1·w0'·w1'·w2'·w3' left to right, w_a' = bit a of k ? w_a :
    // 1 − w_a (lookup.rs module docs), formed here per corner; then c_x,
    // c_z, σ linear along t and T = t_log (ln T linear in ln t).
    var a0 = vec4<f32>(0.0, 0.0, 0.0, 0.0);
    var a1 = vec4<f32>(0.0, 0.0, 0.0, 0.0);
    for (var k = 0u; k < 32u; k = k + 1u) {
        var wk = select(1.0 - l0.y, l0.y, (k & 1u) != 0u);
        wk = wk * select(1.0 - l1.y, l1.y, (k & 2u) != 0u);
        wk = wk * select(1.0 - l2.y, l2.y, (k & 4u) != 0u);
        wk = wk * select(1.0 - l3.y, l3.y, (k & 8u) != 0u);
        let v = quads[base + prm.delta[k]];
        if ((k & 16u) == 0u) {
            a0 = a0 + v * wk;
        } else {
            a1 = a1 + v * wk;
        }
    }
    let w = l4.y;
    let acc = a0 * (1.0 - w) + a1 * w;
    return Canonical(t_log(a0.x, a1.x, w), acc.y * flip, acc.z, acc.w);
}

// T between the two t nodes: ln(T + T_EPS) linear in ln t (lookup.rs;
// T_EPS is generated from shader::lookup::T_EPS).

fn t_log(a0_in: f32, a1_in: f32, w: f32) -> f32 {
    let a0 = max(a0_in, 0.0);
    let a1 = max(a1_in, 0.0);
    if (a0 == 0.0 && a1 == 0.0) {
        return 0.0;
    }
    let b0 = a0 + T_EPS;
    let b1 = a1 + T_EPS;
    return max(b0 * exp_f32(w * ln_f32(b1 / b0)) - T_EPS, 0.0);
}
