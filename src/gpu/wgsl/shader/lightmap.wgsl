// src/shader/lightmap.rs: the light-view transform, the texel resolve and
// the tangent slab; then the two queries of lightmaps/maps.rs the kernel
// makes besides it (`sun_distance`, `surface`).

fn to_light(li: u32, p: vec3<f32>) -> vec3<f32> {
    let q = p - prm.lights[li].origin.xyz;
    return vec3<f32>(
        dot3(q, prm.lights[li].x_axis.xyz),
        dot3(q, prm.lights[li].y_axis.xyz),
        dot3(q, prm.lights[li].z_axis.xyz));
}

fn to_world(li: u32, l: vec3<f32>) -> vec3<f32> {
    return prm.lights[li].origin.xyz + prm.lights[li].x_axis.xyz * l.x
        + prm.lights[li].y_axis.xyz * l.y + prm.lights[li].z_axis.xyz * l.z;
}

fn light_uv(li: u32, l: vec3<f32>) -> vec2<f32> {
    return vec2<f32>(l.x * prm.lights[li].origin.w, l.y * prm.lights[li].x_axis.w);
}

struct Surface {
    coverage: f32,
    z_min: f32,
    z_max: f32,
    normal: vec3<f32>,
    crossings: f32,
    covered: bool,
}

fn resolve(t: Texel, to_sun: vec3<f32>) -> Surface {
    let a = t.a.w;
    let covered = a >= MIN_COVERAGE;
    let n = t.b.xyz;
    let len2 = dot3(n, n);
    let fl = a * C_1EM6;
    let keep = len2 > fl * fl;
    let normal = select(to_sun, n * (1.0 / sqrt(len2)), keep);
    return Surface(
        select(max(a, 0.0), a, covered),
        select(0.0, t.a.x / a, covered),
        select(0.0, t.a.y / a, covered),
        select(to_sun, normal, covered),
        select(0.0, t.a.z / a, covered),
        covered);
}

fn along_light_to_normal(len_along_light: f32, mu_l: f32) -> f32 {
    return len_along_light * min(max(mu_l, 0.0), 1.0);
}

struct Slab {
    point: vec3<f32>,
    normal: vec3<f32>,
    mu_l: f32,
    thickness: f32,
    covered: bool,
}

fn tangent_slab(li: u32, c: vec3<f32>, sigma: f32) -> Slab {
    let l = to_light(li, c);
    let uv = light_uv(li, l);
    let lambda = lod(sigma, prm.lights[li].y_axis.w, u32(prm.lights[li].irradiance.w));
    let t = trilinear(li, uv.x, uv.y, lambda);
    let to_sun = prm.lights[li].to_sun.xyz;
    let s = resolve(t, to_sun);
    let mu_l = clamp_f32(dot3(s.normal, to_sun), 0.0, 1.0);
    return Slab(
        to_world(li, vec3<f32>(l.x, l.y, s.z_min)),
        s.normal,
        mu_l,
        along_light_to_normal(s.z_max - s.z_min, mu_l),
        s.covered);
}

// lightmaps/maps.rs `LightMaps::sun_distance`: max(0, z(p) − Zmin) read
// bilinearly at level 0 (channels A·Zmin and A only).
fn sun_distance(li: u32, p: vec3<f32>) -> f32 {
    let l = to_light(li, p);
    let uv = light_uv(li, l);
    let lv = prm.lights[li].level[0];
    let tx = axis_taps(uv.x, f32(lv.y));
    let ty = axis_taps(uv.y, f32(lv.z));
    let i0 = u32(i32(tx.i0));
    let i1 = u32(i32(tx.i1));
    let j0 = u32(i32(ty.i0));
    let j1 = u32(i32(ty.i1));
    let t00 = texel_at(lv.x, lv.y, i0, j0).a;
    let t01 = texel_at(lv.x, lv.y, i1, j0).a;
    let t10 = texel_at(lv.x, lv.y, i0, j1).a;
    let t11 = texel_at(lv.x, lv.y, i1, j1).a;
    let a = lerp_f(lerp_f(t00.w, t01.w, tx.f), lerp_f(t10.w, t11.w, tx.f), ty.f);
    if (is_nan_f32(a) || a < MIN_COVERAGE) {
        return 0.0;
    }
    let az = lerp_f(lerp_f(t00.x, t01.x, tx.f), lerp_f(t10.x, t11.x, tx.f), ty.f);
    return max(l.z - az / a, 0.0);
}

