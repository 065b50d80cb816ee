/*
** test_traversals.c: thesis, restart and shortstack:N against naive
** references, in every precision (tracegen.md, "Traversals and their
** reads").
**
** For random scenes (depth <= 6) and random rays (general, axis parallel on
** a plane, lattice directions through lattice points, starting inside):
**   1. Hits: every traversal's hit (flag, voxel, t, face) equals ordered's
**      in the same precision.
**   2. thesis reads, double and exact: equal a naive recursive walk of the
**      model (tg_svo_descriptor, boxes recomputed from Morton codes,
**      non-empty met children pushed 0..7 and walked in reverse); and, as a
**      set with no code twice, equal the brute-force set of every internal
**      node of the scene whose closed box the ray meets.  The box test is
**      in double with the library's formula (p - o) / d, or exact with GMP
**      rationals.
**   3. restart and shortstack:N, N in {0, 1, 2, 3, 8, 21}, every
**      precision: equal a naive model of the unit's stack (the whole path
**      and an explicit list of held depths) run over ordered's reads;
**      shortstack:21 equals ordered; restart equals shortstack:0 and
**      ignores tg_method.stack.
**   4. Bounds: every read count is within tg_max_reads; the main diagonal
**      of a full scene attains thesis's bound exactly (7 * 2^d - 6 nodes
**      per depth); a fixed buffer one short gives TG_E_LIMIT and holds the
**      first cap reads.
**   5. The renderer: tg_render with each new traversal (block, and octant
**      with 3 units, which splits rays through the worker's scratch list)
**      writes, for every ray, the reads of tg_trace_ray.
*/
#include <gmp.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "t.h"
#include "tg.h"
#include "tg_check.h"

#define MAXR 200000                    /* read buffer of one cast */
#define MAXN 64                        /* planes per axis: depth <= 6 */

static const char *const PREC[] = {"float", "double", "fixed", "exact"};
static const unsigned STACKS[] = {0, 1, 2, 3, 8, 21};
#define NSTACKS (sizeof STACKS / sizeof *STACKS)

static int cmp_u64(const void *a, const void *b) {
  uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
  return x < y ? -1 : x > y;
}

static double frand(void) { return (double)(t_rand64() >> 11) / 9007199254740992.0; }

/* ------------------------------------------------------------ geometry */

/* One ray's plane times, every plane 0..N of every axis, in double (the
** library's (p - o) / d) and exact. */
typedef struct geo {
  const tg_ray *r;
  unsigned D;
  int exact;
  double td[3][MAXN + 1];
  mpq_t tq[3][MAXN + 1];
} geo;

static void geo_init(geo *G) {
  for (int a = 0; a < 3; a++)
    for (int p = 0; p <= MAXN; p++) mpq_init(G->tq[a][p]);
}
static void geo_clear(geo *G) {
  for (int a = 0; a < 3; a++)
    for (int p = 0; p <= MAXN; p++) mpq_clear(G->tq[a][p]);
}

static void geo_ray(geo *G, const tg_ray *r, unsigned D, int exact) {
  G->r = r;
  G->D = D;
  G->exact = exact;
  const unsigned N = 1u << D;
  mpq_t o, d;
  mpq_inits(o, d, NULL);
  for (int a = 0; a < 3; a++) {
    if (r->d[a] == 0) continue;
    mpq_set_d(o, r->o[a]);
    mpq_set_d(d, r->d[a]);
    for (unsigned p = 0; p <= N; p++) {
      G->td[a][p] = ((double)p - r->o[a]) / r->d[a];
      if (!exact) continue;
      mpq_set_ui(G->tq[a][p], p, 1);
      mpq_sub(G->tq[a][p], G->tq[a][p], o);
      mpq_div(G->tq[a][p], G->tq[a][p], d);
    }
  }
  mpq_clears(o, d, NULL);
}

