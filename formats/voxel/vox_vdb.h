/*
** vox_vdb.h: the OpenVDB adapter (vox_vdb.cpp) behind a C interface.
**
** vox_vdb_encode turns a scene into the bytes of a .vdb file (in memory:
** the caller patches the header UUID and writes them atomically, see
** vox_scene.c); vox_vdb_decode reads a file into a scene, checking the
** structure (grid name and type, metadata presence and types, scene
** version, the grid hash before OpenVDB reads the grid, depth range,
** voxels inside the root cube, transform) and returning the stored count
** and hash for the caller to check against the voxels.
*/
#ifndef OCTRACE_VOX_VDB_H
#define OCTRACE_VOX_VDB_H

#include <stddef.h>
#include <stdint.h>

#include "vox.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The bytes of the file for s; *buf is malloc'd. */
vox_status vox_vdb_encode(const vox_scene *s, unsigned char **buf, size_t *len,
                          vox_error *err);

/* Write the grid hash into the serialized scene file buf[0..len) (its
** 'voxels' grid must carry a 16-character grid_hash, as
** vox_vdb_encode's output does before it seals it): for tests that build
** files with OpenVDB directly. */
vox_status vox_vdb_seal(unsigned char *buf, size_t len, vox_error *err);

/* Read path into s (zeroed by vox_scene_alloc): depth, set, placement,
** mesh bbox, triangles, solid, sources.  *count and *hash receive the
** stored voxel_count and voxel_hash. */
vox_status vox_vdb_decode(const char *path, vox_scene *s, uint64_t *count,
                          uint64_t *hash, vox_error *err);

#ifdef __cplusplus
}
#endif
#endif /* OCTRACE_VOX_VDB_H */
