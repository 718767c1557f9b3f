//! A small damped Gauss–Newton (Levenberg–Marquardt) solver for sparse
//! least-squares problems: each residual depends on a handful of parameters
//! (the nodes of the fit's small tables), so the Jacobian is stored by rows
//! and the normal equations JᵀJ are accumulated densely (a few hundred
//! parameters) and solved by Cholesky. f64, serial, deterministic.

/// Residuals and their sparse Jacobian rows.
#[derive(Default)]
pub struct System {
    /// Residual values.
    pub r: Vec<f64>,
    idx: Vec<u32>,
    val: Vec<f64>,
    start: Vec<usize>,
}

impl System {
    /// Clears for a new evaluation.
    pub fn clear(&mut self) {
        self.r.clear();
        self.idx.clear();
        self.val.clear();
        self.start.clear();
    }
    /// Appends a residual with its nonzero derivatives (parameter, ∂r/∂p).
    pub fn push(&mut self, r: f64, jac: &[(usize, f64)]) {
        self.start.push(self.idx.len());
        self.r.push(r);
        for &(i, v) in jac {
            self.idx.push(i as u32);
            self.val.push(v);
        }
    }
    /// Sum of squared residuals.
    pub fn cost(&self) -> f64 {
        self.r.iter().map(|x| x * x).sum()
    }
    fn row(&self, k: usize) -> (&[u32], &[f64]) {
        let a = self.start[k];
        let b = self.start.get(k + 1).copied().unwrap_or(self.idx.len());
        (&self.idx[a..b], &self.val[a..b])
    }
}

/// Outcome of a solve.
#[derive(Clone, Copy, Debug)]
pub struct LmReport {
    /// Accepted iterations.
    pub iterations: usize,
    /// Final sum of squared residuals.
    pub cost: f64,
    /// Initial sum of squared residuals.
    pub initial_cost: f64,
}

/// Minimises Σ r² over `p` (in place). `eval(p, sys)` fills residuals and
/// Jacobian rows; `clamp(p)` projects onto the allowed box after each step.
pub fn solve(
    p: &mut [f64],
    max_iter: usize,
    mut eval: impl FnMut(&[f64], &mut System),
    clamp: impl Fn(&mut [f64]),
) -> LmReport {
    let n = p.len();
    let mut sys = System::default();
    eval(p, &mut sys);
    let initial_cost = sys.cost();
    let mut cost = initial_cost;
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut trial = vec![0.0; n];
    let mut tsys = System::default();
    let mut jtj = vec![0.0; n * n];
    let mut g = vec![0.0; n];
    for _ in 0..max_iter {
        if !cost.is_finite() {
            break;
        }
        // normal equations
        jtj.iter_mut().for_each(|x| *x = 0.0);
        g.iter_mut().for_each(|x| *x = 0.0);
        for k in 0..sys.r.len() {
            let (ix, v) = sys.row(k);
            let rk = sys.r[k];
            for a in 0..ix.len() {
                let ia = ix[a] as usize;
                g[ia] += v[a] * rk;
                for b in 0..ix.len() {
                    jtj[ia * n + ix[b] as usize] += v[a] * v[b];
                }
            }
        }
        let dmax = (0..n).map(|i| jtj[i * n + i]).fold(0.0f64, f64::max);
        let mut accepted = false;
        for _ in 0..30 {
            let mut m = jtj.clone();
            for i in 0..n {
                let d = jtj[i * n + i].max(1e-9 * dmax).max(1e-30);
                m[i * n + i] += lambda * d;
            }
            let rhs: Vec<f64> = g.iter().map(|x| -x).collect();
            let Some(step) = cholesky_solve(&mut m, n, rhs) else {
                lambda *= 4.0;
                continue;
            };
            for i in 0..n {
                trial[i] = p[i] + step[i];
            }
            clamp(&mut trial);
            eval(&trial, &mut tsys);
            let c = tsys.cost();
            if c.is_finite() && c < cost {
                let rel = (cost - c) / cost.max(1e-300);
                p.copy_from_slice(&trial);
                std::mem::swap(&mut sys, &mut tsys);
                cost = c;
                // a tiny gain under heavy damping is a stall, not convergence: go on
                let converged = rel < 1e-9 && lambda < 1e-2;
                lambda = (lambda / 3.0).max(1e-12);
                accepted = true;
                iterations += 1;
                if converged {
                    return LmReport {
                        iterations,
                        cost,
                        initial_cost,
                    };
                }
                break;
            }
            lambda *= 4.0;
        }
        if !accepted {
            break;
        }
    }
    LmReport {
        iterations,
        cost,
        initial_cost,
    }
}

/// Solves M x = b for symmetric positive definite M (n×n, overwritten).
fn cholesky_solve(m: &mut [f64], n: usize, mut b: Vec<f64>) -> Option<Vec<f64>> {
    for j in 0..n {
        let mut s = m[j * n + j];
        for k in 0..j {
            s -= m[j * n + k] * m[j * n + k];
        }
        if s.is_nan() || s <= 0.0 || !s.is_finite() {
            return None;
        }
        let l = s.sqrt();
        m[j * n + j] = l;
        for i in j + 1..n {
            let mut s = m[i * n + j];
            for k in 0..j {
                s -= m[i * n + k] * m[j * n + k];
            }
            m[i * n + j] = s / l;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= m[i * n + k] * b[k];
        }
        b[i] = s / m[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= m[k * n + i] * b[k];
        }
        b[i] = s / m[i * n + i];
    }
    Some(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_an_exponential_exactly() {
        // y = 2 e^{−0.7 x}: a, b recovered from noiseless data
        let xs: Vec<f64> = (0..20).map(|i| i as f64 * 0.25).collect();
        let mut p = vec![1.0, 0.1];
        let rep = solve(
            &mut p,
            200,
            |p, s| {
                s.clear();
                for &x in &xs {
                    let e = (-p[1] * x).exp();
                    s.push(
                        p[0] * e - 2.0 * (-0.7 * x).exp(),
                        &[(0, e), (1, -p[0] * x * e)],
                    );
                }
            },
            |_| {},
        );
        assert!(
            (p[0] - 2.0).abs() < 1e-6 && (p[1] - 0.7).abs() < 1e-6,
            "{p:?} {rep:?}"
        );
        assert!(rep.cost < 1e-12 * rep.initial_cost);
    }
}
