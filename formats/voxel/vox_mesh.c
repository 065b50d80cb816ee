/*
** vox_mesh.c: triangle meshes, read through assimp's C API or built from
** arrays, and the resolution of a command-line MESH|NAME argument.
**
** Import (vox_mesh_load):
**   1. open(2) the file first, so that a missing or unreadable file is
**      reported with its errno rather than as an importer message;
**   2. aiImportFile with aiProcess_Triangulate (polygons to triangles),
**      aiProcess_JoinIdenticalVertices (shared vertices) and
**      aiProcess_ValidateDataStructure (rejects broken index data);
**   3. walk the node tree depth first from the root (or from the selected
**      node), composing each node's transform with its parent's in double
**      precision, and emit every mesh of every node with its global
**      transform applied: this is what aiProcess_PreTransformVertices
**      does, done here so that one node can be selected and the products
**      are exact to double rounding instead of float;
**   4. keep faces with three indices (points and lines left over by
**      triangulation are ignored), check every coordinate is finite.
**
** A mesh instanced by several nodes appears once per instance.  Vertices
** are copied per instance even when some are unused; the bounding box
** counts only vertices used by a triangle.
*/
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "vox_int.h"

/* Deepest node tree accepted; deeper trees are treated as corrupt.
** Default 1024 (real files nest a few dozen levels at most). */
#define MESH_MAX_NODE_DEPTH 1024

typedef struct mat4 { double m[4][4]; } mat4;   /* row-major, column vectors */

static mat4 mat_from_ai(const struct aiMatrix4x4 *a) {
  mat4 r;
  const ai_real *f = &a->a1;   /* a1..a4, b1..b4, c1..c4, d1..d4: row-major */
  for (int i = 0; i < 4; i++)
    for (int j = 0; j < 4; j++) r.m[i][j] = (double)f[4 * i + j];
  return r;
}

static mat4 mat_mul(const mat4 *a, const mat4 *b) {
  mat4 r;
  for (int i = 0; i < 4; i++)
    for (int j = 0; j < 4; j++) {
      double s = 0;
      for (int k = 0; k < 4; k++) s += a->m[i][k] * b->m[k][j];
      r.m[i][j] = s;
    }
  return r;
}

/* Growable output arrays of the walk. */
typedef struct mesh_build {
  const struct aiScene *sc;
  double *xyz;
  size_t nv, capv;
  uint32_t *tri;
  size_t nt, capt;
  vox_status st;
  vox_error *err;
} mesh_build;

static int grow(void **p, size_t *cap, size_t need, size_t elem) {
  if (need <= *cap) return 1;
  size_t c = *cap ? *cap : 1024;
  while (c < need) c *= 2;
  void *q = realloc(*p, c * elem);
  if (!q) return 0;
  *p = q;
  *cap = c;
  return 1;
}

static void emit_mesh(mesh_build *b, const struct aiMesh *m, const mat4 *t) {
  if (m->mNumVertices == 0 || m->mNumFaces == 0) return;
  if (b->nv + m->mNumVertices > UINT32_MAX) {
    b->st = vox_fail(b->err, VOX_E_MESH, "more than 2^32 vertices");
    return;
  }
  if (!grow((void **)&b->xyz, &b->capv, 3 * (b->nv + m->mNumVertices), sizeof *b->xyz) ||
      !grow((void **)&b->tri, &b->capt, 3 * (b->nt + m->mNumFaces), sizeof *b->tri)) {
    b->st = vox_fail(b->err, VOX_E_NOMEM, "mesh arrays");
    return;
  }
  size_t base = b->nv;
  for (unsigned v = 0; v < m->mNumVertices; v++) {
    double p[3] = {m->mVertices[v].x, m->mVertices[v].y, m->mVertices[v].z};
    double *o = b->xyz + 3 * (base + v);
    for (int i = 0; i < 3; i++)
      o[i] = t->m[i][0] * p[0] + t->m[i][1] * p[1] + t->m[i][2] * p[2] + t->m[i][3];
  }
  b->nv += m->mNumVertices;
  for (unsigned f = 0; f < m->mNumFaces; f++) {
    const struct aiFace *fc = &m->mFaces[f];
    if (fc->mNumIndices != 3) continue;
    for (int i = 0; i < 3; i++) {
      if (fc->mIndices[i] >= m->mNumVertices) {
        b->st = vox_fail(b->err, VOX_E_MESH, "face index out of range");
        return;
      }
      b->tri[3 * b->nt + i] = (uint32_t)(base + fc->mIndices[i]);
    }
    b->nt++;
  }
}

