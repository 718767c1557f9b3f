//! The paper's compact canonical transport function (section 5.2): per order
//! group, analytic forms driven by small 1D/2D tables, fitted to the 5D
//! Monte-Carlo tables by weighted non-linear least squares. This is the form
//! a GPU shader evaluates (`transport = "fit"`); [`FitModel`] implements
//! [`CanonicalModel`] so the renderer reads it through the same code path as
//! the raw [`TransportTable`].
//!
//! # The forms ("paper" model)
//! ```text
//! T   = P(θ)·A(t,φ_V)·X(t,φ_L)·μ_L · ln(d + D)/ln(B + D) · exp(−(d − B)²/(2C²))
//!       B = B1(t,φ_V) − B2(t,φ_L),  C = C(t,φ_V),  D = D(t,φ_V)
//! c_x = A_x ln(1 + E d) + B_x,   A_x = F sinψ_V sin(G φ_L),   B_x = H sinψ_V sin φ_L
//! c_z = A_z ln(1 + E d) + B_z,   A_z = I + J[cosψ_V sin(K φ_L) + L φ_L],   B_z = M + N cosψ_V
//!       E..M = E(φ_V)..M(φ_V),  N = N(φ_V, φ_L)
//! σ   = O + Q t ln(1 + R d) + S ln(1 + Tσ t)      (5 constants per group)
//! ```
//! θ is the scattering angle between the sunlight and the radiance:
//! cos θ = −(μ_L μ_V + sin φ_L sin φ_V cos ψ_V) (cos θ = 1 forward), P ≡ 1
//! for the last group (31+). The paper writes the tables as functions of
//! μ_V and μ_L; cloudref samples them uniformly in the *angles* φ_V, φ_L
//! and in ln t, on the Monte-Carlo table's own nodes (the data carry no
//! information between them), and P uniformly in θ.
//!
//! Lengths are optical depths of the physical medium, as in the tables.
//!
//! # Evaluation (f32, GPU texture rules)
//! Inputs are clamped to the fitted domain like the table's lookup: μ_V to
//! [−1, 1], μ_L to [0, 1], ψ_V wrapped to (−π, π], t to [t_min, t_max] of
//! the source table, d to [0, t]. Each table is sampled with the rule of
//! [`crate::transport::TableAxis::locate`] (texel centres on the samples,
//! clamp-to-edge) and bilinear weights; a 2D table `v[j][i]` (second axis
//! slow) blends as `(1−w_j)((1−w_i)v00 + w_i v10) + w_j((1−w_i)v01 + w_i v11)`.
//!
//! # Guards (why the result is always finite and ≥ 0)
//! * A, X, P are clamped to ≥ 0 (they are fitted as exponentials, so > 0);
//! * D is clamped to ≥ 1 (fitted as 1 + e^δ), so ln(d + D) ≥ 0 for d ≥ 0;
//! * the denominator is ln(max(B + D, 1 + 10⁻³)) ≥ 9.995·10⁻⁴ (B may be
//!   negative: a peak above the lit face);
//! * 2C² is clamped to ≥ 10⁻⁶; the exponent is ≤ 0;
//! * E, R, Tσ are clamped to ≥ 0 and the logs are `ln_1p`; σ is clamped ≥ 0;
//! * any non-finite T (only reachable from a corrupt file, which the loader
//!   rejects anyway) is returned as 0.

mod file;
mod lm;
mod plots;
mod report;
mod solve;

pub use file::{FIT_FORMAT_VERSION, FIT_MAGIC};
pub use lm::LmReport;
pub use plots::plot_fig8;
pub use report::{accuracy_report, GroupAccuracy};
pub use solve::{fit_table, FitOptions, GroupFitStats};

use super::model::CanonicalModel;
use super::{Canonical, TableAxis, TransportTable, N_GROUPS};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The names of the T tables of a group, in storage order.
pub const T_TABLES: [&str; 7] = ["A", "B1", "C", "D", "X", "B2", "P"];
/// The names of the collector-centre 1D tables (functions of φ_V), in order.
pub const C_TABLES: [&str; 9] = ["E", "F", "G", "H", "I", "J", "K", "L", "M"];
/// The names of the σ constants, in order.
pub const SIGMA_CONSTS: [&str; 5] = ["O", "Q", "R", "S", "Tsigma"];

/// The fit's sampling axes (shared by all groups).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitAxes {
    /// φ_V = acos μ_V over [0, π].
    pub phi_v: TableAxis,
    /// φ_L = acos μ_L over [0, π/2].
    pub phi_l: TableAxis,
    /// ln t over [ln t_min, ln t_max].
    pub t: TableAxis,
    /// Scattering angle θ over [0, π] (P's axis).
    pub theta: TableAxis,
}

