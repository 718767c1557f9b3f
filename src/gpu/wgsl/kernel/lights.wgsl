// render/kernel/lights.rs: the ground plane's shading (light 0 = the sun).

fn shade_ground(p: vec3<f32>, albedo: vec3<f32>) -> vec3<f32> {
    var e = prm.sky_irradiance.xyz;
    let to_light_v = prm.lights[0].to_light.xyz;
    let cos_l = max(to_light_v.y, 0.0);
    let s = surface(0u, p, 0.0);
    var tr = 1.0;
    if (s.covered && to_light(0u, p).z > s.z_min) {
        let tau = prm.k0.x * (s.z_max - s.z_min) * cos_l;
        tr = 1.0 / (1.0 + GROUND_K * tau);
    }
    e = e + prm.lights[0].irradiance.xyz * cos_l * tr;
    return albedo * e * FRAC_1_PI;
}
