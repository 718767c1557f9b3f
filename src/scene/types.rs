//! The scene description types (one TOML table each). Every field has a
//! default (listed in its doc and in `docs/scene-format.md`), so a scene file
//! names only what it changes.

use std::path::PathBuf;

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// serde adapters: glam vectors as TOML arrays `[x, y, z]`.
mod v3 {
    use glam::Vec3;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &Vec3, s: S) -> Result<S::Ok, S::Error> {
        serde::Serialize::serialize(&v.to_array(), s)
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec3, D::Error> {
        <[f32; 3]>::deserialize(d).map(Vec3::from_array)
    }
}

mod opt_v3 {
    use glam::Vec3;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &Option<Vec3>, s: S) -> Result<S::Ok, S::Error> {
        serde::Serialize::serialize(&v.map(|v| v.to_array()), s)
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec3>, D::Error> {
        <Option<[f32; 3]>>::deserialize(d).map(|o| o.map(Vec3::from_array))
    }
}

/// A complete scene. Load with [`Scene::load`](crate::scene::Scene::load).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    /// The pinhole camera.
    pub camera: Camera,
    /// The sun (a directional light).
    pub sun: Sun,
    /// The blue sky light from above (paper §8.1).
    pub sky: SkyLight,
    /// The brown ground light from below (paper §8.1).
    pub ground_light: GroundLight,
    /// An opaque ground plane, drawn before the cloud (off by default).
    pub ground: GroundPlane,
    /// The cloud: shape, droplets, iso-level, hypertexture.
    pub cloud: Cloud,
    /// Aerial perspective.
    pub atmosphere: Atmosphere,
    /// Exposure and tone mapping of the PNG.
    pub output: Output,
    /// Every knob that trades speed for accuracy.
    pub render: RenderSettings,
    /// Animation time, seconds (default 0). Animates the stratocumulus mesh
    /// and moves the hypertexture noise with its wind.
    pub time: f32,
    /// The scene file this came from (set by the loader; not a TOML key).
    #[serde(skip)]
    pub source: PathBuf,
    /// The directory relative paths are resolved against (set by the loader).
    #[serde(skip)]
    pub base_dir: PathBuf,
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            camera: Camera::default(),
            sun: Sun::default(),
            sky: SkyLight::default(),
            ground_light: GroundLight::default(),
            ground: GroundPlane::default(),
            cloud: Cloud::default(),
            atmosphere: Atmosphere::default(),
            output: Output::default(),
            render: RenderSettings::default(),
            time: 0.0,
            source: PathBuf::new(),
            base_dir: PathBuf::from("."),
        }
    }
}

/// `[camera]`: a pinhole camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Camera {
    /// Eye position, m. Default `[0, 1500, -5000]`.
    #[serde(with = "v3")]
    pub position: Vec3,
    /// Point looked at, m. Default `[0, 1700, 0]`.
    #[serde(with = "v3")]
    pub look_at: Vec3,
    /// Up vector (need not be unit or orthogonal to the view). Default `[0, 1, 0]`.
    #[serde(with = "v3")]
    pub up: Vec3,
    /// Vertical field of view, degrees, in (0, 180). Default 40.
    pub fov_deg: f32,
    /// Image width, pixels. Default 800.
    pub width: u32,
    /// Image height, pixels. Default 600.
    pub height: u32,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            position: Vec3::new(0.0, 1500.0, -5000.0),
            look_at: Vec3::new(0.0, 1700.0, 0.0),
            up: Vec3::Y,
            fov_deg: 40.0,
            width: 800,
            height: 600,
        }
    }
}