// lightmaps/tau.rs `OpticalDepthMap::optical_depth`: τ from light `li` to
// p through the density, read bilinearly from the light's optical-depth map
// (14 words per texel: coverage, then the depths of τ = 0, ½, … 6).
const TAU_LEVELS: u32 = 13u;
const TAU_STEP: f32 = 0.5;

fn tau_channel(first: u32, w: u32, i0: u32, i1: u32, j0: u32, j1: u32, fx: f32, fy: f32, c: u32) -> f32 {
    let t00 = tau_maps[(first + j0 * w + i0) * 14u + c];
    let t01 = tau_maps[(first + j0 * w + i1) * 14u + c];
    let t10 = tau_maps[(first + j1 * w + i0) * 14u + c];
    let t11 = tau_maps[(first + j1 * w + i1) * 14u + c];
    return lerp_f(lerp_f(t00, t01, fx), lerp_f(t10, t11, fx), fy);
}

fn tau_depth(li: u32, p: vec3<f32>) -> f32 {
    let l = to_light(li, p);
    let uv = light_uv(li, l);
    let m = prm.tau[li];
    let tx = axis_taps(uv.x, f32(m.y));
    let ty = axis_taps(uv.y, f32(m.z));
    let i0 = u32(i32(tx.i0));
    let i1 = u32(i32(tx.i1));
    let j0 = u32(i32(ty.i0));
    let j1 = u32(i32(ty.i1));
    let a = tau_channel(m.x, m.y, i0, i1, j0, j1, tx.f, ty.f, 0u);
    if (is_nan_f32(a) || a < MIN_COVERAGE) {
        return 0.0;
    }
    let z = l.z;
    var z_prev = tau_channel(m.x, m.y, i0, i1, j0, j1, tx.f, ty.f, 1u) / a;
    if (z <= z_prev || is_nan_f32(z) || is_nan_f32(z_prev)) {
        return 0.0;
    }
    for (var k = 1u; k < TAU_LEVELS; k = k + 1u) {
        let z_k = tau_channel(m.x, m.y, i0, i1, j0, j1, tx.f, ty.f, k + 1u) / a;
        if (z < z_k) {
            let span = z_k - z_prev;
            var f = 0.0;
            if (span > 0.0) {
                f = (z - z_prev) / span;
            }
            return (f32(k - 1u) + f) * TAU_STEP;
        }
        z_prev = z_k;
    }
    return f32(TAU_LEVELS - 1u) * TAU_STEP + prm.k0.x * (z - z_prev);
}

// lightmaps/maps.rs `LightMaps::surface`: the surface filtered at sigma.
fn surface(li: u32, p: vec3<f32>, sigma: f32) -> Surface {
    let l = to_light(li, p);
    let uv = light_uv(li, l);
    let lambda = lod(sigma, prm.lights[li].y_axis.w, u32(prm.lights[li].irradiance.w));
    return resolve(trilinear(li, uv.x, uv.y, lambda), prm.lights[li].to_sun.xyz);
}

// src/shader/lightmap.rs `sat_box`, `lateral_coverage` (render.model =
// "finite"): the share of a collector (centre c, RMS radius sigma) on the
// cloud, from the summed-area table of the light's level-0 coverage,
// `prm.cov[li]` = (first word in `tau_maps`, nodes per row, rows of nodes,
// 1 when present).
const COVERAGE_K = array<f32, 3>(0.78125, 1.484375, 2.453125);
const COVERAGE_W = array<f32, 3>(0.25, 0.4375, 0.3125);

