#!/usr/bin/env bash
# The reference tracer's speed to equal error: for each case and each way of
# walking (`--walks shared`, one walk for R, G, B; `--walks per-channel`, one
# walk per channel medium), the run's seconds, the median per-pixel relative
# standard error of R, G, B (`median_pixel_rel_err` of `reference --json`), and
# the time to a 5 % median error it implies, seconds × (e / 0.05)² (the error
# falls as 1/√spp), with e the largest of the three channels'.
#
# Cases: the side-lit 500 m sphere (κ = 0.0452 m⁻¹, sun 45° from the view
# plane's normal) with the default droplets' phase at 510 nm in every channel
# (one medium) and with the default RGB droplets (three media), and the
# shipped cumulus (aerial perspective off), each full Mie and --truncated.
#
# Env: OUT (default /tmp/reference-speed), SPP (default 64), BASELINE (a
# cloudref binary of a version before `--walks`, run on the same cases as
# rows "old": its walks are the per-channel walks, one per channel, so its
# error is taken from the per-channel row, the same estimator; with one
# medium for all channels it walks that medium three times).
# About 3 min on 2 cores (5 min with BASELINE).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-/tmp/reference-speed}"
SPP="${SPP:-64}"
mkdir -p "$OUT"
cargo build --release --quiet
BIN=target/release/cloudref
"$BIN" optics dsd --wavelengths-nm 510,510,510 -o "$OUT/mie510.cot" >/dev/null
side=(--set 'sun.direction=[0.7071068, 0.0, 0.7071068]')
cases=(
  "sphere-510|scenes/sphere.toml|64|48|--set|cloud.optics_table=\"$OUT/mie510.cot\""
  "sphere-rgb|scenes/sphere.toml|64|48"
  "cumulus|scenes/cumulus.toml|64|48|--set|atmosphere.aerial_perspective=false"
)
printf '%-12s %-10s %-13s %8s %24s %10s\n' case phase walks seconds "median rel err R,G,B" "t(5 %) s"
run() { # label bin walks phase scene w h extra...
  local label=$1 bin=$2 walks=$3 phase=$4 scene=$5 w=$6 h=$7; shift 7
  local flags=()
  [ "$phase" = truncated ] && flags+=(--truncated)
  [ "$walks" != old ] && flags+=(--walks "$walks")
  local extra=()
  if [[ $label == sphere* ]]; then extra+=("${side[@]}"); fi
  "$bin" --threads 2 reference "$scene" --width "$w" --height "$h" --spp "$SPP" --jitter \
    "${flags[@]}" "${extra[@]}" "$@" -o "$OUT/$label-$phase-$walks.exr" --json 2>/dev/null \
    > "$OUT/$label-$phase-$walks.json"
  python3 - "$OUT/$label-$phase-$walks.json" "$label" "$phase" "$walks" \
    "$OUT/$label-$phase-per-channel.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
e = j.get("median_pixel_rel_err") or json.load(open(sys.argv[5]))["median_pixel_rel_err"]
t = j["seconds"] * (max(e) / 0.05) ** 2
print("%-12s %-10s %-13s %8.2f %24s %10.1f" % (sys.argv[2], sys.argv[3], sys.argv[4], j["seconds"],
      ",".join("%.4f" % x for x in e), t))
PY
}
for c in "${cases[@]}"; do
  IFS='|' read -r label scene w h rest <<<"$c"
  extra=()
  if [ -n "${rest:-}" ]; then IFS='|' read -r -a extra <<<"$rest"; fi
  for phase in full truncated; do
    for walks in shared per-channel; do
      run "$label" "$BIN" "$walks" "$phase" "$scene" "$w" "$h" "${extra[@]}"
    done
    if [ -n "${BASELINE:-}" ]; then
      run "$label" "$BASELINE" old "$phase" "$scene" "$w" "$h" "${extra[@]}"
    fi
  done
done
