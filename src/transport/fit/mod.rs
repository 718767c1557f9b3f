//! The paper's compact canonical transport function (section 5.2): per order
//! group, analytic forms driven by small 1D/2D tables, fitted to the 5D
//! Monte-Carlo tables by weighted non-linear least squares. This is the form
//! a GPU shader evaluates (`transport = "fit"`); [`FitModel`] implements
//! [`CanonicalModel`] so the renderer reads it through the same code path as
//! the raw [`TransportTable`].
//!
//! # The forms ("paper" model, the default)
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
//! The "extended" form ([`Form::Extended`]) adds C2(t, φ_L) as a factor of
//! C and O_v(φ_V), S_v(φ_V) to σ's O and S (docs/fit.md: what the paper's
//! form misses, measured).
//!
//! # Between the nodes ([`Interp`])
//! The paper's rule filters the parameters A, B1, C, D bilinearly and
//! evaluates the formula once ([`Interp::Params`]); where neighbouring nodes
//! describe different depth profiles the interpolated Gaussian collapses or
//! spikes (up to 10²⁷ off, docs/fit.md). [`Interp::Nodes`] (the fit's
//! default) evaluates the depth profile with each of the 4 surrounding
//! (φ_V, ln t) nodes' parameters at the same relative depth d/t and blends
//! the results, so the fit follows the table's own interpolation.
//!
//! # Evaluation (f32, GPU texture rules)
//! Inputs are clamped to the fitted domain like the table's lookup: μ_V to
//! [−1, 1], μ_L to [0, 1], ψ_V wrapped to (−π, π], t to [t_min, t_max] of
//! the source table, d to [0, t]. Each table is sampled with the rule of
//! [`crate::transport::TableAxis::locate`] (texel centres on the samples,
//! clamp-to-edge) and bilinear weights; a 2D table `v[j][i]` (second axis
//! slow) blends as `(1−w_j)((1−w_i)v00 + w_i v10) + w_j((1−w_i)v01 + w_i v11)`.
//! The arc cosines, sines, cosines, logarithms and the exponential are the
//! kernel's f32 functions of [`crate::shader::math`] (`acos_f32`,
//! `sin_cos_f32`, `atan2_f32`, `log_f32`, `ln_1p_f32`, `exp_f32`), not the
//! platform libm, so a GPU port reproduces them bit for bit.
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
use super::{Canonical, Group, TableAxis, TransportTable, N_GROUPS};
use crate::shader::math::{acos_f32, atan2_f32, exp_f32, ln_1p_f32, log_f32, sin_cos_f32};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The names of the T tables of a group, in storage order.
pub const T_TABLES: [&str; 7] = ["A", "B1", "C", "D", "X", "B2", "P"];
/// The names of the collector-centre 1D tables (functions of φ_V), in order.
pub const C_TABLES: [&str; 9] = ["E", "F", "G", "H", "I", "J", "K", "L", "M"];
/// The names of the σ constants, in order.
pub const SIGMA_CONSTS: [&str; 5] = ["O", "Q", "R", "S", "Tsigma"];
/// The extra tables of the "extended" form, in storage order (after `N`,
/// before `sigma`): C2 on (φ_L, t), O_v and S_v on φ_V.
pub const EXTENDED_TABLES: [&str; 3] = ["C2", "O_v", "S_v"];
/// The extra table of the "tapered" form (after `N`, before `sigma`): the
/// far-face exponent Y on (φ_V, t).
pub const TAPERED_TABLES: [&str; 1] = ["Y"];

