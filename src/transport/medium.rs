//! The scattering medium of a slab: a phase function and the extinction
//! scaling of a truncated (forward-peak-removed) phase function.

use crate::optics::{HenyeyGreenstein, Isotropic, PhaseFunction};
use crate::{Error, Result};
use std::sync::Arc;

/// Default cloud extinction κ in m⁻¹, used to convert `--t-m` metres into
/// optical depth: the paper's eq. 4, κ = N0 π r_e², with its typical cumulus
/// N0 = 4·10⁸ m⁻³ and r_e = 6 µm, i.e. 0.045239 m⁻¹ (mean free path 22 m).
/// It is the extinction of the **full** (untruncated) phase function.
pub const DEFAULT_EXTINCTION_PER_M: f64 = 4.0e8 * std::f64::consts::PI * 6.0e-6 * 6.0e-6;

/// A phase-function choice, as written on the command line.
#[derive(Clone, Debug, PartialEq)]
pub enum PhaseSpec {
    /// Isotropic scattering.
    Iso,
    /// Henyey–Greenstein with asymmetry g.
    Hg(f64),
    /// Truncated ("modified") Mie of the default cloud.
    Mie,
    /// Full Mie of the default cloud (forward peak kept).
    MieFull,
}

impl PhaseSpec {
    /// Parses `iso`, `hg:G`, `mie` or `mie-full`; `flag` names the option in errors.
    pub fn parse(s: &str, flag: &str) -> Result<Self> {
        let fix = "use iso, hg:G (e.g. hg:0.85), mie or mie-full";
        match s {
            "iso" => Ok(PhaseSpec::Iso),
            "mie" => Ok(PhaseSpec::Mie),
            "mie-full" => Ok(PhaseSpec::MieFull),
            _ => {
                if let Some(g) = s.strip_prefix("hg:") {
                    let g: f64 = g
                        .parse()
                        .map_err(|_| Error::arg(flag, format!("'{s}': g is not a number"), fix))?;
                    if !(g.is_finite() && g.abs() < 1.0) {
                        return Err(Error::arg(
                            flag,
                            format!("'{s}': g must satisfy |g| < 1"),
                            fix,
                        ));
                    }
                    Ok(PhaseSpec::Hg(g))
                } else {
                    Err(Error::arg(
                        flag,
                        format!("unknown phase function '{s}'"),
                        fix,
                    ))
                }
            }
        }
    }
}

/// A conservative (single-scattering albedo 1) medium for the slab simulator.
///
/// `truncation` is the fraction f of the scattering moved into the forward
/// peak that the phase function no longer contains; the simulator then uses
/// the scaled extinction κ' = (1 − f) κ, so one internal optical depth equals
/// `scale() = 1/(1 − f)` physical optical depths. f = 0 for full phase functions.
#[derive(Clone)]
pub struct Medium {
    phase: Arc<dyn PhaseFunction>,
    truncation: f64,
    id: String,
}

impl std::fmt::Debug for Medium {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Medium")
            .field("id", &self.id)
            .field("truncation", &self.truncation)
            .finish()
    }
}

impl Medium {
    /// A medium from any phase function. `truncation` f ∈ [0, 1) (see the type
    /// docs); `id` is a short identifier stored in table headers.
    pub fn new(
        phase: Arc<dyn PhaseFunction>,
        truncation: f64,
        id: impl Into<String>,
    ) -> Result<Self> {
        if !(0.0..1.0).contains(&truncation) {
            return Err(Error::arg(
                "truncation",
                format!("must be in [0, 1), got {truncation}"),
                "pass the fraction of scattering removed with the forward peak",
            ));
        }
        Ok(Medium {
            phase,
            truncation,
            id: id.into(),
        })
    }

    /// Isotropic scattering.
    pub fn isotropic() -> Self {
        Medium {
            phase: Arc::new(Isotropic),
            truncation: 0.0,
            id: "iso".into(),
        }
    }

    /// Henyey–Greenstein with asymmetry `g` (|g| < 1).
    pub fn henyey_greenstein(g: f64) -> Result<Self> {
        let hg = HenyeyGreenstein::new(g)
            .filter(|_| g.abs() < 1.0)
            .ok_or_else(|| Error::arg("g", format!("must be finite with |g| < 1, got {g}"), ""))?;
        Ok(Medium {
            phase: Arc::new(hg),
            truncation: 0.0,
            id: format!("hg:{g}"),
        })
    }

    /// The medium named by a [`PhaseSpec`]; `flag` names the option in errors.
    pub fn from_spec(spec: &PhaseSpec, flag: &str) -> Result<Self> {
        match spec {
            PhaseSpec::Iso => Ok(Self::isotropic()),
            PhaseSpec::Hg(g) => {
                Self::henyey_greenstein(*g).map_err(|e| Error::arg(flag, e.to_string(), ""))
            }
            PhaseSpec::Mie | PhaseSpec::MieFull => mie_medium(matches!(spec, PhaseSpec::Mie), flag),
        }
    }

    /// The phase function the walk samples (truncated where f > 0).
    pub fn phase(&self) -> &dyn PhaseFunction {
        &*self.phase
    }

    /// The truncated fraction f.
    pub fn truncation(&self) -> f64 {
        self.truncation
    }

    /// Physical optical depths per internal (scaled) optical depth: 1/(1 − f).
    pub fn scale(&self) -> f64 {
        1.0 / (1.0 - self.truncation)
    }

    /// The identifier stored in table headers (e.g. `iso`, `hg:0.85`).
    pub fn id(&self) -> &str {
        &self.id
    }
}

fn mie_medium(_truncated: bool, flag: &str) -> Result<Medium> {
    Err(Error::arg(
        flag,
        "the tabulated Mie phase function comes from cloudref::optics, which this build does not contain",
        "use iso or hg:G, or a build that includes the optics branch",
    ))
}
