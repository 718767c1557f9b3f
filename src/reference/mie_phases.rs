//! The shipped full Mie phase functions of the default droplets, so that
//! `cloudref reference` (and `tradeoff`'s references) does not recompute
//! three polydisperse Mie phase functions — about 2 s of one core — on every
//! run.
//!
//! `data/phase-mie-default.cpm` holds, for R, G and B, the exact state of
//! the tabulated phase function `droplets.rgb_optics()?[c].phase_full`
//! ([`TabulatedPhase::parts`]) together with every parameter it depends on.
//! [`full_phases`] uses the file only when the scene's droplets (r_e, γ, N0,
//! compared as exact binary values), the wavelengths and the optics
//! integration settings (`optics::Settings::default()`, by its `Debug` text)
//! all equal the header's; otherwise it computes them. A reference with the
//! file is therefore bit-identical to one without it
//! (`tests/reference.rs` recomputes the phase functions and compares every
//! bit). Regenerate after a change to the optics code with
//! `cloudref reference scenes/cumulus.toml --write-mie-phases data/phase-mie-default.cpm`.
//!
//! # File format (version 1, little-endian)
//! The framing of [`crate::util::framed`] with the magic `CLDRMIE\0`, the
//! JSON [`MieHeader`] (`nodes`: K_c per channel) and the body: per channel
//! c = R, G, B, K_c × f64 μ, K_c × f64 p, K_c × f64 CDF, f64 g, f64 raw
//! integral ([`TabulatedPhase::parts`]).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::data::DataSource;
use crate::optics::poly::DEFAULT_RGB_NM;
use crate::optics::TabulatedPhase;
use crate::render::phase_cache::PhaseSource;
use crate::scene::Droplets;
use crate::util::framed;
use crate::{Error, Result};

/// The shipped file, relative to the repository root (embedded:
/// [`crate::data::PHASE_MIE`]).
pub const DEFAULT_MIE_PHASES: &str = "data/phase-mie-default.cpm";

/// File magic.
pub const MAGIC: &[u8; 8] = b"CLDRMIE\0";
/// Format version.
pub const VERSION: u32 = 1;

/// Everything the phase functions depend on, and their node counts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MieHeader {
    /// Droplet effective radius r_e, µm (f32, compared exactly).
    pub r_e_um: f32,
    /// Modified-Gamma width γ (f32, compared exactly).
    pub gamma: f32,
    /// Droplet density N0, m⁻³ (compared exactly).
    pub n0: f64,
    /// Wavelengths of R, G, B, nm.
    pub wavelengths_nm: [f64; 3],
    /// `format!("{:?}", optics::Settings::default())` of the build that wrote it.
    pub optics_settings: String,
    /// Nodes of each channel's table.
    pub nodes: [usize; 3],
}

impl MieHeader {
    /// The header of the phase functions `phases` of `droplets` computed by this build.
    pub fn for_droplets(d: &Droplets, phases: &[TabulatedPhase; 3]) -> MieHeader {
        MieHeader {
            r_e_um: d.r_e_um,
            gamma: d.gamma,
            n0: d.n0,
            wavelengths_nm: DEFAULT_RGB_NM,
            optics_settings: format!("{:?}", crate::optics::Settings::default()),
            nodes: phases.each_ref().map(|p| p.mu().len()),
        }
    }

    /// Whether the file's phase functions are those this build computes for
    /// `d`: the same droplets (binary values; +0 and −0 differ), wavelengths
    /// and optics settings.
    pub fn matches(&self, d: &Droplets) -> bool {
        self.r_e_um.to_bits() == d.r_e_um.to_bits()
            && self.gamma.to_bits() == d.gamma.to_bits()
            && self.n0.to_bits() == d.n0.to_bits()
            && self
                .wavelengths_nm
                .iter()
                .zip(DEFAULT_RGB_NM)
                .all(|(a, b)| a.to_bits() == b.to_bits())
            && self.optics_settings == format!("{:?}", crate::optics::Settings::default())
    }
}

/// The file's framing ([`crate::util::framed`]).
const KIND: framed::Kind<'static> = framed::Kind {
    magic: MAGIC,
    version: VERSION,
    name: "Mie phase file",
    fix: "regenerate it with `cloudref reference SCENE --write-mie-phases FILE`, or delete it",
};