/// `[sun]`: a directional light. Give either `direction` or
/// `elevation_deg`/`azimuth_deg` (default: elevation 40°, azimuth 30°).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sun {
    /// Direction in which sunlight travels (from the sun into the scene).
    /// Default: none (use elevation/azimuth).
    #[serde(with = "opt_v3", skip_serializing_if = "Option::is_none")]
    pub direction: Option<Vec3>,
    /// Sun elevation above the horizon, degrees, in [−90, 90]. Default 40.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elevation_deg: Option<f32>,
    /// Sun azimuth, degrees, from +x toward +z. Default 30.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub azimuth_deg: Option<f32>,
    /// Irradiance on a plane perpendicular to the beam, linear RGB. Default `[1, 1, 1]`.
    #[serde(with = "v3")]
    pub irradiance: Vec3,
}

impl Default for Sun {
    fn default() -> Self {
        Sun {
            direction: None,
            elevation_deg: None,
            azimuth_deg: None,
            irradiance: Vec3::ONE,
        }
    }
}

impl Sun {
    /// Default elevation when neither `direction` nor `elevation_deg` is given.
    pub const DEFAULT_ELEVATION_DEG: f32 = 40.0;
    /// Default azimuth when neither `direction` nor `azimuth_deg` is given.
    pub const DEFAULT_AZIMUTH_DEG: f32 = 30.0;

    /// Unit vector toward the sun.
    pub fn to_sun(&self) -> Vec3 {
        match self.direction {
            Some(d) => -d.normalize(),
            None => {
                let e = self
                    .elevation_deg
                    .unwrap_or(Self::DEFAULT_ELEVATION_DEG)
                    .to_radians();
                let a = self
                    .azimuth_deg
                    .unwrap_or(Self::DEFAULT_AZIMUTH_DEG)
                    .to_radians();
                Vec3::new(e.cos() * a.cos(), e.sin(), e.cos() * a.sin()).normalize()
            }
        }
    }

    /// Unit direction in which sunlight propagates (`−to_sun`).
    pub fn propagation(&self) -> Vec3 {
        -self.to_sun()
    }
}

/// `[sky]`: the blue environment light from above (§8.1), treated like a
/// second sun along +y-down propagation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SkyLight {
    /// On/off. Default true. Off costs nothing.
    pub enabled: bool,
    /// Irradiance colour, linear RGB. Default `[0.12, 0.2, 0.35]`.
    #[serde(with = "v3")]
    pub color: Vec3,
}

impl Default for SkyLight {
    fn default() -> Self {
        SkyLight {
            enabled: true,
            color: Vec3::new(0.12, 0.2, 0.35),
        }
    }
}

/// `[ground_light]`: the brown light from below (§8.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundLight {
    /// On/off. Default true. Off costs nothing.
    pub enabled: bool,
    /// Irradiance colour, linear RGB. Default `[0.08, 0.06, 0.04]`.
    #[serde(with = "v3")]
    pub color: Vec3,
}

impl Default for GroundLight {
    fn default() -> Self {
        GroundLight {
            enabled: true,
            color: Vec3::new(0.08, 0.06, 0.04),
        }
    }
}

/// `[ground]`: an opaque horizontal ground plane y = `height`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundPlane {
    /// On/off. Default false.
    pub enabled: bool,
    /// Height of the plane, m. Default 0.
    pub height: f32,
    /// Lambertian albedo, linear RGB in [0, 1]. Default `[0.3, 0.25, 0.2]`.
    #[serde(with = "v3")]
    pub albedo: Vec3,
}

impl Default for GroundPlane {
    fn default() -> Self {
        GroundPlane {
            enabled: false,
            height: 0.0,
            albedo: Vec3::new(0.3, 0.25, 0.2),
        }
    }
}

/// Which shape the cloud has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// A mesh file (`cloud.mesh`).
    Mesh,
    /// An icosphere (`[cloud.sphere]`).
    Sphere,
    /// A closed box, e.g. a wide slab (`[cloud.box]`).
    Box,
    /// A procedural cumulus (`[cloud.cumulus]`).
    Cumulus,
    /// A procedural, animated stratocumulus layer (`[cloud.stratocumulus]`).
    Stratocumulus,
}

