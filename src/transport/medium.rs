//! The scattering medium of a slab: a phase function and the extinction
//! scaling of a truncated (forward-peak-removed) phase function.

use crate::optics::{
    default_cloud_550nm, HenyeyGreenstein, Isotropic, PhaseFunction, PolyOptics, TabulatedPhase,
};
use crate::{Error, Result};
use std::sync::{Arc, OnceLock};

/// Half-angle of the forward cone removed by the `mie` (truncated) phase
/// function: the paper's 5° (Appendix A, after Lenoble 1985).
pub const MIE_TRUNCATION_DEG: f64 = 5.0;

/// Wavelength of the scalar multiple-scattering Mie phase function, nm: the
/// optics module's default cloud at 550 nm (green, mid-visible).
pub const MIE_WAVELENGTH_NM: f64 = 550.0;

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

fn cached_cloud(truncated: bool) -> std::result::Result<&'static PolyOptics, String> {
    static TRUNC: OnceLock<std::result::Result<PolyOptics, String>> = OnceLock::new();
    static FULL: OnceLock<std::result::Result<PolyOptics, String>> = OnceLock::new();
    let cell = if truncated { &TRUNC } else { &FULL };
    cell.get_or_init(|| {
        default_cloud_550nm(if truncated { MIE_TRUNCATION_DEG } else { 0.0 })
            .map_err(|e| e.to_string())
    })
    .as_ref()
    .map_err(|e| e.clone())
}

fn mie_medium(truncated: bool, flag: &str) -> Result<Medium> {
    let optics = cached_cloud(truncated).map_err(|e| Error::arg(flag, e, ""))?;
    let f = if truncated {
        optics.truncated_fraction
    } else {
        0.0
    };
    let id = if truncated {
        format!("mie:default-cloud:{MIE_WAVELENGTH_NM}nm:truncated-{MIE_TRUNCATION_DEG}deg")
    } else {
        format!("mie-full:default-cloud:{MIE_WAVELENGTH_NM}nm")
    };
    Medium::new(Arc::new(FastTabulated::new(optics.phase.clone())), f, id)
}

/// The default cloud's optics (r_e = 6 µm, γ = 2, N0 = 4·10⁸ m⁻³, 550 nm),
/// truncated by [`MIE_TRUNCATION_DEG`] or full; computed once per process.
pub fn default_cloud_optics(truncated: bool) -> Result<&'static PolyOptics> {
    cached_cloud(truncated).map_err(|e| Error::arg("optics", e, ""))
}

/// A [`TabulatedPhase`] with an O(1) segment search for `eval` (next-event
/// estimation calls it dozens of times per scattering event). The segment
/// and the interpolation formula are those of `TabulatedPhase::eval`, so the
/// value is bit-identical; sampling is delegated unchanged.
///
/// The index: 4096 bins uniform in x = sin(θ/2) = √((1 − μ)/2), which is
/// ≈ θ/2 near the forward peak where the nodes are densest; each bin knows
/// the range of nodes that can hold its segment (with one bin of margin on
/// each side, far wider than the rounding of x), and a binary search runs in it.
#[derive(Clone, Debug)]
pub struct FastTabulated {
    inner: TabulatedPhase,
    mu: Vec<f64>,
    p: Vec<f64>,
    bins: Vec<(u32, u32)>,
}

const FAST_BINS: usize = 4096;

impl FastTabulated {
    /// Indexes `phase`.
    pub fn new(phase: TabulatedPhase) -> Self {
        let mu = phase.mu().to_vec();
        let p = phase.values().to_vec();
        let count = |m: f64| mu.partition_point(|&x| x <= m);
        let mu_of = |x: f64| 1.0 - 2.0 * x.clamp(0.0, 1.0).powi(2);
        let bins = (0..FAST_BINS)
            .map(|b| {
                let x_lo = (b as f64 - 1.0) / FAST_BINS as f64;
                let x_hi = (b as f64 + 2.0) / FAST_BINS as f64;
                // larger x is smaller μ
                let lo = count(mu_of(x_hi) - 1e-12).saturating_sub(1);
                let hi = (count(mu_of(x_lo) + 1e-12) + 1).min(mu.len());
                (lo as u32, hi as u32)
            })
            .collect();
        FastTabulated {
            inner: phase,
            mu,
            p,
            bins,
        }
    }

    /// The wrapped table.
    pub fn table(&self) -> &TabulatedPhase {
        &self.inner
    }
}

impl PhaseFunction for FastTabulated {
    #[inline]
    fn eval(&self, cos_theta: f64) -> f64 {
        let mu = cos_theta.clamp(-1.0, 1.0);
        let x = (0.5 * (1.0 - mu)).max(0.0).sqrt();
        let b = ((x * FAST_BINS as f64) as usize).min(FAST_BINS - 1);
        let (lo, hi) = self.bins[b];
        let (lo, hi) = (lo as usize, hi as usize);
        // number of nodes ≤ μ (as TabulatedPhase::segment computes it)
        let n = lo + self.mu[lo..hi].partition_point(|&m| m <= mu);
        let i = n.clamp(1, self.mu.len() - 1) - 1;
        let (m0, m1) = (self.mu[i], self.mu[i + 1]);
        let t = (mu - m0) / (m1 - m0);
        self.p[i] + (self.p[i + 1] - self.p[i]) * t
    }
    fn sample_cos(&self, u: f64) -> f64 {
        self.inner.sample_cos(u)
    }
    fn asymmetry(&self) -> f64 {
        self.inner.asymmetry()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn fast_tabulated_eval_is_bit_identical() {
        let optics = default_cloud_optics(false).unwrap();
        let fast = FastTabulated::new(optics.phase.clone());
        let mut r = Rng::new(1);
        let mut xs: Vec<f64> = optics.phase.mu().to_vec();
        xs.extend((0..200_000).map(|_| 2.0 * r.f64() - 1.0));
        xs.extend((0..100_000).map(|_| 1.0 - 1e-6 * r.f64()));
        xs.extend((0..100_000).map(|_| -1.0 + 1e-4 * r.f64()));
        xs.extend([-1.0, 1.0, 0.0, -2.0, 2.0]);
        for m in xs {
            assert_eq!(
                fast.eval(m).to_bits(),
                optics.phase.eval(m).to_bits(),
                "μ = {m}"
            );
        }
    }

    #[test]
    fn extinction_constant_is_the_optics_eq4_value() {
        let e = crate::optics::Dsd::default().extinction_eq4_per_m();
        assert!((e - DEFAULT_EXTINCTION_PER_M).abs() < 1e-15, "{e}");
    }
}
