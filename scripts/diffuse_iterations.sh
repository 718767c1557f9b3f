#!/usr/bin/env bash
# What `render.diffuse_iterations` (the sky and ground lights' search cap)
# changes: for each scene, renders at the caps given and compares each with
# the uncapped render (`render.iterations`, the paper's: every light searched
# alike), per order group: Σ capped / Σ uncapped of the group layer (the
# `mean_ratio` of `cloudref compare --layer group.X`, green channel; the group
# layers are zero off the cloud), and the 95th and 99th percentile of the
# per-pixel relative change of the main layer over the whole image.
#
#   scripts/diffuse_iterations.sh                      # from the repository root
#
# Knobs (environment): SCENES (default: cumulus cumulus-sidelit stratocumulus
# stratocumulus-below), CAPS (default: 3 2 1), W, H (default 400×300).
# Aerial perspective is off so that only the cloud's light differs, and
# every pixel is searched (render.ms_stride = 1).
set -euo pipefail
cd "$(dirname "$0")/.."
SCENES=${SCENES:-"cumulus cumulus-sidelit stratocumulus stratocumulus-below"}
CAPS=${CAPS:-"3 2 1"}
W=${W:-400}
H=${H:-300}
cargo build --release --quiet --bin cloudref
B=target/release/cloudref
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
GROUPS_="2 3-4 5-6 7-8 9-12 13-18 19-30 31+"
field() { tr -d '\n ' | sed -n "s/.*\"$1\":\([0-9.e+-]*\).*/\1/p" | head -1; }
printf '| scene | cap |'
for g in $GROUPS_; do printf ' %s |' "$g"; done
printf ' main p95 | main p99 |\n|---|---|'
for g in $GROUPS_; do printf -- '---|'; done
printf -- '---|---|\n'
for s in $SCENES; do
  # every pixel searched and 32 march steps (the shipped stratocumulus
  # strides its searches and marches 8), so that only the cap differs
  common=(--width "$W" --height "$H" --set atmosphere.aerial_perspective=false --set render.ms_stride=1 --set render.march_steps=32 --backend cpu)
  # uncapped: every light at render.iterations (10 in every shipped scene;
  # the stratocumulus caps its diffuse lights at 2 as shipped)
  "$B" render "scenes/$s.toml" "${common[@]}" --set "render.diffuse_iterations=${ITERATIONS:-10}" \
    -o "$tmp/full.png" --exr "$tmp/full.exr" > /dev/null
  for c in $CAPS; do
    "$B" render "scenes/$s.toml" "${common[@]}" --set "render.diffuse_iterations=$c" \
      -o "$tmp/cap.png" --exr "$tmp/cap.exr" > /dev/null
    printf '| `%s` | %s |' "$s" "$c"
    for g in $GROUPS_; do
      "$B" compare "$tmp/cap.exr" "$tmp/full.exr" --layer "group.$g" --channels G --flip off \
        --json > "$tmp/c.json" || true
      printf ' %.4f |' "$(field mean_ratio < "$tmp/c.json")"
    done
    "$B" compare "$tmp/cap.exr" "$tmp/full.exr" --channels G --flip off --json > "$tmp/c.json" || true
    p95=$(tr -d '\n ' < "$tmp/c.json" | sed -n 's/.*"rel":{[^}]*"percentiles":\[{"p":50.0,"value":[0-9.e+-]*},{"p":95.0,"value":\([0-9.e+-]*\)},{"p":99.0,"value":\([0-9.e+-]*\)}.*/\1 \2/p')
    read -r a b <<< "$p95"
    printf ' %.1f %% | %.1f %% |\n' "$(echo "$a * 100" | bc -l)" "$(echo "$b * 100" | bc -l)"
  done
done
