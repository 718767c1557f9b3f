// render/kernel/collector.rs: the fixed-point collector search of one
// group (0-based over the 8 groups; table group g + 1) and one light at
// the shading point p, radiance direction u (the CPU's 1-lane instance,
// which its 8-lane lockstep search equals bit for bit).

struct CollectorResult {
    t: f32,
    iterations: u32,
    converged: bool,
    step: f32,
    c: vec3<f32>,
    sigma: f32,
    d_tau: f32,
    t_tau: f32,
}

fn result_of(a: Step, inp: SlabInputs, i: u32) -> CollectorResult {
    return CollectorResult(a.t, i + 1u, a.converged, a.step, a.c, a.sigma, inp.d_tau, inp.t_tau);
}

// Iteration 0 of either search (c0 = p, sigma0): the tangent slab, the
// canonical inputs and the lookup (kernel/collector.rs `start`); the slab
// is not covered when the light ray at sigma0 holds no cloud.
struct SearchStart {
    slab: Slab,
    inp: SlabInputs,
    can: Canonical,
}

fn search_start(li: u32, group: u32, p: vec3<f32>, u: vec3<f32>) -> SearchStart {
    let s0 = tangent_slab(li, p, prm.k0.w);
    let i0 = slab_inputs(s0, prm.lights[li].to_light.xyz, p, u, prm.k0.x, has_flag(FLAG_EXTEND));
    var can0 = Canonical(0.0, 0.0, 0.0, 0.0);
    if (s0.covered) {
        can0 = model_lookup(group, i0.mu_v, i0.psi_v, s0.mu_l, i0.d_tau, i0.t_tau);
    }
    return SearchStart(s0, i0, can0);
}

// The light's cap on search iterations (`render.iterations` for the sun,
// `render.diffuse_iterations` for the sky and ground lights), an integer
// stored in z_axis.w.
fn light_iterations(li: u32) -> u32 {
    return u32(prm.lights[li].z_axis.w);
}

fn collector_search(li: u32, g: u32, p: vec3<f32>, u: vec3<f32>) -> CollectorResult {
    if (has_flag(FLAG_ANDERSON)) {
        return collector_search_anderson(li, g, p, u);
    }
    let kappa = prm.k0.x;
    let tol = prm.k0.z;
    let sigma0 = prm.k0.w;
    let iterations = light_iterations(li);
    let extend = has_flag(FLAG_EXTEND);
    let tl = prm.lights[li].to_light.xyz;
    let group = g + 1u;
    var res = CollectorResult(0.0, 0u, false, 0.0, vec3<f32>(0.0, 0.0, 0.0), 0.0, 0.0, 0.0);
    let st = search_start(li, group, p, u);
    if (!st.slab.covered) {
        return res;
    }
    let s0 = st.slab;
    let i0 = st.inp;
    let can0 = st.can;
    let a0 = advance(s0, i0, can0, p, sigma0, kappa, tol);
    res = result_of(a0, i0, 0u);
    var searching = iterations > 1u && !a0.converged;
    var c = a0.c;
    var sigma = a0.sigma;
    for (var i = 1u; i < max(iterations, 1u); i = i + 1u) {
        if (!searching) {
            break;
        }
        let slab = tangent_slab(li, c, sigma);
        if (!slab.covered) {
            break;
        }
        let inp = slab_inputs(slab, tl, p, u, kappa, extend);
        let can = model_lookup(group, inp.mu_v, inp.psi_v, slab.mu_l, inp.d_tau, inp.t_tau);
        let a = advance(slab, inp, can, p, sigma, kappa, tol);
        res = result_of(a, inp, i);
        searching = !a.converged;
        if (searching) {
            c = a.c;
            sigma = a.sigma;
        }
    }
    return res;
}

// render.search = "anderson" (kernel/collector.rs `search_anderson`): the
// Anderson(1) step from the last accepted iterate of iteration >= 1 (the
// paper's step until there is one) inside the trust region σ_i; a new
// collector off the cloud, or unlit after a lit one, is rejected and the
// step halved back toward the accepted one.
fn eval_result(e: Eval, next: vec3<f32>, inp: SlabInputs, i: u32) -> CollectorResult {
    return CollectorResult(e.t, i + 1u, e.converged, e.residual, next, e.sigma, inp.d_tau, inp.t_tau);
}

fn collector_search_anderson(li: u32, g: u32, p: vec3<f32>, u: vec3<f32>) -> CollectorResult {
    let kappa = prm.k0.x;
    let tol = prm.k0.z;
    let sigma0 = prm.k0.w;
    let iterations = light_iterations(li);
    let extend = has_flag(FLAG_EXTEND);
    let tl = prm.lights[li].to_light.xyz;
    let group = g + 1u;
    var res = CollectorResult(0.0, 0u, false, 0.0, vec3<f32>(0.0, 0.0, 0.0), 0.0, 0.0, 0.0);
    let st = search_start(li, group, p, u);
    if (!st.slab.covered) {
        return res;
    }
    let s0 = st.slab;
    let i0 = st.inp;
    let can0 = st.can;
    let e0 = evaluate(s0, i0, can0, p, kappa, tol);
    var q = trust_region(e0.x, e0.f, sigma0);
    res = eval_result(e0, q, i0, 0u);
    var searching = iterations > 1u && !e0.converged;
    var xa = e0.x;
    var fa = e0.f;
    var ta = e0.t;
    var sigma = e0.sigma;
    var mem = false;
    for (var i = 1u; i < max(iterations, 1u); i = i + 1u) {
        if (!searching) {
            break;
        }
        let slab = tangent_slab(li, q, sigma);
        var accept = false;
        if (slab.covered) {
            let inp = slab_inputs(slab, tl, p, u, kappa, extend);
            let can = model_lookup(group, inp.mu_v, inp.psi_v, slab.mu_l, inp.d_tau, inp.t_tau);
            let e = evaluate(slab, inp, can, p, kappa, tol);
            if (e.t > 0.0 || !(ta > 0.0)) {
                accept = true;
                // the memory: an accepted iterate of iteration >= 1
                var next = trust_region(e.x, e.f, sigma);
                if (mem) {
                    next = anderson_step(e, xa, fa, sigma);
                }
                mem = true;
                res = eval_result(e, next, inp, i);
                searching = !e.converged;
                q = next;
                xa = e.x;
                fa = e.f;
                ta = e.t;
                sigma = e.sigma;
            }
        }
        if (!accept) {
            res.iterations = i + 1u;
            q = xa + (q - xa) * 0.5;
        }
    }
    return res;
}
