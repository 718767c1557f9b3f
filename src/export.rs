//! Export of every table the per-pixel kernel reads, for GPU ports
//! (`cloudref export-tables -o DIR`): the compact fit's tables
//! ([`FitModel`]), the single-scattering RGB Mie phase texture
//! ([`RgbPhaseLut`]) and, on request, the raw 5D Monte-Carlo tables
//! ([`TransportTable`]), each as one f32 OpenEXR image, plus `manifest.json`
//! describing shapes, axes, the sampling rule and the formulas.
//!
//! # Layout of `DIR`
//! ```text
//! manifest.json                 names, shapes, axes, rules, formulas, checksums
//! fit/<TABLE>.exr               one image per fit table (A B1 C D X B2 P E..M N sigma,
//!                               plus C2 O_v S_v for the extended form);
//!                               one channel per order group, named by the group ("1", "2", "3-4", ...);
//!                               x = the fast axis, y = the slow axis (row 0 first)
//! phase_lut.exr                 N×1, channels R G B: p(θ_i) sr⁻¹, θ_i = π((i + 0.5)/N)²
//! raw/transport.exr             (--raw) n_φV × (n_ψ·n_φL·n_d·n_t); one layer per group
//!                               (layer "3-4", channels T cx cz sigma); row = ((t·n_d + d)·n_φL + φL)·n_ψ + ψ
//! ```
//! Every image is f32, lossless (ZIPS), so its samples are the in-memory
//! bits; each carries its own axes in the EXR header (the `cloudref` text
//! attribute, JSON: `table`, `axes`, `shape`). Files are written atomically.
//!
//! The readers here ([`read_fit`], [`read_phase_lut`], [`read_raw_table`])
//! rebuild the models from the EXR files and the manifest only; a test
//! checks their lookups are bit-identical to the in-memory models.

use crate::film::Film;
use crate::film::{read_exr, write_exr};
use crate::optics::lut::RgbPhaseLut;
use crate::transport::fit::{FitAxes, Form, GroupFit, Interp};
use crate::transport::table::fnv1a64;
use crate::transport::{FitModel, Grid, TableAxis, TransportTable, N_GROUPS, ORDER_GROUPS};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Version of the export layout written in the manifest.
pub const EXPORT_VERSION: u32 = 1;

/// The texture sampling rule shared by every table (fit and raw).
pub const SAMPLING_RULE: &str = "Each axis of n samples over [lo, hi] (in its coordinate): \
f = clamp((x - lo)/(hi - lo)*(n - 1), 0, n - 1); i0 = min(floor(f), n - 2); w = f - i0 \
(texel centres on the samples, clamp-to-edge: normalised texture coordinate (f + 0.5)/n). \
1D: (1 - w)*v[i0] + w*v[i0+1]. 2D v[j][i] (second axis slow, image row j): \
(1 - wj)*((1 - wi)*v[j][i0] + wi*v[j][i0+1]) + wj*((1 - wi)*v[j+1][i0] + wi*v[j+1][i0+1]), in that order, f32. \
Raw 5D table: sum over the 32 corners (bit a of the corner index = upper sample of axis a, \
axes in the order phi_v, psi_v, phi_l, d, t) of prod_a (w_a or 1 - w_a) * value, accumulated in corner order, f32. \
Blend in the shader: hardware filtering has 8-bit weights.";