fn sat_node(li: u32, i: u32, j: u32) -> f32 {
    let m = prm.cov[li];
    return tau_maps[m.x + j * m.y + i];
}

fn sat_r(li: u32, i: u32, j: u32) -> f32 {
    return sat_node(li, i + 1u, j) - sat_node(li, i, j);
}

fn sat_c(li: u32, i: u32, j: u32) -> f32 {
    return sat_node(li, i, j + 1u) - sat_node(li, i, j);
}

fn sat_a(li: u32, i: u32, j: u32) -> f32 {
    return (sat_node(li, i + 1u, j + 1u) - sat_node(li, i, j + 1u))
        - (sat_node(li, i + 1u, j) - sat_node(li, i, j));
}

fn sat_box(li: u32, x0: f32, x1: f32, y0: f32, y1: f32) -> f32 {
    let m = prm.cov[li];
    let nx = m.y - 1u;
    let ny = m.z - 1u;
    let i0 = min(u32(floor_small(x0)), nx - 1u);
    let i1 = min(u32(floor_small(x1)), nx - 1u);
    let j0 = min(u32(floor_small(y0)), ny - 1u);
    let j1 = min(u32(floor_small(y1)), ny - 1u);
    let fx0 = x0 - f32(i0);
    let fx1 = x1 - f32(i1);
    let fy0 = y0 - f32(j0);
    let fy1 = y1 - f32(j1);
    let whole = (sat_node(li, i1, j1) - sat_node(li, i0, j1)) - (sat_node(li, i1, j0) - sat_node(li, i0, j0));
    let dr1 = sat_r(li, i1, j1) - sat_r(li, i1, j0);
    let dr0 = sat_r(li, i0, j1) - sat_r(li, i0, j0);
    let dc1 = sat_c(li, i1, j1) - sat_c(li, i0, j1);
    let dc0 = sat_c(li, i1, j0) - sat_c(li, i0, j0);
    let edges = (fx1 * dr1 - fx0 * dr0) + (fy1 * dc1 - fy0 * dc0);
    let corners = ((fx1 * fy1) * sat_a(li, i1, j1) - (fx0 * fy1) * sat_a(li, i0, j1))
        - ((fx1 * fy0) * sat_a(li, i1, j0) - (fx0 * fy0) * sat_a(li, i0, j0));
    return whole + edges + corners;
}

fn lateral_coverage(li: u32, c: vec3<f32>, sigma: f32) -> f32 {
    let m = prm.cov[li];
    let inv_texel = prm.lights[li].y_axis.w;
    let l = to_light(li, c);
    let x = l.x * inv_texel;
    let y = l.y * inv_texel;
    let s = (sigma * bitcast<f32>(0x3f3504f3u)) * inv_texel;
    let nx = f32(m.y - 1u);
    let ny = f32(m.z - 1u);
    var sum = 0.0;
    for (var km = 0u; km < 3u; km = km + 1u) {
        let by = COVERAGE_K[km] * s;
        let y0 = clamp_f32(y - by, 0.0, ny);
        let y1 = clamp_f32(y + by, 0.0, ny);
        for (var kk = 0u; kk < 3u; kk = kk + 1u) {
            let bx = COVERAGE_K[kk] * s;
            let x0 = clamp_f32(x - bx, 0.0, nx);
            let x1 = clamp_f32(x + bx, 0.0, nx);
            let area = (2.0 * bx) * (2.0 * by);
            if (area > 0.0) {
                sum = sum + (COVERAGE_W[kk] * COVERAGE_W[km]) * (sat_box(li, x0, x1, y0, y1) / area);
            }
        }
    }
    return select(0.0, min(sum, 1.0), sum > 0.0);
}