/// `[cloud]`: the cloud's shape and matter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Cloud {
    /// Shape kind. Default `"cumulus"`.
    pub shape: Shape,
    /// Wavefront OBJ file for `shape = "mesh"`, relative to the scene file.
    /// After loading this holds the resolved path.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mesh: Option<PathBuf>,
    /// Uniform scale applied to the shape (after generation/loading). Default 1.
    pub scale: f32,
    /// Translation applied after `scale`, m. Default `[0, 0, 0]`.
    #[serde(with = "v3")]
    pub offset: Vec3,
    /// Parameters of `shape = "sphere"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sphere: Option<SphereShape>,
    /// Parameters of `shape = "box"`.
    #[serde(rename = "box", skip_serializing_if = "Option::is_none")]
    pub box_: Option<BoxShape>,
    /// Parameters of `shape = "cumulus"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cumulus: Option<CumulusShape>,
    /// Parameters of `shape = "stratocumulus"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stratocumulus: Option<StratocumulusShape>,
    /// Droplet size distribution. Default r_e = 6 µm, γ = 2, N0 = 4·10⁸ m⁻³.
    /// Exclusive with `optics_table`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub droplets: Option<Droplets>,
    /// A precomputed optics table file instead of `droplets` (relative to the
    /// scene file; resolved after loading). Default none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optics_table: Option<PathBuf>,
    /// Iso-level ρ0 of the cloud surface (§6.1), in (0, 1). Default 0.5.
    pub iso_level: f32,
    /// The hypertexture layer (§8). Default off.
    pub hypertexture: Hypertexture,
}

impl Default for Cloud {
    fn default() -> Self {
        Cloud {
            shape: Shape::Cumulus,
            mesh: None,
            scale: 1.0,
            offset: Vec3::ZERO,
            sphere: None,
            box_: None,
            cumulus: None,
            stratocumulus: None,
            droplets: None,
            optics_table: None,
            iso_level: 0.5,
            hypertexture: Hypertexture::default(),
        }
    }
}

impl Cloud {
    /// The droplet parameters in effect (the defaults when none are given).
    pub fn droplets(&self) -> Droplets {
        self.droplets.clone().unwrap_or_default()
    }
}

/// `[cloud.sphere]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SphereShape {
    /// Centre, m. Default `[0, 1500, 0]`.
    #[serde(with = "v3")]
    pub center: Vec3,
    /// Radius, m. Default 500.
    pub radius: f32,
    /// Icosphere subdivision levels (20·4ⁿ triangles), 0..=7. Default 5 (20 480).
    pub subdivisions: u32,
}

impl Default for SphereShape {
    fn default() -> Self {
        SphereShape {
            center: Vec3::new(0.0, 1500.0, 0.0),
            radius: 500.0,
            subdivisions: 5,
        }
    }
}

/// `[cloud.box]`: a closed axis-aligned box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoxShape {
    /// Minimum corner, m. Default `[-50000, 1000, -50000]`.
    #[serde(with = "v3")]
    pub min: Vec3,
    /// Maximum corner, m. Default `[50000, 1500, 50000]` (a 500 m slab).
    #[serde(with = "v3")]
    pub max: Vec3,
}

impl Default for BoxShape {
    fn default() -> Self {
        BoxShape {
            min: Vec3::new(-50_000.0, 1000.0, -50_000.0),
            max: Vec3::new(50_000.0, 1500.0, 50_000.0),
        }
    }
}

/// `[cloud.cumulus]`: see [`crate::geometry::generate::CumulusParams`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CumulusShape {
    /// Overall radius, m. Default 1000.
    pub radius: f32,
    /// Height of the flat base, m. Default 1000.
    pub base: f32,
    /// Satellite spheres, 0..=200. Default 14.
    pub spheres: u32,
    /// Marching-tetrahedra cells along the largest axis, 2..=256. Default 18 (≈ 5 000 triangles).
    pub cells: u32,
    /// Seed. Default 1.
    pub seed: u64,
    /// Levels of cauliflower turrets on the upper surface, 0..=3. Default 0
    /// (the smooth union of spheres alone).
    pub turrets: u32,
}

