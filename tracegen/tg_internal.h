/*
** tg_internal.h: what the tracegen sources share beyond tg.h.
*/
#ifndef OCTRACE_TG_INTERNAL_H
#define OCTRACE_TG_INTERNAL_H
#include "tg.h"

struct tg_svo {
  unsigned depth;                             /* D */
  uint64_t voxels;                            /* occupied voxels */
  size_t count[FMT_MORTON_MAX_DEPTH];         /* internal nodes per depth */
  uint8_t *mask[FMT_MORTON_MAX_DEPTH];        /* per depth: child masks */
  uint32_t *first[FMT_MORTON_MAX_DEPTH];      /* per depth < D-1: first child */
  uint64_t *code[FMT_MORTON_MAX_DEPTH];       /* per depth: node codes, during
                                                 the build only (NULL after) */
};

#ifndef NDEBUG
int tg_svo_check(const tg_svo *s);
#endif

/* The index of child oct among the non-empty children of a node with child
** mask `mask`: the number of set bits of mask below bit oct, from a table
** (svo.c) rather than __builtin_popcount, which without -mpopcnt is a
** libgcc call (measured at a few percent of the render), or a bit trick
** (a dozen instructions per visit). */
extern const uint8_t tg_pop8[256];
static inline unsigned tg_rank8(unsigned mask, unsigned oct) {
  return tg_pop8[mask & ((1u << oct) - 1)];
}

/* Growable read list of one ray (render.c keeps one per worker). */
typedef struct tg_reads {
  uint64_t *c;            /* codes */
  size_t n;               /* used */
  size_t cap;             /* allocated */
  int fixed;              /* 1: cap is the caller's and may not grow */
} tg_reads;

/* The ordered traversal in each precision (trav_ordered.c, trav_exact.c). */
tg_status tg_trav_ordered_double(const tg_svo *s, const tg_ray *r, tg_reads *rd, tg_hit *hit);
tg_status tg_trav_ordered_float(const tg_svo *s, const tg_ray *r, tg_reads *rd, tg_hit *hit);
tg_status tg_trav_ordered_fixed(const tg_svo *s, const tg_ray *r, tg_reads *rd, tg_hit *hit);
tg_status tg_trav_ordered_exact(const tg_svo *s, const tg_ray *r, tg_reads *rd, tg_hit *hit);

/* The thesis traversal in each precision (trav_thesis.inc, instantiated
** next to ordered in trav_ordered.c and trav_exact.c). */
tg_status tg_trav_thesis_double(const tg_svo *s, const tg_ray *r, tg_reads *rd, tg_hit *hit);
tg_status tg_trav_thesis_float(const tg_svo *s, const tg_ray *r, tg_reads *rd, tg_hit *hit);
tg_status tg_trav_thesis_fixed(const tg_svo *s, const tg_ray *r, tg_reads *rd, tg_hit *hit);
tg_status tg_trav_thesis_exact(const tg_svo *s, const tg_ray *r, tg_reads *rd, tg_hit *hit);

/* restart (stack = 0) and shortstack:stack in each precision
** (trav_restart.c): ordered's visits, read as a unit with a stack of at
** most `stack` ancestor states would read them. */
tg_status tg_trav_restart_double(const tg_svo *s, const tg_ray *r, unsigned stack, tg_reads *rd, tg_hit *hit);
tg_status tg_trav_restart_float(const tg_svo *s, const tg_ray *r, unsigned stack, tg_reads *rd, tg_hit *hit);
tg_status tg_trav_restart_fixed(const tg_svo *s, const tg_ray *r, unsigned stack, tg_reads *rd, tg_hit *hit);
tg_status tg_trav_restart_exact(const tg_svo *s, const tg_ray *r, unsigned stack, tg_reads *rd, tg_hit *hit);

/* Free room, in codes, that the render keeps in a job's read buffer to
** cast a ray straight into it (render.c; default 4096).  A test hook: tests
** set it small so that rays overflow the room and take the cast-again
** path.  Not thread safe; only tests write it. */
extern size_t tg_direct_room;

/* A camera prepared for many rays (camera.c). */
typedef struct tg_cam {
  double f[3], r[3], u[3];  /* forward, right, true up */
  double eye[3];
  double half_w, half_h;    /* perspective: tan of half angles; ortho: half sizes */
  int ortho;
  double root[3];           /* root cube origin */
  double scale;             /* 2^D / root size */
  unsigned width, height;
} tg_cam;

void tg_cam_setup(const tg_camera *c, const tg_place *p, unsigned depth, unsigned width,
                  unsigned height, tg_cam *cb);
void tg_cam_ray(const tg_cam *cb, unsigned px, unsigned py, tg_ray *ray);
#endif