/* Does the ray (t >= 0) meet the closed box of node `code`? */
static int meets(const geo *G, uint64_t code) {
  uint32_t c[3];
  unsigned d = fmt_morton_decode(code, &c[0], &c[1], &c[2]);
  unsigned sz = 1u << (G->D - d);
  double en = 0, ex = INFINITY;
  mpq_srcptr qen = NULL, qex = NULL;   /* NULL: 0 and +infinity */
  for (int a = 0; a < 3; a++) {
    unsigned p0 = c[a] * sz, p1 = p0 + sz;
    if (G->r->d[a] == 0) {
      if (!((double)p0 <= G->r->o[a] && G->r->o[a] <= (double)p1)) return 0;
      continue;
    }
    if (G->r->d[a] < 0) { unsigned t = p0; p0 = p1; p1 = t; }
    if (!G->exact) {
      if (G->td[a][p0] > en) en = G->td[a][p0];
      if (G->td[a][p1] < ex) ex = G->td[a][p1];
      continue;
    }
    mpq_srcptr t0 = G->tq[a][p0], t1 = G->tq[a][p1];
    if (qen ? mpq_cmp(t0, qen) > 0 : mpq_sgn(t0) > 0) qen = t0;
    if (!qex || mpq_cmp(t1, qex) < 0) qex = t1;
  }
  if (!G->exact) return en <= ex;
  if (!qex) return 1;
  return qen ? mpq_cmp(qen, qex) <= 0 : mpq_sgn(qex) >= 0;
}

/* ------------------------------------------------------------ references */

typedef struct list {
  uint64_t c[MAXR];
  size_t n;
} list;

/* thesis, naively: read, then walk the met internal children in reverse
** of the order they were pushed (0..7). */
static void ref_thesis(const tg_svo *s, const geo *G, uint64_t code, list *out) {
  out->c[out->n++] = code;
  int desc = tg_svo_descriptor(s, code);
  uint64_t pushed[8];
  int np = 0;
  for (unsigned o = 0; o < 8; o++)
    if (((desc >> (2 * o)) & 3) == 1 && meets(G, code << 3 | o)) pushed[np++] = code << 3 | o;
  while (np > 0) ref_thesis(s, G, pushed[--np], out);
}

/* The stack model, naively, over ordered's visits v[0..n): path[q] is the
** current node's ancestor at depth q, held[] the depths whose states the
** unit holds, shallowest first. */
static void ref_stack(const uint64_t *v, size_t n, unsigned N, list *out) {
  uint64_t path[32];
  unsigned held[32], nh = 0, k = 0;
  out->n = 0;
  if (!n) return;
  out->c[out->n++] = v[0];
  path[0] = v[0];
  for (size_t i = 1; i < n; i++) {
    uint64_t c = v[i];
    unsigned d = fmt_morton_depth(c), a = d - 1;
    if (a == k) {                      /* descent: push, drop the shallowest */
      held[nh++] = k;
      if (nh > N) {
        memmove(held, held + 1, (nh - 1) * sizeof *held);
        nh--;
      }
    } else {                           /* backtrack */
      while (nh > 0 && held[nh - 1] > a) nh--;
      if (!(nh > 0 && held[nh - 1] == a)) {
        for (unsigned q = 0; q <= a; q++) out->c[out->n++] = path[q];
        nh = 0;
        for (unsigned q = a + 1 > N ? a + 1 - N : 0; q <= a; q++) held[nh++] = q;
      }
    }
    out->c[out->n++] = c;
    path[d] = c;
    k = d;
  }
}

/* ------------------------------------------------------------ the checks */

static list got, want, ord;

typedef struct scene {
  unsigned D;
  const uint64_t *vox;
  size_t nv;
  uint64_t *nodes;                     /* every internal node, ascending */
  size_t nnodes;
  tg_svo *s;
} scene;

static int same_hit(const tg_hit *a, const tg_hit *b) {
  return a->hit == b->hit && a->voxel == b->voxel && a->t == b->t && a->face == b->face &&
         a->x == b->x && a->y == b->y && a->z == b->z;
}

static int cast(const scene *S, int trav, int prec, unsigned stack, const tg_ray *r, list *l, tg_hit *h) {
  tg_method m = {trav, prec, stack};
  return tg_trace_ray(S->s, &m, r, l->c, MAXR, &l->n, h) == TG_OK && l->n <= tg_max_reads(S->s, &m);
}

static int same_list(const list *a, const list *b) {
  return a->n == b->n && !memcmp(a->c, b->c, a->n * sizeof *a->c);
}

typedef struct counts {
  unsigned long rays, hit, thesis_walk, thesis_set, stack, limit;   /* failures */
  unsigned long restarts;              /* rays whose restart reads exceed ordered's */
  unsigned long rereads2;              /* rays whose shortstack:2 reads exceed ordered's */
} counts;

static void report_ray(const char *what, int prec, const tg_ray *r, unsigned long *n) {
  if ((*n)++ < 5)
    fprintf(stderr, "%s (%s): o=(%a,%a,%a) d=(%a,%a,%a)\n", what, PREC[prec], r->o[0], r->o[1], r->o[2],
            r->d[0], r->d[1], r->d[2]);
}

