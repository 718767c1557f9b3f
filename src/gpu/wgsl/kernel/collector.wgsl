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

fn collector_search(li: u32, g: u32, p: vec3<f32>, u: vec3<f32>) -> CollectorResult {
    let kappa = prm.k0.x;
    let tol = prm.k0.z;
    let sigma0 = prm.k0.w;
    let iterations = prm.k1.y;
    let extend = has_flag(FLAG_EXTEND);
    let tl = prm.lights[li].to_light.xyz;
    let group = g + 1u;
    var res = CollectorResult(0.0, 0u, false, 0.0, vec3<f32>(0.0, 0.0, 0.0), 0.0, 0.0, 0.0);
    let s0 = tangent_slab(li, p, sigma0);
    if (!s0.covered) {
        return res;
    }
    let i0 = slab_inputs(s0, tl, p, u, kappa, extend);
    let can0 = model_lookup(group, i0.mu_v, i0.psi_v, s0.mu_l, i0.d_tau, i0.t_tau);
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