static void walk(mesh_build *b, const struct aiNode *n, const mat4 *parent, int depth) {
  if (b->st) return;
  if (depth > MESH_MAX_NODE_DEPTH) {
    b->st = vox_fail(b->err, VOX_E_MESH, "node tree deeper than %d", MESH_MAX_NODE_DEPTH);
    return;
  }
  mat4 local = mat_from_ai(&n->mTransformation);
  mat4 global = mat_mul(parent, &local);
  for (unsigned i = 0; i < n->mNumMeshes && !b->st; i++) {
    if (n->mMeshes[i] >= b->sc->mNumMeshes) {
      b->st = vox_fail(b->err, VOX_E_MESH, "node mesh index out of range");
      return;
    }
    emit_mesh(b, b->sc->mMeshes[n->mMeshes[i]], &global);
  }
  for (unsigned i = 0; i < n->mNumChildren && !b->st; i++)
    walk(b, n->mChildren[i], &global, depth + 1);
}

static const struct aiNode *find_node(const struct aiNode *n, const char *name, int depth) {
  if (depth > MESH_MAX_NODE_DEPTH) return NULL;
  if (strcmp(n->mName.data, name) == 0) return n;
  for (unsigned i = 0; i < n->mNumChildren; i++) {
    const struct aiNode *r = find_node(n->mChildren[i], name, depth + 1);
    if (r) return r;
  }
  return NULL;
}

/* The global transform of n's parent (identity for the root). */
static mat4 parent_transform(const struct aiNode *n) {
  mat4 r;
  memset(&r, 0, sizeof r);
  for (int i = 0; i < 4; i++) r.m[i][i] = 1;
  for (const struct aiNode *p = n->mParent; p; p = p->mParent) {
    mat4 l = mat_from_ai(&p->mTransformation);
    r = mat_mul(&l, &r);
  }
  return r;
}

static vox_mesh *mesh_new(double *xyz, size_t nv, uint32_t *tri, size_t nt) {
  vox_mesh *m = calloc(1, sizeof *m);
  if (!m) return NULL;
  m->xyz = xyz;
  m->nverts = nv;
  m->tris = tri;
  m->ntris = nt;
  return m;
}

/* Every coordinate used by a triangle is finite. */
static int mesh_finite(const vox_mesh *m) {
  for (size_t t = 0; t < 3 * m->ntris; t++) {
    const double *p = m->xyz + 3 * (size_t)m->tris[t];
    if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2])) return 0;
  }
  return 1;
}

vox_status vox_mesh_load(const char *path, const char *node, vox_mesh **out,
                         vox_error *err) {
  *out = NULL;
  /* 1. */
  int fd = open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return vox_fail_errno(err, errno, "open");
  struct stat sb;
  if (fstat(fd, &sb) != 0) {
    int e = errno;
    close(fd);
    return vox_fail_errno(err, e, "stat");
  }
  close(fd);
  if (S_ISDIR(sb.st_mode)) return vox_fail_errno(err, EISDIR, "open");
  if (sb.st_size == 0) return vox_fail(err, VOX_E_EMPTY, "empty file");

  /* 2. */
  const struct aiScene *sc = aiImportFile(
      path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                aiProcess_ValidateDataStructure);
  if (!sc) return vox_fail(err, VOX_E_MESH, "%s", aiGetErrorString());
  if (!sc->mRootNode) {
    aiReleaseImport(sc);
    return vox_fail(err, VOX_E_EMPTY, "no node tree");
  }

  /* 3. */
  mesh_build b;
  memset(&b, 0, sizeof b);
  b.sc = sc;
  b.err = err;
  const struct aiNode *start = sc->mRootNode;
  if (node) {
    start = find_node(sc->mRootNode, node, 0);
    if (!start) {
      aiReleaseImport(sc);
      return vox_fail(err, VOX_E_MESH, "no node named '%s'", node);
    }
  }
  mat4 pt = parent_transform(start);
  walk(&b, start, &pt, 0);
  aiReleaseImport(sc);

  /* 4. */
  vox_status s = b.st;
  if (!s && b.nt == 0)
    s = node ? vox_fail(err, VOX_E_EMPTY, "node '%s'", node)
             : vox_fail(err, VOX_E_EMPTY, "%s", "");
  vox_mesh *m = NULL;
  if (!s && !(m = mesh_new(b.xyz, b.nv, b.tri, b.nt)))
    s = vox_fail(err, VOX_E_NOMEM, "mesh");
  if (s) {
    free(b.xyz);
    free(b.tri);
    return s;
  }
  if (!mesh_finite(m)) {
    vox_mesh_free(m);
    return vox_fail(err, VOX_E_DEGENERATE, "non-finite vertex coordinate");
  }
  *out = m;
  return VOX_OK;
}