static void check_ray(const scene *S, geo *G, int prec, const tg_ray *r, counts *k) {
  tg_hit ho, h;
  k->rays++;
  if (!cast(S, FMT_TRAV_ORDERED, prec, 0, r, &ord, &ho)) { report_ray("ordered fails", prec, r, &k->hit); return; }

  /* 1, 2. thesis. */
  if (!cast(S, FMT_TRAV_THESIS, prec, 0, r, &got, &h) || !same_hit(&h, &ho)) report_ray("thesis hit", prec, r, &k->hit);
  if (prec == FMT_PREC_DOUBLE || prec == FMT_PREC_EXACT) {
    geo_ray(G, r, S->D, prec == FMT_PREC_EXACT);
    want.n = 0;
    if (S->nv && meets(G, 1)) ref_thesis(S->s, G, 1, &want);
    if (!same_list(&got, &want)) report_ray("thesis reads != naive walk", prec, r, &k->thesis_walk);
    size_t nb = 0;
    for (size_t i = 0; i < S->nnodes; i++)
      if (meets(G, S->nodes[i])) want.c[nb++] = S->nodes[i];
    want.n = nb;
    qsort(got.c, got.n, sizeof *got.c, cmp_u64);
    if (!same_list(&got, &want)) report_ray("thesis read set != brute force", prec, r, &k->thesis_set);
  }

  /* 3. restart and shortstack:N. */
  int bad = 0;
  if (!cast(S, FMT_TRAV_RESTART, prec, 0, r, &got, &h) || !same_hit(&h, &ho)) bad = 1;
  ref_stack(ord.c, ord.n, 0, &want);
  bad |= !same_list(&got, &want);
  k->restarts += got.n > ord.n;
  list *rs = &want;                    /* restart's reads, for the next two */
  if (!cast(S, FMT_TRAV_RESTART, prec, 7, r, &got, &h) || !same_list(&got, rs)) bad = 1;
  if (!cast(S, FMT_TRAV_SHORTSTACK, prec, 0, r, &got, &h) || !same_list(&got, rs)) bad = 1;
  for (size_t i = 0; i < NSTACKS; i++) {
    if (!cast(S, FMT_TRAV_SHORTSTACK, prec, STACKS[i], r, &got, &h) || !same_hit(&h, &ho)) bad = 1;
    ref_stack(ord.c, ord.n, STACKS[i], &want);
    bad |= !same_list(&got, &want);
    if (STACKS[i] >= 21) bad |= !same_list(&got, &ord);
    if (STACKS[i] == 2) k->rereads2 += got.n > ord.n;
  }
  if (bad) report_ray("restart/shortstack reads != naive stack model", prec, r, &k->stack);

  /* 4. One short: TG_E_LIMIT and the first cap reads, for every traversal. */
  const int travs[] = {FMT_TRAV_THESIS, FMT_TRAV_RESTART, FMT_TRAV_SHORTSTACK};
  for (int i = 0; i < 3; i++) {
    tg_method m = {travs[i], prec, 1};
    if (!cast(S, travs[i], prec, 1, r, &want, &h) || want.n < 2) continue;
    size_t n;
    if (tg_trace_ray(S->s, &m, r, got.c, want.n - 1, &n, &h) != TG_E_LIMIT || n != want.n - 1 ||
        memcmp(got.c, want.c, n * sizeof *got.c))
      report_ray("short buffer", prec, r, &k->limit);
  }
}

static void make_ray(unsigned D, int i, tg_ray *r) {
  double N = (double)(1u << D);
  int kind = i % 4;
  for (int a = 0; a < 3; a++) {
    r->o[a] = kind == 3 ? frand() * N : -0.5 * N + 2 * N * frand();
    r->d[a] = 2 * frand() - 1;
  }
  if (kind == 1) { r->d[i % 3] = (i & 8) ? -0.0 : 0.0; r->o[i % 3] = floor(r->o[i % 3]); } /* on a plane, parallel */
  if (kind == 2)                                                                            /* lattice */
    for (int a = 0; a < 3; a++) { r->o[a] = floor(r->o[a]); r->d[a] = (double)((int)t_randn(5) - 2); }
  if (r->d[0] == 0 && r->d[1] == 0 && r->d[2] == 0) r->d[0] = 1;
}

