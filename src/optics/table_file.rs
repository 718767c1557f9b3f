//! The phase-table file written by `cloudref optics dsd -o FILE`
//! (format version 1). Binary, little-endian, fixed layout:
//!
//! | offset | type | field |
//! |---|---|---|
//! | 0 | 8 bytes | magic `CLDRPHT\0` |
//! | 8 | u32 | version = 1 |
//! | 12 | u32 | W, number of wavelengths (1..=64) |
//! | 16 | u32 | A, number of angles (2..=10⁶) |
//! | 20 | u32 | reserved, 0 |
//! | 24 | f64 | truncation cone half-angle, degrees (0: full Mie) |
//! | 32 | f64 | extinction_eq4_per_m, κ = N0 π r_e² (m⁻¹) |
//! | 40 | W × f64 | wavelengths_nm |
//! | … | W × f64 | g (asymmetry of the tabulated phase) |
//! | … | W × f64 | forward_fraction (energy within the cone, or 5°) |
//! | … | W × f64 | truncated_fraction f (0 when not truncated) |
//! | … | W × f64 | extinction_per_m (N0⟨C_ext⟩(1 − ω f)) |
//! | … | A × f64 | angles_deg, θ ascending, first 0, last 180 |
//! | … | W × A × f64 | phase p(θ) in sr⁻¹, one row of A per wavelength |
//! | end − 8 | u64 | FNV-1a 64 hash of every preceding byte |
//!
//! Total size = 48 + 8·(5W + A + W·A) bytes. The phase between angles is
//! linear in cos θ ([`TabulatedPhase`]); every row integrates to 1 over the
//! sphere. [`PhaseTableFile::read`] checks magic, version, size, hash,
//! finiteness, the angle grid, and the normalisation (1 ± 1e-6) of each row.

use super::poly::PolyOptics;
use super::tabulated::TabulatedPhase;
use crate::{Error, Result};
use std::path::Path;

/// File magic.
pub const MAGIC: &[u8; 8] = b"CLDRPHT\0";
/// Current format version.
pub const VERSION: u32 = 1;

/// The content of a phase-table file.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseTableFile {
    /// Truncation cone half-angle in degrees (0: full Mie).
    pub truncate_deg: f64,
    /// κ = N0 π r_e² in m⁻¹.
    pub extinction_eq4_per_m: f64,
    /// Wavelengths in nm.
    pub wavelengths_nm: Vec<f64>,
    /// Asymmetry g per wavelength.
    pub g: Vec<f64>,
    /// Energy fraction within the cone (or 5°) per wavelength.
    pub forward_fraction: Vec<f64>,
    /// Truncated fraction f per wavelength.
    pub truncated_fraction: Vec<f64>,
    /// Extinction to use with the phase, m⁻¹, per wavelength.
    pub extinction_per_m: Vec<f64>,
    /// Scattering angles in degrees, ascending, 0 … 180.
    pub angles_deg: Vec<f64>,
    /// p(θ) in sr⁻¹, `phase[w][a]`.
    pub phase: Vec<Vec<f64>>,
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Expected file size for W wavelengths and A angles.
pub fn file_size(w: usize, a: usize) -> usize {
    48 + 8 * (5 * w + a + w * a)
}