impl Default for CumulusShape {
    fn default() -> Self {
        let p = crate::geometry::generate::CumulusParams::default();
        CumulusShape {
            radius: p.radius,
            base: p.base,
            spheres: p.spheres,
            cells: p.cells,
            seed: p.seed,
            turrets: p.turrets,
        }
    }
}

/// `[cloud.stratocumulus]`: see [`crate::geometry::generate::StratocumulusParams`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StratocumulusShape {
    /// Side of the square layer, m. Default 8000.
    pub size: f32,
    /// Mean bottom height, m. Default 1000.
    pub base: f32,
    /// Mean thickness, m. Default 300.
    pub thickness: f32,
    /// Top displacement amplitude, m (bottom: half). Default 150.
    pub amplitude: f32,
    /// Noise frequency, cycles per metre. Default 1/1500.
    pub frequency: f32,
    /// fBm octaves, 1..=12. Default 4.
    pub octaves: u32,
    /// Grid cells per side (4n² + 8n triangles), 1..=1000. Default 180 (131 040 triangles).
    pub cells: u32,
    /// Seed. Default 1.
    pub seed: u64,
    /// Animation rate, noise lattice units per second of `time`. Default 0.01.
    pub evolution: f32,
}

impl Default for StratocumulusShape {
    fn default() -> Self {
        let p = crate::geometry::generate::StratocumulusParams::default();
        StratocumulusShape {
            size: p.size,
            base: p.base,
            thickness: p.thickness,
            amplitude: p.amplitude,
            frequency: p.frequency,
            octaves: p.octaves,
            cells: p.cells,
            seed: p.seed,
            evolution: p.evolution,
        }
    }
}

/// `[cloud.droplets]`: the modified-Gamma droplet size distribution (eq. 3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Droplets {
    /// Effective radius r_e = (γ + 2) r_n, µm, in (0, 100]. Default 6.
    pub r_e_um: f32,
    /// Width parameter γ > 0. Default 2.
    pub gamma: f32,
    /// Total droplet density N0, m⁻³, > 0. Default 4·10⁸.
    pub n0: f64,
}

impl Default for Droplets {
    fn default() -> Self {
        Droplets {
            r_e_um: 6.0,
            gamma: 2.0,
            n0: 4.0e8,
        }
    }
}

impl Droplets {
    /// Extinction of the homogeneous core, κ = N0 π r_e² (eq. 4), m⁻¹
    /// (0.0452 m⁻¹ for the defaults: a 22 m mean free path).
    pub fn extinction(&self) -> f32 {
        let r = self.r_e_um as f64 * 1e-6;
        (self.n0 * std::f64::consts::PI * r * r) as f32
    }

    /// The modified-Gamma distribution (eq. 3) these parameters describe.
    pub fn dsd(&self) -> crate::optics::Dsd {
        crate::optics::Dsd::ModifiedGamma {
            re_um: self.r_e_um as f64,
            gamma: self.gamma as f64,
            n0_per_m3: self.n0,
        }
    }

    /// Untruncated water-cloud Mie optics of these droplets at the renderer's
    /// R, G, B wavelengths (650, 550, 450 nm): what the renderer's
    /// single-scattering texture and the reference tracer's media are built
    /// from (one definition, so the two cannot drift apart).
    pub fn rgb_optics(&self) -> crate::Result<Vec<crate::optics::PolyOptics>> {
        crate::optics::poly::water_cloud_spectrum(
            &self.dsd(),
            &crate::optics::poly::DEFAULT_RGB_NM,
            0.0,
            &crate::optics::Settings::default(),
            &crate::progress::Progress::hidden(),
        )
    }
}