/// One group's fitted tables (f32, as a GPU holds them).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct GroupFit {
    /// A, B1, C, D on (φ_V, t): `[t][phi_v]`.
    pub a: Vec<f32>,
    /// B1 (see `a`).
    pub b1: Vec<f32>,
    /// C (see `a`).
    pub c: Vec<f32>,
    /// D (see `a`).
    pub d: Vec<f32>,
    /// X on (φ_L, t): `[t][phi_l]`.
    pub x: Vec<f32>,
    /// B2 (see `x`).
    pub b2: Vec<f32>,
    /// P on θ (all ones for the 31+ group).
    pub p: Vec<f32>,
    /// E..M on φ_V, in [`C_TABLES`] order.
    pub cfun: [Vec<f32>; 9],
    /// N on (φ_V, φ_L): `[phi_l][phi_v]`.
    pub n: Vec<f32>,
    /// O, Q, R, S, Tσ.
    pub sigma: [f32; 5],
}

/// The compact canonical transport function: all groups' tables.
#[derive(Clone, Debug, PartialEq)]
pub struct FitModel {
    /// The form ("paper").
    pub form: String,
    /// Sampling axes.
    pub axes: FitAxes,
    /// Per group, in [`super::ORDER_GROUPS`] order.
    pub groups: Vec<GroupFit>,
    /// Slab thickness domain [t_min, t_max] (optical depths).
    pub t_range: [f64; 2],
    name: String,
}

/// Default number of θ samples for P (5° steps).
pub const DEFAULT_N_THETA: usize = 37;

impl FitAxes {
    /// The axes for a table: its own φ_V, φ_L, t nodes and `n_theta` θ samples.
    pub fn for_table(table: &TransportTable, n_theta: usize) -> FitAxes {
        let a = table.axes();
        FitAxes {
            phi_v: a[0].clone(),
            phi_l: a[2].clone(),
            t: a[4].clone(),
            theta: TableAxis {
                name: "theta".into(),
                coordinate: "theta = acos(-(mu_l mu_v + sin phi_l sin phi_v cos psi_v))".into(),
                lo: 0.0,
                hi: PI,
                n: n_theta,
            },
        }
    }
}

#[inline]
fn lin1(axis: &TableAxis, v: &[f32], x: f32) -> f32 {
    let (i, w) = axis.locate(x);
    let j = (i + 1).min(axis.n - 1);
    (1.0 - w) * v[i] + w * v[j]
}

#[inline]
fn lin2(ax: &TableAxis, ay: &TableAxis, v: &[f32], x: f32, y: f32) -> f32 {
    let (i, wi) = ax.locate(x);
    let (j, wj) = ay.locate(y);
    let i1 = (i + 1).min(ax.n - 1);
    let j1 = (j + 1).min(ay.n - 1);
    let n = ax.n;
    (1.0 - wj) * ((1.0 - wi) * v[j * n + i] + wi * v[j * n + i1])
        + wj * ((1.0 - wi) * v[j1 * n + i] + wi * v[j1 * n + i1])
}

/// The inputs of one evaluation after clamping, shared by all groups.
#[derive(Clone, Copy, Debug)]
pub struct FitInputs {
    /// φ_V (rad).
    pub phi_v: f32,
    /// ψ_V wrapped to (−π, π].
    pub psi: f32,
    /// φ_L (rad).
    pub phi_l: f32,
    /// μ_L.
    pub mu_l: f32,
    /// d clamped to [0, t].
    pub d: f32,
    /// t clamped to the domain.
    pub t: f32,
    /// ln t.
    pub ln_t: f32,
    /// Scattering angle θ (rad).
    pub theta: f32,
}

impl FitModel {
    /// Builds a model from fitted tables (checks shapes; see [`Self::validate`]).
    pub fn new(
        form: &str,
        axes: FitAxes,
        groups: Vec<GroupFit>,
        t_range: [f64; 2],
    ) -> crate::Result<Self> {
        let m = FitModel {
            name: format!("fit:{form}"),
            form: form.into(),
            axes,
            groups,
            t_range,
        };
        m.validate()?;
        Ok(m)
    }

