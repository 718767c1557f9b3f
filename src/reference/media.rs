//! The scattering media of the three colour channels: a phase function and an
//! extinction per unit density (κ, m⁻¹) for each of R, G, B.
//!
//! Full (default): the full Mie phase function of each channel's wavelength
//! with the scene's κ = N0 π r_e² (eq. 4, [`crate::scene::Droplets::extinction`],
//! the same κ the renderer reads from [`CloudGeometry::extinction`]).
//! Truncated (option): the 5° "modified Mie" phase function
//! ([`crate::transport::medium::MIE_TRUNCATION_DEG`], the collector tables')
//! with the scaled extinction κ(1 − f_c) (albedo 1, so κ(1 − ωf) = κ(1 − f)):
//! the forward peak's scattering events are then not events, so scattering
//! orders are counted in the medium the tables use. Both describe the same
//! light field up to the truncation's small systematic (docs/optics.md).
//!
//! Channels whose media are identical (the same phase table and κ) share
//! one medium ([`Media::channel`]). One random walk per sample serves all
//! three channels (spectral tracking, [`super::tracker`]); with
//! [`super::Walks::PerChannel`] each distinct medium has its own walk.

use std::sync::Arc;

use crate::geometry::CloudGeometry;
use crate::optics::table_file::PhaseTableFile;
use crate::optics::{PhaseFunction, PolyOptics, TabulatedPhase};
use crate::scene::Scene;
use crate::transport::medium::{FastTabulated, MIE_TRUNCATION_DEG};
use crate::{Error, Result};

/// One channel's medium.
#[derive(Clone)]
pub struct ChannelMedium {
    /// Phase function (cos θ = 1 forward), sampled exactly.
    pub phase: Arc<dyn PhaseFunction>,
    /// Extinction at density ρ = 1, m⁻¹ (κ, or κ(1 − f) when truncated).
    pub extinction: f64,
    /// Fraction f of the scattering removed with the forward peak (0: full).
    pub truncation: f64,
}

impl std::fmt::Debug for ChannelMedium {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ChannelMedium")
            .field("extinction", &self.extinction)
            .field("truncation", &self.truncation)
            .finish()
    }
}

/// The media of R, G, B.
#[derive(Clone, Debug)]
pub struct Media {
    /// Distinct media (1 to 3).
    pub media: Vec<ChannelMedium>,
    /// Medium index of channel R, G, B.
    pub channel: [usize; 3],
    /// The physical (untruncated) extinction κ at ρ = 1, m⁻¹: used for the
    /// opacity channel A.
    pub extinction_full: f64,
    /// True when the media are the truncated ones.
    pub truncated: bool,
}

impl Media {
    /// One medium for all three channels (validation media: iso, HG, …):
    /// a single walk per sample serves R, G and B.
    pub fn uniform(phase: Arc<dyn PhaseFunction>, extinction: f64) -> Result<Media> {
        check_extinction(extinction)?;
        Ok(Media {
            media: vec![ChannelMedium {
                phase,
                extinction,
                truncation: 0.0,
            }],
            channel: [0; 3],
            extinction_full: extinction,
            truncated: false,
        })
    }

    /// Media from three full (untruncated) tabulated phase functions (R, G, B)
    /// and the physical extinction κ; truncated at 5° with κ(1 − f_c) when
    /// `truncated`.
    pub fn from_full_phases(
        phases: [TabulatedPhase; 3],
        extinction: f64,
        truncated: bool,
    ) -> Result<Media> {
        check_extinction(extinction)?;
        let mut channels = Vec::with_capacity(3);
        for p in phases {
            let (phase, f) = if truncated {
                p.truncate(MIE_TRUNCATION_DEG.to_radians())?
            } else {
                (p, 0.0)
            };
            channels.push((phase, f));
        }
        Ok(Self::from_channels(channels, extinction, truncated))
    }