/// The analytic form of a fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Form {
    /// The paper's forms exactly (section 5.2).
    #[default]
    Paper,
    /// The paper's forms plus the μ_L dependence of the Gaussian width,
    /// C = C(t, φ_V)·C2(t, φ_L), and σ's O and S as functions of φ_V:
    /// σ = O + O_v(φ_V) + Q t ln(1 + R d) + (S + S_v(φ_V)) ln(1 + Tσ t).
    Extended,
    /// The paper's forms with T's depth profile times a far-face taper
    /// (1 − d/t)^Y, Y = Y(t, φ_V) ≥ 0: seen toward the lit face the high
    /// orders' profiles have a broad top and vanish at the far face, which
    /// the log-Gaussian alone cannot follow (`docs/fit.md`).
    Tapered,
}

impl Form {
    /// The form's name ("paper", "extended").
    pub fn name(self) -> &'static str {
        match self {
            Form::Paper => "paper",
            Form::Extended => "extended",
            Form::Tapered => "tapered",
        }
    }
    /// Parses a form name.
    pub fn parse(s: &str) -> Option<Form> {
        match s {
            "paper" => Some(Form::Paper),
            "extended" => Some(Form::Extended),
            "tapered" => Some(Form::Tapered),
            _ => None,
        }
    }
}

/// How the per-(φ_V, ln t) parameter tables A, B1, C, D are read between
/// their nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Interp {
    /// The paper's (and fit file version 1's) rule, hence the enum's
    /// `Default` (a version-1 header has no `interp`); [`FitOptions`]'s
    /// default is [`Interp::Nodes`]. The parameters are
    /// bilinearly interpolated (one hardware-filtered texture fetch each),
    /// then the formula is evaluated once. Between nodes whose depth
    /// profiles differ, the interpolated Gaussian can collapse to 0 or
    /// peak in the wrong place (docs/fit.md).
    #[default]
    Params,
    /// The formula's depth profile is evaluated with each of the 4
    /// surrounding (φ_V, ln t) nodes' parameters (A, B1, C, D at the node,
    /// X, B2, C2 at φ_L on the node's t row, d at the same relative depth
    /// d·t_k/t as the table's d axis) and the 4 results are blended with
    /// the bilinear weights: between nodes the fit follows the table's own
    /// interpolation, with the node errors. 4 unfiltered fetches per table.
    Nodes,
}

impl Interp {
    /// The rule's name ("params", "nodes").
    pub fn name(self) -> &'static str {
        match self {
            Interp::Params => "params",
            Interp::Nodes => "nodes",
        }
    }
    /// Parses a rule name.
    pub fn parse(s: &str) -> Option<Interp> {
        match s {
            "params" => Some(Interp::Params),
            "nodes" => Some(Interp::Nodes),
            _ => None,
        }
    }
}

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
    /// Extended form only (empty for "paper"): C2 on (φ_L, t), `[t][phi_l]`.
    pub c2: Vec<f32>,
    /// Extended form only: O_v on φ_V (added to O).
    pub o_v: Vec<f32>,
    /// Extended form only: S_v on φ_V (added to S).
    pub s_v: Vec<f32>,
    /// Tapered form only (empty otherwise): Y on (φ_V, t), `[t][phi_v]`.
    pub y: Vec<f32>,
    /// O, Q, R, S, Tσ.
    pub sigma: [f32; 5],
}

