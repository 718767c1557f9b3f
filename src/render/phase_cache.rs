//! The shipped RGB phase texture of the default droplets, so a render does
//! not recompute three polydisperse Mie phase functions (a few seconds of
//! CPU) on every run.
//!
//! `data/phase-rgb-default.lut` holds the exact f32 texels of
//! `RgbPhaseLut::from_optics(&droplets.rgb_optics()?, true, LUT_SIZE)`
//! together with every parameter that texture depends on. [`phase_lut`]
//! uses the file only when the scene's droplets (r_e, γ, N0, compared as
//! exact binary values), the wavelengths, the texture size, the "full Mie"
//! flag and the optics integration settings (`optics::Settings::default()`,
//! by its `Debug` text) all equal the header's; otherwise it computes the
//! texture. A render with the file is therefore bit-identical to one
//! without it (`tests/render_phase_lut.rs` recomputes the texture and
//! compares every bit). Regenerate after a change to the optics code with
//! `cloudref render scenes/cumulus.toml --write-phase-lut data/phase-rgb-default.lut`.
//!
//! # File format (version 1, little-endian)
//! | offset | type | field |
//! |---|---|---|
//! | 0 | 8 bytes | magic `CLDRLUT\0` |
//! | 8 | u32 | version = 1 |
//! | 12 | u32 | H, length of the JSON header in bytes |
//! | 16 | H bytes | JSON [`LutHeader`] |
//! | 16 + H | N × 3 × f32 | texels, RGB per texel (N = header `size`) |
//! | end − 8 | u64 | FNV-1a 64 of every preceding byte |

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::data::DataSource;
use crate::optics::lut::{RgbPhaseLut, LUT_SIZE};
use crate::optics::poly::DEFAULT_RGB_NM;
use crate::scene::Droplets;
use crate::util::framed;
use crate::{Error, Result};

/// The shipped texture, relative to the repository root (embedded:
/// [`crate::data::PHASE_LUT`]).
pub const DEFAULT_PHASE_LUT: &str = "data/phase-rgb-default.lut";

/// File magic.
pub const MAGIC: &[u8; 8] = b"CLDRLUT\0";
/// Format version.
pub const VERSION: u32 = 1;

/// Everything the texels depend on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LutHeader {
    /// Droplet effective radius r_e, µm (f32, compared exactly).
    pub r_e_um: f32,
    /// Modified-Gamma width γ (f32, compared exactly).
    pub gamma: f32,
    /// Droplet density N0, m⁻³ (compared exactly).
    pub n0: f64,
    /// Wavelengths of R, G, B, nm.
    pub wavelengths_nm: [f64; 3],
    /// Texels N.
    pub size: usize,
    /// Full (untruncated) Mie phase functions.
    pub full: bool,
    /// `format!("{:?}", optics::Settings::default())` of the build that wrote it.
    pub optics_settings: String,
}

impl LutHeader {
    /// The header a texture for `droplets` computed by this build would have.
    pub fn for_droplets(d: &Droplets) -> LutHeader {
        LutHeader {
            r_e_um: d.r_e_um,
            gamma: d.gamma,
            n0: d.n0,
            wavelengths_nm: DEFAULT_RGB_NM,
            size: LUT_SIZE,
            full: true,
            optics_settings: format!("{:?}", crate::optics::Settings::default()),
        }
    }

    /// Exact equality (binary values of the floats; +0 and −0 differ).
    pub fn matches(&self, other: &LutHeader) -> bool {
        self.r_e_um.to_bits() == other.r_e_um.to_bits()
            && self.gamma.to_bits() == other.gamma.to_bits()
            && self.n0.to_bits() == other.n0.to_bits()
            && self
                .wavelengths_nm
                .iter()
                .zip(other.wavelengths_nm)
                .all(|(a, b)| a.to_bits() == b.to_bits())
            && self.size == other.size
            && self.full == other.full
            && self.optics_settings == other.optics_settings
    }
}