vox_status vox_mesh_from_arrays(const double *xyz, size_t nverts,
                                const uint32_t *tris, size_t ntris,
                                vox_mesh **out, vox_error *err) {
  *out = NULL;
  for (size_t i = 0; i < 3 * ntris; i++)
    if (tris[i] >= nverts)
      return vox_fail(err, VOX_E_ARG, "triangle %zu: vertex index %u >= %zu",
                      i / 3, (unsigned)tris[i], nverts);
  double *x = malloc((nverts ? 3 * nverts : 1) * sizeof *x);
  uint32_t *t = malloc((ntris ? 3 * ntris : 1) * sizeof *t);
  vox_mesh *m = x && t ? mesh_new(x, nverts, t, ntris) : NULL;
  if (!m) {
    free(x);
    free(t);
    return vox_fail(err, VOX_E_NOMEM, "mesh");
  }
  if (nverts) memcpy(x, xyz, 3 * nverts * sizeof *x);
  if (ntris) memcpy(t, tris, 3 * ntris * sizeof *t);
  if (!mesh_finite(m)) {
    vox_mesh_free(m);
    return vox_fail(err, VOX_E_DEGENERATE, "non-finite vertex coordinate");
  }
  *out = m;
  return VOX_OK;
}

void vox_mesh_free(vox_mesh *m) {
  if (!m) return;
  free(m->xyz);
  free(m->tris);
  free(m->source);
  free(m->source_file);
  free(m);
}

size_t vox_mesh_vertex_count(const vox_mesh *m) { return m->nverts; }
const double *vox_mesh_vertices(const vox_mesh *m) { return m->xyz; }
size_t vox_mesh_triangle_count(const vox_mesh *m) { return m->ntris; }
const uint32_t *vox_mesh_triangles(const vox_mesh *m) { return m->tris; }
const char *vox_mesh_source(const vox_mesh *m) { return m->source ? m->source : ""; }
const char *vox_mesh_source_file(const vox_mesh *m) {
  return m->source_file ? m->source_file : "";
}

void vox_mesh_bbox(const vox_mesh *m, double lo[3], double hi[3]) {
  for (int d = 0; d < 3; d++) {
    lo[d] = INFINITY;
    hi[d] = -INFINITY;
  }
  for (size_t t = 0; t < 3 * m->ntris; t++) {
    const double *p = m->xyz + 3 * (size_t)m->tris[t];
    for (int d = 0; d < 3; d++) {
      if (p[d] < lo[d]) lo[d] = p[d];
      if (p[d] > hi[d]) hi[d] = p[d];
    }
  }
}

/*
** Resolve MESH|NAME:
**   1. a catalogue name wins (use ./bunny to read a file called bunny);
**      the entry is resolved (extracted if needed), loaded with its node
**      selection, and its triangle count must match the catalogue;
**   2. otherwise arg is a path; a missing file whose name has neither '/'
**      nor '.' was most likely meant as a name, and is reported as
**      VOX_E_NAME.
*/
vox_status vox_mesh_open(const char *arg, vox_mesh **out, vox_error *err) {
  *out = NULL;
  vox_mesh *m = NULL;
  char *src_file = NULL;
  vox_status s;
  /* 1. */
  const vox_catalog_entry *e = vox_catalog_find(arg);
  if (e) {
    char *path = NULL;
    if ((s = vox_catalog_resolve(e, &path, err))) return s;
    s = vox_mesh_load(path, e->node, &m, err);
    free(path);
    if (s) return s;
    if (m->ntris != e->triangles) {
      size_t got = m->ntris;
      vox_mesh_free(m);
      return vox_fail(err, VOX_E_CATALOG, "%zu triangles, the catalogue expects %u",
                      got, (unsigned)e->triangles);
    }
    size_t n = strlen(e->file) + (e->member ? strlen(e->member) : 0) +
               (e->node ? strlen(e->node) : 0) + 3;
    src_file = malloc(n);
    if (src_file)
      snprintf(src_file, n, "%s%s%s%s%s", e->file, e->member ? ":" : "",
               e->member ? e->member : "", e->node ? "#" : "", e->node ? e->node : "");
  } else {
    /* 2. */
    struct stat sb;
    if (stat(arg, &sb) != 0 && errno == ENOENT && !strchr(arg, '/') &&
        !strchr(arg, '.'))
      return vox_fail(err, VOX_E_NAME, "not in the catalogue (see --list) and no such file");
    if ((s = vox_mesh_load(arg, NULL, &m, err))) return s;
    char *rp = realpath(arg, NULL);
    src_file = vox_strdup(rp ? rp : arg);
    free(rp);
  }
  m->source = vox_strdup(arg);
  m->source_file = src_file;
  if (!m->source || !m->source_file) {
    vox_mesh_free(m);
    return vox_fail(err, VOX_E_NOMEM, "mesh source");
  }
  *out = m;
  return VOX_OK;
}
