#!/usr/bin/env python3
"""The reference tracer's side-lit sphere in Mitsuba 3, for a speed and mean comparison.

The scene of `scripts/reference_speed.sh`'s "sphere-510" case: `scenes/sphere.toml` with
`sun.direction = [0.7071068, 0, 0.7071068]` (the direction sunlight travels, as Mitsuba's
`directional` emitter takes it), the default droplets' full Mie phase at 510 nm in every
channel, 64x48 pixels, box pixel filter (cloudref's `--jitter`):

  camera  pinhole at (0, 1500, -3000) looking at (0, 1500, 0), up +y, vertical fov 30 deg;
          image x runs toward world -x in both renderers (not mirrored);
  cloud   an analytic sphere r = 500 m at (0, 1500, 0), null BSDF, a homogeneous interior
          medium with sigma_t = kappa (eq. 4, `extinction_eq4_per_m` of `cloudref optics dsd
          --json`), albedo 1 and a `tabphase` of cloudref's phase resampled onto a uniform
          cos(theta) grid (each node the hat-weighted mean of cloudref's piecewise-linear phase:
          the integral and g are kept; the script checks both);
  light   a directional sun of irradiance 1, no environment (black background);
  paths   `volpath`, max_depth -1 and Russian roulette never starting (rr_depth 1e8): a path
          ends only where it leaves the sphere, as cloudref's walks do.

Prints the variant and threads, the cold (JIT-compiling) and warm render times, the warm
paths per second (width x height x spp / wall time) and the image mean per channel.

Needs Mitsuba 3 (`pip install mitsuba`) and, for the LLVM variants, a libLLVM that Dr.Jit
accepts (Debian 12: `apt-get install -y --no-install-recommends libllvm19`, then
DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1; libLLVM 16 aborts in Dr.Jit
1.5), plus numpy. Run from the repository after `cargo build --release`:

    python3 scripts/mitsuba_sphere.py [--spp 64] [--threads 2] [--repeat 5]

and the cloudref side with
    target/release/cloudref optics dsd --wavelengths-nm 510,510,510 -o mie510.cot
    target/release/cloudref --threads 2 reference scenes/sphere.toml --width 64 --height 48 \\
        --spp 64 --jitter --set 'sun.direction=[0.7071068, 0.0, 0.7071068]' \\
        --set 'cloud.optics_table="mie510.cot"' -o sphere510.exr --json [--truncated]
(`seconds` of its JSON; samples/s = 64 * 48 * spp / seconds).
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLOUDREF = os.path.join(ROOT, "target", "release", "cloudref")


def pl_moments(x, y):
    """The integral and first moment of the piecewise-linear function (x, y), exactly."""
    h = np.diff(x)
    a, b = y[:-1], y[1:]
    x0, x1 = x[:-1], x[1:]
    m0 = np.sum(h * (a + b) / 2)
    m1 = np.sum(h * (a * (2 * x0 + x1) + b * (x0 + 2 * x1)) / 6)
    return m0, m1


def resample(mu, p, n):
    """Hat-function averages of the piecewise-linear phase (mu, p) on n uniform nodes of
    [-1, 1] (Simpson on the union of breakpoints: exact for the piecewise products)."""
    grid = np.linspace(-1.0, 1.0, n)
    h = grid[1] - grid[0]
    xs = np.union1d(mu, grid)
    f = np.interp(xs, mu, p)
    a, b = xs[:-1], xs[1:]
    m = 0.5 * (a + b)
    fa, fb, fm = f[:-1], f[1:], 0.5 * (f[:-1] + f[1:])
    k = np.clip(np.searchsorted(grid, m) - 1, 0, n - 2)
    vals = np.zeros(n)
    for side in (0, 1):
        def hat(x):
            return (grid[k + 1] - x) / h if side == 0 else (x - grid[k]) / h
        np.add.at(vals, k + side, (b - a) / 6 * (fa * hat(a) + 4 * fm * hat(m) + fb * hat(b)))
    w = np.full(n, h)
    w[0] = w[-1] = h / 2
    return grid, vals / w


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--height", type=int, default=48)
    ap.add_argument("--n-phase", type=int, default=65537,
                    help="uniform cos(theta) nodes of the tabphase")
    ap.add_argument("--repeat", type=int, default=1, help="warm renders (median time)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default="mitsuba-sphere.exr")
    args = ap.parse_args()

    dsd = json.loads(subprocess.run(
        [CLOUDREF, "optics", "dsd", "--wavelengths-nm", "510", "--json"],
        stdout=subprocess.PIPE, check=True).stdout)
    mu = np.cos(np.radians(np.array(dsd["angles_deg"], dtype=np.float64)))[::-1]
    p = np.array(dsd["phase"][0], dtype=np.float64)[::-1]
    kappa = float(dsd["extinction_eq4_per_m"])
    g_ref = float(dsd["g"][0])
    grid, vals = resample(mu, p, args.n_phase)
    m0, m1 = pl_moments(grid, vals)
    if abs(2 * np.pi * m0 - 1) > 1e-6 or abs(m1 / m0 - g_ref) > 1e-3:
        sys.exit(f"phase resampling off: 2pi*int = {2 * np.pi * m0}, g {m1 / m0} vs {g_ref}")

    import drjit as dr
    import mitsuba as mi
    mi.set_variant(args.variant)
    dr.set_thread_count(args.threads)
    T = mi.ScalarTransform4f
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": -1, "rr_depth": 100000000},
        "sensor": {
            "type": "perspective", "fov": 30.0, "fov_axis": "y",
            "near_clip": 1.0, "far_clip": 1.0e5,
            "to_world": T().look_at(origin=[0, 1500, -3000], target=[0, 1500, 0], up=[0, 1, 0]),
            "sampler": {"type": "independent", "sample_count": args.spp},
            "film": {"type": "hdrfilm", "width": args.width, "height": args.height,
                     "rfilter": {"type": "box"}, "pixel_format": "rgb"},
        },
        "sun": {"type": "directional", "direction": [0.7071068, 0.0, 0.7071068],
                "irradiance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}},
        "cloud": {
            "type": "sphere", "center": [0, 1500, 0], "radius": 500.0,
            "bsdf": {"type": "null"},
            "interior": {"type": "homogeneous", "sigma_t": kappa, "albedo": 1.0,
                         "phase": {"type": "tabphase",
                                   "values": ",".join("%.9g" % v for v in vals)}},
        },
    })

    def render(seed):
        t0 = time.perf_counter()
        img = mi.render(scene, seed=seed, spp=args.spp)
        arr = np.array(img)
        return time.perf_counter() - t0, arr

    t_cold, _ = render(args.seed + 1000)
    runs = [render(args.seed + k) for k in range(args.repeat)]
    t_warm = float(np.median([t for t, _ in runs]))
    img = np.mean([a for _, a in runs], axis=0)
    paths = args.width * args.height * args.spp
    mean = img.reshape(-1, img.shape[-1])[:, :3].mean(axis=0)
    mi.Bitmap(img.astype(np.float32)).write(args.out)
    print(f"mitsuba {mi.__version__}, drjit {dr.__version__}, variant {args.variant}, "
          f"threads {dr.thread_count()}")
    print(f"kappa {kappa:.9g} 1/m, tabphase {args.n_phase} nodes, g {m1 / m0:.7f} "
          f"(cloudref {g_ref:.7f})")
    print(f"{args.width}x{args.height}x{args.spp} = {paths} paths: cold {t_cold:.3f} s, "
          f"warm {t_warm:.3f} s (median of {len(runs)}) = {paths / t_warm:.4g} paths/s")
    print(f"image mean R G B {mean[0]:.6g} {mean[1]:.6g} {mean[2]:.6g} "
          f"({len(runs) * args.spp} spp); wrote {args.out}")


if __name__ == "__main__":
    main()
