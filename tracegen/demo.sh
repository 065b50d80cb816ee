#!/usr/bin/env bash
# demo.sh BUILD_DIR: the quick start's main job.
#   1. voxelize the bunny (libcgal-demo's bunny00.off) at depth 8;
#   2. trace it at 640x480 in 2x2 tiles on one unit (ordered, double);
#   3. print the traceinfo summary of the trace;
#   4. write the EXR image and the PNG preview, and say where they are;
#   5. simulate the naive system (no cache) and the thesis's caches with
#      4096 lines per deep level on the trace, and print the table of OsM
#      reads and hit rate per depth.
# Every output goes to BUILD_DIR/demo/.
set -euo pipefail
b=${1:?usage: demo.sh BUILD_DIR}
bin=$b/bin
out=$b/demo
mkdir -p "$out"
"$bin/voxelize" bunny -d 8 -o "$out/bunny-d8.vdb"
"$bin/tracegen" "$out/bunny-d8.vdb" --res 640x480 --tile 2 --units 1 \
  -o "$out/bunny-d8.trace" --image "$out/bunny-d8.exr" --preview "$out/bunny-d8.png"
"$bin/traceinfo" "$out/bunny-d8.trace"
echo
echo "demo: trace   $out/bunny-d8.trace"
echo "demo: image   $out/bunny-d8.exr (channels Z, hit.x, hit.y, hit.z, reads, unit)"
echo "demo: preview $out/bunny-d8.png"
echo
"$bin/cachesim" "$out/bunny-d8.trace" --preset naive --preset thesis:4096 --format table
