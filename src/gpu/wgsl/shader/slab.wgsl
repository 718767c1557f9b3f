// src/shader/slab.rs: the slab frame, the view angles, the slab inputs.

struct Frame {
    x: vec3<f32>,
    n: vec3<f32>,
    z: vec3<f32>,
}

fn slab_frame(normal: vec3<f32>, to_light: vec3<f32>) -> Frame {
    let n = normal;
    let zt = to_light - n * dot3(to_light, n);
    let l2 = dot3(zt, zt);
    // Both branches evaluated, as the CPU's select.
    let z = select(orthonormal_basis_x(n), normalize3(zt), l2 > C_1EM10);
    return Frame(cross3(n, z), n, z);
}

// (mu_v, psi_v)
fn view_angles(u: vec3<f32>, f: Frame) -> vec2<f32> {
    let mu_v = clamp_f32(dot3(u, f.n), -1.0, 1.0);
    return vec2<f32>(mu_v, atan2_f32(dot3(u, f.x), dot3(u, f.z)));
}

struct SlabInputs {
    frame: Frame,
    depth: f32,
    mu_v: f32,
    psi_v: f32,
    d_tau: f32,
    t_tau: f32,
}

fn slab_inputs(slab: Slab, to_light: vec3<f32>, p: vec3<f32>, u: vec3<f32>, kappa: f32, extend: bool) -> SlabInputs {
    let frame = slab_frame(slab.normal, to_light);
    let depth = dot3(slab.point - p, slab.normal);
    let tk = max(slab.thickness, 0.0);
    var t_m = tk;
    if (extend) {
        t_m = max(tk, depth);
    }
    let d_m = clamp_f32(depth, 0.0, t_m);
    let va = view_angles(u, frame);
    return SlabInputs(frame, depth, va.x, va.y, d_m * kappa, t_m * kappa);
}
