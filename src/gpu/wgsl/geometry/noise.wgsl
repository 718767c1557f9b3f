// geometry/noise.rs: Perlin's improved noise (gradient lattice, quintic
// fade) and its fBm, in the CPU's order of f32 operations. The permutation
// is the first 256 words of `ht_words`.

const GRAD_X = array<f32, 16>(1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0);
const GRAD_Y = array<f32, 16>(1.0, 1.0, -1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -1.0, 1.0, -1.0, 1.0, 1.0, -1.0, -1.0);
const GRAD_Z = array<f32, 16>(0.0, 0.0, 0.0, 0.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 0.0, 0.0, 1.0, -1.0);

fn perm(i: u32) -> u32 {
    return ht_words[i & 255u];
}

// `floor_i`: truncate, then step down where the truncation rounded up.
fn floor_i(x: f32) -> i32 {
    let t = i32(x);
    return t - select(0, 1, f32(t) > x);
}

fn fade(t: f32) -> f32 {
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
}

// The gradient of hash `h` dotted with (x, y, z): gx·x + gy·y + gz·z.
fn grad_dot(h: u32, x: f32, y: f32, z: f32) -> f32 {
    let g = perm(h) & 15u;
    return GRAD_X[g] * x + GRAD_Y[g] * y + GRAD_Z[g] * z;
}

fn noise_lerp(a: f32, b: f32, t: f32) -> f32 {
    return b * t + a * (1.0 - t);
}

// `Perlin::eval`.
fn perlin_eval(p: vec3<f32>) -> f32 {
    let ix = floor_i(p.x);
    let iy = floor_i(p.y);
    let iz = floor_i(p.z);
    let dx = p.x - f32(ix);
    let dy = p.y - f32(iy);
    let dz = p.z - f32(iz);
    let x0 = u32(ix & 255);
    let x1 = u32((ix + 1) & 255);
    let y0 = u32(iy & 255);
    let y1 = u32((iy + 1) & 255);
    let z0 = u32(iz & 255);
    let z1 = u32((iz + 1) & 255);
    let hx0 = perm(x0);
    let hx1 = perm(x1);
    let h00 = perm(hx0 ^ y0);
    let h01 = perm(hx0 ^ y1);
    let h10 = perm(hx1 ^ y0);
    let h11 = perm(hx1 ^ y1);
    let ex = dx - 1.0;
    let ey = dy - 1.0;
    let ez = dz - 1.0;
    // the four lanes (h00, h01, h10, h11) of the faces z0 and z1
    let a = vec4<f32>(grad_dot(h00 ^ z0, dx, dy, dz), grad_dot(h01 ^ z0, dx, ey, dz),
                      grad_dot(h10 ^ z0, ex, dy, dz), grad_dot(h11 ^ z0, ex, ey, dz));
    let b = vec4<f32>(grad_dot(h00 ^ z1, dx, dy, ez), grad_dot(h01 ^ z1, dx, ey, ez),
                      grad_dot(h10 ^ z1, ex, dy, ez), grad_dot(h11 ^ z1, ex, ey, ez));
    let u = fade(dx);
    let v = fade(dy);
    let w = fade(dz);
    let lz = b * w + a * (1.0 - w);
    let r = noise_lerp(noise_lerp(lz.x, lz.y, v), noise_lerp(lz.z, lz.w, v), u) * NOISE_SCALE;
    return clamp_f32(r, -1.0, 1.0);
}

// `Perlin::fbm`: octaves at gain 1/2 and lacunarity 2, octave k offset by
// k·FBM_OCTAVE_OFFSET, normalised by the sum of the amplitudes.
fn fbm(p: vec3<f32>, octaves: u32) -> f32 {
    var sum = 0.0;
    var norm = 0.0;
    var amp = 1.0;
    var q = p;
    let offset = vec3<f32>(FBM_OFFSET_X, FBM_OFFSET_Y, FBM_OFFSET_Z);
    for (var k = 0u; k < octaves; k = k + 1u) {
        let qk = q + offset * f32(k);
        let e = perlin_eval(qk);
        sum = sum + amp * e;
        norm = norm + amp;
        amp = amp * 0.5;
        q = q * 2.0;
    }
    return select(0.0, sum / norm, norm > 0.0);
}