    /// Checks table shapes and that every value is finite.
    pub fn validate(&self) -> crate::Result<()> {
        let bad = |m: String| {
            Err(crate::Error::arg(
                "fit model",
                m,
                "refit with `cloudref fit --table FILE.ctt -o FILE.ctf`",
            ))
        };
        if self.groups.len() != N_GROUPS {
            return bad(format!("{} groups, need {N_GROUPS}", self.groups.len()));
        }
        let (nv, nl, nt, nth) = (
            self.axes.phi_v.n,
            self.axes.phi_l.n,
            self.axes.t.n,
            self.axes.theta.n,
        );
        if nv < 2 || nl < 2 || nt < 2 || nth < 2 {
            return bad("every axis needs ≥ 2 samples".into());
        }
        if !(self.t_range[0] > 0.0 && self.t_range[1] > self.t_range[0]) {
            return bad(format!("bad t range {:?}", self.t_range));
        }
        for (g, gf) in self.groups.iter().enumerate() {
            for (name, v, n) in gf.tables() {
                let want = match name {
                    "A" | "B1" | "C" | "D" => nv * nt,
                    "X" | "B2" => nl * nt,
                    "P" => nth,
                    "N" => nv * nl,
                    "sigma" => 5,
                    _ => nv,
                };
                if n != want {
                    return bad(format!("group {g} table {name}: {n} values, need {want}"));
                }
                if v.iter().any(|x| !x.is_finite()) {
                    return bad(format!("group {g} table {name}: non-finite value"));
                }
            }
        }
        Ok(())
    }

    /// The same model with every table value rounded to f16 (round to
    /// nearest even) and back: what a GPU port holding the tables in half
    /// precision evaluates. `cloudref fit --fit F --report --f16` reports
    /// its accuracy.
    pub fn quantized_f16(&self) -> FitModel {
        let q = |v: &[f32]| -> Vec<f32> {
            v.iter().map(|&x| half::f16::from_f32(x).to_f32()).collect()
        };
        let groups = self
            .groups
            .iter()
            .map(|g| {
                let mut o = g.clone();
                for (name, v, _) in g.tables() {
                    // set_table only fails on unknown names or a wrong sigma
                    // length, impossible for names taken from `tables()`
                    let _ = o.set_table(name, q(v));
                }
                o
            })
            .collect();
        FitModel {
            name: format!("{}-f16", self.name),
            form: self.form.clone(),
            axes: self.axes.clone(),
            groups,
            t_range: self.t_range,
        }
    }

    /// Clamps and converts the inputs (see the module docs).
    #[inline]
    pub fn inputs(&self, mu_v: f32, psi_v: f32, mu_l: f32, d_tau: f32, t_tau: f32) -> FitInputs {
        let mu_v = if mu_v.is_nan() {
            1.0
        } else {
            mu_v.clamp(-1.0, 1.0)
        };
        let mu_l = if mu_l.is_nan() {
            1.0
        } else {
            mu_l.clamp(0.0, 1.0)
        };
        let psi = if psi_v.is_finite() {
            psi_v.sin().atan2(psi_v.cos())
        } else {
            0.0
        };
        let (t0, t1) = (self.t_range[0] as f32, self.t_range[1] as f32);
        let t = if t_tau.is_nan() {
            t0
        } else {
            t_tau.clamp(t0, t1)
        };
        let d = if d_tau.is_nan() {
            0.0
        } else {
            d_tau.clamp(0.0, t)
        };
        let phi_v = mu_v.acos();
        let phi_l = mu_l.acos();
        let sv = (1.0 - mu_v * mu_v).max(0.0).sqrt();
        let sl = (1.0 - mu_l * mu_l).max(0.0).sqrt();
        let cos_theta = (-(mu_l * mu_v + sl * sv * psi.cos())).clamp(-1.0, 1.0);
        FitInputs {
            phi_v,
            psi,
            phi_l,
            mu_l,
            d,
            t,
            ln_t: t.ln(),
            theta: cos_theta.acos(),
        }
    }