/// The exact formulas of the fit ("paper" form, "params" rule) and their
/// variable names; [`fit_formulas`] gives those of any fit.
pub const FIT_FORMULAS: [(&str, &str); 7] = [
    ("inputs", "clamp mu_v to [-1,1], mu_l to [0,1], psi_v = atan2(sin psi_v, cos psi_v), t to t_range, d to [0,t]; NaN: mu = 1, psi = 0, t = t_min, d = 0. phi_v = acos(mu_v), phi_l = acos(mu_l), coordinate of t: ln t"),
    ("theta", "theta = acos(clamp(-(mu_l*mu_v + sqrt(1-mu_l^2)*sqrt(1-mu_v^2)*cos psi_v), -1, 1))  (scattering angle, cos theta = 1 forward)"),
    ("T", "T = P(theta)*A*X*mu_l * ln(d + D)/ln(B + D) * exp(-(d - B)^2/(2 C^2)); A,B1,C,D of (phi_v, ln t); X,B2 of (phi_l, ln t); B = B1 - B2. Guards: A, X, P >= 0; D >= 1; ln(max(B + D, 1.001)); 2C^2 >= 1e-6; non-finite T -> 0; T >= 0"),
    ("cx", "cx = F*sin(psi_v)*sin(G*phi_l)*ln(1 + E*d) + H*sin(psi_v)*sin(phi_l); E..M of phi_v; E >= 0; ln(1 + x) as ln_1p"),
    ("cz", "cz = (I + J*(cos(psi_v)*sin(K*phi_l) + L*phi_l))*ln(1 + E*d) + M + N*cos(psi_v); N of (phi_v, phi_l)"),
    ("sigma", "sigma = max(0, O + Q*t*ln(1 + max(R,0)*d) + S*ln(1 + max(Tsigma,0)*t)); sigma image: x = 0..4 is O, Q, R, S, Tsigma"),
    ("units", "d, t, cx, cz, sigma in optical depths of the physical medium (metres = value / extinction); T in sr^-1 per unit sun irradiance"),
];

/// The "nodes" between-node rule ([`Interp::Nodes`]), as the manifest states it.
pub const NODES_RULE: &str = "interp = nodes: A, B1, C, D are NOT filtered. With (iv, wv) the phi_v texel \
position and (it, wt) the ln t one (the sampling rule), for each of the 4 nodes (jv, jt) in {iv, iv+1} x {it, it+1}: \
t_k = t_nodes[jt] (listed in the manifest), d_k = min((d/t)*t_k, t_k), X_k, B2_k (and C2_k) = 1D lerp along phi_l \
of row jt of X, B2 (C2); prof_k = A*X_k*ln(d_k + D)/ln(B + D)*exp(-(d_k - B)^2/(2 C^2)) with A, B1, C, D of node \
(jv, jt), B = B1 - B2_k, C = C*C2_k (extended form), guards as in T; \
profile = (1 - wt)*((1 - wv)*prof(iv,it) + wv*prof(iv+1,it)) + wt*((1 - wv)*prof(iv,it+1) + wv*prof(iv+1,it+1)); \
T = P(theta)*mu_l*profile, non-finite -> 0, T >= 0. interp = params: the parameters are filtered (sampling rule) \
and the formula T is evaluated once.";

/// The formulas of `fit` (its form and between-node rule).
pub fn fit_formulas(fit: &FitModel) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = FIT_FORMULAS
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    if fit.form() == Form::Extended {
        v.push((
            "extended".into(),
            "form = extended: C is replaced by C*C2 with C2 of (phi_l, ln t) (bilinear); \
sigma = max(0, (O + O_v) + Q*t*ln(1 + max(R,0)*d) + (S + S_v)*ln(1 + max(Tsigma,0)*t)) with O_v, S_v of phi_v \
(1D); the stored constants O and S are 0"
                .into(),
        ));
    }
    if fit.form() == Form::Tapered {
        v.push((
            "tapered".into(),
            "form = tapered: T's depth profile (at each node, for the nodes rule; with Y interpolated \
bilinearly on (phi_v, ln t) for the params rule) is multiplied by exp(Y*ln(max(1 - d/t, 1e-12))) when Y > 0 \
(1 otherwise), Y of (phi_v, ln t)"
                .into(),
        ));
    }
    v.push(("interp".into(), NODES_RULE.into()));
    v
}

/// One exported image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TableEntry {
    /// Table name (`A`, `phase_lut`, `transport`, ...).
    pub name: String,
    /// File, relative to the export directory.
    pub file: String,
    /// Image shape [height, width] = [slow axis, fast axis].
    pub shape: [usize; 2],
    /// Axis names, slow first (`["t", "phi_v"]`); `"index"` for a list of constants.
    pub axes: Vec<String>,
    /// Channels (group labels, or R G B, or T cx cz sigma per group layer).
    pub channels: Vec<String>,
}