impl PhaseTableFile {
    /// Collects the tables of several wavelengths (all on the same angular grid).
    pub fn from_optics(optics: &[PolyOptics]) -> Result<Self> {
        let first = optics.first().ok_or_else(|| {
            Error::arg(
                "phase table",
                "no wavelengths",
                "pass at least one wavelength",
            )
        })?;
        let angles_rad = first.phase.theta_nodes();
        for o in optics {
            if o.phase.mu() != first.phase.mu() {
                return Err(Error::arg(
                    "phase table",
                    "wavelengths use different angular grids",
                    "compute them with the same Settings and truncation",
                ));
            }
        }
        Ok(PhaseTableFile {
            truncate_deg: first.truncate_deg,
            extinction_eq4_per_m: first.extinction_eq4_per_m,
            wavelengths_nm: optics.iter().map(|o| o.wavelength_nm).collect(),
            g: optics.iter().map(|o| o.g).collect(),
            forward_fraction: optics.iter().map(|o| o.forward_fraction).collect(),
            truncated_fraction: optics.iter().map(|o| o.truncated_fraction).collect(),
            extinction_per_m: optics.iter().map(|o| o.extinction_per_m).collect(),
            angles_deg: angles_rad.iter().map(|t| t.to_degrees()).collect(),
            phase: optics.iter().map(|o| o.phase.values_by_theta()).collect(),
        })
    }

    /// The phase function of wavelength index `w` as a [`TabulatedPhase`].
    pub fn tabulated(&self, w: usize) -> Result<TabulatedPhase> {
        let row = self.phase.get(w).ok_or_else(|| {
            Error::arg(
                "wavelength index",
                format!("{w} ≥ {}", self.phase.len()),
                "",
            )
        })?;
        let th: Vec<f64> = self.angles_deg.iter().map(|d| d.to_radians()).collect();
        TabulatedPhase::from_theta(&th, row)
    }

    /// Serialises to the version-1 byte layout.
    pub fn to_bytes(&self) -> Vec<u8> {
        let (w, a) = (self.wavelengths_nm.len(), self.angles_deg.len());
        let mut b = Vec::with_capacity(file_size(w, a));
        b.extend_from_slice(MAGIC);
        for v in [VERSION, w as u32, a as u32, 0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        let mut put = |v: f64| b.extend_from_slice(&v.to_le_bytes());
        put(self.truncate_deg);
        put(self.extinction_eq4_per_m);
        for list in [
            &self.wavelengths_nm,
            &self.g,
            &self.forward_fraction,
            &self.truncated_fraction,
            &self.extinction_per_m,
            &self.angles_deg,
        ] {
            list.iter().for_each(|&v| put(v));
        }
        for row in &self.phase {
            row.iter().for_each(|&v| put(v));
        }
        let h = fnv1a(&b);
        b.extend_from_slice(&h.to_le_bytes());
        b
    }

    /// Writes atomically to `path`.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::atomic::write_bytes_atomic(path, &self.to_bytes())
    }

