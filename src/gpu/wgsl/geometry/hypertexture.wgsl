// geometry/hypertexture.rs `Hypertexture::density`: ρ(p) = S(s − ½ + a(1 − s)·fbm(q)),
// s = D(p)/h, q = (p − offset)·frequency (0 outside the mesh, 1 deeper than h).
// Uniforms: ht0 = (1/h, a, frequency, k), ht1 = (offset, s_lo),
// ht2.x = 1/(s_hi − s_lo), ht5.w = octaves.

fn logistic(x: f32) -> f32 {
    return 1.0 / (1.0 + exp_f32(-x));
}

fn sigmoid(u: f32) -> f32 {
    if (u >= 0.5) {
        return 1.0;
    }
    return clamp_f32((logistic(prm.ht0.w * u) - prm.ht1.w) * prm.ht2.x, 0.0, 1.0);
}

fn ht_density(p: vec3<f32>) -> f32 {
    return ht_density_at(p, field_sample(p));
}

// ht_density with the distance field's value at p, D(p), already sampled.
fn ht_density_at(p: vec3<f32>, d: f32) -> f32 {
    let s = d * prm.ht0.x;
    if (s <= 0.0) {
        return 0.0;
    }
    if (s >= 1.0) {
        return 1.0;
    }
    let q = (p - prm.ht1.xyz) * prm.ht0.z;
    let n = fbm(q, prm.ht5.w);
    let u = s - 0.5 + prm.ht0.y * (1.0 - s) * n;
    return sigmoid(u);
}

// The march's density: the Hypertexture's, clamped to [0, 1], else 1.
fn density(p: vec3<f32>) -> f32 {
    if (has_flag(FLAG_HYPER)) {
        return clamp_f32(ht_density(p), 0.0, 1.0);
    }
    return 1.0;
}
