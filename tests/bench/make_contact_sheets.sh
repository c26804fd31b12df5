#!/usr/bin/env bash
# Reproduces the seed paper's Figs. 5 and 6 (a block broken by a sphere and by a cylinder, frames
# a-e) as contact sheets: builds softbreak-server and contact_sheet, dumps each shipped scene
# every 5 steps with its own camera (the scene's "render" section), and tiles five frames side
# by side into tests/bench/results/paper-sphere-sheet.png and paper-cylinder-sheet.png. Then the
# same sphere press in material mode (youngs_modulus 4.5 kPa, the paper block's mass as a
# density, 1 ms steps) on the uniform 10x10x5 box and on the two graded Gmsh blocks of
# tests/data/graded, one row each, into tests/bench/results/graded-sphere-sheet.png. Last, the
# paper block cut in two by sb_world_cut_plane off the lattice and its halves pulled apart
# (tests/bench/cut_frames.cpp, t = 0 to 0.4 s), into tests/bench/results/paper-cut-sheet.png,
# and a blade lowered through it (tests/bench/blade_frames.cpp) into paper-blade-sheet.png.
# The two paper scenes again with fracture_cuts, a row beside each scene's node splitting
# alone, go into paper-fracture-cuts-sheet.png.
#
#   bash tests/bench/make_contact_sheets.sh [build-dir]
#
# The frames are chosen by simulated time (a-e below) through the dump's frames.csv index.
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-build-release}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j "$(nproc)" --target softbreak-server contact_sheet cut_frames blade_frames
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p tests/bench/results
# a: the tool touches the top, b: pressed in, c: the first cracks, d: the crack grows, e: the end.
times="0.5 1.2 1.6 2.4 3.5"
# Appends to frames the dumped frame of DIR nearest each time of $times (frames.csv: frame, step,
# time, splits, fragments, file), printing its time, splits and fragments.
add_frames() {
  local dir=$1 t f
  for t in $times; do
    f=$(awk -F, -v t="$t" 'NR > 1 { d = $3 - t; if (d < 0) d = -d;
          if (best == "" || d < bd) { best = $6; bd = d } } END { print best }' "$dir/frames.csv")
    frames+=("$dir/$f")
    awk -F, -v f="$f" '$6 == f { printf "  %s t=%s s: %s splits, %s fragment(s)\n", f, $3, $4, $5 }' \
      "$dir/frames.csv"
  done
}
for scene in paper-sphere paper-cylinder; do
  "$build/server/softbreak-server" --offline --scene "server/scenes/$scene.json" \
    --dump "$work/$scene" --dump-every 5 | tail -n 1 > "$work/$scene.json"
  frames=()
  add_frames "$work/$scene"
  "$build/tests/bench/contact_sheet" --gap 8 "tests/bench/results/$scene-sheet.png" "${frames[@]}"
done

# The paper scenes with fracture_cuts (strands no split can separate are cut inside their tets)
# beside node splitting alone: for each scene a row of each, frames a-e.
frames=()
for scene in paper-sphere paper-cylinder; do
  python3 -c 'import json, sys; s = json.load(open(sys.argv[1])); s["world"]["fracture_cuts"] = True
json.dump(s, open(sys.argv[2], "w"))' "server/scenes/$scene.json" "$work/$scene-cuts.json"
  for variant in "server/scenes/$scene.json" "$work/$scene-cuts.json"; do
    name=$(basename "$variant" .json)
    "$build/server/softbreak-server" --offline --scene "$variant" --dump "$work/rows-$name" \
      --dump-every 5 | tail -n 1 > "$work/rows-$name.json"
    echo "$name:"
    add_frames "$work/rows-$name"
  done
done
"$build/tests/bench/contact_sheet" --gap 8 --columns 5 --half \
  tests/bench/results/paper-fracture-cuts-sheet.png "${frames[@]}"

# The uniform block and the graded ones in the same material, frames a-e in rows.
frames=()
for scene in material-sphere graded-sphere graded-fine-sphere; do
  "$build/server/softbreak-server" --offline --scene "server/scenes/$scene.json" \
    --dump "$work/$scene" --dump-every 50 | tail -n 1 > "$work/$scene.json"
  echo "$scene:"
  add_frames "$work/$scene"
done
"$build/tests/bench/contact_sheet" --gap 8 --columns 5 --half \
  tests/bench/results/graded-sphere-sheet.png "${frames[@]}"

# The block cut by a plane finer than the mesh: its copies drawn as their material only.
mkdir -p "$work/cut"
"$build/tests/bench/cut_frames" "$work/cut" 0 0.1 0.2 0.3 0.4
"$build/tests/bench/contact_sheet" --gap 8 tests/bench/results/paper-cut-sheet.png "$work"/cut/cut_*.png

# A blade lowered through the anchored block cuts it in two (the last frame: lifted out, the
# halves drawn 5 mm apart).
mkdir -p "$work/blade"
"$build/tests/bench/blade_frames" "$work/blade"
"$build/tests/bench/contact_sheet" --gap 8 tests/bench/results/paper-blade-sheet.png \
  "$work"/blade/blade_*.png