/// Serialises the phase functions with their header.
pub fn to_bytes(header: &MieHeader, phases: &[TabulatedPhase; 3]) -> Result<Vec<u8>> {
    let mut body = Vec::with_capacity(phases.iter().map(|p| 24 * p.mu().len() + 16).sum());
    for p in phases {
        let (mu, v, cdf, g, raw) = p.parts();
        for x in mu.iter().chain(v).chain(cdf).chain([&g, &raw]) {
            body.extend_from_slice(&x.to_le_bytes());
        }
    }
    framed::frame(&KIND, header, &body)
}

/// Parses and validates a file's bytes (`path` names it in errors).
pub fn from_bytes(b: &[u8], path: &Path) -> Result<(MieHeader, [TabulatedPhase; 3])> {
    let bad = |field: &str, msg: String| Error::input(path, field, msg, KIND.fix);
    let (header, body): (MieHeader, &[u8]) = framed::unframe(&KIND, b, path)?;
    // saturating: a header with absurd counts is a size error, not an overflow
    let need = header.nodes.iter().fold(0usize, |n, &k| {
        n.saturating_add(k.saturating_mul(24).saturating_add(16))
    });
    if header.nodes.iter().any(|&k| !(2..=1 << 24).contains(&k)) || body.len() != need {
        return Err(bad(
            "size",
            format!(
                "{} body bytes for tables of {:?} nodes",
                body.len(),
                header.nodes
            ),
        ));
    }
    let mut at = 0usize;
    let mut take = |n: usize| -> Vec<f64> {
        let v = body[at..at + 8 * n]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
            .collect();
        at += 8 * n;
        v
    };
    let mut phases = Vec::with_capacity(3);
    for (c, &k) in header.nodes.iter().enumerate() {
        let (mu, p, cdf) = (take(k), take(k), take(k));
        let gr = take(2);
        let t = TabulatedPhase::from_parts(mu, p, cdf, gr[0], gr[1])
            .map_err(|e| bad("phase", format!("channel {c}: {e}")))?;
        phases.push(t);
    }
    let phases: [TabulatedPhase; 3] = phases
        .try_into()
        .map_err(|_| bad("phase", "not three channels".into()))?;
    Ok((header, phases))
}

/// Computes the full Mie phase functions of `droplets` at R, G, B (three
/// polydisperse Mie computations).
pub fn compute(droplets: &Droplets) -> Result<[TabulatedPhase; 3]> {
    let optics = droplets.rgb_optics()?;
    let phases: Vec<TabulatedPhase> = optics.into_iter().map(|o| o.phase_full).collect();
    phases.try_into().map_err(|v: Vec<TabulatedPhase>| {
        Error::arg(
            "optics",
            format!("needs 3 wavelengths (R, G, B), got {}", v.len()),
            "report this bug",
        )
    })
}

/// Computes the phase functions of `droplets` and writes them with their
/// header to `path` (atomically).
pub fn write(path: &Path, droplets: &Droplets) -> Result<[TabulatedPhase; 3]> {
    let phases = compute(droplets)?;
    let bytes = to_bytes(&MieHeader::for_droplets(droplets, &phases), &phases)?;
    crate::atomic::write_bytes_atomic(path, &bytes)?;
    Ok(phases)
}

/// The full Mie phase functions of `droplets` at R, G, B: read from `file`
/// (default: the shipped [`DEFAULT_MIE_PHASES`], found like the transport
/// table: `CLOUDREF_DATA`, else the copy built into the binary) when its
/// header matches exactly, else computed. A file that exists but is corrupt
/// is an error naming it; a missing file or a different header is not.
pub fn full_phases(
    droplets: &Droplets,
    file: Option<&Path>,
) -> Result<([TabulatedPhase; 3], PhaseSource)> {
    let src = DataSource::resolve(file, &crate::data::PHASE_MIE);
    if src.exists() {
        let (header, phases) = from_bytes(&src.bytes()?, &src.label())?;
        if header.matches(droplets) {
            let source = match src {
                DataSource::File { path, .. } => PhaseSource::File(path),
                DataSource::Embedded(name) => PhaseSource::Embedded(name),
            };
            return Ok((phases, source));
        }
    }
    Ok((compute(droplets)?, PhaseSource::Computed))
}
