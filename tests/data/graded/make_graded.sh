#!/bin/bash
# Regenerates the graded blocks from their sources (block_*.geo, which include block.geo) with
# Debian 12's gmsh (4.8.4): fixed options only, one thread, so that the same version writes the
# same bytes (two runs were checked to). Run from anywhere:
#   bash tests/data/graded/make_graded.sh
set -euo pipefail
cd "$(dirname "$0")"

GMSH=${GMSH:-gmsh}

# Every option that could make a run differ is set here, not left to a user's ~/.gmsh-options.
gmsh_run() {
  "$GMSH" -nopopup -v 2 -setnumber General.NumThreads 1 -setnumber Mesh.MaxNumThreads3D 1 \
    -setnumber Mesh.RandomSeed 1 "$@"
}

for geo in block_f2p5 block_f1p25; do
  gmsh_run -3 "$geo.geo" -format msh41 -o "${geo}_v41.msh"
done
