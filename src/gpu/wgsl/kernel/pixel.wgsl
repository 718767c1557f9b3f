// render/kernel/pixel.rs: the eye ray, the cloud segments front to back
// (found by the CPU: `segs`), aerial perspective, the composite over the
// ground or the background; then the AOVs of the pixel into `out`.

fn camera_ray(x: u32, y: u32) -> vec3<f32> {
    let w = f32(prm.size.x);
    let h = f32(prm.size.y);
    let tan_half = prm.cam_origin.w;
    let aspect = w / h;
    let sx = (2.0 * (f32(x) + 0.5) / w - 1.0) * aspect * tan_half;
    let sy = (1.0 - 2.0 * (f32(y) + 0.5) / h) * tan_half;
    return normalize3(prm.cam_forward.xyz + prm.cam_right.xyz * sx + prm.cam_up.xyz * sy);
}

fn aerial(l: vec3<f32>, dist: f32, a: f32, dir: vec3<f32>, to_sun: vec3<f32>, e_sun: vec3<f32>) -> vec3<f32> {
    if (!has_flag(FLAG_AERIAL)) {
        return l;
    }
    let lin = aerial_perspective(vec3<f32>(0.0, 0.0, 0.0), dist, dir, to_sun, e_sun);
    let fex = aerial_perspective(vec3<f32>(1.0, 1.0, 1.0), dist, dir, to_sun, e_sun) - lin;
    return l * fex + lin * a;
}

fn shade_pixel(x: u32, y: u32, pix: u32, node: u32) {
    let o = prm.cam_origin.xyz;
    let dir = camera_ray(x, y);
    let sb = pix * SEG_WORDS;
    let info = bitcast<u32>(segs[sb]);
    let count = info & 0xffu;
    let ground_hit = (info >> 8u) != 0u;
    let t_ground = segs[sb + 1u];
    var trans = 1.0;
    var t_first = 0.0;
    var has_first = false;
    for (var s = 0u; s < count; s = s + 1u) {
        let t_in = segs[sb + 2u + 2u * s];
        let t_out = segs[sb + 3u + 2u * s];
        if (!has_first) {
            t_first = t_in;
            has_first = true;
        }
        shade_segment(o, dir, t_in, t_out, &trans);
        if (trans < MIN_TRANSMITTANCE) {
            break;
        }
    }
    shade_ms_all(x, y, -dir, node);
    px.alpha = 1.0 - trans;
    var sum = vec3<f32>(0.0, 0.0, 0.0);
    for (var g = 0u; g < MS_GROUPS; g = g + 1u) {
        sum = sum + px.groups[g];
    }
    let cloud = px.single + sum;
    let to_sun = prm.lights[0].to_light.xyz;
    let e_sun = prm.lights[0].irradiance.xyz;
    var behind = prm.background.xyz;
    if (has_flag(FLAG_GROUND) && ground_hit) {
        behind = aerial(shade_ground(o + dir * t_ground, prm.albedo.xyz), t_ground, 1.0, dir, to_sun, e_sun);
    }
    var front = vec3<f32>(0.0, 0.0, 0.0);
    if (has_first) {
        front = aerial(cloud, t_first, px.alpha, dir, to_sun, e_sun);
    }
    let rgb = front + behind * trans;
    if (is_finite_f32(rgb.x) && is_finite_f32(rgb.y) && is_finite_f32(rgb.z)) {
        px.rgb = max(rgb, vec3<f32>(0.0, 0.0, 0.0));
    } else {
        px.rgb = vec3<f32>(0.0, 0.0, 0.0);
    }
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= chunk.y) {
        return;
    }
    // MS_PASS_LATTICE walks the lattice pixels (i·S, j·S); MS_PASS_REST
    // every pixel but those (their words are the lattice pass's)
    var pix = chunk.x + gid.x;
    var x = pix % prm.size.x;
    var y = pix / prm.size.x;
    if (chunk.z == MS_PASS_LATTICE) {
        x = (pix % prm.ms.y) * prm.ms.x;
        y = (pix / prm.ms.y) * prm.ms.x;
    } else if (chunk.z == MS_PASS_REST && x % prm.ms.x == 0u && y % prm.ms.x == 0u) {
        return;
    }
    let zero = vec3<f32>(0.0, 0.0, 0.0);
    let none = CollectorResult(0.0, 0u, false, 0.0, zero, 0.0, 0.0, 0.0);
    px.rgb = zero;
    px.alpha = 0.0;
    px.single = zero;
    px.has_ms = false;
    px.ms_point = zero;
    for (var g = 0u; g < MS_GROUPS; g = g + 1u) {
        px.groups[g] = zero;
        px.search[g] = none;
        interp[g] = 0u;
    }
    n_reqs = 0u;
    shade_pixel(x, y, y * prm.size.x + x, pix);
    if (chunk.z == MS_PASS_LATTICE) {
        store_node(pix);
    }
    var b = gid.x * OUT_WORDS;
    out_px[b] = px.rgb.x;
    out_px[b + 1u] = px.rgb.y;
    out_px[b + 2u] = px.rgb.z;
    out_px[b + 3u] = px.alpha;
    out_px[b + 4u] = px.single.x;
    out_px[b + 5u] = px.single.y;
    out_px[b + 6u] = px.single.z;
    b = b + 7u;
    for (var g = 0u; g < MS_GROUPS; g = g + 1u) {
        out_px[b + 3u * g] = px.groups[g].x;
        out_px[b + 3u * g + 1u] = px.groups[g].y;
        out_px[b + 3u * g + 2u] = px.groups[g].z;
    }
    b = b + 3u * MS_GROUPS;
    for (var g = 0u; g < MS_GROUPS; g = g + 1u) {
        out_px[b + g] = f32(px.search[g].iterations);
        out_px[b + MS_GROUPS + g] = px.search[g].step;
        out_px[b + 2u * MS_GROUPS + g] = select(0.0, 1.0, px.search[g].converged);
    }
    b = b + 3u * MS_GROUPS;
    let s = px.search[prm.k1.w];
    out_px[b] = s.c.x;
    out_px[b + 1u] = s.c.y;
    out_px[b + 2u] = s.c.z;
    out_px[b + 3u] = s.sigma;
    out_px[b + 4u] = s.d_tau;
    out_px[b + 5u] = s.t_tau;
    b = b + 6u;
    for (var g = 0u; g < MS_GROUPS; g = g + 1u) {
        out_px[b + g] = f32(interp[g]);
    }
}