/// The fit part of the manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitManifest {
    /// Form name ("paper", "extended" or "tapered").
    pub form: String,
    /// Between-node rule of A, B1, C, D ("params" or "nodes"); absent in
    /// version-1 manifests (then "params").
    #[serde(default)]
    pub interp: Interp,
    /// Where the fit came from (file name and FNV-1a-64 of its bytes).
    pub source: String,
    /// Slab thickness domain [t_min, t_max] (optical depths).
    pub t_range: [f64; 2],
    /// The axes (name, coordinate, lo, hi, n).
    pub axes: FitAxes,
    /// Formulas and variable names.
    pub formulas: Vec<(String, String)>,
    /// t at the nodes of the t axis (f32), read by the "nodes" rule.
    #[serde(default)]
    pub t_nodes: Vec<f32>,
    /// One entry per table.
    pub tables: Vec<TableEntry>,
}

/// The phase-texture part of the manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseManifest {
    /// The image.
    pub table: TableEntry,
    /// Wavelengths of R, G, B (nm).
    pub wavelengths_nm: [f64; 3],
    /// Coordinate and lookup rule.
    pub rule: String,
    /// Where it came from (scene droplets).
    pub source: String,
}

/// The raw-table part of the manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RawManifest {
    /// The image (one layer per group).
    pub table: TableEntry,
    /// The table's grid (axis sizes and ranges).
    pub grid: Grid,
    /// The five axes (phi_v, psi_v, phi_l, d, t) with their coordinates.
    pub axes: Vec<TableAxis>,
    /// Phase id and truncation of the simulated medium.
    pub phase_id: String,
    /// Truncated fraction f of the phase function.
    pub truncation: f64,
    /// Lookup conventions (ψ_V mirror, d coordinate).
    pub rule: String,
    /// Source file and FNV-1a-64 of its bytes.
    pub source: String,
}

/// `manifest.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Layout version ([`EXPORT_VERSION`]).
    pub version: u32,
    /// Writer (crate version).
    pub generator: String,
    /// Order groups, in channel order.
    pub groups: Vec<String>,
    /// The sampling rule of every table.
    pub sampling_rule: String,
    /// The compact fit.
    pub fit: FitManifest,
    /// The single-scattering phase texture.
    pub phase_lut: PhaseManifest,
    /// The raw tables (with `--raw`).
    pub raw: Option<RawManifest>,
}

/// What to export, with a description of each source for the manifest.
pub struct ExportSources<'a> {
    /// The compact fit.
    pub fit: &'a FitModel,
    /// Its source (e.g. `data/transport-fit.ctf fnv1a64=...`).
    pub fit_source: String,
    /// The phase texture.
    pub phase: &'a RgbPhaseLut,
    /// Its source (scene name).
    pub phase_source: String,
    /// The raw table and its source, if exported.
    pub raw: Option<(&'a TransportTable, String)>,
}

/// `"<path> fnv1a64=<hex>"` of a file's bytes (the checksum the manifest records).
pub fn describe_file(path: &Path) -> Result<String> {
    let b = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(describe_bytes(path, &b))
}

/// `"<name> fnv1a64=<hex>"` of bytes already read (e.g. embedded data, named
/// `<embedded data/transport-fit.ctf>`).
pub fn describe_bytes(name: &Path, b: &[u8]) -> String {
    format!("{} fnv1a64={:016x}", name.display(), fnv1a64(b))
}

/// One image layer to write: name, channel names, one plane per channel.
type LayerPlanes<'a> = (&'a str, Vec<&'a str>, Vec<&'a [f32]>);

fn write_image(
    dir: &Path,
    file: &str,
    (w, h): (usize, usize),
    layers: &[LayerPlanes],
    meta: serde_json::Value,
) -> Result<()> {
    let path = dir.join(file);
    if let Some(p) = path.parent() {
        std::fs::create_dir_all(p).map_err(|e| Error::io(p, e))?;
    }
    let mut film = Film::new(w, h)?;
    for (name, chans, planes) in layers {
        let id = film.add_layer(name, chans)?;
        let l = film.layer_mut(id);
        for (c, p) in planes.iter().enumerate() {
            l.plane_mut(c).copy_from_slice(p);
        }
    }
    film.set_attribute("export", &meta.to_string());
    write_exr(&path, &film)
}

