//! Range and consistency checks of a deserialised scene. Every error names
//! the dotted field, its line in the file (or the `--set` that gave it) and
//! the fix.

use glam::Vec3;

use super::toml_util::find_key_line;
use super::types::*;
use crate::{Error, Result};

struct Ctx<'a> {
    file: &'a std::path::Path,
    text: &'a str,
    overrides: &'a [(&'a str, &'a str)],
}

impl Ctx<'_> {
    fn err(&self, field: &str, msg: impl Into<String>, fix: impl Into<String>) -> Error {
        let name = if let Some((k, v)) = self.overrides.iter().find(|(k, _)| *k == field) {
            format!("--set {k}={v}")
        } else if let Some(l) = find_key_line(self.text, field) {
            format!("{field} (line {l})")
        } else {
            field.to_string()
        };
        Error::input(self.file, name, msg, fix)
    }

    fn positive(&self, field: &str, v: f32, fix: &str) -> Result<()> {
        if v > 0.0 && v.is_finite() {
            Ok(())
        } else {
            Err(self.err(field, format!("must be a finite number > 0, got {v}"), fix))
        }
    }

    fn non_negative(&self, field: &str, v: f32, fix: &str) -> Result<()> {
        if v >= 0.0 && v.is_finite() {
            Ok(())
        } else {
            Err(self.err(field, format!("must be a finite number ≥ 0, got {v}"), fix))
        }
    }

    fn finite3(&self, field: &str, v: Vec3) -> Result<()> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.err(
                field,
                format!("must be finite, got {v}"),
                "give three finite numbers [x, y, z]",
            ))
        }
    }

    fn colour(&self, field: &str, v: Vec3) -> Result<()> {
        if v.is_finite() && v.min_element() >= 0.0 {
            Ok(())
        } else {
            Err(self.err(
                field,
                format!("must be finite and ≥ 0 per channel, got {v}"),
                "give [r, g, b] with non-negative values",
            ))
        }
    }

    fn range_u(&self, field: &str, v: u32, lo: u32, hi: u32, fix: &str) -> Result<()> {
        if (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(self.err(field, format!("must be in {lo}..={hi}, got {v}"), fix))
        }
    }

    fn range_f(&self, field: &str, v: f32, lo: f32, hi: f32, open: bool, fix: &str) -> Result<()> {
        let ok = if open {
            v > lo && v < hi
        } else {
            v >= lo && v <= hi
        };
        if ok {
            Ok(())
        } else {
            let (a, b) = if open { ("(", ")") } else { ("[", "]") };
            Err(self.err(field, format!("must be in {a}{lo}, {hi}{b}, got {v}"), fix))
        }
    }

    /// Names a table given for a shape other than the chosen one.
    fn unused_table(&self, field: &str, given: bool, shape: &str) -> Result<()> {
        if given {
            Err(self.err(
                field,
                format!("is given but cloud.shape = \"{shape}\", so it would be ignored"),
                format!("remove [{field}] or set cloud.shape to its kind"),
            ))
        } else {
            Ok(())
        }
    }
}

/// Bytes of memory available to this process (MemAvailable of
/// /proc/meminfo), or `None` where that is unknown.
pub fn available_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = s.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// An upper estimate of the buffers a render of `s` allocates, in bytes:
/// the image with its AOV layers (64 f32 per pixel), the light maps with
/// their MIP pyramids (8 f32 per texel × 4/3) and, with the hypertexture on,
/// the distance field's dense inside/outside bitset (1 bit per texel) plus
/// its band bricks bounded by 6 faces × N² texels × (N/4 + 16) deep × 4 bytes.
pub fn estimated_memory_bytes(s: &Scene) -> u64 {
    let px = s.camera.width as u64 * s.camera.height as u64;
    let image = px * 64 * 4;
    let lm = s.render.lightmap_resolution as u64;
    let maps = lm * lm * 8 * 4 * 4 / 3;
    let df = if s.cloud.hypertexture.enabled {
        let n = s.render.distance_field_resolution as u64;
        n * n * n / 8 + 6 * n * n * (n / 4 + 16) * 4
    } else {
        0
    };
    image + maps + df
}