/// Where a render's phase texture came from.
#[derive(Clone, Debug, PartialEq)]
pub enum PhaseSource {
    /// Read from this file (its header matched).
    File(PathBuf),
    /// The copy built into the binary ([`crate::data::PHASE_LUT`]; its header matched).
    Embedded(&'static str),
    /// Computed from the droplets (no file, or its header did not match).
    Computed,
}

/// The file's framing ([`crate::util::framed`]).
const KIND: framed::Kind<'static> = framed::Kind {
    magic: MAGIC,
    version: VERSION,
    name: "phase-LUT file",
    fix: "regenerate it with `cloudref render SCENE --write-phase-lut FILE`, or delete it",
};

/// Serialises a texture with its header.
pub fn to_bytes(header: &LutHeader, lut: &RgbPhaseLut) -> Result<Vec<u8>> {
    let mut body = Vec::with_capacity(12 * lut.texels.len());
    for t in &lut.texels {
        for v in t {
            body.extend_from_slice(&v.to_le_bytes());
        }
    }
    framed::frame(&KIND, header, &body)
}

/// Parses and validates a file's bytes (`path` names it in errors).
pub fn from_bytes(b: &[u8], path: &Path) -> Result<(LutHeader, RgbPhaseLut)> {
    let bad = |field: &str, msg: String| Error::input(path, field, msg, KIND.fix);
    let (header, body): (LutHeader, &[u8]) = framed::unframe(&KIND, b, path)?;
    if !(2..=1 << 20).contains(&header.size) || body.len() != header.size * 12 {
        return Err(bad(
            "size",
            format!(
                "{} texel bytes for {} texels of 3 f32",
                body.len(),
                header.size
            ),
        ));
    }
    let mut texels = Vec::with_capacity(header.size);
    for t in body.chunks_exact(12) {
        let f = |o: usize| f32::from_le_bytes([t[o], t[o + 1], t[o + 2], t[o + 3]]);
        let px = [f(0), f(4), f(8)];
        if px.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(bad("texels", "non-finite or negative phase value".into()));
        }
        texels.push(px);
    }
    let lut = RgbPhaseLut {
        texels,
        wavelengths_nm: header.wavelengths_nm,
    };
    Ok((header, lut))
}

/// Computes the texture of `droplets` (three polydisperse Mie phase functions).
pub fn compute(droplets: &Droplets) -> Result<RgbPhaseLut> {
    RgbPhaseLut::from_optics(&droplets.rgb_optics()?, true, LUT_SIZE)
}

/// Computes the texture of `droplets` and writes it with its header to `path` (atomically).
pub fn write(path: &Path, droplets: &Droplets) -> Result<RgbPhaseLut> {
    let lut = compute(droplets)?;
    let bytes = to_bytes(&LutHeader::for_droplets(droplets), &lut)?;
    crate::atomic::write_bytes_atomic(path, &bytes)?;
    Ok(lut)
}

/// The RGB phase texture of `droplets`: read from `file` (default: the
/// shipped [`DEFAULT_PHASE_LUT`], found like the transport table:
/// `CLOUDREF_DATA`, else the copy built into the binary) when its header
/// matches exactly, else computed. A file that exists but is corrupt is an
/// error naming it; a missing file or a different header is not.
pub fn phase_lut(droplets: &Droplets, file: Option<&Path>) -> Result<(RgbPhaseLut, PhaseSource)> {
    let src = DataSource::resolve(file, &crate::data::PHASE_LUT);
    if src.exists() {
        let (header, lut) = from_bytes(&src.bytes()?, &src.label())?;
        if header.matches(&LutHeader::for_droplets(droplets)) {
            let source = match src {
                DataSource::File { path, .. } => PhaseSource::File(path),
                DataSource::Embedded(name) => PhaseSource::Embedded(name),
            };
            return Ok((lut, source));
        }
    }
    Ok((compute(droplets)?, PhaseSource::Computed))
}
