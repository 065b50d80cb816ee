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
  uint64_t *code[FMT_MORTON_MAX_DEPTH];       /* per depth: node codes */
};

#ifndef NDEBUG
int tg_svo_check(const tg_svo *s);
#endif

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