    /// Reads and validates a file.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_bytes(&bytes, path)
    }

    /// Parses and validates bytes; `path` names the source in errors.
    pub fn from_bytes(b: &[u8], path: &Path) -> Result<Self> {
        let bad = |field: &str, msg: String| {
            Error::input(
                path,
                field,
                msg,
                "regenerate it with `cloudref optics dsd -o FILE`",
            )
        };
        if b.len() < 48 || &b[0..8] != MAGIC {
            return Err(bad("magic", "not a cloudref phase-table file".into()));
        }
        let u32_at = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
        let version = u32_at(8);
        if version != VERSION {
            return Err(bad(
                "version",
                format!("version {version}, this cloudref reads version {VERSION}"),
            ));
        }
        let (w, a) = (u32_at(12) as usize, u32_at(16) as usize);
        if !(1..=64).contains(&w) || !(2..=1_000_000).contains(&a) {
            return Err(bad(
                "header",
                format!("{w} wavelengths, {a} angles: out of range"),
            ));
        }
        let size = file_size(w, a);
        if b.len() != size {
            return Err(bad(
                "size",
                format!(
                    "{} bytes, expected {size} for {w} wavelengths × {a} angles",
                    b.len()
                ),
            ));
        }
        let mut hb = [0u8; 8];
        hb.copy_from_slice(&b[size - 8..]);
        if u64::from_le_bytes(hb) != fnv1a(&b[..size - 8]) {
            return Err(bad(
                "checksum",
                "content hash does not match (file corrupted)".into(),
            ));
        }
        let mut off = 24;
        let mut take = |n: usize| -> Vec<f64> {
            let v = (0..n)
                .map(|i| {
                    let mut x = [0u8; 8];
                    x.copy_from_slice(&b[off + 8 * i..off + 8 * i + 8]);
                    f64::from_le_bytes(x)
                })
                .collect();
            off += 8 * n;
            v
        };
        let head = take(2);
        let t = PhaseTableFile {
            truncate_deg: head[0],
            extinction_eq4_per_m: head[1],
            wavelengths_nm: take(w),
            g: take(w),
            forward_fraction: take(w),
            truncated_fraction: take(w),
            extinction_per_m: take(w),
            angles_deg: take(a),
            phase: (0..w).map(|_| take(a)).collect(),
        };
        let all_finite = head
            .iter()
            .chain(&t.wavelengths_nm)
            .chain(&t.g)
            .chain(&t.forward_fraction)
            .chain(&t.truncated_fraction)
            .chain(&t.extinction_per_m)
            .chain(&t.angles_deg)
            .chain(t.phase.iter().flatten())
            .all(|v| v.is_finite());
        if !all_finite {
            return Err(bad("values", "contains NaN or infinity".into()));
        }
        if t.angles_deg[0] != 0.0
            || t.angles_deg[a - 1] != 180.0
            || t.angles_deg.windows(2).any(|p| p[1] <= p[0])
        {
            return Err(bad(
                "angles_deg",
                "must ascend strictly from 0 to 180".into(),
            ));
        }
        for i in 0..w {
            let tab = t
                .tabulated(i)
                .map_err(|e| bad(&format!("phase[{i}]"), e.to_string()))?;
            if (tab.raw_integral() - 1.0).abs() > 1e-6 {
                return Err(bad(
                    &format!("phase[{i}]"),
                    format!(
                        "integrates to {} over the sphere, not 1",
                        tab.raw_integral()
                    ),
                ));
            }
        }
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> PhaseTableFile {
        let p = 1.0 / (4.0 * std::f64::consts::PI);
        PhaseTableFile {
            truncate_deg: 5.0,
            extinction_eq4_per_m: 0.045,
            wavelengths_nm: vec![650.0, 550.0],
            g: vec![0.0, 0.0],
            forward_fraction: vec![0.1, 0.2],
            truncated_fraction: vec![0.0, 0.0],
            extinction_per_m: vec![0.03, 0.03],
            angles_deg: vec![0.0, 90.0, 180.0],
            phase: vec![vec![p; 3], vec![p; 3]],
        }
    }

    #[test]
    fn round_trip_and_validation() {
        let t = sample();
        let b = t.to_bytes();
        assert_eq!(b.len(), file_size(2, 3));
        let p = Path::new("t.bin");
        assert_eq!(PhaseTableFile::from_bytes(&b, p).unwrap(), t);
        // corrupted byte → checksum
        let mut c = b.clone();
        c[60] ^= 1;
        let e = PhaseTableFile::from_bytes(&c, p).unwrap_err().to_string();
        assert!(e.contains("checksum"), "{e}");
        // truncated → size
        let e = PhaseTableFile::from_bytes(&b[..b.len() - 8], p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("size"), "{e}");
        // wrong magic, wrong version
        let mut c = b.clone();
        c[0] = b'X';
        assert!(PhaseTableFile::from_bytes(&c, p)
            .unwrap_err()
            .to_string()
            .contains("magic"));
        let mut c = b.clone();
        c[8] = 2;
        assert!(PhaseTableFile::from_bytes(&c, p)
            .unwrap_err()
            .to_string()
            .contains("version"));
        // not normalised → rejected
        let mut t2 = sample();
        t2.phase[1] = vec![1.0; 3];
        let e = PhaseTableFile::from_bytes(&t2.to_bytes(), p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("phase[1]"), "{e}");
    }
}
