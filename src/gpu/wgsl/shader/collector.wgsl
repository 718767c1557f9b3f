// src/shader/collector.rs: the advance step of the collector search.

struct Step {
    c: vec3<f32>,
    sigma: f32,
    step: f32,
    t: f32,
    converged: bool,
}

fn collector_world(foot: vec3<f32>, cx: f32, cz: f32, x: vec3<f32>, z: vec3<f32>, inv_kappa: f32) -> vec3<f32> {
    return foot + (x * cx + z * cz) * inv_kappa;
}

fn advance(slab: Slab, inp: SlabInputs, can: Canonical, p: vec3<f32>, sigma: f32, kappa: f32, tolerance: f32) -> Step {
    let inv_kappa = 1.0 / kappa;
    let foot = p + slab.normal * inp.depth;
    let target_c = collector_world(foot, can.cx, can.cz, inp.frame.x, inp.frame.z, inv_kappa);
    let delta = target_c - slab.point;
    let len = length3(delta);
    let clip = len > sigma && len > 0.0;
    let c = select(target_c, slab.point + delta * (sigma / len), clip);
    let sigma_next = max(can.sigma / kappa, inv_kappa);
    let stp = length3(c - slab.point);
    return Step(
        c,
        sigma_next,
        stp,
        select(0.0, max(can.t, 0.0), is_finite_f32(can.t)),
        stp < sigma_next * tolerance);
}

// render.search = "anderson": the collector map at one iterate, the trust
// region and the Anderson(1) step (src/shader/collector.rs).
struct Eval {
    x: vec3<f32>,
    f: vec3<f32>,
    sigma: f32,
    residual: f32,
    t: f32,
    converged: bool,
}

fn evaluate(slab: Slab, inp: SlabInputs, can: Canonical, p: vec3<f32>, kappa: f32, tolerance: f32) -> Eval {
    let inv_kappa = 1.0 / kappa;
    let foot = p + slab.normal * inp.depth;
    let f = collector_world(foot, can.cx, can.cz, inp.frame.x, inp.frame.z, inv_kappa);
    let residual = length3(f - slab.point);
    let sigma = max(can.sigma / kappa, inv_kappa);
    return Eval(
        slab.point,
        f,
        sigma,
        residual,
        select(0.0, max(can.t, 0.0), is_finite_f32(can.t)),
        residual < sigma * tolerance);
}

fn trust_region(x: vec3<f32>, q: vec3<f32>, r: f32) -> vec3<f32> {
    let delta = q - x;
    let len = length3(delta);
    let clip = len > r && len > 0.0;
    return select(q, x + delta * (r / len), clip);
}

fn anderson_step(e: Eval, xa: vec3<f32>, fa: vec3<f32>, sigma: f32) -> vec3<f32> {
    let g = e.f - e.x;
    let ga = fa - xa;
    let dg = g - ga;
    let den = dot3(dg, dg);
    var theta = dot3(g, dg) / den;
    theta = select(0.0, theta, den > 0.0 && is_finite_f32(theta));
    let q = e.f - (e.f - fa) * theta;
    return trust_region(e.x, q, sigma);
}