static void test_scene(const char *name, unsigned D, uint64_t *vox, size_t nv, int rays, int exact_rays, geo *G) {
  qsort(vox, nv, sizeof *vox, cmp_u64);
  size_t k = 0;
  for (size_t i = 0; i < nv; i++)
    if (!k || vox[i] != vox[k - 1]) vox[k++] = vox[i];
  scene S = {D, vox, k, NULL, 0, NULL};
  if (!T_EQ_INT(tg_svo_build(vox, k, D, &S.s), TG_OK)) return;
  S.nodes = malloc((k * D + 1) * sizeof *S.nodes);
  for (unsigned d = 0; d < D; d++)
    for (size_t i = 0; i < k; i++) S.nodes[S.nnodes++] = vox[i] >> (3 * (D - d));
  qsort(S.nodes, S.nnodes, sizeof *S.nodes, cmp_u64);
  size_t u = 0;
  for (size_t i = 0; i < S.nnodes; i++)
    if (!u || S.nodes[i] != S.nodes[u - 1]) S.nodes[u++] = S.nodes[i];
  S.nnodes = u;
  T_EQ_U64(S.nnodes, tg_svo_nodes(S.s));
  for (int p = 0; p < 4; p++) {
    counts c;
    memset(&c, 0, sizeof c);
    int n = p == FMT_PREC_EXACT ? exact_rays : rays;
    for (int i = 0; i < n; i++) {
      tg_ray r;
      make_ray(D, i, &r);
      check_ray(&S, G, p, &r, &c);
    }
    printf("%s, %s: %lu rays, re-reads with restart %lu, shortstack:2 %lu; failures: hit %lu, thesis walk %lu, "
           "thesis set %lu, stack %lu, limit %lu\n", name, PREC[p], c.rays, c.restarts, c.rereads2, c.hit,
           c.thesis_walk, c.thesis_set, c.stack, c.limit);
    T_EQ_U64(c.rays, (unsigned long)n);
    T_EQ_U64(c.hit, 0);
    T_EQ_U64(c.thesis_walk, 0);
    T_EQ_U64(c.thesis_set, 0);
    T_EQ_U64(c.stack, 0);
    T_EQ_U64(c.limit, 0);
    /* The restart model is exercised, not only its trivial case. */
    if (D >= 3 && k > 8) T_CHECK(c.restarts > 0);
    if (D == 6) T_CHECK(c.rereads2 > 0);
  }
  free(S.nodes);
  tg_svo_free(S.s);
}

static void test_random(geo *G) {
  char name[64];
  /* Sparse random voxels at depths 1..6. */
  for (unsigned D = 1; D <= 6; D++) {
    size_t nv = 1 + t_randn(D < 4 ? 8u << D : 300);
    uint64_t *v = malloc(nv * sizeof *v);
    uint32_t m = (1u << D) - 1;
    for (size_t i = 0; i < nv; i++)
      v[i] = fmt_morton_encode((uint32_t)t_rand64() & m, (uint32_t)t_rand64() & m, (uint32_t)t_rand64() & m, D);
    snprintf(name, sizeof name, "random depth %u", D);
    test_scene(name, D, v, nv, 4000, 800, G);
    free(v);
  }
  /* Half full at depth 4, and clusters at depth 6: many backtracks. */
  uint64_t *v = malloc(4096 * sizeof *v);
  size_t nv = 0;
  for (uint32_t i = 0; i < 4096; i++)
    if (t_rand64() & 1) v[nv++] = fmt_morton_encode(i & 15, (i >> 4) & 15, i >> 8, 4);
  test_scene("half full depth 4", 4, v, nv, 4000, 800, G);
  nv = 0;
  for (int b = 0; b < 6; b++) {
    uint32_t c[3];
    for (int a = 0; a < 3; a++) c[a] = (uint32_t)t_randn(60);
    for (int i = 0; i < 40; i++)
      v[nv++] = fmt_morton_encode(c[0] + (uint32_t)t_randn(4), c[1] + (uint32_t)t_randn(4), c[2] + (uint32_t)t_randn(4), 6);
  }
  test_scene("clusters depth 6", 6, v, nv, 4000, 800, G);
  free(v);
}

