#!/usr/bin/env bash
# The compact fit against the table it was fitted to, on every shipped scene,
# both against one Monte-Carlo reference per scene (docs/fit.md, *The fit on
# the shipped scenes*): per scene, render / reference over the cloud's pixels
# (reference A > 0.01, R + G + B) of the image total and of groups 9-12 … 31+,
# with the table and with each fit file given; prints one Markdown row per
# scene and model.
#
#   scripts/fit_study.sh FIT.ctf [FIT2.ctf ...]   # from the repository root
#
# The references are those of scripts/finite_study.sh (`cloudref reference
# --truncated`, 32×24 at 192 spp, aerial perspective off; about 3 min on 2
# cores for all), kept between runs in STUDY_DIR (the same directory serves
# both scripts). Each scene keeps its own settings (the default cumulus its
# finite-extent model); only render.transport changes.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 1 ] || { echo "usage: scripts/fit_study.sh FIT.ctf [FIT2.ctf ...]" >&2; exit 2; }
cargo build --release --quiet --bin cloudref
B=target/release/cloudref
DIR=${STUDY_DIR:-$(mktemp -d)}
mkdir -p "$DIR"
# aerial perspective off, every pixel searched (the shipped stratocumulus
# strides its searches, which at 32×24 would interpolate across the layer),
# 32 march steps (the shipped stratocumulus marches 8)
NOAP="--set atmosphere.aerial_perspective=false --set render.ms_stride=1 --set render.march_steps=32"
cat >"$DIR/fitrow.py" <<'PY'
import json, sys
d = json.load(sys.stdin)["groups"]["groups"]
g = {e["group"]: e for e in d}
t = g["total"]
cells = " | ".join("%.3f" % g[k]["ratio"] if g[k]["reference"] > 0 else "–" for k in ["9-12", "13-18", "19-30", "31+"])
print("| %s | %s | %.3f | %s | %.4g ± %.2g |" % (sys.argv[1], sys.argv[2], t["ratio"], cells, t["reference"], t["reference_se"]))
PY
echo "| scene | transport | total | 9-12 | 13-18 | 19-30 | 31+ | reference total ± s.e. |"
echo "|---|---|---|---|---|---|---|---|"
for s in scenes/*.toml; do
  n=$(basename "$s" .toml)
  key=$(echo "$n" | tr -c 'a-zA-Z0-9' '_')
  # finite_study.sh renders these two at 16×12: their own files here
  case $n in thick-box | sphere) key="${key}32x24" ;; esac
  ref="$DIR/$key.exr"
  # shellcheck disable=SC2086
  [ -f "$ref" ] || "$B" reference "$s" --width 32 --height 24 --spp 192 --truncated $NOAP -o "$ref" >/dev/null
  run() {
    # shellcheck disable=SC2086
    "$B" tradeoff "$s" --reference "$ref" --width 32 --height 24 $NOAP "$@" \
      --iterations none --march-steps none --lightmap-resolution none --diffuse-lightmap-resolution none --no-transport --no-groups \
      --no-order1 --no-model --ref-spp none -o "$DIR/trade" --json 2>/dev/null
  }
  run | python3 "$DIR/fitrow.py" "$n" table
  for f in "$@"; do
    run --set 'render.transport="fit"' --table "$f" | python3 "$DIR/fitrow.py" "$n" "fit $(basename "$f")"
  done
done
