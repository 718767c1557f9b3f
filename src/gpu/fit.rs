//! The compact fit as the GPU kernel reads it (`wgsl/shader/fit.wgsl`): one
//! buffer of 32-bit words, a header then the tables, bound where the raw
//! table's quads go.
//!
//! | words | contents |
//! |---|---|
//! | 0, 1 | form (0: paper, 1: extended, 2: tapered), between-node rule (1: nodes) |
//! | 2, 3 | the t range, f32 |
//! | 4–15 | the axes φ_V, φ_L, ln t, θ: (lo, span, n) each, lo and span as the CPU's `TableAxis::locate` rounds them to f32 |
//! | 16–19 | groups, first t node, first group record, words per record |
//! | records | per group the first word of each of its 21 tables (A B1 C D X B2 P E F G H I J K L M N C2 O_v S_v Y; 0 for an absent one) and its 5 σ constants |
//! | then | the t nodes (optical depths, f32), then every table |
//!
//! Integers are stored as their bits (the shader reads them with `bitcast`).

use crate::transport::FitModel;

/// Words per group record.
const RECORD: usize = 26;

/// The fit's words (the module docs), padded to whole `vec4`s.
pub(crate) fn fit_words(fit: &FitModel) -> Vec<f32> {
    let u = f32::from_bits;
    let ax = fit.axes();
    let mut w: Vec<f32> = vec![
        u(match fit.form() {
            crate::transport::fit::Form::Paper => 0,
            crate::transport::fit::Form::Extended => 1,
            crate::transport::fit::Form::Tapered => 2,
        }),
        u((fit.interp() == crate::transport::fit::Interp::Nodes) as u32),
        fit.t_range()[0] as f32,
        fit.t_range()[1] as f32,
    ];
    for a in [&ax.phi_v, &ax.phi_l, &ax.t, &ax.theta] {
        let t = a.texel_axis();
        w.extend([t.lo, t.span, u(t.n as u32)]);
    }
    let groups = fit.groups();
    let records = 20;
    let nodes = records + groups.len() * RECORD;
    w.extend([
        u(groups.len() as u32),
        u(nodes as u32),
        u(records as u32),
        u(RECORD as u32),
    ]);
    debug_assert_eq!(w.len(), records);
    w.resize(nodes, 0.0);
    w.extend_from_slice(fit.t_nodes());
    for (g, gf) in groups.iter().enumerate() {
        let tables: [&[f32]; 21] = [
            &gf.a,
            &gf.b1,
            &gf.c,
            &gf.d,
            &gf.x,
            &gf.b2,
            &gf.p,
            &gf.cfun[0],
            &gf.cfun[1],
            &gf.cfun[2],
            &gf.cfun[3],
            &gf.cfun[4],
            &gf.cfun[5],
            &gf.cfun[6],
            &gf.cfun[7],
            &gf.cfun[8],
            &gf.n,
            &gf.c2,
            &gf.o_v,
            &gf.s_v,
            &gf.y,
        ];
        let rec = records + g * RECORD;
        for (k, t) in tables.iter().enumerate() {
            let at = if t.is_empty() { 0 } else { w.len() as u32 };
            w[rec + k] = u(at);
            w.extend_from_slice(t);
        }
        w[rec + 21..rec + 26].copy_from_slice(&gf.sigma);
    }
    w.resize(w.len().div_ceil(4) * 4, 0.0);
    w
}