/// `[cloud.hypertexture]`: procedural density in a layer of depth `depth_m`
/// under the surface (§8). Formula in `docs/geometry.md`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Hypertexture {
    /// On/off. Default false (off costs nothing: no distance field, no noise).
    pub enabled: bool,
    /// Layer depth h, m, > 0. Default 100.
    pub depth_m: f32,
    /// Noise frequency, cycles per metre, > 0. Default 0.01 (100 m features).
    pub frequency: f32,
    /// fBm octaves, 0..=12. Default 4.
    pub octaves: u32,
    /// Noise amplitude a ≥ 0 (in units of the layer depth). Default 1.
    pub amplitude: f32,
    /// Noise seed. Default 1.
    pub seed: u64,
    /// Sigmoid sharpness k > 0 (k → 0: linear ramp; large k: a step). Default 6.
    pub sharpness: f32,
    /// Wind, m/s: the noise moves by `wind · time`. Default `[0, 0, 0]`.
    #[serde(with = "v3")]
    pub wind: Vec3,
}

impl Default for Hypertexture {
    fn default() -> Self {
        Hypertexture {
            enabled: false,
            depth_m: 100.0,
            frequency: 0.01,
            octaves: 4,
            amplitude: 1.0,
            seed: 1,
            sharpness: 6.0,
            wind: Vec3::ZERO,
        }
    }
}

/// `[atmosphere]`: Hoffman–Preetham aerial perspective coefficients.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Atmosphere {
    /// On/off. Default true.
    pub aerial_perspective: bool,
    /// Rayleigh scattering β_R, m⁻¹, RGB. Default `[5.8e-6, 13.5e-6, 33.1e-6]`.
    #[serde(with = "v3")]
    pub beta_rayleigh: Vec3,
    /// Mie (haze) scattering β_M, m⁻¹, RGB. Default `[2e-6, 2e-6, 2e-6]`.
    #[serde(with = "v3")]
    pub beta_mie: Vec3,
    /// Haze Henyey–Greenstein asymmetry, in (−1, 1). Default 0.76.
    pub g_mie: f32,
}

impl Default for Atmosphere {
    fn default() -> Self {
        Atmosphere {
            aerial_perspective: true,
            beta_rayleigh: Vec3::new(5.8e-6, 13.5e-6, 33.1e-6),
            beta_mie: Vec3::splat(2e-6),
            g_mie: 0.76,
        }
    }
}

/// Tone-mapping operator of the PNG (the EXR stays linear).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ToneMap {
    /// Reinhard et al. 2002 global operator (the simplified Goodnight et al. of §8.1).
    Reinhard,
    /// Exposure then clamp to [0, 1].
    None,
}

/// `[output]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Output {
    /// Exposure multiplier > 0. Default 1.
    pub exposure: f32,
    /// `"reinhard"` or `"none"`. Default `"reinhard"`.
    pub tone_map: ToneMap,
    /// Reinhard key value > 0. Default 0.18.
    pub key: f32,
    /// Reinhard white point > 0 (`inf`: no burn-out). Default `inf`.
    pub white: f32,
}

impl Default for Output {
    fn default() -> Self {
        Output {
            exposure: 1.0,
            tone_map: ToneMap::Reinhard,
            key: 0.18,
            white: f32::INFINITY,
        }
    }
}

/// Source of the canonical transport function.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Transport {
    /// Interpolated Monte-Carlo tables (exact to the table resolution).
    Table,
    /// The compact analytic fit of §5.2 (faster, less accurate).
    Fit,
}

/// How the collector search's tangent slab treats a shading point p that lies
/// deeper below the lit face than the slab is thick (`render.slab_depth`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SlabDepth {
    /// `d = clamp(d_N, 0, t_N)`: p on the slab's far face (paper §5.1: viewpoints
    /// outside the slab have d = 0 or d = t). The default.
    Clamp,
    /// `t = max(t_N, d_N)`: the slab is extended to contain p (closer to the
    /// reference on the cumulus's lower silhouette; docs/validation.md).
    Extend,
}