pub(super) fn validate(s: &mut Scene, text: &str, overrides: &[(&str, &str)]) -> Result<()> {
    let file = s.source.clone();
    let c = Ctx {
        file: &file,
        text,
        overrides,
    };
    // Camera.
    let cam = &s.camera;
    c.finite3("camera.position", cam.position)?;
    c.finite3("camera.look_at", cam.look_at)?;
    c.finite3("camera.up", cam.up)?;
    let view = cam.look_at - cam.position;
    if view.length_squared() <= 0.0 {
        return Err(c.err(
            "camera.look_at",
            "equals camera.position: no view direction",
            "look at a point away from the camera",
        ));
    }
    if view.normalize().cross(cam.up.normalize_or_zero()).length() < 1e-4 {
        return Err(c.err(
            "camera.up",
            format!("{} is parallel to the view direction", cam.up),
            "use an up vector not along the view, e.g. [0, 1, 0]",
        ));
    }
    c.range_f(
        "camera.fov_deg",
        cam.fov_deg,
        0.0,
        180.0,
        true,
        "use a vertical field of view such as 40",
    )?;
    c.range_u("camera.width", cam.width, 1, 65_536, "use e.g. 800")?;
    c.range_u("camera.height", cam.height, 1, 65_536, "use e.g. 600")?;

    // Sun.
    let sun = &s.sun;
    if sun.direction.is_some() && (sun.elevation_deg.is_some() || sun.azimuth_deg.is_some()) {
        return Err(c.err(
            "sun.direction",
            "is given together with elevation_deg/azimuth_deg",
            "give either direction or elevation_deg and azimuth_deg",
        ));
    }
    if let Some(d) = sun.direction {
        if !d.is_finite() || d.length_squared() <= 0.0 {
            return Err(c.err(
                "sun.direction",
                format!("must be a finite non-zero vector, got {d}"),
                "e.g. [0.3, -1, 0.2] (the direction light travels)",
            ));
        }
    }
    if let Some(e) = sun.elevation_deg {
        c.range_f(
            "sun.elevation_deg",
            e,
            -90.0,
            90.0,
            false,
            "use degrees above the horizon, e.g. 40",
        )?;
    }
    if let Some(a) = sun.azimuth_deg {
        if !a.is_finite() {
            return Err(c.err(
                "sun.azimuth_deg",
                format!("must be finite, got {a}"),
                "use degrees, e.g. 30",
            ));
        }
    }
    c.colour("sun.irradiance", sun.irradiance)?;
    c.colour("sky.color", s.sky.color)?;
    c.colour("ground_light.color", s.ground_light.color)?;

    // Ground plane.
    if !s.ground.height.is_finite() {
        return Err(c.err(
            "ground.height",
            "must be finite",
            "give a height in metres, e.g. 0",
        ));
    }
    if !(s.ground.albedo.is_finite()
        && s.ground.albedo.min_element() >= 0.0
        && s.ground.albedo.max_element() <= 1.0)
    {
        return Err(c.err(
            "ground.albedo",
            format!("must be in [0, 1] per channel, got {}", s.ground.albedo),
            "e.g. [0.3, 0.25, 0.2]",
        ));
    }

    // Cloud shape.
    let cl = &mut s.cloud;
    let shape = match cl.shape {
        Shape::Mesh => "mesh",
        Shape::Sphere => "sphere",
        Shape::Box => "box",
        Shape::Cumulus => "cumulus",
        Shape::Stratocumulus => "stratocumulus",
    };
    c.unused_table(
        "cloud.sphere",
        cl.sphere.is_some() && cl.shape != Shape::Sphere,
        shape,
    )?;
    c.unused_table(
        "cloud.box",
        cl.box_.is_some() && cl.shape != Shape::Box,
        shape,
    )?;
    c.unused_table(
        "cloud.cumulus",
        cl.cumulus.is_some() && cl.shape != Shape::Cumulus,
        shape,
    )?;
    c.unused_table(
        "cloud.stratocumulus",
        cl.stratocumulus.is_some() && cl.shape != Shape::Stratocumulus,
        shape,
    )?;
    match cl.shape {
        Shape::Mesh => {
            let Some(m) = &cl.mesh else {
                return Err(c.err(
                    "cloud.mesh",
                    "cloud.shape = \"mesh\" needs a mesh file",
                    "add cloud.mesh = \"cloud.obj\" (relative to the scene file)",
                ));
            };
            let p = if m.is_absolute() {
                m.clone()
            } else {
                s.base_dir.join(m)
            };
            if !p.is_file() {
                return Err(c.err(
                    "cloud.mesh",
                    format!("mesh file {} not found", p.display()),
                    "check the path; it is relative to the scene file",
                ));
            }
            cl.mesh = Some(p);
        }
        _ => {
            if cl.mesh.is_some() {
                return Err(c.err(
                    "cloud.mesh",
                    format!("is given but cloud.shape = \"{shape}\""),
                    "set cloud.shape = \"mesh\" or remove cloud.mesh",
                ));
            }
        }
    }
    c.positive("cloud.scale", cl.scale, "use a positive scale, e.g. 1")?;
    c.finite3("cloud.offset", cl.offset)?;
    if let Some(sp) = &cl.sphere {
        c.finite3("cloud.sphere.center", sp.center)?;
        c.positive(
            "cloud.sphere.radius",
            sp.radius,
            "give a radius in metres, e.g. 500",
        )?;
        c.range_u(
            "cloud.sphere.subdivisions",
            sp.subdivisions,
            0,
            7,
            "use 5 (20 480 triangles)",
        )?;
    }
    if let Some(b) = &cl.box_ {
        c.finite3("cloud.box.min", b.min)?;
        c.finite3("cloud.box.max", b.max)?;
        if !(b.max - b.min).cmpgt(Vec3::ZERO).all() {
            return Err(c.err(
                "cloud.box.max",
                format!(
                    "must exceed cloud.box.min on every axis ({} vs {})",
                    b.max, b.min
                ),
                "give a box with positive size",
            ));
        }
    }
    if let Some(cu) = &cl.cumulus {
        c.positive("cloud.cumulus.radius", cu.radius, "e.g. 1000")?;
        if !cu.base.is_finite() {
            return Err(c.err("cloud.cumulus.base", "must be finite", "e.g. 1000"));
        }
        c.range_u("cloud.cumulus.spheres", cu.spheres, 0, 200, "e.g. 14")?;
        c.range_u("cloud.cumulus.cells", cu.cells, 2, 256, "e.g. 18")?;
        c.range_u(
            "cloud.cumulus.turrets",
            cu.turrets,
            0,
            3,
            "0 for the smooth shape, 2 or 3 for cauliflower turrets",
        )?;
    }
    if let Some(st) = &cl.stratocumulus {
        c.positive("cloud.stratocumulus.size", st.size, "e.g. 8000")?;
        if !st.base.is_finite() {
            return Err(c.err("cloud.stratocumulus.base", "must be finite", "e.g. 1000"));
        }
        c.positive("cloud.stratocumulus.thickness", st.thickness, "e.g. 300")?;
        c.non_negative("cloud.stratocumulus.amplitude", st.amplitude, "e.g. 150")?;
        c.positive(
            "cloud.stratocumulus.frequency",
            st.frequency,
            "e.g. 0.000667",
        )?;
        c.range_u("cloud.stratocumulus.octaves", st.octaves, 1, 12, "e.g. 4")?;
        c.range_u("cloud.stratocumulus.cells", st.cells, 1, 1000, "e.g. 180")?;
        if !st.evolution.is_finite() {
            return Err(c.err(
                "cloud.stratocumulus.evolution",
                "must be finite",
                "e.g. 0.01",
            ));
        }
    }
    // Matter.
    if cl.droplets.is_some() && cl.optics_table.is_some() {
        return Err(c.err(
            "cloud.optics_table",
            "is given together with [cloud.droplets]",
            "give either droplet parameters or an optics table",
        ));
    }
    if let Some(d) = &cl.droplets {
        c.range_f(
            "cloud.droplets.r_e_um",
            d.r_e_um,
            0.0,
            100.0,
            false,
            "cloud droplets: e.g. 6",
        )?;
        if d.r_e_um <= 0.0 {
            return Err(c.err("cloud.droplets.r_e_um", "must be > 0", "e.g. 6"));
        }
        c.positive("cloud.droplets.gamma", d.gamma, "e.g. 2")?;
        if !(d.n0 > 0.0 && d.n0.is_finite()) {
            return Err(c.err(
                "cloud.droplets.n0",
                format!("must be a finite number > 0, got {}", d.n0),
                "droplets per m³, e.g. 4e8",
            ));
        }
    }
    if let Some(t) = &cl.optics_table {
        let p = if t.is_absolute() {
            t.clone()
        } else {
            s.base_dir.join(t)
        };
        if !p.is_file() {
            return Err(c.err(
                "cloud.optics_table",
                format!("optics table {} not found", p.display()),
                "check the path; it is relative to the scene file",
            ));
        }
        cl.optics_table = Some(p);
    }
    c.range_f(
        "cloud.iso_level",
        cl.iso_level,
        0.0,
        1.0,
        true,
        "use e.g. 0.5",
    )?;
    let ht = &cl.hypertexture;
    c.positive("cloud.hypertexture.depth_m", ht.depth_m, "e.g. 100")?;
    c.positive(
        "cloud.hypertexture.frequency",
        ht.frequency,
        "cycles per metre, e.g. 0.01",
    )?;
    c.range_u("cloud.hypertexture.octaves", ht.octaves, 0, 12, "e.g. 4")?;
    c.non_negative("cloud.hypertexture.amplitude", ht.amplitude, "e.g. 1")?;
    c.positive("cloud.hypertexture.sharpness", ht.sharpness, "e.g. 6")?;
    c.finite3("cloud.hypertexture.wind", ht.wind)?;

    // Atmosphere and output.
    c.colour("atmosphere.beta_rayleigh", s.atmosphere.beta_rayleigh)?;
    c.colour("atmosphere.beta_mie", s.atmosphere.beta_mie)?;
    c.range_f(
        "atmosphere.g_mie",
        s.atmosphere.g_mie,
        -1.0,
        1.0,
        true,
        "e.g. 0.76",
    )?;
    c.positive("output.exposure", s.output.exposure, "e.g. 1")?;
    c.positive("output.key", s.output.key, "e.g. 0.18")?;
    if s.output.white.is_nan() || s.output.white <= 0.0 {
        return Err(c.err(
            "output.white",
            format!("must be > 0 (inf allowed), got {}", s.output.white),
            "e.g. inf",
        ));
    }

    // Render settings.
    let r = &s.render;
    c.range_u(
        "render.iterations",
        r.iterations,
        1,
        1000,
        "the paper uses 10",
    )?;
    if let Some(n) = r.diffuse_iterations {
        c.range_u(
            "render.diffuse_iterations",
            n,
            1,
            1000,
            "e.g. 3, or leave it out to search the sky and ground lights like the sun",
        )?;
    }
    if let Some(t) = r.shading_depth {
        if !(t.is_finite() && t > 0.0) {
            return Err(c.err(
                "render.shading_depth",
                format!("must be a finite optical depth > 0, got {t}"),
                "e.g. 1, or leave it out for the first point with ρ ≥ ρ0",
            ));
        }
    }
    c.range_u(
        "render.ms_stride",
        r.ms_stride,
        1,
        8,
        "1 searches every pixel (the paper's); e.g. 2",
    )?;
    if !(r.ms_tolerance > 0.0 && r.ms_tolerance <= 1.0) {
        return Err(c.err(
            "render.ms_tolerance",
            format!("must be in (0, 1], got {}", r.ms_tolerance),
            "e.g. 0.1",
        ));
    }
    c.positive("render.tolerance", r.tolerance, "e.g. 0.01")?;
    c.positive("render.sigma0_m", r.sigma0_m, "e.g. 1000")?;
    c.range_u("render.march_steps", r.march_steps, 1, 100_000, "e.g. 32")?;
    c.range_u(
        "render.lightmap_resolution",
        r.lightmap_resolution,
        1,
        16_384,
        "e.g. 512",
    )?;
    if let Some(n) = r.diffuse_lightmap_resolution {
        c.range_u(
            "render.diffuse_lightmap_resolution",
            n,
            1,
            16_384,
            "e.g. 256, or leave it out for the sun's render.lightmap_resolution",
        )?;
    }
    c.range_u(
        "render.distance_field_resolution",
        r.distance_field_resolution,
        8,
        4096,
        "e.g. 256 (the paper: 512)",
    )?;
    c.range_u("render.tile_size", r.tile_size, 1, 1024, "e.g. 16")?;
    if !s.time.is_finite() {
        return Err(c.err(
            "time",
            format!("must be finite, got {}", s.time),
            "seconds, e.g. 0",
        ));
    }

    // Memory, estimated before anything is allocated.
    if let Some(avail) = available_memory_bytes() {
        let need = estimated_memory_bytes(s);
        if need > avail / 10 * 9 {
            let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
            return Err(c.err(
                "render",
                format!(
                    "the image, light maps and distance field would need about {:.1} GiB; {:.1} GiB is available",
                    gib(need),
                    gib(avail)
                ),
                "lower camera.width/height, render.lightmap_resolution or render.distance_field_resolution",
            ));
        }
    }
    Ok(())
}
