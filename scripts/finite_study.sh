#!/usr/bin/env bash
# The finite-extent model against the Monte-Carlo reference on the cases of
# docs/validation.md (*The finite-extent model*): boxes 1 km thick of
# growing width (sun overhead, at 60° and at 30° elevation), spheres of
# radius 125, 500 and 1400 m lit from the front, the side and behind, a
# cylinder and a sphere of the same light-view coverage seen from above, and
# the shipped scenes (the cumulus also one light at a time). For each case
# one reference (`cloudref reference --truncated`) and the per-group sums of `cloudref tradeoff`'s baseline with
# render.model = "paper" and "finite" (and, with STUDY_SEARCH=1, both again
# with render.search = "anderson"); prints one Markdown row per case.
#
#   scripts/finite_study.sh            # from the repository root (several minutes on 2 cores; the references are most of it)
#
# Knobs (environment): STUDY_CASES (a regular expression on the case names,
# default all), STUDY_DIR (where the references are kept between runs,
# default a temporary directory), STUDY_DEPTH (rules of the depth-aware
# coverage of examples/depth_coverage.rs, e.g. 0,h0.75,h1,s1: 0 the finite
# model itself, hK the depth K·H_c, sK the depth K·σ, mK the maps' MIP
# coverage at K·σ instead of the summed-area table, vK, xK and aK the eye's
# coverage C_e beside the light's C_l; adds one row per rule,
# model "finite", search "paper"), STUDY_VIEW (rules of
# examples/view_side.rs, e.g. paper,far,nearer: the eye mirrored through the
# tangent slab where the shading point lies on its far face; adds one row
# per rule, model "finite", search "paper").
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet --bin cloudref
if [ -n "${STUDY_DEPTH:-}" ]; then
  cargo build --release --quiet --example depth_coverage
fi
if [ -n "${STUDY_VIEW:-}" ]; then
  cargo build --release --quiet --example view_side