/// What the `single` term (order 1) is (`render.order1`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Order1 {
    /// Order 1 of the 5°-truncated medium the transport tables describe
    /// (the full Mie phase outside the forward cone, the exponent scaled by
    /// 1 − f per channel), plus the physical medium's single scattering
    /// inside the cone above the cone-edge value: with the groups (orders
    /// ≥ 2 of the same truncated medium) every scattering order is counted
    /// once. The default.
    Truncated,
    /// The paper's eq. 1: order 1 of the physical medium (full Mie, full κ);
    /// light that is truncated order 1 but physical order ≥ 2 is missing.
    Paper,
}

/// Which lights get the `single` term (`render.order1_lights`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Order1Lights {
    /// The sun only (paper §8.1: the sky and ground lights run the
    /// multiple-scattering algorithm only; their order 1 is in no layer).
    /// The default: their order 1 is a small part of the image (0.3 % of
    /// the cumulus's scattered light) for a third of the kernel's time.
    Sun,
    /// The sun, the sky and the ground light: each directional light is
    /// single-scattered along the view ray through its own light maps, as
    /// the reference tracer counts it.
    All,
}

/// How the `single` term attenuates the light on its way in
/// (`render.order1_attenuation`); it matters only with a Hypertexture.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Order1Attenuation {
    /// `e^{−κ l}`, l the distance below the light maps' ρ0 surface (the
    /// paper's eq. 1 with l from the depth map): full density from the
    /// Hypertexture's iso-surface on, none above it. The default.
    Surface,
    /// `e^{−τ}`, τ the optical depth through the Hypertexture's density
    /// along the light ray, from an optical-depth map per single-scattered
    /// light (`docs/algorithm.md` §6.2–6.3).
    Density,
}

/// What the collector's tangent slab stands for (`render.model`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// The paper's: the cloud at each collector is a laterally infinite
    /// slab. The default.
    Paper,
    /// The slab's transport times the fraction of the collector (an
    /// isotropic Gaussian of the group's RMS radius σ around c) that falls
    /// on the cloud as the light sees it: the light that would have
    /// entered beyond the cloud's edge is not there
    /// (`docs/algorithm.md`, *The finite-extent model*).
    Finite,
}

/// The collector search's iteration (`render.search`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SearchScheme {
    /// The paper's plain fixed-point iteration (§6.1, figure 9): the next
    /// collector is the canonical function's, the step clamped to σ; the
    /// search stops when the light ray at the collector holds no cloud.
    /// The default.
    Paper,
    /// The same fixed point, found by Anderson(1) acceleration of the
    /// collector map with the paper's step clamp as a trust region, and a
    /// halved step back toward the last accepted collector where the new
    /// one is off the cloud or unlit (`docs/algorithm.md`, *Collector
    /// search*). Same iteration cap, same convergence test.
    Anderson,
}

