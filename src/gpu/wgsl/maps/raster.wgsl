// The mesh rasterised from the light (gpu/maps.rs; the CPU's rule is
// lightmaps/raster.rs). The vertices arrive projected and snapped on the
// CPU: clip x, y on the 1/256-texel grid, depth in [0, 1] for the depth
// test, and the light-space depth z itself as an attribute. Three passes
// draw them: the sun-facing triangles with the nearest fragment kept
// (`entry`: Zmin and the normal there), the others with the farthest kept
// (`exit`: Zmax), and every triangle counted additively (`count`).

struct RasterParams {
    z_axis: vec4<f32>,  // the light's propagation direction; w: 1 for smooth normals
}

@group(0) @binding(0) var<uniform> rp: RasterParams;

struct VertexIn {
    @location(0) clip: vec4<f32>,
    @location(1) z: f32,
    @location(2) corner: vec3<f32>,
    @location(3) face: vec3<f32>,
}

struct Fragment {
    @builtin(position) clip: vec4<f32>,
    @location(0) z: f32,
    @location(1) corner: vec3<f32>,
    @location(2) @interpolate(flat) face: vec3<f32>,
}

@vertex
fn vs(v: VertexIn) -> Fragment {
    var f: Fragment;
    f.clip = v.clip;
    f.z = v.z;
    f.corner = v.corner;
    f.face = v.face;
    return f;
}

// glam's normalize_or_zero: v·(1/|v|) where that reciprocal is finite and
// positive, else 0.
fn normalize_or_zero3(v: vec3<f32>) -> vec3<f32> {
    let r = 1.0 / sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
    if (r > 0.0 && r <= 3.4028234663852886e38) {
        return v * r;
    }
    return vec3<f32>(0.0, 0.0, 0.0);
}

// mesh_caster.rs `smooth_normal` for an entering crossing: the interpolated
// corner normal, or the face normal where it does not face the light.
@fragment
fn entry(f: Fragment) -> @location(0) vec4<f32> {
    var n = f.face;
    if (rp.z_axis.w > 0.5) {
        let s = normalize_or_zero3(f.corner);
        let d = s.x * rp.z_axis.x + s.y * rp.z_axis.y + s.z * rp.z_axis.z;
        if (d < 0.0) {
            n = s;
        }
    }
    return vec4<f32>(f.z, n);
}

@fragment
fn exit(f: Fragment) -> @location(0) vec4<f32> {
    return vec4<f32>(f.z, 0.0, 0.0, 0.0);
}

@fragment
fn count(f: Fragment) -> @location(0) vec4<f32> {
    return vec4<f32>(1.0, 0.0, 0.0, 0.0);
}