/* 4. The main diagonal of a full scene meets 7 * 2^d - 6 nodes per depth:
** thesis reads exactly tg_max_reads, which the old 3n - 2 bound missed. */
static void test_bound(void) {
  for (unsigned D = 1; D <= 5; D++) {
    size_t nv = (size_t)1 << (3 * D);
    uint64_t *v = malloc(nv * sizeof *v);
    for (size_t i = 0; i < nv; i++) v[i] = ((uint64_t)1 << (3 * D)) | i;
    tg_svo *s;
    if (!T_EQ_INT(tg_svo_build(v, nv, D, &s), TG_OK)) { free(v); continue; }
    tg_ray r = {{-1, -1, -1}, {1, 1, 1}};
    static uint64_t reads[MAXR];
    size_t n;
    tg_hit h;
    for (int p = 0; p < 4; p++) {
      tg_method m = {FMT_TRAV_THESIS, p, 0};
      T_EQ_INT(tg_trace_ray(s, &m, &r, reads, MAXR, &n, &h), TG_OK);
      T_EQ_U64(n, tg_max_reads(s, &m));
      T_EQ_U64(h.voxel, (uint64_t)1 << (3 * D));
    }
    /* The bounds of the stack traversals grow with fewer entries, and
    ** reach ordered's at N = D - 1. */
    tg_method rm = {FMT_TRAV_RESTART, FMT_PREC_DOUBLE, 0}, om = {FMT_TRAV_ORDERED, FMT_PREC_DOUBLE, 0};
    tg_method sm = {FMT_TRAV_SHORTSTACK, FMT_PREC_DOUBLE, D - 1};
    T_EQ_U64(tg_max_reads(s, &sm), tg_max_reads(s, &om));
    T_EQ_U64(tg_max_reads(s, NULL), tg_max_reads(s, &om));
    if (D >= 2) T_CHECK(tg_max_reads(s, &rm) > tg_max_reads(s, &om));
    tg_svo_free(s);
    free(v);
  }
}

/* 5. */
static void test_render(void) {
  unsigned D = 6;
  uint64_t v[400];
  size_t nv = 0;
  for (uint32_t x = 8; x < 56; x += 3)
    for (uint32_t y = 8; y < 56; y += 5) v[nv++] = fmt_morton_encode(x, y, 20 + (x * y) % 17, D);
  qsort(v, nv, sizeof *v, cmp_u64);
  tg_svo *s;
  if (!T_EQ_INT(tg_svo_build(v, nv, D, &s), TG_OK)) return;
  char dir[] = "/tmp/test_traversals.XXXXXX";
  if (!mkdtemp(dir)) return;
  const tg_method methods[] = {{FMT_TRAV_THESIS, FMT_PREC_DOUBLE, 0},
                               {FMT_TRAV_RESTART, FMT_PREC_FLOAT, 0},
                               {FMT_TRAV_SHORTSTACK, FMT_PREC_FIXED, 2}};
  for (int mi = 0; mi < 3; mi++)
    for (int ai = 0; ai < 2; ai++) {
      tg_config cfg;
      memset(&cfg, 0, sizeof cfg);
      cfg.width = 41;
      cfg.height = 29;
      cfg.tile = 4;
      cfg.units = ai ? 3 : 1;
      cfg.assign = ai ? FMT_ASSIGN_OCTANT : FMT_ASSIGN_BLOCK;
      cfg.method = methods[mi];
      cfg.place.size = 1.0;
      double lo[3] = {0.1, 0.1, 0.1}, hi[3] = {0.9, 0.9, 0.9};
      tg_camera_default(lo, hi, cfg.width, cfg.height, &cfg.camera);
      cfg.batch = 37;
      cfg.threads = 2;
      char path[300];
      snprintf(path, sizeof path, "%s/r.trace", dir);
      fmt_trace_header hd;
      fmt_trace_header_init(&hd);
      hd.depth = D;
      hd.units = cfg.units;
      fmt_trace_writer *w;
      fmt_error e;
      if (!T_EQ_INT(fmt_tw_create(path, &hd, NULL, &w, &e), FMT_OK)) continue;
      tg_stats st;
      fmt_status wst;
      T_EQ_INT(tg_render(s, &cfg, w, NULL, NULL, NULL, &st, &wst), TG_OK);
      T_EQ_INT(fmt_tw_close(w, &e), FMT_OK);
      fmt_tw_free(w);
      fmt_trace_reader *r;
      if (!T_EQ_INT(fmt_tr_open(path, &r, &e), FMT_OK)) continue;
      uint64_t total = 0;
      T_EQ_U64(tgc_check_trace(s, &cfg, r, &total), 0);
      T_EQ_U64(total, st.reads);
      T_CHECK(total > 0);
      fmt_tr_free(r);
      unlink(path);
    }
  rmdir(dir);
  tg_svo_free(s);
}

int main(void) {
  static geo G;
  geo_init(&G);
  test_random(&G);
  test_bound();
  test_render();
  geo_clear(&G);
  return t_done();
}