fn fit_shape(axes: &FitAxes, name: &str) -> ([usize; 2], Vec<String>) {
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect();
    match name {
        "A" | "B1" | "C" | "D" | "Y" => ([axes.t.n, axes.phi_v.n], s(&["t", "phi_v"])),
        "X" | "B2" | "C2" => ([axes.t.n, axes.phi_l.n], s(&["t", "phi_l"])),
        "P" => ([1, axes.theta.n], s(&["theta"])),
        "N" => ([axes.phi_l.n, axes.phi_v.n], s(&["phi_l", "phi_v"])),
        "sigma" => ([1, 5], s(&["index"])),
        _ => ([1, axes.phi_v.n], s(&["phi_v"])),
    }
}

/// Writes every table into `dir` (created if needed) and returns the manifest
/// (also written as `dir/manifest.json`).
pub fn export_tables(dir: &Path, src: &ExportSources) -> Result<Manifest> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let groups: Vec<String> = ORDER_GROUPS.iter().map(|s| s.to_string()).collect();
    let gl: Vec<&str> = ORDER_GROUPS.to_vec();
    let fit = src.fit;
    let names: Vec<&'static str> = fit.groups()[0].tables().iter().map(|t| t.0).collect();
    let mut tables = Vec::new();
    for (k, name) in names.iter().enumerate() {
        let (shape, axes) = fit_shape(fit.axes(), name);
        let file = format!("fit/{name}.exr");
        let planes: Vec<&[f32]> = fit.groups().iter().map(|g| g.tables()[k].1).collect();
        for p in &planes {
            if p.len() != shape[0] * shape[1] {
                return Err(Error::arg(
                    "fit model",
                    format!("table {name} has {} values, need {shape:?}", p.len()),
                    "refit it with `cloudref fit`",
                ));
            }
        }
        let meta = serde_json::json!({"table": name, "axes": axes, "shape": shape,
            "fit_axes": fit.axes(), "channels": "order groups"});
        write_image(
            dir,
            &file,
            (shape[1], shape[0]),
            &[("", gl.clone(), planes)],
            meta,
        )?;
        tables.push(TableEntry {
            name: name.to_string(),
            file,
            shape,
            axes,
            channels: groups.clone(),
        });
    }
    // phase texture
    let n = src.phase.texels.len();
    let planes: Vec<Vec<f32>> = (0..3)
        .map(|c| src.phase.texels.iter().map(|t| t[c]).collect())
        .collect();
    let rule = "theta_i = pi*((i + 0.5)/N)^2 (coordinate u = sqrt(theta/pi)); lookup in f32: \
u = sqrt(theta/pi); s = u*N - 0.5; i0 = floor(s); f = s - i0; a = T[clamp(i0,0,N-1)]; \
b = T[clamp(i0+1,0,N-1)]; p = a + f*(b - a). theta = acos(clamp(cos_theta,-1,1)); \
single scattering uses the full (untruncated) Mie phase function.";
    let phase_table = TableEntry {
        name: "phase_lut".into(),
        file: "phase_lut.exr".into(),
        shape: [1, n],
        axes: vec!["u = sqrt(theta/pi)".into()],
        channels: vec!["R".into(), "G".into(), "B".into()],
    };
    write_image(
        dir,
        "phase_lut.exr",
        (n, 1),
        &[(
            "",
            vec!["R", "G", "B"],
            planes.iter().map(|p| p.as_slice()).collect(),
        )],
        serde_json::json!({"table": "phase_lut", "axes": ["u = sqrt(theta/pi)"], "shape": [1, n],
            "wavelengths_nm": src.phase.wavelengths_nm, "rule": rule}),
    )?;
    // raw tables
    let raw = match &src.raw {
        None => None,
        Some((t, source)) => Some(export_raw(dir, t, source)?),
    };
    let m = Manifest {
        version: EXPORT_VERSION,
        generator: concat!("cloudref ", env!("CARGO_PKG_VERSION")).into(),
        groups,
        sampling_rule: SAMPLING_RULE.into(),
        fit: FitManifest {
            form: fit.form().name().into(),
            interp: fit.interp(),
            source: src.fit_source.clone(),
            t_range: fit.t_range(),
            axes: fit.axes().clone(),
            formulas: fit_formulas(fit),
            t_nodes: fit.t_nodes().to_vec(),
            tables,
        },
        phase_lut: PhaseManifest {
            table: phase_table,
            wavelengths_nm: src.phase.wavelengths_nm,
            rule: rule.into(),
            source: src.phase_source.clone(),
        },
        raw,
    };
    let j =
        serde_json::to_string_pretty(&m).map_err(|e| Error::arg("manifest", e.to_string(), ""))?;
    crate::atomic::write_bytes_atomic(dir.join("manifest.json"), j.as_bytes())?;
    Ok(m)
}

