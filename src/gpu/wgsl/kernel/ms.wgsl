// render/kernel/march.rs (shade_ms, shade_ms_blend) and render/stride.rs:
// each multiple-scattering request's collector searches, after the eye
// ray; with render.ms_stride > 1 the lattice pass (MS_PASS_LATTICE) stores
// each lattice pixel's radiance per unit weight, and the other pixels
// (MS_PASS_REST) take a light's group from the lattice where the corners
// agree and search the rest.

// (chunk.z = 0: every pixel searched, one pass)
const MS_PASS_LATTICE: u32 = 1u;
const MS_PASS_REST: u32 = 2u;

// A node: per light and group E·T (RGB, light-major), the distance from
// the eye to the shading point, 1 when the pixel has exactly one
// multiple-scattering segment.
const NODE_UNIT: u32 = 72u; // 3 lights × 8 groups × 3
const NODE_WORDS: u32 = 74u;

// render.ms_stride > 1: per group, the lights interpolated.
var<private> interp: array<u32, 8>;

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

fn node_unit(n: u32, li: u32, g: u32) -> vec3<f32> {
    let b = n * NODE_WORDS + 3u * (li * MS_GROUPS + g);
    return vec3<f32>(nodes[b], nodes[b + 1u], nodes[b + 2u]);
}

// MS_PASS_LATTICE: node n of this pixel (its E·T are written by the
// search of its one request, shade_ms_all; a node of no or several
// requests is never read for them).
fn store_node(n: u32) {
    let b = n * NODE_WORDS;
    var dist = 0.0;
    if (n_reqs == 1u) {
        dist = length3(req_p[0] - prm.cam_origin.xyz);
    }
    nodes[b + NODE_UNIT] = dist;
    nodes[b + NODE_UNIT + 1u] = select(0.0, 1.0, n_reqs == 1u);
}

// The pixel's lattice corners (stride.rs: Lattice::corners): their node
// indices and bilinear weights, `n` of them; n = 0 where the rule's
// segment, image or distance condition fails.
struct Corners {
    at: array<u32, 4>,
    b: array<f32, 4>,
    n: u32,
}

fn lattice_corners(x: u32, y: u32) -> Corners {
    var c: Corners;
    c.n = 0u;
    if (n_reqs != 1u) {
        return c;
    }
    let s = prm.ms.x;
    let cols = prm.ms.y;
    let slack = bitcast<f32>(prm.ms.w);
    let i0 = x / s;
    let j0 = y / s;
    let rx = x % s;
    let ry = y % s;
    if ((rx > 0u && (i0 + 1u) * s >= prm.size.x) || (ry > 0u && (j0 + 1u) * s >= prm.size.y)) {
        return c;
    }
    let fx = f32(rx) / f32(s);
    let fy = f32(ry) / f32(s);
    let di = array<u32, 4>(0u, 1u, 0u, 1u);
    let dj = array<u32, 4>(0u, 0u, 1u, 1u);
    let ws = array<f32, 4>((1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy);
    var n = 0u;
    for (var k = 0u; k < 4u; k = k + 1u) {
        if (ws[k] > 0.0) {
            c.at[n] = (j0 + dj[k]) * cols + i0 + di[k];
            c.b[n] = ws[k];
            n = n + 1u;
        }
    }
    var lo = prm.albedo.w;
    var hi = -prm.albedo.w;
    for (var k = 0u; k < n; k = k + 1u) {
        let b = c.at[k] * NODE_WORDS + NODE_UNIT;
        if (nodes[b + 1u] == 0.0) {
            return c;
        }
        lo = min(lo, nodes[b]);
        hi = max(hi, nodes[b]);
    }
    let dist = length3(req_p[0] - prm.cam_origin.xyz);
    if (dist >= lo - slack && dist <= hi + slack) {
        c.n = n;
    }
    return c;
}

// The pixel's multiple scattering (shade_ms on each request, or
// shade_ms_blend on its one request with its corners), with one call of
// the search: a GPU compiler inlines every call site.
fn shade_ms_all(x: u32, y: u32, u: vec3<f32>, node: u32) {
    var c: Corners;
    c.n = 0u;
    if (chunk.z == MS_PASS_REST) {
        c = lattice_corners(x, y);
    }
    let blend = c.n > 0u;
    let tol = bitcast<f32>(prm.ms.z);
    let n = select(n_reqs, 1u, blend);
    for (var i = 0u; i < n; i = i + 1u) {
        let p = req_p[i];
        let w = req_w[i];
        px.has_ms = true;
        px.ms_point = p;
        for (var li = 0u; li < prm.size.z; li = li + 1u) {
            let e = prm.lights[li].irradiance.xyz;
            for (var g = 0u; g < MS_GROUPS; g = g + 1u) {
                // with corners: E·T interpolated where they agree
                var agree = false;
                var un = vec3<f32>(0.0, 0.0, 0.0);
                if (blend) {
                    var lo = prm.albedo.w;
                    var hi = 0.0;
                    for (var k = 0u; k < c.n; k = k + 1u) {
                        let v = node_unit(c.at[k], li, g);
                        let m = v.x + v.y + v.z;
                        lo = min(lo, m);
                        hi = max(hi, m);
                    }
                    agree = hi - lo <= tol * hi;
                    if (agree) {
                        for (var k = 0u; k < c.n; k = k + 1u) {
                            un = un + node_unit(c.at[k], li, g) * c.b[k];
                        }
                    }
                }
                if (agree) {
                    px.groups[g] = px.groups[g] + un * w;
                    interp[g] = interp[g] + 1u;
                } else {
                    let t = searched_t(li, g, p, u);
                    px.groups[g] = px.groups[g] + e * (t * w);
                    if (chunk.z == MS_PASS_LATTICE && n_reqs == 1u) {
                        let v = e * t;
                        let b = node * NODE_WORDS + 3u * (li * MS_GROUPS + g);
                        nodes[b] = v.x;
                        nodes[b + 1u] = v.y;
                        nodes[b + 2u] = v.z;
                    }
                }
            }
        }
    }
}
