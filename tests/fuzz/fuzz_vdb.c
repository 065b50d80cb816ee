/*
** fuzz_vdb.c: libFuzzer target for the scene reader (vox_scene_open).
**
** The input is a whole .vdb file, handed to the reader through a memfd
** (fuzz_memfd.h).  It runs the reader's container pre-check (header, file
** metadata and grid descriptors against the file size), then OpenVDB's
** grid reader inside the adapter (vox_vdb.cpp), our metadata, bounds and
** transform checks, and the recomputed voxel count and hash.  The seed
** corpus (corpus/vdb) holds small scenes written by build/bin/voxelize
** (scene version 2), damaged copies of them (v2-*: truncated, a bit
** flipped, and metadata edits sealed again so that they reach the checks
** after the read), and older inputs of version 1, which the reader now
** refuses after its header checks.
**
** OpenVDB trusts the sizes stored inside a grid; a corrupt one can make it
** ask for a huge buffer, or read a chunk past the end of its buffer.
** Since version 2 the grid's hash (grid_hash) is checked before OpenVDB
** reads the grid, so a mutated grid stops there; what the fuzzer reaches
** is the container and metadata checks before it, and the hash check.
** Reaching OpenVDB's decoder takes a file sealed with a matching hash
** (scene_vdb.md section 8, "Trust"; test_vox seals one on purpose).  Run
** the fuzzer with -rss_limit_mb=2048 -malloc_limit_mb=1024 so that a huge
** request is reported at once.
**
** One leak is OpenVDB's and is suppressed by tests/lsan_openvdb.c, linked
** into both executables (RootNode::readTopology loses a child node when
** the child's read throws).
**
** Rejecting the input is the normal outcome.  A scene the reader accepts
** must keep the reader's promises, checked here:
**   1. depth in 1..VOX_MAX_DEPTH and a finite, positive root cube;
**   2. vox_scene_codes() yields voxel_count codes, strictly ascending, each
**      a valid Morton code of the scene's depth, each reported occupied by
**      vox_scene_contains();
**   3. the codes hash to vox_scene_hash() (the stored hash, which the
**      reader compared with its own);
**   4. vox_scene_parents() lists exactly the codes' distinct parents, in
**      order, each with the octants of its voxels.
** replay.c runs the same function over the committed corpus under ctest.
*/
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "fmt.h"
#include "fuzz_memfd.h"
#include "vox.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Abort unless the accepted scene s keeps steps 1 to 4 above. */
static void check_scene(const vox_scene *s) {
  unsigned D = vox_scene_depth(s);
  double origin[3], edge;
  vox_scene_root(s, origin, &edge);
  if (D < 1 || D > VOX_MAX_DEPTH || !isfinite(edge) || !(edge > 0)) abort();   /* 1 */
  uint64_t *codes = NULL;
  size_t n = 0;
  if (vox_scene_codes(s, &codes, &n) != VOX_OK) abort();                     /* 2 */
  if (n != vox_scene_voxel_count(s)) abort();
  for (size_t i = 0; i < n; i++) {
    uint32_t x, y, z;
    if (!fmt_morton_valid(codes[i]) || fmt_morton_depth(codes[i]) != D) abort();
    if (i > 0 && codes[i - 1] >= codes[i]) abort();
    fmt_morton_decode(codes[i], &x, &y, &z);
    if (!vox_scene_contains(s, x, y, z)) abort();
  }
  if (vox_hash_codes(codes, n) != vox_scene_hash(s)) abort();                /* 3 */
  uint64_t *par = NULL;                                                      /* 4 */
  uint8_t *pm = NULL;
  size_t np = 0, k = 0;
  if (vox_scene_parents(s, &par, &pm, &np) != VOX_OK) abort();
  for (size_t i = 0; i < n; k++) {
    unsigned m = 0;
    size_t j = i;
    for (; j < n && codes[j] >> 3 == codes[i] >> 3; j++) m |= 1u << (codes[j] & 7);
    if (k >= np || par[k] != codes[i] >> 3 || pm[k] != m) abort();
    i = j;
  }
  if (k != np) abort();
  free(par);
  free(pm);
  free(codes);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  fuzz_memfd mf;
  vox_scene *s = NULL;
  vox_error e;
  fuzz_memfd_open(&mf, "fuzz_vdb", data, size);
  if (vox_scene_open(mf.path, &s, &e) == VOX_OK) {
    if (!s) abort();
    check_scene(s);
  } else if (s) {
    abort();                     /* a failed open must not hand out a scene */
  }
  vox_scene_free(s);
  fuzz_memfd_close(&mf);
  return 0;
}
