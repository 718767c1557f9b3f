// render/kernel/march.rs (shade_ms, shade_ms_blend) and render/stride.rs:
// each multiple-scattering request's collector searches, after the eye
// ray; with render.ms_stride > 1 the lattice pass (MS_PASS_LATTICE) stores
// each lattice pixel's radiance per unit weight, and the other pixels
// (MS_PASS_REST) take a light's group from the lattice where the corners
// agree and search the rest.

const MS_PASS_ALL: u32 = 0u;
const MS_PASS_LATTICE: u32 = 1u;
const MS_PASS_REST: u32 = 2u;

// A node: per light and group E·T (RGB, light-major), the distance from
// the eye to the shading point, 1 when the pixel has exactly one
// multiple-scattering segment.
const NODE_UNIT: u32 = 72u; // 3 lights × 8 groups × 3
const NODE_WORDS: u32 = 74u;

// render.ms_stride > 1: per group, the lights interpolated.
var<private> interp: array<u32, 8>;
// MS_PASS_LATTICE: E·T per light and group, summed over the requests.
var<private> unit: array<vec3<f32>, 24>;

// One light's group g searched at p: T (times the coverage with
// render.model = "finite"); the sun's result kept in px.search.
fn searched_t(li: u32, g: u32, p: vec3<f32>, u: vec3<f32>) -> f32 {
    let r = collector_search(li, g, p, u);
    // render.model = "finite": T times the share of the collector on the
    // cloud.
    var t = r.t;
    if (prm.cov[li].w != 0u && r.t > 0.0) {
        t = r.t * lateral_coverage(li, r.c, r.sigma);
    }
    if (li == 0u) {
        px.search[g] = r;
    }
    return t;
}

// shade_ms: every light's 8 groups searched at request i.
fn shade_ms(i: u32, u: vec3<f32>) {
    let p = req_p[i];
    let w = req_w[i];
    px.has_ms = true;
    px.ms_point = p;
    for (var li = 0u; li < prm.size.z; li = li + 1u) {
        let e = prm.lights[li].irradiance.xyz;
        for (var g = 0u; g < MS_GROUPS; g = g + 1u) {
            let t = searched_t(li, g, p, u);
            px.groups[g] = px.groups[g] + e * (t * w);
            unit[li * MS_GROUPS + g] = unit[li * MS_GROUPS + g] + e * t;
        }
    }
}

fn node_unit(n: u32, li: u32, g: u32) -> vec3<f32> {
    let b = n * NODE_WORDS + 3u * (li * MS_GROUPS + g);
    return vec3<f32>(nodes[b], nodes[b + 1u], nodes[b + 2u]);
}

// MS_PASS_LATTICE: node n of this pixel.
fn store_node(n: u32) {
    let b = n * NODE_WORDS;
    for (var i = 0u; i < 24u; i = i + 1u) {
        nodes[b + 3u * i] = unit[i].x;
        nodes[b + 3u * i + 1u] = unit[i].y;
        nodes[b + 3u * i + 2u] = unit[i].z;
    }
    var dist = 0.0;
    if (n_reqs == 1u) {
        dist = length3(req_p[0] - prm.cam_origin.xyz);
    }
    nodes[b + NODE_UNIT] = dist;
    nodes[b + NODE_UNIT + 1u] = select(0.0, 1.0, n_reqs == 1u);
}

// MS_PASS_REST, pixel (x, y) off the lattice: stride.rs's rule, then the
// blend (or every request searched where the rule fails).
fn shade_ms_lattice(x: u32, y: u32, u: vec3<f32>) {
    let s = prm.ms.x;
    let cols = prm.ms.y;
    let tol = bitcast<f32>(prm.ms.z);
    let slack = bitcast<f32>(prm.ms.w);
    var ok = n_reqs == 1u;
    let i0 = x / s;
    let j0 = y / s;
    let rx = x % s;
    let ry = y % s;
    if ((rx > 0u && (i0 + 1u) * s >= prm.size.x) || (ry > 0u && (j0 + 1u) * s >= prm.size.y)) {
        ok = false;
    }
    let fx = f32(rx) / f32(s);
    let fy = f32(ry) / f32(s);
    var at: array<u32, 4>;
    var bw: array<f32, 4>;
    var nc = 0u;
    let di = array<u32, 4>(0u, 1u, 0u, 1u);
    let dj = array<u32, 4>(0u, 0u, 1u, 1u);
    let ws = array<f32, 4>((1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy);
    if (ok) {
        for (var c = 0u; c < 4u; c = c + 1u) {
            if (ws[c] > 0.0) {
                at[nc] = (j0 + dj[c]) * cols + i0 + di[c];
                bw[nc] = ws[c];
                nc = nc + 1u;
            }
        }
        var lo = prm.albedo.w;
        var hi = -prm.albedo.w;
        for (var c = 0u; c < nc; c = c + 1u) {
            let b = at[c] * NODE_WORDS + NODE_UNIT;
            if (nodes[b + 1u] == 0.0) {
                ok = false;
            }
            lo = min(lo, nodes[b]);
            hi = max(hi, nodes[b]);
        }
        let dist = length3(req_p[0] - prm.cam_origin.xyz);
        if (!(dist >= lo - slack && dist <= hi + slack)) {
            ok = false;
        }
    }
    if (!ok) {
        for (var i = 0u; i < n_reqs; i = i + 1u) {
            shade_ms(i, u);
        }
        return;
    }
    let p = req_p[0];
    let w = req_w[0];
    px.has_ms = true;
    px.ms_point = p;
    for (var li = 0u; li < prm.size.z; li = li + 1u) {
        let e = prm.lights[li].irradiance.xyz;
        for (var g = 0u; g < MS_GROUPS; g = g + 1u) {
            var lo = prm.albedo.w;
            var hi = 0.0;
            for (var c = 0u; c < nc; c = c + 1u) {
                let v = node_unit(at[c], li, g);
                let m = v.x + v.y + v.z;
                lo = min(lo, m);
                hi = max(hi, m);
            }
            if (hi - lo <= tol * hi) {
                var un = vec3<f32>(0.0, 0.0, 0.0);
                for (var c = 0u; c < nc; c = c + 1u) {
                    un = un + node_unit(at[c], li, g) * bw[c];
                }
                px.groups[g] = px.groups[g] + un * w;
                interp[g] = interp[g] + 1u;
            } else {
                let t = searched_t(li, g, p, u);
                px.groups[g] = px.groups[g] + e * (t * w);
            }
        }
    }
}

// The pixel's multiple scattering for this pass.
fn shade_ms_all(x: u32, y: u32, u: vec3<f32>) {
    if (chunk.z == MS_PASS_REST) {
        shade_ms_lattice(x, y, u);
        return;
    }
    for (var i = 0u; i < n_reqs; i = i + 1u) {
        shade_ms(i, u);
    }
}
