// render/kernel/shading_point.rs: the search for p along one segment.

const SHADING_LEVELS: u32 = 8u;

struct ShadingPoint {
    rho0: f32,
    capped: bool,
    cap: f32,
    found: bool,
    found_p: vec3<f32>,
    found_tau: f32,
    best_p: vec3<f32>,
    best_rho: f32,
    rho_prev: f32,
    levels: array<f32, 8>,
    n_levels: u32,
}

// With render.shading_depth (FLAG_SHADING_DEPTH, the cap C in
// background.w) the target depth C·m(τ_s/C).
fn shading_depth_target(tau_s: f32, cap: f32) -> f32 {
    return cap * mean_received_depth(tau_s / cap);
}

fn shading_point_start(p0: vec3<f32>, rho: f32, rho0: f32) -> ShadingPoint {
    var sp: ShadingPoint;
    sp.rho0 = rho0;
    sp.capped = has_flag(FLAG_SHADING_DEPTH);
    sp.cap = prm.background.w;
    sp.found = rho >= rho0;
    sp.found_p = p0;
    sp.found_tau = 0.0;
    sp.best_p = p0;
    sp.best_rho = rho;
    sp.rho_prev = rho;
    sp.n_levels = 0u;
    return sp;
}

fn shading_level(sp: ptr<function, ShadingPoint>, k: u32) -> f32 {
    return (*sp).cap * (f32(k) / f32(SHADING_LEVELS));
}

// Whether the step starting at eye depth tau still needs ρ at its end.
fn shading_point_searching(sp: ptr<function, ShadingPoint>, tau: f32) -> bool {
    return !(*sp).found && !((*sp).capped && tau >= (*sp).cap);
}

// The step [x_prev, x_prev + dx] ending at pe (density rho_end); the ray
// point of abscissa xs is o + dir·(t0 + xs); the crossing's eye depth is
// tau + f·dtau.
fn shading_point_step(sp: ptr<function, ShadingPoint>, rho_end: f32, pe: vec3<f32>, x_prev: f32, dx: f32, o: vec3<f32>, dir: vec3<f32>, t0: f32, tau: f32, dtau: f32) {
    if (rho_end >= (*sp).rho0) {
        var f = 1.0;
        if (rho_end > (*sp).rho_prev) {
            f = clamp_f32(((*sp).rho0 - (*sp).rho_prev) / (rho_end - (*sp).rho_prev), 0.0, 1.0);
        }
        (*sp).found = true;
        (*sp).found_p = o + dir * (t0 + (x_prev + f * dx));
        (*sp).found_tau = tau + f * dtau;
    } else if (rho_end > (*sp).best_rho) {
        (*sp).best_p = pe;
        (*sp).best_rho = rho_end;
    }
    (*sp).rho_prev = rho_end;
}

// With a cap: the abscissae at which the eye depth reaches the levels
// C·k/8 inside the step.
fn shading_point_record_depth(sp: ptr<function, ShadingPoint>, x_prev: f32, dx: f32, tau: f32, dtau: f32) {
    if (!(*sp).capped || !(dtau > 0.0)) {
        return;
    }
    let end = tau + dtau;
    loop {
        if ((*sp).n_levels >= SHADING_LEVELS) {
            break;
        }
        let lk = shading_level(sp, (*sp).n_levels + 1u);
        if (!(end >= lk)) {
            break;
        }
        let f = clamp_f32((lk - tau) / dtau, 0.0, 1.0);
        (*sp).levels[(*sp).n_levels] = x_prev + f * dx;
        (*sp).n_levels = (*sp).n_levels + 1u;
    }
}

// p of the segment of total eye depth tau_s whose march ended at x_end.
fn shading_point_point(sp: ptr<function, ShadingPoint>, tau_s: f32, x_end: f32, o: vec3<f32>, dir: vec3<f32>, t0: f32) -> vec3<f32> {
    if (!(*sp).capped) {
        return select((*sp).best_p, (*sp).found_p, (*sp).found);
    }
    let goal = shading_depth_target(tau_s, (*sp).cap);
    if ((*sp).found && (*sp).found_tau <= goal) {
        return (*sp).found_p;
    }
    var ta = 0.0;
    var xa = 0.0;
    var tb = tau_s;
    var xb = x_end;
    for (var k = 0u; k < (*sp).n_levels; k = k + 1u) {
        let lk = shading_level(sp, k + 1u);
        if (lk >= goal) {
            tb = lk;
            xb = (*sp).levels[k];
            break;
        }
        ta = lk;
        xa = (*sp).levels[k];
    }
    var x = xa;
    if (tb > ta) {
        x = xa + (xb - xa) * clamp_f32((goal - ta) / (tb - ta), 0.0, 1.0);
    }
    return o + dir * (t0 + x);
}