fi
B=target/release/cloudref
DIR=${STUDY_DIR:-$(mktemp -d)}
mkdir -p "$DIR"
PAT=${STUDY_CASES:-.}
box() { echo "--set cloud.box.min=[-$1,1000,-$1] --set cloud.box.max=[$1,2000,$1]"; }
sph() { echo "--set cloud.sphere.radius=$1 --set camera.position=[0,1500,-$((6 * $1))]"; }
NOAP="--set atmosphere.aerial_perspective=false"
# every pixel searched: the shipped stratocumulus strides its searches, which
# at 32×24 would interpolate across the whole layer (and 32 march steps, as
# its rows were taken before it marched 8)
STRIDE1="--set render.ms_stride=1 --set render.march_steps=32"
# name | scene | width | height | spp | overrides
cases=(
  "thick-box|scenes/thick-box.toml|16|12|384|"
  "box 1 km, sun 90°|scenes/thick-box.toml|16|12|384|$(box 500) --set sun.elevation_deg=90"
  "box 2 km, sun 90°|scenes/thick-box.toml|16|12|384|$(box 1000) --set sun.elevation_deg=90"
  "box 4 km, sun 90°|scenes/thick-box.toml|16|12|384|$(box 2000) --set sun.elevation_deg=90"
  "box 100 km, sun 90°|scenes/thick-box.toml|16|12|384|--set sun.elevation_deg=90"
  "box 1 km, sun 60°|scenes/thick-box.toml|16|12|384|$(box 500) --set sun.elevation_deg=60"
  "box 2 km, sun 60°|scenes/thick-box.toml|16|12|384|$(box 1000) --set sun.elevation_deg=60"
  "box 4 km, sun 60°|scenes/thick-box.toml|16|12|384|$(box 2000) --set sun.elevation_deg=60"
  "box 100 km, sun 60°|scenes/thick-box.toml|16|12|384|--set sun.elevation_deg=60"
  "box 1 km, sun 30°|scenes/thick-box.toml|16|12|384|$(box 500) --set sun.elevation_deg=30"
  "box 2 km, sun 30°|scenes/thick-box.toml|16|12|384|$(box 1000) --set sun.elevation_deg=30"
  "box 4 km, sun 30°|scenes/thick-box.toml|16|12|384|$(box 2000) --set sun.elevation_deg=30"
  "sphere 125 m, front|scenes/sphere.toml|16|12|384|$(sph 125) --set sun.direction=[0,0,1]"
  "sphere 125 m, side|scenes/sphere.toml|16|12|384|$(sph 125) --set sun.direction=[1,0,0]"
  "sphere 125 m, behind|scenes/sphere.toml|16|12|384|$(sph 125) --set sun.direction=[0,0,-1]"
  "sphere 500 m, front|scenes/sphere.toml|16|12|384|--set sun.direction=[0,0,1]"
  "sphere 500 m, side|scenes/sphere.toml|16|12|384|--set sun.direction=[1,0,0]"
  "sphere 500 m, behind|scenes/sphere.toml|16|12|384|--set sun.direction=[0,0,-1]"
  "sphere 1400 m, front|scenes/sphere.toml|16|12|384|$(sph 1400) --set sun.direction=[0,0,1]"
  "sphere 1400 m, side|scenes/sphere.toml|16|12|384|$(sph 1400) --set sun.direction=[1,0,0]"
  "sphere 1400 m, behind|scenes/sphere.toml|16|12|384|$(sph 1400) --set sun.direction=[0,0,-1]"
  "cylinder 500 m, top, sun 90°|tests/data/cylinder.toml|16|12|384|"
  "sphere 500 m, top, sun 90°|tests/data/sphere-top.toml|16|12|384|"
)
for s in scenes/*.toml; do
  n=$(basename "$s" .toml)
  case $n in thick-box | sphere) continue ;; esac
  cases+=("$n|$s|32|24|192|$NOAP $STRIDE1")
done
# the shipped cumulus one light at a time
cases+=(
  "cumulus, sun only|scenes/cumulus-paper.toml|32|24|192|$NOAP --set sky.enabled=false --set ground_light.enabled=false"
  "cumulus, sky only|scenes/cumulus-paper.toml|32|24|192|$NOAP --set sun.irradiance=[0,0,0] --set ground_light.enabled=false"
  "cumulus, ground light only|scenes/cumulus-paper.toml|32|24|192|$NOAP --set sun.irradiance=[0,0,0] --set sky.enabled=false"
)
models=(paper finite)
searches=(paper)
[ "${STUDY_SEARCH:-0}" = 1 ] && searches=(paper anderson)
cat >"$DIR/row.py" <<'PY'
import json, sys
d = json.load(sys.stdin)["groups"]["groups"]
g = {e["group"]: e for e in d}
t = g["total"]
order = ["1", "2", "3-4", "5-6", "7-8", "9-12", "13-18", "19-30", "31+"]
cells = " | ".join("%.3f" % g[k]["ratio"] if g[k]["reference"] > 0 else "–" for k in order)
name, model, search = sys.argv[1:4]
print("| %s | %s | %s | %.3f | %s | %.4g ± %.2g |" % (name, model, search, t["ratio"], cells, t["reference"], t["reference_se"]))
PY
cat >"$DIR/depthrow.py" <<'PY'
import json, sys
order = ["1", "2", "3-4", "5-6", "7-8", "9-12", "13-18", "19-30", "31+"]
for line in sys.stdin:
    d = json.loads(line)
    g = {e["group"]: e for e in d["groups"]}
    t = g["total"]
    cells = " | ".join("%.3f" % g[k]["ratio"] if g[k]["reference"] > 0 else "–" for k in order)
    print("| %s | finite, %s %s | paper | %.3f | %s | %.4g ± %.2g |" % (sys.argv[1], sys.argv[2], d["rule"], t["ratio"], cells, t["reference"], t["reference_se"]))
PY
head="| case | model | search | total | 1 | 2 | 3-4 | 5-6 | 7-8 | 9-12 | 13-18 | 19-30 | 31+ | reference total ± s.e. |"
echo "$head"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for c in "${cases[@]}"; do
  IFS='|' read -r name scene w h spp sets <<<"$c"
  [[ $name =~ $PAT ]] || continue
  key=$(echo "$name" | tr -c 'a-zA-Z0-9' '_')
  ref="$DIR/$key.exr"
  # shellcheck disable=SC2086
  [ -f "$ref" ] || "$B" reference "$scene" --width "$w" --height "$h" --spp "$spp" --truncated $sets -o "$ref" >/dev/null
  for m in "${models[@]}"; do
    for q in "${searches[@]}"; do
      # shellcheck disable=SC2086
      "$B" tradeoff "$scene" --reference "$ref" --width "$w" --height "$h" $sets --set "render.model=\"$m\"" --set "render.search=\"$q\"" \
        --iterations none --march-steps none --lightmap-resolution none --diffuse-lightmap-resolution none --no-transport --no-groups \
        --no-order1 --no-model --ref-spp none -o "$DIR/trade" --json 2>/dev/null |
        python3 "$DIR/row.py" "$name" "$m" "$q"
    done
  done
  if [ -n "${STUDY_DEPTH:-}" ]; then
    # shellcheck disable=SC2086
    target/release/examples/depth_coverage "$scene" "$ref" "$STUDY_DEPTH" ${sets//--set /} 'render.model="finite"' |
      python3 "$DIR/depthrow.py" "$name" depth
  fi
  if [ -n "${STUDY_VIEW:-}" ]; then
    # shellcheck disable=SC2086
    target/release/examples/view_side "$scene" "$ref" "$STUDY_VIEW" ${sets//--set /} 'render.model="finite"' |
      python3 "$DIR/depthrow.py" "$name" view
  fi
done