/// `[render]`: every setting that trades speed for accuracy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSettings {
    /// Collector-search iterations per order group (§6.1), 1..=1000. Default 10 (§9).
    pub iterations: u32,
    /// Collector-search iterations per order group of the sky and ground
    /// lights (§8.1's two diffuse lights), 1..=1000. Default: `iterations`
    /// (the paper's: every light searched alike).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diffuse_iterations: Option<u32>,
    /// The eye optical depth into a cloud segment at which the shading point
    /// p stops being searched for if ρ has not reached ρ0 before (> 0;
    /// docs/algorithm.md, §6.1 The shading point). Left out: no cap, p is
    /// the first point with ρ ≥ ρ0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shading_depth: Option<f32>,
    /// Collector convergence tolerance: stop when ‖c_i − c_{i−1}‖ < tolerance · σ_i. Default 0.01.
    pub tolerance: f32,
    /// Initial collector size σ0, m, > 0. Default 1000.
    pub sigma0_m: f32,
    /// Samples along the view ray for opacity and single scattering (§6.2–6.3), 1..=100000. Default 32.
    pub march_steps: u32,
    /// Light-view map resolution (Zmin, Zmax, N; §7), 1..=16384. Default 512.
    pub lightmap_resolution: u32,
    /// Light-view map resolution of the sky and ground lights (§8.1's two
    /// diffuse lights), 1..=16384. Default: `lightmap_resolution` (the
    /// paper's: every light's maps alike).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diffuse_lightmap_resolution: Option<u32>,
    /// Distance-field texels along the cloud's longest axis (§8), 8..=4096. Default 256
    /// (the paper used 512³).
    pub distance_field_resolution: u32,
    /// `"table"` or `"fit"`. Default `"table"`.
    pub transport: Transport,
    /// Multiple scattering by the 8 order groups on/off. Default true.
    pub groups: bool,
    /// Single scattering on/off. Default true.
    pub single_scattering: bool,
    /// Render tile size, pixels, 1..=1024. Default 16.
    pub tile_size: u32,
    /// `"clamp"` (the paper's d = t for p beyond the slab) or `"extend"`
    /// (t = max(t_N, d_N)). Default `"clamp"`.
    pub slab_depth: SlabDepth,
    /// `"truncated"` (order 1 of the tables' truncated medium, plus the
    /// forward cone; every order counted once) or `"paper"` (eq. 1).
    /// Default `"truncated"`.
    pub order1: Order1,
    /// `"sun"` (paper §8.1: only the sun is single-scattered) or `"all"`
    /// (the sun, sky and ground lights). Default `"sun"`.
    pub order1_lights: Order1Lights,
    /// `"surface"` (κ × the depth below the ρ0 surface, the paper's) or
    /// `"density"` (the optical depth through the Hypertexture's density).
    /// Default `"surface"`.
    pub order1_attenuation: Order1Attenuation,
    /// `"paper"` (the plain fixed-point iteration) or `"anderson"`
    /// (Anderson-accelerated, with a trust region and backtracking).
    /// Default `"paper"`.
    pub search: SearchScheme,
    /// `"paper"` (the infinite tangent slab) or `"finite"` (each group's
    /// transport times the share of its collector on the cloud).
    /// Default `"paper"`.
    pub model: Model,
    /// The multiple scattering's pixel stride, 1..=8: `1` (every pixel
    /// searched, the paper's) or `S` (the collector searches run on every
    /// S-th pixel in x and y; a pixel between four such pixels whose
    /// transports agree to `ms_tolerance` interpolates theirs, the others
    /// search). Default 1.
    #[serde(skip_serializing_if = "is_one")]
    pub ms_stride: u32,
    /// With `ms_stride > 1`: the agreement a pixel's corner transports need
    /// for it to interpolate, per group `max − min ≤ ms_tolerance · max`,
    /// in (0, 1]. Default 0.1.
    #[serde(skip_serializing_if = "is_default_ms_tolerance")]
    pub ms_tolerance: f32,
}

/// The default of `render.ms_tolerance`.
pub const DEFAULT_MS_TOLERANCE: f32 = 0.1;

fn is_one(v: &u32) -> bool {
    *v == 1
}

fn is_default_ms_tolerance(v: &f32) -> bool {
    *v == DEFAULT_MS_TOLERANCE
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            iterations: 10,
            diffuse_iterations: None,
            shading_depth: None,
            tolerance: 0.01,
            sigma0_m: 1000.0,
            march_steps: 32,
            lightmap_resolution: 512,
            diffuse_lightmap_resolution: None,
            distance_field_resolution: 256,
            transport: Transport::Table,
            groups: true,
            single_scattering: true,
            tile_size: 16,
            slab_depth: SlabDepth::Clamp,
            order1: Order1::Truncated,
            order1_lights: Order1Lights::Sun,
            order1_attenuation: Order1Attenuation::Surface,
            search: SearchScheme::Paper,
            model: Model::Paper,
            ms_stride: 1,
            ms_tolerance: DEFAULT_MS_TOLERANCE,
        }
    }
}
