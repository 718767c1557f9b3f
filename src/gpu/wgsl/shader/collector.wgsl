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
