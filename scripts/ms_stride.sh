#!/usr/bin/env bash
# What `render.ms_stride` (the collector searches on every S-th pixel, the
# others interpolated where the lattice agrees to `render.ms_tolerance`)
# changes: for each scene, renders at each stride and tolerance and compares
# with the stride-1 render (every pixel searched, the paper's): the share of
# the (pixel, light, group) transports interpolated instead of searched
# (`ms_interpolated_transports` of `render --json` over 8 × 3 lights × the
# stride-1 render's `ms_pixels`: the shipped scenes have the sun, the sky and
# the ground light), the kernel's seconds (`kernel_s`, one run: compare
# within a run), Σ strided / Σ searched of the main layer (green), the
# mean, 95th and 99th percentile of the per-pixel relative change, and the
# mean HDR-FLIP error (`cloudref compare`).
#
#   scripts/ms_stride.sh                               # from the repository root
#
# Knobs (environment): SCENES (default: cumulus cumulus-sidelit stratocumulus
# stratocumulus-below), STRIDES (default: 2 3), TOLERANCES (default: 0.1 0.25
# 0.5), W, H (default: the scenes' 800×600). About 2.5 min on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
SCENES=${SCENES:-"cumulus cumulus-sidelit stratocumulus stratocumulus-below"}
STRIDES=${STRIDES:-"2 3"}
TOLERANCES=${TOLERANCES:-"0.1 0.25 0.5"}
W=${W:-800}
H=${H:-600}
cargo build --release --quiet --bin cloudref
B=target/release/cloudref
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo '| scene | stride | tolerance | interpolated | `kernel_s` | Σ ratio | mean | p95 | p99 | HDR-FLIP mean |'
echo '|---|---|---|---|---|---|---|---|---|---|'
for s in $SCENES; do
  # 32 march steps (the shipped stratocumulus marches 8), as the rows of
  # docs/performance.md were taken
  common=(--width "$W" --height "$H" --backend cpu --json --set render.march_steps=32)
  "$B" render "scenes/$s.toml" "${common[@]}" --set render.ms_stride=1 -o "$tmp/full.png" --exr "$tmp/full.exr" > "$tmp/full.json"
  python3 - "$tmp/full.json" "$s" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
print("| `%s` | 1 | | 0 of %d | %.2f | | | | | |" % (sys.argv[2], j["ms_pixels"], j["kernel_s"]))
PY
  for st in $STRIDES; do
    for tol in $TOLERANCES; do
      "$B" render "scenes/$s.toml" "${common[@]}" --set "render.ms_stride=$st" \
        --set "render.ms_tolerance=$tol" -o "$tmp/s.png" --exr "$tmp/s.exr" > "$tmp/s.json"
      "$B" compare "$tmp/s.exr" "$tmp/full.exr" --json > "$tmp/c.json" || true
      python3 - "$tmp/s.json" "$tmp/c.json" "$s" "$st" "$tol" "$tmp/full.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
c = json.load(open(sys.argv[2]))
n = json.load(open(sys.argv[6]))["ms_pixels"]
g = next(ch for ch in c["channels"] if ch["name"] == "G")
p = {q["p"]: q["value"] for q in g["rel"]["percentiles"]}
print("| `%s` | %s | %s | %.1f %% | %.2f | %.5f | %.3f %% | %.2f %% | %.2f %% | %.4f |" % (
    sys.argv[3], sys.argv[4], sys.argv[5], 100 * r["ms_interpolated_transports"] / max(24 * n, 1),
    r["kernel_s"], g["mean_ratio"], 100 * g["rel"]["mean"], 100 * p[95.0], 100 * p[99.0],
    c["flip"]["mean"]))
PY
    done
  done
done