    /// Evaluates group `g` at prepared inputs (f32, the shader's arithmetic).
    #[inline]
    pub fn eval(&self, g: usize, x: &FitInputs) -> Canonical {
        let Some(gf) = self.groups.get(g) else {
            return Canonical::default();
        };
        let ax = &self.axes;
        let a = lin2(&ax.phi_v, &ax.t, &gf.a, x.phi_v, x.ln_t).max(0.0);
        let b1 = lin2(&ax.phi_v, &ax.t, &gf.b1, x.phi_v, x.ln_t);
        let c = lin2(&ax.phi_v, &ax.t, &gf.c, x.phi_v, x.ln_t);
        let dd = lin2(&ax.phi_v, &ax.t, &gf.d, x.phi_v, x.ln_t).max(1.0);
        let xx = lin2(&ax.phi_l, &ax.t, &gf.x, x.phi_l, x.ln_t).max(0.0);
        let b2 = lin2(&ax.phi_l, &ax.t, &gf.b2, x.phi_l, x.ln_t);
        let p = lin1(&ax.theta, &gf.p, x.theta).max(0.0);
        let b = b1 - b2;
        let num = (x.d + dd).ln();
        let den = (b + dd).max(1.0 + 1e-3).ln();
        let two_c2 = (2.0 * c * c).max(1e-6);
        let gauss = (-(x.d - b) * (x.d - b) / two_c2).exp();
        let t = p * a * xx * x.mu_l * (num / den) * gauss;
        let t = if t.is_finite() { t.max(0.0) } else { 0.0 };

        let f = |k: usize| lin1(&ax.phi_v, &gf.cfun[k], x.phi_v);
        let (e, ff, gg, h, i, j, kk, l, m) = (
            f(0).max(0.0),
            f(1),
            f(2),
            f(3),
            f(4),
            f(5),
            f(6),
            f(7),
            f(8),
        );
        let n = lin2(&ax.phi_v, &ax.phi_l, &gf.n, x.phi_v, x.phi_l);
        let lg = (e * x.d).ln_1p();
        let (sp, cp) = x.psi.sin_cos();
        let cx = ff * sp * (gg * x.phi_l).sin() * lg + h * sp * x.phi_l.sin();
        let cz = (i + j * (cp * (kk * x.phi_l).sin() + l * x.phi_l)) * lg + m + n * cp;
        let s = &gf.sigma;
        let sigma = s[0]
            + s[1] * x.t * (s[2].max(0.0) * x.d).ln_1p()
            + s[3] * (s[4].max(0.0) * x.t).ln_1p();
        Canonical {
            t,
            cx,
            cz,
            sigma: sigma.max(0.0),
        }
    }
}

impl GroupFit {
    /// Every table of the group with its name and length, in storage order:
    /// A B1 C D X B2 P E F G H I J K L M N sigma.
    pub fn tables(&self) -> Vec<(&'static str, &[f32], usize)> {
        let mut v: Vec<(&'static str, &[f32], usize)> = vec![
            ("A", &self.a, self.a.len()),
            ("B1", &self.b1, self.b1.len()),
            ("C", &self.c, self.c.len()),
            ("D", &self.d, self.d.len()),
            ("X", &self.x, self.x.len()),
            ("B2", &self.b2, self.b2.len()),
            ("P", &self.p, self.p.len()),
        ];
        for (k, name) in C_TABLES.iter().enumerate() {
            v.push((name, &self.cfun[k], self.cfun[k].len()));
        }
        v.push(("N", &self.n, self.n.len()));
        v.push(("sigma", &self.sigma, 5));
        v
    }

    /// Replaces the table called `name` (see [`Self::tables`]) by `v`; the
    /// length is checked by [`FitModel::new`] (sigma must have 5 values).
    pub fn set_table(&mut self, name: &str, v: Vec<f32>) -> std::result::Result<(), String> {
        if name == "sigma" {
            if v.len() != 5 {
                return Err(format!("sigma has {} constants, need 5", v.len()));
            }
            self.sigma.copy_from_slice(&v);
            return Ok(());
        }
        let k = self
            .tables()
            .iter()
            .position(|t| t.0 == name)
            .ok_or_else(|| format!("unknown fit table {name:?}"))?;
        *self.table_mut(k) = v;
        Ok(())
    }

    /// Mutable access to table `k` of [`Self::tables`]' order.
    fn table_mut(&mut self, k: usize) -> &mut Vec<f32> {
        match k {
            0 => &mut self.a,
            1 => &mut self.b1,
            2 => &mut self.c,
            3 => &mut self.d,
            4 => &mut self.x,
            5 => &mut self.b2,
            6 => &mut self.p,
            7..=15 => &mut self.cfun[k - 7],
            _ => &mut self.n,
        }
    }
}

impl CanonicalModel for FitModel {
    fn lookup(
        &self,
        group: usize,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> Canonical {
        let x = self.inputs(mu_v, psi_v, mu_l, d_tau, t_tau);
        self.eval(group, &x)
    }

    fn lookup_all(
        &self,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> [Canonical; N_GROUPS] {
        let x = self.inputs(mu_v, psi_v, mu_l, d_tau, t_tau);
        std::array::from_fn(|g| self.eval(g, &x))
    }

    fn name(&self) -> &str {
        &self.name
    }
}