    /// Media of R, G, B from each channel's tabulated phase function and
    /// truncated fraction f (extinction κ(1 − f)): channels whose phase
    /// tables and f are equal share one medium, hence one walk.
    fn from_channels(
        channels: Vec<(TabulatedPhase, f64)>,
        extinction: f64,
        truncated: bool,
    ) -> Media {
        let mut media = Vec::with_capacity(3);
        let mut channel = [0usize; 3];
        for (c, (phase, f)) in channels.iter().enumerate() {
            channel[c] = match channels[..c]
                .iter()
                .position(|(p, g)| p == phase && g.to_bits() == f.to_bits())
            {
                Some(first) => channel[first],
                None => {
                    media.push(ChannelMedium {
                        phase: Arc::new(FastTabulated::new(phase.clone())),
                        extinction: extinction * (1.0 - f),
                        truncation: *f,
                    });
                    media.len() - 1
                }
            };
        }
        Media {
            media,
            channel,
            extinction_full: extinction,
            truncated,
        }
    }

    /// Media from the optics module's RGB spectrum (their `phase_full`).
    pub fn from_optics(optics: &[PolyOptics], extinction: f64, truncated: bool) -> Result<Media> {
        if optics.len() != 3 {
            return Err(Error::arg(
                "optics",
                format!("needs 3 wavelengths (R, G, B), got {}", optics.len()),
                "compute optics at e.g. 650, 550, 450 nm",
            ));
        }
        Self::from_full_phases(
            [
                optics[0].phase_full.clone(),
                optics[1].phase_full.clone(),
                optics[2].phase_full.clone(),
            ],
            extinction,
            truncated,
        )
    }

    /// The scene's media: `cloud.optics_table` when given (3 wavelengths,
    /// untruncated, or truncated only together with `truncated`), else the
    /// water-cloud Mie spectrum of `[cloud.droplets]` at 650/550/450 nm
    /// (read from the shipped file for the default droplets,
    /// [`super::mie_phases`]; a few seconds to compute for others). κ is
    /// `geometry.extinction` (eq. 4).
    pub fn from_scene(scene: &Scene, geometry: &CloudGeometry, truncated: bool) -> Result<Media> {
        let kappa = geometry.extinction() as f64;
        if let Some(path) = &scene.cloud.optics_table {
            let t = PhaseTableFile::read(path)?;
            if t.wavelengths_nm.len() != 3 {
                return Err(Error::input(
                    path,
                    "wavelengths_nm",
                    format!(
                        "the reference needs 3 wavelengths (R, G, B), the table has {}",
                        t.wavelengths_nm.len()
                    ),
                    "write the table with --wavelengths-nm 650,550,450",
                ));
            }
            let p = [t.tabulated(0)?, t.tabulated(1)?, t.tabulated(2)?];
            if t.truncate_deg > 0.0 {
                if !truncated {
                    return Err(Error::input(
                        path,
                        "truncate_deg",
                        format!(
                            "the table is truncated at {}°, the reference's default is the full phase function",
                            t.truncate_deg
                        ),
                        "write the table with --truncate-deg 0, or use --truncated",
                    ));
                }
                let channels = p
                    .into_iter()
                    .zip(&t.truncated_fraction)
                    .map(|(phase, &f)| (phase, f))
                    .collect();
                return Ok(Self::from_channels(channels, kappa, true));
            }
            return Self::from_full_phases(p, kappa, truncated);
        }
        // the default droplets' phase functions are shipped, bit for bit
        let (phases, _) = super::mie_phases::full_phases(&scene.cloud.droplets(), None)?;
        Self::from_full_phases(phases, kappa, truncated)
    }
}

fn check_extinction(k: f64) -> Result<()> {
    if !(k.is_finite() && k > 0.0) {
        return Err(Error::arg(
            "extinction",
            format!("must be finite and > 0 m⁻¹, got {k}"),
            "check cloud.droplets (κ = N0 π r_e²)",
        ));
    }
    Ok(())
}