fn export_raw(dir: &Path, t: &TransportTable, source: &str) -> Result<RawManifest> {
    let g = t.grid();
    let (w, h) = (g.n_phi_v, g.n_psi * g.n_phi_l * g.n_d * g.n_t);
    let fields = ["T", "cx", "cz", "sigma"];
    // values are [t][d][phi_l][psi][phi_v][group][field]: pixel (iv, row) of
    // channel (group, field) is values[(row*w + iv)*36 + group*4 + field]
    let planes: Vec<Vec<Vec<f32>>> = (0..N_GROUPS)
        .map(|gi| {
            (0..4)
                .map(|f| {
                    (0..w * h)
                        .map(|px| t.values()[px * N_GROUPS * 4 + gi * 4 + f])
                        .collect()
                })
                .collect()
        })
        .collect();
    let layers: Vec<LayerPlanes> = ORDER_GROUPS
        .iter()
        .zip(&planes)
        .map(|(name, p)| {
            (
                *name,
                fields.to_vec(),
                p.iter().map(|v| v.as_slice()).collect(),
            )
        })
        .collect();
    let rule = "coordinates: phi_v = acos(mu_v); |psi_v| after wrapping psi_v to (-pi, pi], \
cx negated for psi_v < 0; phi_l = acos(mu_l); q = acos(clamp(1 - 2d/t, -1, 1))/pi; ln t. \
Image row = ((i_t*n_d + i_d)*n_phi_l + i_phi_l)*n_psi + i_psi, column = i_phi_v.";
    let axes: Vec<String> = ["t", "d", "phi_l", "psi_v", "phi_v"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    write_image(
        dir,
        "raw/transport.exr",
        (w, h),
        &layers,
        serde_json::json!({"table": "transport", "axes": axes, "shape": [h, w],
            "table_axes": t.axes(), "rule": rule}),
    )?;
    Ok(RawManifest {
        table: TableEntry {
            name: "transport".into(),
            file: "raw/transport.exr".into(),
            shape: [h, w],
            axes,
            channels: ORDER_GROUPS
                .iter()
                .flat_map(|gname| fields.iter().map(move |f| format!("{gname}.{f}")))
                .collect(),
        },
        grid: g.clone(),
        axes: t.axes().to_vec(),
        phase_id: t.header().phase_id.clone(),
        truncation: t.header().truncation,
        rule: rule.into(),
        source: source.into(),
    })
}

/// Reads `dir/manifest.json`.
pub fn read_manifest(dir: &Path) -> Result<Manifest> {
    let p = dir.join("manifest.json");
    let b = std::fs::read(&p).map_err(|e| Error::io(&p, e))?;
    let m: Manifest = serde_json::from_slice(&b).map_err(|e| {
        Error::input(
            &p,
            "manifest",
            e.to_string(),
            "re-export with `cloudref export-tables -o DIR`",
        )
    })?;
    if m.version != EXPORT_VERSION {
        return Err(Error::input(
            &p,
            "version",
            format!("version {}, this build reads {EXPORT_VERSION}", m.version),
            "re-export with this build",
        ));
    }
    Ok(m)
}

fn channel(film: &Film, layer: &str, ch: &str, path: &Path, len: usize) -> Result<Vec<f32>> {
    let l = film.require_layer(layer, path)?;
    let c = l.channel_index(ch).ok_or_else(|| {
        Error::input(
            path,
            "channels",
            format!("no channel {ch:?} in layer {layer:?}"),
            "re-export with `cloudref export-tables`",
        )
    })?;
    let v = l.plane(c).to_vec();
    if v.len() != len {
        return Err(Error::input(
            path,
            "shape",
            format!("{} samples, the manifest says {len}", v.len()),
            "re-export with `cloudref export-tables`",
        ));
    }
    Ok(v)
}

/// Rebuilds the compact fit from an export (EXR files + manifest only).
pub fn read_fit(dir: &Path) -> Result<FitModel> {
    let m = read_manifest(dir)?;
    let mut groups = vec![GroupFit::default(); N_GROUPS];
    for e in &m.fit.tables {
        let path: PathBuf = dir.join(&e.file);
        let film = read_exr(&path)?;
        for (gi, g) in groups.iter_mut().enumerate() {
            let v = channel(&film, "", &m.groups[gi], &path, e.shape[0] * e.shape[1])?;
            g.set_table(&e.name, v).map_err(|msg| {
                Error::input(
                    &path,
                    "table",
                    msg,
                    "re-export with `cloudref export-tables`",
                )
            })?;
        }
    }
    let form = Form::parse(&m.fit.form).ok_or_else(|| {
        Error::input(
            dir.join("manifest.json"),
            "fit.form",
            format!("unknown form {:?}", m.fit.form),
            "re-export with `cloudref export-tables`",
        )
    })?;
    FitModel::new(
        form,
        m.fit.interp,
        m.fit.axes.clone(),
        groups,
        m.fit.t_range,
    )
}

/// Rebuilds the phase texture from an export.
pub fn read_phase_lut(dir: &Path) -> Result<RgbPhaseLut> {
    let m = read_manifest(dir)?;
    let e = &m.phase_lut.table;
    let path = dir.join(&e.file);
    let film = read_exr(&path)?;
    let n = e.shape[0] * e.shape[1];
    let c: Vec<Vec<f32>> = ["R", "G", "B"]
        .iter()
        .map(|ch| channel(&film, "", ch, &path, n))
        .collect::<Result<_>>()?;
    Ok(RgbPhaseLut {
        texels: (0..n).map(|i| [c[0][i], c[1][i], c[2][i]]).collect(),
        wavelengths_nm: m.phase_lut.wavelengths_nm,
    })
}

/// Rebuilds the raw table's values (standard errors are not exported: zero).
pub fn read_raw_table(dir: &Path) -> Result<TransportTable> {
    let m = read_manifest(dir)?;
    let Some(r) = &m.raw else {
        return Err(Error::input(
            dir.join("manifest.json"),
            "raw",
            "the export has no raw tables",
            "export with `cloudref export-tables --raw`",
        ));
    };
    let path = dir.join(&r.table.file);
    let film = read_exr(&path)?;
    let mut t = TransportTable::empty(&r.grid, &r.phase_id, r.truncation, 0);
    let n = r.table.shape[0] * r.table.shape[1];
    if n * N_GROUPS * 4 != t.values().len() {
        return Err(Error::input(
            &path,
            "shape",
            format!("{n} pixels, the grid needs {}", t.values().len() / 36),
            "re-export with `cloudref export-tables --raw`",
        ));
    }
    for (gi, gname) in m.groups.iter().enumerate() {
        for (f, ch) in ["T", "cx", "cz", "sigma"].iter().enumerate() {
            let v = channel(&film, gname, ch, &path, n)?;
            for (px, x) in v.into_iter().enumerate() {
                t.values_mut()[px * N_GROUPS * 4 + gi * 4 + f] = x;
            }
        }
    }
    for c in t.cells_mut() {
        c.done = true;
    }
    Ok(t)
}
