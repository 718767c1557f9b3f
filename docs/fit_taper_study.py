# Does a far-face taper help the compact fit's depth profile? Per (t, φ_V) node of one order
# group of the table, fits the paper's profile alone to the node's entries (ψ_V, φ_L, d), and
# the same profile times (1 − d/t)^E, and prints the T-weighted relative error over all entries
# and on the lit face (d = 0), and the lit face's fitted/table sum. A one-off study (needs numpy
# and scipy; cloudref itself does not use Python):
#   cargo run --release --example table_csv -- 31+ > g31.csv
#   python3 docs/fit_taper_study.py g31.csv 7        # 7: the t node index (t = 24.25)
# Per node the model is, for groups without P(θ) (31+; for others P is absorbed per ψ_V, φ_L
# only through X, so use it on 31+ or read it as a bound):
#   ln T = a + x(φ_L) + ln μ_L + ln(ln(d + D)/ln(B + D)) − (d − B)²/(2C²) [+ E ln(1 − d/t)]
#   B = B1 − B2(φ_L), C = e^γ, D = 1 + e^δ, E = e^ε; ln residuals weighted by √(T/T_max) on the
#   entries with T > 10⁻³ T_max, absolute ones (10⁻³ T_max units, ×10⁻³) below.
import csv, sys
import numpy as np
from scipy.optimize import least_squares

rows = list(csv.DictReader(open(sys.argv[1])))
keys = ['it', 'iv', 'ip', 'il', 'id', 'phv', 'psi', 'phl', 'dt', 't', 'T']
A = np.array([[float(r[k]) for k in keys] for r in rows])


def fit_node(it, iv, taper):
    m = (A[:, 0] == it) & (A[:, 1] == iv)
    D_ = A[m]
    D_ = D_[np.cos(D_[:, 7]) > 1e-3]
    mul = np.cos(D_[:, 7])
    T = D_[:, 10]
    tmax = T.max()
    if tmax <= 0:
        return None
    keep = T > 1e-3 * tmax
    t = D_[0, 9]
    d = D_[:, 8] * t
    il = D_[:, 3].astype(int)
    nl = il.max() + 1
    w = np.sqrt(T / tmax)

    def model(p):
        a, x = p[0], np.concatenate([[0], p[1:nl]])
        b1, b2 = p[nl], p[nl + 1:2 * nl + 1]
        C, Dd = np.exp(p[2 * nl + 1]), 1 + np.exp(p[2 * nl + 2])
        B = b1 - b2[il]
        den = np.log(np.maximum(B + Dd, 1.0001))
        v = a + x[il] + np.log(mul) + np.log(np.maximum(np.log(d + Dd), 1e-30)) - np.log(den) \
            - (d - B) ** 2 / (2 * C * C)
        if taper:
            v = v + np.exp(p[2 * nl + 3]) * np.log(np.maximum(1 - d / t, 1e-12))
        return v

    def res(p):
        v = model(p)
        return np.where(keep, (v - np.log(np.maximum(T, 1e-300))) * w,
                        (np.exp(v) - T) / (1e-3 * tmax) * 1e-3)

    best = None
    for b in [0.1 * t, 0.3 * t, 0.6 * t]:
        for c in [0.2 * t, 0.5 * t, 1.0 * t]:
            p0 = np.concatenate([[np.log(tmax)], np.zeros(nl - 1), [b], np.zeros(nl),
                                 [np.log(c), 0.0]] + ([[np.log(0.5)]] if taper else []))
            r = least_squares(res, p0, max_nfev=3000)
            if best is None or r.cost < best.cost:
                best = r
    v = np.exp(model(best.x))
    lit = (D_[:, 4] == 0) & keep
    rel = np.abs(v / np.where(T > 0, T, 1) - 1)
    tw = lambda s: (T[s] * rel[s]).sum() / T[s].sum() if T[s].sum() > 0 else float('nan')
    litsum = v[lit].sum() / T[lit].sum() if T[lit].sum() > 0 else float('nan')
    return tw(keep), tw(lit), litsum


it = int(sys.argv[2])
print("phi_V node | paper: all, lit face, lit sum | tapered: all, lit face, lit sum")
for iv in sorted(set(A[:, 1].astype(int))):
    a, b = fit_node(it, iv, False), fit_node(it, iv, True)
    if a is None:
        continue
    print(f"{iv:2d} | {a[0]:.3f} {a[1]:.3f} {a[2]:.3f} | {b[0]:.3f} {b[1]:.3f} {b[2]:.3f}")
