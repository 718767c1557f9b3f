// geometry/distance.rs `DistanceField::sample`: the sparse narrow-band
// distance field, trilinear with clamp-to-edge. `ht_words` holds the brick
// table from word `prm.ht6.z` (a data slot per brick), `ht_data` the slots
// (8³ texels each, x fastest). Every corner is read through the table (the
// CPU's one-brick fast path gives the same bits).

const BRICK: u32 = 8u;

fn field_texel(bt: u32, lt: u32) -> f32 {
    let slot = ht_words[prm.ht6.z + bt];
    return ht_data[slot * (BRICK * BRICK * BRICK) + lt];
}

fn field_lerp(a: f32, b: f32, w: f32) -> f32 {
    return a + (b - a) * w;
}

fn field_sample(p: vec3<f32>) -> f32 {
    let x0 = (p - prm.ht3.xyz) / prm.ht2.w - vec3<f32>(0.5, 0.5, 0.5);
    // glam's max/min: the non-NaN operand (a NaN coordinate becomes −2)
    let lo = vec3<f32>(-2.0, -2.0, -2.0);
    let x1 = select(lo, x0, x0 >= lo);
    let x = select(prm.ht4.xyz, x1, x1 <= prm.ht4.xyz);
    let ix = vec3<i32>(floor_i(x.x), floor_i(x.y), floor_i(x.z));
    let f = x - vec3<f32>(ix);
    let n = vec3<i32>(prm.ht5.xyz) - vec3<i32>(1, 1, 1);
    let zero = vec3<i32>(0, 0, 0);
    let i0 = vec3<u32>(min(max(ix, zero), n));
    let i1 = vec3<u32>(min(max(ix + vec3<i32>(1, 1, 1), zero), n));
    let bdx = prm.ht6.x;
    let bdy = prm.ht6.y;
    let bx = array<u32, 2>(i0.x / BRICK, i1.x / BRICK);
    let by = array<u32, 2>(bdx * (i0.y / BRICK), bdx * (i1.y / BRICK));
    let bz = array<u32, 2>(bdx * bdy * (i0.z / BRICK), bdx * bdy * (i1.z / BRICK));
    let lx = array<u32, 2>(i0.x % BRICK, i1.x % BRICK);
    let ly = array<u32, 2>(BRICK * (i0.y % BRICK), BRICK * (i1.y % BRICK));
    let lz = array<u32, 2>(BRICK * BRICK * (i0.z % BRICK), BRICK * BRICK * (i1.z % BRICK));
    let t000 = field_texel(bx[0] + by[0] + bz[0], lx[0] + ly[0] + lz[0]);
    let t100 = field_texel(bx[1] + by[0] + bz[0], lx[1] + ly[0] + lz[0]);
    let t010 = field_texel(bx[0] + by[1] + bz[0], lx[0] + ly[1] + lz[0]);
    let t110 = field_texel(bx[1] + by[1] + bz[0], lx[1] + ly[1] + lz[0]);
    let t001 = field_texel(bx[0] + by[0] + bz[1], lx[0] + ly[0] + lz[1]);
    let t101 = field_texel(bx[1] + by[0] + bz[1], lx[1] + ly[0] + lz[1]);
    let t011 = field_texel(bx[0] + by[1] + bz[1], lx[0] + ly[1] + lz[1]);
    let t111 = field_texel(bx[1] + by[1] + bz[1], lx[1] + ly[1] + lz[1]);
    let c00 = field_lerp(t000, t100, f.x);
    let c10 = field_lerp(t010, t110, f.x);
    let c01 = field_lerp(t001, t101, f.x);
    let c11 = field_lerp(t011, t111, f.x);
    return field_lerp(field_lerp(c00, c10, f.y), field_lerp(c01, c11, f.y), f.z);
}
