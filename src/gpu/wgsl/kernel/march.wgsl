// render/kernel/march.rs: one enter/exit segment of the eye ray: the
// exponentially spaced march, eq. 1, eq. 2, and the shading point p and
// weight of its multiple scattering (searched after the eye ray:
// kernel/ms.wgsl). The density is the Hypertexture's
// (`density`, geometry/hypertexture.wgsl), 1 without one.

struct PixelOut {
    rgb: vec3<f32>,
    alpha: f32,
    single: vec3<f32>,
    groups: array<vec3<f32>, 8>,
    search: array<CollectorResult, 8>,
    has_ms: bool,
    ms_point: vec3<f32>,
}

var<private> px: PixelOut;

// The segments' multiple-scattering requests (render/kernel/pixel.rs:
// MsRequests), shaded after the eye ray (pixel.wgsl: shade_ms_all).
var<private> req_p: array<vec3<f32>, MAX_SEGMENTS>;
var<private> req_w: array<f32, MAX_SEGMENTS>;
var<private> n_reqs: u32;

// MarchScale: delta = 1/κ, a = ln(1 + L/δ); at(u) = min(δ·expm1(u·a), L).
struct MarchScale {
    delta: f32,
    a: f32,
    len: f32,
}

fn march_scale(len: f32, kappa: f32) -> MarchScale {
    let delta = 1.0 / max(kappa, C_1EM12);
    return MarchScale(delta, ln_1p_f32(len / delta), len);
}

fn march_at(s: MarchScale, u: f32) -> f32 {
    return min(s.delta * exp_m1_f32(u * s.a), s.len);
}

fn march_abscissa(u: f32, len: f32, kappa: f32) -> f32 {
    return march_at(march_scale(len, kappa), u);
}

fn segment_inscatter(kappa_rho: f32, len: f32, e0: f32, e1: f32) -> f32 {
    let ade = abs(e1 - e0);
    if (ade < C_1EM4) {
        return kappa_rho * len * exp_f32(-0.5 * (e0 + e1));
    } else if (is_finite_f32(ade)) {
        return kappa_rho * len * exp_f32(-min(e0, e1)) * (-exp_m1_f32(-ade)) / ade;
    }
    return 0.0;
}

fn step_optical_depth(kappa: f32, rho: f32, dx: f32) -> f32 {
    return kappa * rho * dx;
}

fn segment_opacity(tau: f32) -> f32 {
    return -exp_m1_f32(-tau);
}

// render/kernel/march.rs `SingleLight::light_depth`: κ·l from the depth
// maps, or the optical-depth map's τ when the light has one.
fn light_depth(li: u32, p: vec3<f32>, kappa: f32) -> f32 {
    if (prm.tau[li].w != 0u) {
        return tau_depth(li, p);
    }
    return kappa * sun_distance(li, p);
}

fn shade_segment(o: vec3<f32>, dir: vec3<f32>, t0: f32, t1: f32, trans: ptr<function, f32>) {
    let kappa = prm.k0.x;
    let len = max(t1 - t0, 0.0);
    let n = max(prm.k1.x, 1u);
    let single_on = has_flag(FLAG_SINGLE);
    let n_lights = min(prm.size.z, 3u);
    // the single-scattered lights (to_light.w = 1: the sun, and the sky and
    // ground lights with render.order1_lights = "all"), each with its own
    // phase, forward cone and light-map distance
    // render.order1 = "truncated": the per-channel scaled integrals, and the
    // physical one only inside the forward cone
    let split = has_flag(FLAG_ORDER1);
    var lit: array<bool, 3>;
    var ph: array<vec3<f32>, 3>;
    var in_cone: array<bool, 3>;
    var l_prev: array<f32, 3>;
    var single: array<f32, 3>;
    var single_t: array<vec3<f32>, 3>;
    for (var li = 0u; li < n_lights; li = li + 1u) {
        lit[li] = prm.lights[li].to_light.w != 0.0;
        ph[li] = vec3<f32>(0.0, 0.0, 0.0);
        in_cone[li] = false;
        l_prev[li] = 0.0;
        single[li] = 0.0;
        single_t[li] = vec3<f32>(0.0, 0.0, 0.0);
        if (lit[li]) {
            let cos_theta = dot3(dir, prm.lights[li].to_light.xyz);
            ph[li] = eval_cos(cos_theta);
            in_cone[li] = split && cos_theta > prm.o1.w;
            if (single_on) {
                l_prev[li] = light_depth(li, o + dir * t0, kappa);
            }
        }
    }
    var tau = 0.0;
    var x_prev = 0.0;
    var sp = shading_point_start(o + dir * t0, density(o + dir * t0), prm.k0.y);
    let scale = march_scale(len, kappa);
    for (var i = 1u; i <= n; i = i + 1u) {
        let x = march_at(scale, f32(i) / f32(n));
        let dx = x - x_prev;
        let pm = o + dir * (t0 + 0.5 * (x + x_prev));
        let pe = o + dir * (t0 + x);
        let rho = density(pm);
        let dtau = step_optical_depth(kappa, rho, dx);
        if (shading_point_searching(&sp, tau)) {
            shading_point_step(&sp, density(pe), pe, x_prev, dx, o, dir, t0, tau, dtau);
        }
        shading_point_record_depth(&sp, x_prev, dx, tau, dtau);
        if (single_on) {
            for (var li = 0u; li < n_lights; li = li + 1u) {
                if (!lit[li]) {
                    continue;
                }
                let l = light_depth(li, pe, kappa);
                let e0 = tau + l_prev[li];
                let e1 = tau + dtau + l;
                if (!split) {
                    single[li] = single[li] + segment_inscatter(kappa * rho, dx, e0, e1);
                } else {
                    let a = prm.o1s.xyz;
                    var st = single_t[li];
                    st.x = st.x + segment_inscatter(kappa * rho, dx, a.x * e0, a.x * e1);
                    st.y = st.y + segment_inscatter(kappa * rho, dx, a.y * e0, a.y * e1);
                    st.z = st.z + segment_inscatter(kappa * rho, dx, a.z * e0, a.z * e1);
                    single_t[li] = st;
                    if (in_cone[li]) {
                        single[li] = single[li] + segment_inscatter(kappa * rho, dx, e0, e1);
                    }
                }
                l_prev[li] = l;
            }
        }
        tau = tau + dtau;
        x_prev = x;
        if (*trans * exp_f32(-tau) < MIN_TRANSMITTANCE) {
            break;
        }
    }
    let w_in = *trans;
    for (var li = 0u; li < n_lights; li = li + 1u) {
        if (!lit[li]) {
            continue;
        }
        let e = prm.lights[li].irradiance.xyz;
        if (!split) {
            px.single = px.single + ph[li] * e * (single[li] * w_in);
        } else {
            // outside the cone p(θ)·S_c; inside p_cone·S_c + (p(θ) − p_cone)·S
            var pt = ph[li];
            var pf = vec3<f32>(0.0, 0.0, 0.0);
            if (in_cone[li]) {
                pt = prm.o1.xyz;
                pf = ph[li] - prm.o1.xyz;
            }
            px.single = px.single + (pt * single_t[li] + pf * single[li]) * e * w_in;
        }
    }
    if (has_flag(FLAG_MS)) {
        let p = shading_point_point(&sp, tau, x_prev, o, dir, t0);
        let w = w_in * segment_opacity(tau);
        if (w > 0.0) {
            req_p[n_reqs] = p;
            req_w[n_reqs] = w;
            n_reqs = n_reqs + 1u;
        }
    }
    *trans = *trans * exp_f32(-tau);
}
