#!/usr/bin/env bash
# Seeds the corpora and runs every fuzz target for SECONDS each (default 180).
# Usage (from the repository root): tests/fuzz/run-all.sh [SECONDS] [TARGET...]
# Needs the nightly toolchain and `cargo install cargo-fuzz`. Crashers land in
# tests/fuzz/artifacts/<target>/; add each as a regression test under tests/.
set -euo pipefail
secs=${1:-180}
shift || true
targets=${*:-"scene obj ctt ctf cot image"}
root=$(cd "$(dirname "$0")/../.." && pwd)
fz="$root/tests/fuzz"
c="$fz/corpus"
mkdir -p "$c"/{scene,obj,ctt,ctf,cot,image}
bin="$root/target/release/cloudref"
[ -x "$bin" ] || cargo build --release --manifest-path "$root/Cargo.toml"
cp "$root"/scenes/*.toml "$c/scene/"
printf '[cloud]\nshape = "mesh"\nmesh = "m.obj"\n[render]\niterations = 3\n' > "$c/scene/mesh.toml"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n' > "$c/obj/tet.obj"
tmp=$(mktemp -d)
"$bin" mesh "$root/scenes/sphere.toml" --set cloud.sphere.subdivisions=1 -o "$c/obj/sphere1.obj" > /dev/null
# The table targets drop the first byte (odd: re-checksum the rest).
{ printf '\001'; cat "$root/data/transport-ci.ctt"; } > "$c/ctt/ci.ctt"
{ printf '\001'; cat "$root/data/transport-fit.ctf"; } > "$c/ctf/fit.ctf"
"$bin" optics dsd --wavelengths-nm 550 -o "$tmp/one.cot" > /dev/null
{ printf '\001'; cat "$tmp/one.cot"; } > "$c/cot/one.cot"
"$bin" render "$root/scenes/sphere.toml" --width 6 --height 4 --set render.lightmap_resolution=16 \
    --exr "$c/image/r.exr" -o "$c/image/r.png" > /dev/null
rm -rf "$tmp"
cd "$root"
for t in $targets; do
    echo "== $t: ${secs} s"
    cargo +nightly fuzz run --fuzz-dir tests/fuzz "$t" "tests/fuzz/corpus/$t" -- \
        -max_total_time="$secs" -timeout=20 -print_final_stats=1 2>&1 | \
        grep -E "^(stat::number_of_executed_units|stat::peak_rss_mb|Done|==[0-9]+==|SUMMARY|artifact_prefix|Test unit written)|panicked" || true
done
