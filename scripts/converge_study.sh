#!/usr/bin/env bash
# The two collector searches (render.search = "paper" and "anderson") on
# every shipped scene and on the spheres of radius 125, 500 and 1400 m lit
# from the front, the side and behind: `cloudref converge` at 120×90 (it
# runs the other search at the same shading points) and one Markdown row per
# scene and search: the share of the sun's searches converged within the cap
# per order group, the T-weighted share (the share of the group's T in
# converged searches), and the mean lookups (docs/validation.md,
# *Convergence of the collector search*). STUDY_LIGHT=sky or ground measures
# that light's searches instead of the sun's (`converge --light`; the scenes
# without that light are left out). STUDY_SET adds --set arguments to every
# case, e.g. STUDY_SET='--set render.diffuse_iterations=10' lifts the diffuse
# lights' caps of the shipped files.
#
#   scripts/converge_study.sh          # from the repository root (about 2 min on 2 cores, idle)
#   STUDY_LIGHT=sky scripts/converge_study.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet --bin cloudref
B=target/release/cloudref
light=${STUDY_LIGHT:-sun}
extra=${STUDY_SET:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cases=()
for s in scenes/*.toml; do cases+=("$(basename "$s" .toml)|$s|"); done
for r in 125 500 1400; do
  for d in "front|[0,0,1]" "side|[1,0,0]" "behind|[0,0,-1]"; do
    cases+=("sphere $r m, ${d%%|*}|scenes/sphere.toml|--set cloud.sphere.radius=$r --set camera.position=[0,1500,-$((6 * r))] --set sun.direction=${d##*|}")
  done
done
cat >"$tmp/row.py" <<'PY'
import json, sys
d = json.load(sys.stdin)
rows = [(d["scheme"], d["groups"])]
if d["other_scheme"]:
    rows.append((d["other_scheme"]["scheme"], d["other_scheme"]["groups"]))
for scheme, gs in sorted(rows, key=lambda r: r[0] != "paper"):
    pc = " ".join("%.1f" % (100 * g["converged_share"]) for g in gs)
    tw = " ".join("%.1f" % (100 * g["converged_t_share"]) for g in gs)
    mi = sum(g["mean_iterations"] for g in gs) / len(gs)
    print("| %s | %s | %s | %s | %.2f |" % (sys.argv[1], scheme, pc, tw, mi))
PY
echo "| scene | search | converged per group: 2, 3-4, 5-6, 7-8, 9-12, 13-18, 19-30, 31+ (%) | T-weighted (%) | mean lookups |"
echo "|---|---|---|---|---|"
for c in "${cases[@]}"; do
  IFS='|' read -r name scene sets <<<"$c"
  # shellcheck disable=SC2086
  if ! "$B" converge "$scene" --width 120 --height 90 --samples 0 $sets $extra --light "$light" \
    -o "$tmp/c" --json >"$tmp/out.json" 2>"$tmp/err"; then
    # a scene without the light asked for is left out; any other error stops
    grep -q "has no $light light" "$tmp/err" && continue
    cat "$tmp/err" >&2
    exit 1
  fi
  python3 "$tmp/row.py" "$name" <"$tmp/out.json"
done
