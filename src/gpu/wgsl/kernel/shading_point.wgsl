// render/kernel/shading_point.rs: the search for p along one segment.

struct ShadingPoint {
    rho0: f32,
    found: bool,
    found_p: vec3<f32>,
    best_p: vec3<f32>,
    best_rho: f32,
    rho_prev: f32,
}

fn shading_point_start(p0: vec3<f32>, rho: f32, rho0: f32) -> ShadingPoint {
    return ShadingPoint(rho0, rho >= rho0, p0, p0, rho, rho);
}

// The step [x_prev, x_prev + dx] ending at pe (density rho_end); the ray
// point of abscissa xs is o + dir·(t0 + xs). With render.shading_depth
// (FLAG_SHADING_DEPTH, the cap in background.w) the eye optical depth
// tau + dtau reaching the cap inside the step also ends the search, at the
// smaller of the two fractions (the rho0 one when equal).
fn shading_point_step(sp: ptr<function, ShadingPoint>, rho_end: f32, pe: vec3<f32>, x_prev: f32, dx: f32, o: vec3<f32>, dir: vec3<f32>, t0: f32, tau: f32, dtau: f32) {
    var hit = false;
    var f = 1.0;
    if (rho_end >= (*sp).rho0) {
        hit = true;
        if (rho_end > (*sp).rho_prev) {
            f = clamp_f32(((*sp).rho0 - (*sp).rho_prev) / (rho_end - (*sp).rho_prev), 0.0, 1.0);
        }
    }
    let cap = prm.background.w;
    if (has_flag(FLAG_SHADING_DEPTH) && dtau > 0.0 && tau + dtau >= cap) {
        let ft = clamp_f32((cap - tau) / dtau, 0.0, 1.0);
        if (!hit || ft < f) {
            f = ft;
        }
        hit = true;
    }
    if (hit) {
        (*sp).found = true;
        (*sp).found_p = o + dir * (t0 + (x_prev + f * dx));
    } else if (rho_end > (*sp).best_rho) {
        (*sp).best_p = pe;
        (*sp).best_rho = rho_end;
    }
    (*sp).rho_prev = rho_end;
}

fn shading_point_point(sp: ShadingPoint) -> vec3<f32> {
    return select(sp.best_p, sp.found_p, sp.found);
}
