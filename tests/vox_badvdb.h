/*
** vox_badvdb.h: test helpers that craft invalid (and unusual but valid)
** scene files with OpenVDB directly, to exercise vox_scene_open's checks.
*/
#ifndef OCTRACE_VOX_BADVDB_H
#define OCTRACE_VOX_BADVDB_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

enum vbad_defect {
  VBAD_RENAME_GRID,   /* grid renamed: no "voxels" grid */
  VBAD_FLOAT_GRID,    /* "voxels" is a FloatGrid */
  VBAD_NO_DEPTH,      /* metadata "depth" removed */
  VBAD_DEPTH_STRING,  /* "depth" stored as a string */
  VBAD_DEPTH_0,       /* depth 0 */
  VBAD_DEPTH_22,      /* depth 22 */
  VBAD_VERSION_1,     /* octrace_scene_version 1 (before grid_hash) */
  VBAD_VERSION_3,     /* octrace_scene_version 3 */
  VBAD_NO_GRID_HASH,  /* metadata "grid_hash" removed */
  VBAD_NO_HASH,       /* metadata "voxel_hash" removed */
  VBAD_HASH_FORMAT,   /* voxel_hash not 16 hex digits */
  VBAD_HASH_VALUE,    /* voxel_hash of another set */
  VBAD_EXTRA_VOXEL,   /* one more active voxel, count unchanged */
  VBAD_EXTRA_COUNTED, /* one more active voxel, count updated, hash not */
  VBAD_OUTSIDE_HIGH,  /* active voxel at (2^D, 0, 0) */
  VBAD_OUTSIDE_NEG,   /* active voxel at (-1, 0, 0) */
  VBAD_XFORM,         /* transform scaled by 2 */
  VBAD_NO_SIZE        /* metadata "root_size" removed */
};

/* Read the scene file src with OpenVDB, apply one defect, write dst with
** OpenVDB and seal it (vox_vdb_seal: its grid_hash matches the grid
** written), so that the file breaks only the rule of the defect.  Returns
** 0 on success. */
int vbad_rewrite(const char *src, const char *dst, int defect);

/* Write a valid (sealed) scene of depth d whose voxels are one active
** tile covering [0, 128)^3 (d >= 7), with the given count and hash.
** Returns 0 on success. */
int vbad_write_tile(const char *dst, unsigned d, uint64_t count, uint64_t hash);

#ifdef __cplusplus
}
#endif
#endif