/// The compact canonical transport function: all groups' tables.
///
/// The fields are private: the name is derived from the form and the
/// between-node rule, the t nodes from the axes, and the tables' shapes are
/// checked against the axes once, by [`FitModel::new`] (which every other
/// constructor goes through); they are read through accessors.
#[derive(Clone, Debug, PartialEq)]
pub struct FitModel {
    form: Form,
    interp: Interp,
    axes: FitAxes,
    groups: Vec<GroupFit>,
    t_range: [f64; 2],
    name: String,
    /// t at the nodes of the t axis (optical depths, f32), for `Interp::Nodes`.
    t_nodes: Vec<f32>,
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
        form: Form,
        interp: Interp,
        axes: FitAxes,
        groups: Vec<GroupFit>,
        t_range: [f64; 2],
    ) -> crate::Result<Self> {
        let t_nodes = (0..axes.t.n).map(|j| axes.t.at(j).exp() as f32).collect();
        let m = FitModel {
            name: Self::model_name(form, interp),
            form,
            interp,
            axes,
            groups,
            t_range,
            t_nodes,
        };
        m.validate()?;
        Ok(m)
    }

    /// `fit:paper` (parameters interpolated, the paper's rule), or
    /// `fit:FORM+nodes` (see [`Interp::Nodes`]).
    fn model_name(form: Form, interp: Interp) -> String {
        match interp {
            Interp::Params => format!("fit:{}", form.name()),
            Interp::Nodes => format!("fit:{}+nodes", form.name()),
        }
    }

    /// The same tables read with another between-node rule.
    pub fn with_interp(&self, interp: Interp) -> FitModel {
        FitModel {
            name: Self::model_name(self.form, interp),
            interp,
            ..self.clone()
        }
    }

    /// The analytic form.
    #[inline]
    pub fn form(&self) -> Form {
        self.form
    }

    /// How A, B1, C, D are read between their nodes.
    #[inline]
    pub fn interp(&self) -> Interp {
        self.interp
    }

    /// Sampling axes.
    #[inline]
    pub fn axes(&self) -> &FitAxes {
        &self.axes
    }

    /// Per group, in [`super::ORDER_GROUPS`] order.
    #[inline]
    pub fn groups(&self) -> &[GroupFit] {
        &self.groups
    }

    /// Slab thickness domain [t_min, t_max] (optical depths).
    #[inline]
    pub fn t_range(&self) -> [f64; 2] {
        self.t_range
    }

    /// The t of the t axis' nodes (optical depths, f32): t_k = exp(ln t_min +
    /// (ln t_max − ln t_min)·k/(n − 1)), computed in f64 and rounded.
    pub fn t_nodes(&self) -> &[f32] {
        &self.t_nodes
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
            let ext = !gf.c2.is_empty() || !gf.o_v.is_empty() || !gf.s_v.is_empty();
            if ext != (self.form == Form::Extended) {
                return bad(format!(
                    "group {g}: the tables C2, O_v, S_v belong to the extended form only (form {})",
                    self.form.name()
                ));
            }
            if gf.y.is_empty() == (self.form == Form::Tapered) {
                return bad(format!(
                    "group {g}: the table Y belongs to the tapered form only (form {})",
                    self.form.name()
                ));
            }
            for (name, v, n) in gf.tables() {
                let want = match name {
                    "A" | "B1" | "C" | "D" | "Y" => nv * nt,
                    "X" | "B2" | "C2" => nl * nt,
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
            groups,
            ..self.clone()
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
            let (s, c) = sin_cos_f32(psi_v);
            atan2_f32(s, c)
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
        let phi_v = acos_f32(mu_v);
        let phi_l = acos_f32(mu_l);
        let sv = (1.0 - mu_v * mu_v).max(0.0).sqrt();
        let sl = (1.0 - mu_l * mu_l).max(0.0).sqrt();
        let cos_theta = (-(mu_l * mu_v + sl * sv * sin_cos_f32(psi).1)).clamp(-1.0, 1.0);
        FitInputs {
            phi_v,
            psi,
            phi_l,
            mu_l,
            d,
            t,
            ln_t: log_f32(t),
            theta: acos_f32(cos_theta),
        }
    }

    /// Evaluates group `group` at prepared inputs (f32, the shader's
    /// arithmetic); an invalid group gives zeros.
    #[inline]
    pub fn eval(&self, group: Group, x: &FitInputs) -> Canonical {
        let Some(gf) = self.groups.get(group.index()) else {
            return Canonical::default();
        };
        let ax = &self.axes;
        let p = lin1(&ax.theta, &gf.p, x.theta).max(0.0);
        let profile = match self.interp {
            Interp::Params => self.profile_params(gf, x),
            Interp::Nodes => self.profile_nodes(gf, x),
        };
        let t = p * x.mu_l * profile;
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
        let lg = ln_1p_f32(e * x.d);
        let (sp, cp) = sin_cos_f32(x.psi);
        let sin = |a: f32| sin_cos_f32(a).0;
        let cx = ff * sp * sin(gg * x.phi_l) * lg + h * sp * sin(x.phi_l);
        let cz = (i + j * (cp * sin(kk * x.phi_l) + l * x.phi_l)) * lg + m + n * cp;
        let s = &gf.sigma;
        let (o, ss) = if self.form == Form::Extended {
            (
                s[0] + lin1(&ax.phi_v, &gf.o_v, x.phi_v),
                s[3] + lin1(&ax.phi_v, &gf.s_v, x.phi_v),
            )
        } else {
            (s[0], s[3])
        };
        let sigma =
            o + s[1] * x.t * ln_1p_f32(s[2].max(0.0) * x.d) + ss * ln_1p_f32(s[4].max(0.0) * x.t);
        Canonical {
            t,
            cx,
            cz,
            sigma: sigma.max(0.0),
        }
    }

    /// The tapered form's far-face factor `(1 − d/t)^Y` at `rel = d/t`:
    /// `exp_f32(Y · log_f32(max(1 − rel, 10⁻¹²)))`, 1 for Y ≤ 0 (every
    /// other form).
    #[inline]
    fn taper(y: f32, rel: f32) -> f32 {
        if y > 0.0 {
            exp_f32(y * log_f32((1.0 - rel).max(1e-12)))
        } else {
            1.0
        }
    }

    /// A·X · ln(d + D)/ln(B + D) · exp(−(d − B)²/(2C²)) with the guards of
    /// the module docs (not yet multiplied by P·μ_L).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn depth_profile(a: f32, b1: f32, c: f32, dd: f32, xx: f32, b2: f32, d: f32) -> f32 {
        let (a, dd, xx) = (a.max(0.0), dd.max(1.0), xx.max(0.0));
        let b = b1 - b2;
        let num = log_f32(d + dd);
        let den = log_f32((b + dd).max(1.0 + 1e-3));
        let two_c2 = (2.0 * c * c).max(1e-6);
        let gauss = exp_f32(-(d - b) * (d - b) / two_c2);
        a * xx * (num / den) * gauss
    }

    /// [`Interp::Params`]: every parameter interpolated, one profile.
    #[inline]
    fn profile_params(&self, gf: &GroupFit, x: &FitInputs) -> f32 {
        let ax = &self.axes;
        let a = lin2(&ax.phi_v, &ax.t, &gf.a, x.phi_v, x.ln_t);
        let b1 = lin2(&ax.phi_v, &ax.t, &gf.b1, x.phi_v, x.ln_t);
        let mut c = lin2(&ax.phi_v, &ax.t, &gf.c, x.phi_v, x.ln_t);
        if self.form == Form::Extended {
            c *= lin2(&ax.phi_l, &ax.t, &gf.c2, x.phi_l, x.ln_t);
        }
        let dd = lin2(&ax.phi_v, &ax.t, &gf.d, x.phi_v, x.ln_t);
        let xx = lin2(&ax.phi_l, &ax.t, &gf.x, x.phi_l, x.ln_t);
        let b2 = lin2(&ax.phi_l, &ax.t, &gf.b2, x.phi_l, x.ln_t);
        let prof = Self::depth_profile(a, b1, c, dd, xx, b2, x.d);
        if self.form == Form::Tapered {
            let y = lin2(&ax.phi_v, &ax.t, &gf.y, x.phi_v, x.ln_t);
            prof * Self::taper(y, x.d / x.t)
        } else {
            prof
        }
    }

    /// [`Interp::Nodes`]: one profile per surrounding (φ_V, ln t) node, at
    /// the node's t (d scaled to the same d/t), blended linearly along φ_V,
    /// P_j = (1−w_v)P0j + w_v P1j, then along t with the table's rule,
    /// `t_log(P_0, P_1, w_t)` (`shader::lookup`: ln T linear in ln t).
    #[inline]
    fn profile_nodes(&self, gf: &GroupFit, x: &FitInputs) -> f32 {
        let ax = &self.axes;
        let (nv, nl) = (ax.phi_v.n, ax.phi_l.n);
        let (iv, wv) = ax.phi_v.locate(x.phi_v);
        let (it, wt) = ax.t.locate(x.ln_t);
        let (il, wl) = ax.phi_l.locate(x.phi_l);
        let (iv1, it1, il1) = (
            (iv + 1).min(nv - 1),
            (it + 1).min(ax.t.n - 1),
            (il + 1).min(nl - 1),
        );
        let rel = x.d / x.t;
        let ext = self.form == Form::Extended;
        let tapered = self.form == Form::Tapered;
        let node = |jv: usize, jt: usize| {
            let k = jt * nv + jv;
            let row = |v: &[f32]| (1.0 - wl) * v[jt * nl + il] + wl * v[jt * nl + il1];
            let c = if ext { gf.c[k] * row(&gf.c2) } else { gf.c[k] };
            let d = (rel * self.t_nodes[jt]).min(self.t_nodes[jt]);
            let prof =
                Self::depth_profile(gf.a[k], gf.b1[k], c, gf.d[k], row(&gf.x), row(&gf.b2), d);
            if tapered {
                prof * Self::taper(gf.y[k], rel)
            } else {
                prof
            }
        };
        let lo = (1.0 - wv) * node(iv, it) + wv * node(iv1, it);
        let hi = (1.0 - wv) * node(iv, it1) + wv * node(iv1, it1);
        crate::shader::lookup::t_log(lo, hi, wt)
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
        if !self.c2.is_empty() || !self.o_v.is_empty() || !self.s_v.is_empty() {
            v.push(("C2", &self.c2, self.c2.len()));
            v.push(("O_v", &self.o_v, self.o_v.len()));
            v.push(("S_v", &self.s_v, self.s_v.len()));
        }
        if !self.y.is_empty() {
            v.push(("Y", &self.y, self.y.len()));
        }
        v.push(("sigma", &self.sigma, 5));
        v
    }

    /// The table names of a form, in storage order.
    pub fn table_names(form: Form) -> Vec<&'static str> {
        let mut v: Vec<&'static str> = T_TABLES.to_vec();
        v.extend_from_slice(&C_TABLES);
        v.push("N");
        if form == Form::Extended {
            v.extend_from_slice(&EXTENDED_TABLES);
        }
        if form == Form::Tapered {
            v.extend_from_slice(&TAPERED_TABLES);
        }
        v.push("sigma");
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
        *self
            .table_mut(name)
            .ok_or_else(|| format!("unknown fit table {name:?}"))? = v;
        Ok(())
    }

    /// Mutable access to the table called `name` (not `sigma`).
    fn table_mut(&mut self, name: &str) -> Option<&mut Vec<f32>> {
        Some(match name {
            "A" => &mut self.a,
            "B1" => &mut self.b1,
            "C" => &mut self.c,
            "D" => &mut self.d,
            "X" => &mut self.x,
            "B2" => &mut self.b2,
            "P" => &mut self.p,
            "N" => &mut self.n,
            "C2" => &mut self.c2,
            "O_v" => &mut self.o_v,
            "S_v" => &mut self.s_v,
            "Y" => &mut self.y,
            _ => {
                let k = C_TABLES.iter().position(|c| *c == name)?;
                &mut self.cfun[k]
            }
        })
    }
}

impl CanonicalModel for FitModel {
    fn lookup(
        &self,
        group: Group,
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
        std::array::from_fn(|g| self.eval(Group::new(g), &x))
    }

    fn name(&self) -> &str {
        &self.name
    }

    fn as_fit(&self) -> Option<&FitModel> {
        Some(self)
    }
}
