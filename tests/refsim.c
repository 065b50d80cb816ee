/*
** refsim.c: the naive reference cache simulator (interface and rationale
** in refsim.h).
**
** Layout:
**   1. Small helpers: the seeded generator, the set index, line addresses,
**      distinct-line counting by sorting.
**   2. rcache, one cache as plain per-way arrays, and the three moments of
**      a replacement policy written out per policy: a hit, the choice of a
**      victim in a full set, the fill of a way; rc_open and rc_access make
**      a cache and present one read to it.
**   3. The fully associative LRU of the 3C split, as an array kept in
**      recency order.
**   4. ref_level (one cache over its reads) and ref_config (a config over
**      a trace: per unit, per depth or unified).
**   5. The shared L2: rstep, one cache replayed a read at a time (the
**      rcache of section 2, a list of lines seen, or nothing), and
**      ref_config_l2, which walks the units' rays round-robin through
**      their private caches and the L2; ref_unit_misses, one unit's
**      private misses in its own order.
**
** Every policy below is read from the header comment of its file in
** cachesim/policy/ (and rrip.h, list.h for the shared parts).  Where a
** rule is subtle the comment quotes it.
*/
#include "refsim.h"

#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------------ */
/* 1. Helpers                                                               */
/* ------------------------------------------------------------------------ */

/* splitmix64 (cs_internal.h): add the golden gamma, then mix. */
static uint64_t ref_rand(uint64_t *state) {
  uint64_t z = (*state += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

static int ref_pow2(uint64_t x) { return x != 0 && (x & (x - 1)) == 0; }

/* x >> s, with every bit shifted out when s >= 64. */
static uint64_t shr(uint64_t x, unsigned s) { return s >= 64 ? 0 : x >> s; }

/* The set of a line (cs_internal.h, cs_cache_set):
**   low: line mod sets;
**   xor with 2^k sets, k >= 1: fold line ^ line>>k ^ line>>2k ^ line>>3k;
**   xor otherwise (one set, or a count not a power of two): fold
**   line ^ line>>17 ^ line>>31;
** then mod sets. */
static uint64_t ref_set(uint64_t line, uint64_t sets, int index) {
  uint64_t h = line;
  if (index == CS_INDEX_XOR) {
    if (ref_pow2(sets) && sets > 1) {
      unsigned k = 0;
      while ((1ull << k) < sets) k++;
      h = line ^ shr(line, k) ^ shr(line, 2 * k) ^ shr(line, 3 * k);
    } else {
      h = line ^ (line >> 17) ^ (line >> 31);
    }
  }
  return h % sets;
}

static uint64_t ref_line(uint64_t code, uint32_t line_nodes) {
  return line_nodes == 8 ? code / 8 : code;
}

static int cmp_u64(const void *a, const void *b) {
  uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
  return x < y ? -1 : x > y;
}

/* Distinct lines among codes[0..n): copy, sort, count. */
static int ref_distinct(const uint64_t *codes, size_t n, uint32_t line_nodes, uint64_t *out) {
  uint64_t *v = malloc((n ? n : 1) * sizeof *v);
  if (!v) return -1;
  for (size_t i = 0; i < n; i++) v[i] = ref_line(codes[i], line_nodes);
  qsort(v, n, sizeof *v, cmp_u64);
  uint64_t d = 0;
  for (size_t i = 0; i < n; i++)
    if (i == 0 || v[i] != v[i - 1]) d++;
  free(v);
  *out = d;
  return 0;
}

/* ------------------------------------------------------------------------ */
/* 2. One cache                                                             */
/* ------------------------------------------------------------------------ */

enum {
  P_LRU, P_FIFO, P_RANDOM, P_PLRU, P_BITPLRU, P_NRU, P_LIP, P_BIP,
  P_SRRIP, P_BRRIP, P_DRRIP, P_OPT
};

static const char *const pol_names[] = {
  "lru", "fifo", "random", "plru", "bitplru", "nru", "lip", "bip",
  "srrip", "brrip", "drrip", "opt"
};

static int pol_of(const char *name) {
  for (int i = 0; i < (int)(sizeof pol_names / sizeof pol_names[0]); i++)
    if (!strcmp(pol_names[i], name)) return i;
  return -1;
}

/* The parameters the specs name (bip.c, rrip.h, drrip.c). */
#define R_EPSILON 32             /* BIP and BRRIP: 1 in 32 */
#define R_RRPV_MAX 3             /* 2-bit RRPV */
#define R_SPACING 32             /* DRRIP leader spacing */
#define R_PSEL_MAX 1023          /* 10-bit PSEL */

/* One cache.  Entry (s, w) is index s * ways + w of every per-way array. */
typedef struct rcache {
  int pol;                       /* P_* */
  uint64_t sets, ways;
  int index;                     /* cs_index */
  uint32_t line_nodes;
  uint64_t *tag;                 /* line held by the way */
  unsigned char *valid;          /* 1 once the way holds a line */
  int64_t *stamp;                /* LRU family: recency (larger = more
                                    recent); FIFO: the time it came in */
  unsigned char *bit;            /* NRU reference bit, bit-PLRU MRU bit */
  unsigned *rrpv;                /* RRIP family: re-reference prediction */
  uint64_t *nextuse;             /* OPT: stream index of the next use */
  unsigned char *tree;           /* PLRU: per set, ways nodes (heap order,
                                    node 0 unused) */
  int64_t newest, oldest;        /* stamp counters: ++newest is above every
                                    stamp, --oldest below every stamp */
  uint64_t rng;                  /* the cache's generator */
  unsigned psel;                 /* DRRIP */
  const uint64_t *codes;         /* the raw stream (OPT scans it) */
  size_t n;
} rcache;

/* OPT: the next index after t at which `line` is read, or UINT64_MAX.  A
** plain forward scan of the raw stream. */
static uint64_t scan_next_use(const rcache *c, uint64_t line, size_t t) {
  for (size_t j = t + 1; j < c->n; j++)
    if (ref_line(c->codes[j], c->line_nodes) == line) return j;
  return UINT64_MAX;
}

/* Tree-PLRU (plru.c): "a bit says which half was used less recently: 0
** the left, 1 the right.  A hit or fill ... points every bit away from the
** path".  Walked top-down over way ranges [lo, hi). */
static void plru_touch(rcache *c, uint64_t set, uint64_t way) {
  unsigned char *tree = c->tree + set * c->ways;
  uint64_t node = 1, lo = 0, hi = c->ways;
  while (hi - lo > 1) {
    uint64_t mid = lo + (hi - lo) / 2;
    if (way < mid) { tree[node] = 1; node = 2 * node; hi = mid; }     /* used left */
    else { tree[node] = 0; node = 2 * node + 1; lo = mid; }           /* used right */
  }
}
static uint64_t plru_victim(const rcache *c, uint64_t set) {
  const unsigned char *tree = c->tree + set * c->ways;
  uint64_t node = 1, lo = 0, hi = c->ways;
  while (hi - lo > 1) {
    uint64_t mid = lo + (hi - lo) / 2;
    if (tree[node] == 0) { node = 2 * node; hi = mid; }
    else { node = 2 * node + 1; lo = mid; }
  }
  return lo;
}

/* Bit-PLRU (bitplru.c): "a hit or fill sets the way's bit; when that would
** make every bit of the set one, all the others are cleared first". */
static void bitplru_touch(rcache *c, uint64_t base, uint64_t way) {
  c->bit[base + way] = 1;
  int all = 1;
  for (uint64_t w = 0; w < c->ways; w++)
    if (!c->bit[base + w]) all = 0;
  if (all)
    for (uint64_t w = 0; w < c->ways; w++)
      if (w != way) c->bit[base + w] = 0;
}

/* A hit on way w of the set starting at base, at stream index t. */
static void on_hit(rcache *c, uint64_t base, uint64_t set, uint64_t w, size_t t) {
  switch (c->pol) {
  case P_LRU: case P_LIP: case P_BIP:
    c->stamp[base + w] = ++c->newest;          /* a hit moves to MRU */
    break;
  case P_FIFO: case P_RANDOM:
    break;                                     /* hits change nothing */
  case P_PLRU:
    plru_touch(c, set, w);
    break;
  case P_BITPLRU:
    bitplru_touch(c, base, w);
    break;
  case P_NRU:
    c->bit[base + w] = 1;
    break;
  case P_SRRIP: case P_BRRIP: case P_DRRIP:
    c->rrpv[base + w] = 0;                     /* hit priority */
    break;
  case P_OPT:
    c->nextuse[base + w] = scan_next_use(c, c->tag[base + w], t);
    break;
  }
}

/* The victim of a full set. */
static uint64_t victim(rcache *c, uint64_t base, uint64_t set) {
  uint64_t best = 0;
  switch (c->pol) {
  case P_LRU: case P_LIP: case P_BIP: case P_FIFO:
    /* Least recent stamp (FIFO: earliest to come in). */
    for (uint64_t w = 1; w < c->ways; w++)
      if (c->stamp[base + w] < c->stamp[base + best]) best = w;
    return best;
  case P_RANDOM:
    return (uint64_t)(((unsigned __int128)ref_rand(&c->rng) * c->ways) >> 64);
  case P_PLRU:
    return plru_victim(c, set);
  case P_BITPLRU:
    for (uint64_t w = 0; w < c->ways; w++)
      if (!c->bit[base + w]) return w;
    return 0;
  case P_NRU:
    /* "the lowest way whose bit is clear; when every bit is set, all are
    ** cleared first and way 0 is taken". */
    for (uint64_t w = 0; w < c->ways; w++)
      if (!c->bit[base + w]) return w;
    for (uint64_t w = 0; w < c->ways; w++) c->bit[base + w] = 0;
    return 0;
  case P_SRRIP: case P_BRRIP: case P_DRRIP:
    /* The lowest way at RRPV MAX; if none, age the whole set by one and
    ** look again (the classic loop; rrip.h does it in one step). */
    for (;;) {
      for (uint64_t w = 0; w < c->ways; w++)
        if (c->rrpv[base + w] == R_RRPV_MAX) return w;
      for (uint64_t w = 0; w < c->ways; w++) c->rrpv[base + w]++;
    }
  case P_OPT:
    /* Farthest next use; never used again is farthest; ties: lowest way. */
    for (uint64_t w = 1; w < c->ways; w++)
      if (c->nextuse[base + w] > c->nextuse[base + best]) best = w;
    return best;
  }
  return 0;
}

/* BRRIP's new RRPV: MAX, except one line in 32 at MAX - 1; the generator
** is drawn at every BRRIP insertion (rrip.h). */
static unsigned brrip_rrpv(rcache *c) {
  return ref_rand(&c->rng) % R_EPSILON == 0 ? R_RRPV_MAX - 1 : R_RRPV_MAX;
}

/* The missing line was put in way w (an empty way or the victim's). */
static void on_fill(rcache *c, uint64_t base, uint64_t set, uint64_t w, size_t t) {
  int bimodal = 0;
  switch (c->pol) {
  case P_LRU:
  case P_FIFO:
    c->stamp[base + w] = ++c->newest;          /* MRU / newest arrival */
    break;
  case P_LIP:
    c->stamp[base + w] = --c->oldest;          /* enters at the LRU end */
    break;
  case P_BIP:
    /* One new line in 32 (a draw of the generator at every fill) enters
    ** at MRU, the others at the LRU end. */
    if (ref_rand(&c->rng) % R_EPSILON == 0) c->stamp[base + w] = ++c->newest;
    else c->stamp[base + w] = --c->oldest;
    break;
  case P_RANDOM:
    break;
  case P_PLRU:
    plru_touch(c, set, w);
    break;
  case P_BITPLRU:
    bitplru_touch(c, base, w);
    break;
  case P_NRU:
    c->bit[base + w] = 1;
    break;
  case P_SRRIP:
    c->rrpv[base + w] = R_RRPV_MAX - 1;
    break;
  case P_DRRIP:
    /* Set dueling: set s % 32 == 0 is an SRRIP leader, == 16 a BRRIP
    ** leader; a miss in the first moves PSEL up, in the second down
    ** (saturating, 10 bits); followers insert as BRRIP while PSEL's top
    ** bit is set, unless there are too few sets (16 or fewer) for a BRRIP
    ** leader, when they stay SRRIP. */
    if (set % R_SPACING == 0) {
      if (c->psel < R_PSEL_MAX) c->psel++;
      bimodal = 0;
    } else if (set % R_SPACING == R_SPACING / 2) {
      if (c->psel > 0) c->psel--;
      bimodal = 1;
    } else {
      bimodal = c->sets > R_SPACING / 2 && (c->psel & 512u) != 0;
    }
    c->rrpv[base + w] = bimodal ? brrip_rrpv(c) : R_RRPV_MAX - 1;
    break;
  case P_BRRIP:
    c->rrpv[base + w] = brrip_rrpv(c);
    break;
  case P_OPT:
    c->nextuse[base + w] = scan_next_use(c, c->tag[base + w], t);
    break;
  }
}

static void rcache_free(rcache *c) {
  free(c->tag);
  free(c->valid);
  free(c->stamp);
  free(c->bit);
  free(c->rrpv);
  free(c->nextuse);
  free(c->tree);
}

/* Make c a real cache of level l, every way empty: check the geometry,
** find the policy, allocate the per-way arrays.  codes[0..n) is the raw
** stream, which only OPT reads (it scans it for next uses).  A stepwise
** replay (section 5, `stepwise` 1) has no stream ahead of it: it passes
** none, and OPT is refused.  Returns 0, or -1 as ref_level. */
static int rc_open(rcache *c, const cs_level_cfg *l, const uint64_t *codes, size_t n,
                   int stepwise) {
  memset(c, 0, sizeof *c);
  if (l->line_nodes != 1 && l->line_nodes != 8) return -1;
  uint64_t ways = l->ways ? l->ways : l->lines;
  if (l->lines == 0 || ways == 0 || ways > l->lines || l->lines % ways) return -1;
  c->pol = pol_of(l->policy ? cs_policy_name(l->policy) : "lru");
  if (c->pol < 0 || (c->pol == P_OPT && stepwise)) return -1;
  c->sets = l->lines / ways;
  c->ways = ways;
  if (l->index == CS_INDEX_LOW && !ref_pow2(c->sets)) return -1;
  if (c->pol == P_PLRU && !ref_pow2(ways)) return -1;
  c->index = l->index;
  c->line_nodes = l->line_nodes;
  c->rng = l->seed;
  c->psel = R_PSEL_MAX >> 1;
  c->codes = codes;
  c->n = n;
  size_t slots = (size_t)(c->sets * c->ways);
  c->tag = calloc(slots, sizeof *c->tag);
  c->valid = calloc(slots, 1);
  c->stamp = calloc(slots, sizeof *c->stamp);
  c->bit = calloc(slots, 1);
  c->rrpv = calloc(slots, sizeof *c->rrpv);
  c->nextuse = calloc(slots, sizeof *c->nextuse);
  c->tree = calloc(slots, 1);
  if (!c->tag || !c->valid || !c->stamp || !c->bit || !c->rrpv || !c->nextuse || !c->tree) {
    rcache_free(c);
    return -1;
  }
  return 0;
}

/* Read node `code`, the read at index t of the stream: search the set; on
** a hit, the policy's hit rule; on a miss, the lowest empty way or else
** the policy's victim, then its fill rule.  Returns 1 on a hit. */
static int rc_access(rcache *c, uint64_t code, size_t t) {
  uint64_t line = ref_line(code, c->line_nodes);
  uint64_t set = ref_set(line, c->sets, c->index);
  uint64_t base = set * c->ways;
  uint64_t w, found = c->ways;
  for (w = 0; w < c->ways; w++)
    if (c->valid[base + w] && c->tag[base + w] == line) { found = w; break; }
  if (found < c->ways) {
    on_hit(c, base, set, found, t);
    return 1;
  }
  uint64_t way = c->ways;
  for (w = 0; w < c->ways; w++)
    if (!c->valid[base + w]) { way = w; break; }
  if (way == c->ways) way = victim(c, base, set);
  c->tag[base + way] = line;
  c->valid[base + way] = 1;
  on_fill(c, base, set, way, t);
  return 0;
}

/* ------------------------------------------------------------------------ */
/* 3. The fully associative LRU of the 3C split                             */
/* ------------------------------------------------------------------------ */

/* Misses of a fully associative LRU of `lines` lines over codes[0..n):
** an array in recency order, most recent first; a hit moves its line to
** the front, a miss inserts at the front and drops the last when full. */
static int ref_fa_lru(const uint64_t *codes, size_t n, uint32_t line_nodes, uint64_t lines,
                      uint64_t *misses) {
  uint64_t cap = lines < n ? lines : n;
  uint64_t *v = malloc((cap ? cap : 1) * sizeof *v);
  if (!v) return -1;
  uint64_t used = 0, m = 0;
  for (size_t i = 0; i < n; i++) {
    uint64_t line = ref_line(codes[i], line_nodes);
    uint64_t at = used;
    for (uint64_t k = 0; k < used; k++)
      if (v[k] == line) { at = k; break; }
    if (at == used) {                            /* miss */
      m++;
      if (used < cap) used++;
      at = used - 1;                             /* the last slot is dropped */
    }
    memmove(v + 1, v, at * sizeof *v);
    v[0] = line;
  }
  free(v);
  *misses = m;
  return 0;
}

/* ------------------------------------------------------------------------ */
/* 4. ref_level and ref_config                                              */
/* ------------------------------------------------------------------------ */

/* One cache over its reads:
**   1. bypass and infinite need no cache;
**   2. make the cache (rc_open: geometry, policy, empty ways);
**   3. replay every read (rc_access);
**   4. the 3C counts. */
int ref_level(const cs_level_cfg *l, const uint64_t *codes, size_t n, ref_counts *out) {
  memset(out, 0, sizeof *out);
  out->accesses = n;
  uint32_t ln = l->line_nodes == 8 ? 8 : 1;
  if (l->kind == CS_KIND_BYPASS) {                                     /* 1 */
    out->misses = out->fa_misses = n;
    return ref_distinct(codes, n, 1, &out->compulsory);
  }
  if (l->line_nodes != 1 && l->line_nodes != 8) return -1;
  if (l->kind == CS_KIND_INFINITE) {
    if (ref_distinct(codes, n, ln, &out->compulsory)) return -1;
    out->misses = out->fa_misses = out->compulsory;
    out->hits = n - out->misses;
    return 0;
  }
  if (l->kind != CS_KIND_CACHE) return -1;

  rcache c;                                                            /* 2 */
  if (rc_open(&c, l, codes, n, 0)) return -1;
  for (size_t t = 0; t < n; t++) {                                     /* 3 */
    if (rc_access(&c, codes[t], t)) out->hits++;
    else out->misses++;
  }
  rcache_free(&c);

  if (ref_distinct(codes, n, ln, &out->compulsory)) return -1;         /* 4 */
  return ref_fa_lru(codes, n, ln, l->lines, &out->fa_misses);
}

/* A config over a trace: for each unit, the unified cache over all its
** reads, or for each depth the depth's cache (level[d], or the default
** when level[d] is unset) over the reads of that depth. */
int ref_config(const cs_config *c, const ref_trace *t, ref_counts *out) {
  if (c->has_l2) return -1;
  for (unsigned u = 0; u < t->units; u++) {
    if (c->unified) {
      if (ref_level(&c->unified_cfg, t->codes[u], t->n[u], &out[u])) return -1;
      continue;
    }
    uint64_t *buf = malloc((t->n[u] ? t->n[u] : 1) * sizeof *buf);
    if (!buf) return -1;
    for (unsigned d = 0; d < t->depth; d++) {
      size_t k = 0;
      for (size_t i = 0; i < t->n[u]; i++) {
        uint64_t code = t->codes[u][i];
        unsigned cd = (unsigned)(63 - __builtin_clzll(code)) / 3;
        if (cd == d) buf[k++] = code;
      }
      const cs_level_cfg *l = c->level[d].kind != CS_KIND_UNSET ? &c->level[d] : &c->deflt;
      if (l->kind == CS_KIND_UNSET || ref_level(l, buf, k, &out[u * t->depth + d])) {
        free(buf);
        return -1;
      }
    }
    free(buf);
  }
  return 0;
}

/* ------------------------------------------------------------------------ */
/* 5. The shared L2: a stepwise replay                                      */
/* ------------------------------------------------------------------------ */

/* One cache of the stepwise replay, read one read at a time: a real cache
** (an rcache), the ideal cache (the lines seen so far, in an array
** searched linearly) or none (bypass).  Every read presented to it is
** kept, in order, so that at the end ref_level can replay the same reads
** in one go: the 3C counts come from there, and its hits must equal the
** stepwise ones (a check of the reference on itself). */
typedef struct rstep {
  const cs_level_cfg *l;         /* its settings */
  rcache c;                      /* kind cache */
  int open;                      /* c holds arrays */
  uint64_t *seen;                /* kind infinite: the lines seen so far */
  size_t nseen, capseen;
  uint64_t *reads;               /* every read presented, in order */
  size_t nreads, capreads;
  uint64_t hits;                 /* stepwise hits */
} rstep;

/* Append x to the growing array *v of *n entries (*cap allocated). */
static int push(uint64_t **v, size_t *n, size_t *cap, uint64_t x) {
  if (*n == *cap) {
    size_t c2 = *cap ? 2 * *cap : 64;
    uint64_t *p = realloc(*v, c2 * sizeof *p);
    if (!p) return -1;
    *v = p;
    *cap = c2;
  }
  (*v)[(*n)++] = x;
  return 0;
}

static int rstep_open(rstep *s, const cs_level_cfg *l) {
  memset(s, 0, sizeof *s);
  s->l = l;
  if (l->kind == CS_KIND_BYPASS) return 0;
  if (l->kind == CS_KIND_INFINITE) return l->line_nodes == 1 || l->line_nodes == 8 ? 0 : -1;
  if (l->kind != CS_KIND_CACHE || rc_open(&s->c, l, NULL, 0, 1)) return -1;
  s->open = 1;
  return 0;
}

/* Present one read: 1 on a hit, 0 on a miss, -1 out of memory. */
static int rstep_read(rstep *s, uint64_t code) {
  if (push(&s->reads, &s->nreads, &s->capreads, code)) return -1;
  int hit = 0;
  if (s->l->kind == CS_KIND_CACHE) {
    hit = rc_access(&s->c, code, s->nreads - 1);
  } else if (s->l->kind == CS_KIND_INFINITE) {
    uint64_t line = ref_line(code, s->l->line_nodes);
    for (size_t i = 0; i < s->nseen && !hit; i++) hit = s->seen[i] == line;
    if (!hit && push(&s->seen, &s->nseen, &s->capseen, line)) return -1;
  }
  s->hits += (uint64_t)hit;
  return hit;
}

static void rstep_free(rstep *s) {
  if (s->open) rcache_free(&s->c);
  s->open = 0;
  free(s->seen);
  free(s->reads);
  s->seen = s->reads = NULL;
}

/* The counts of s (ref_level over the reads it saw), then free it.  -1
** also when ref_level's hits are not the stepwise ones. */
static int rstep_close(rstep *s, ref_counts *out) {
  int rc = ref_level(s->l, s->reads, s->nreads, out);
  if (!rc && out->hits != s->hits) rc = -1;
  rstep_free(s);
  return rc;
}

/* The private cache of depth d (or the unified one) as ref_config reads
** the config: level[d], or the default when level[d] is unset. */
static const cs_level_cfg *private_level(const cs_config *c, unsigned d) {
  if (c->unified) return &c->unified_cfg;
  return c->level[d].kind != CS_KIND_UNSET ? &c->level[d] : &c->deflt;
}

/* The depth of node code `code`, from its leading 1 bit; -1 if code is 0
** or at depth >= depth. */
static int code_depth(uint64_t code, unsigned depth) {
  if (!code) return -1;
  unsigned d = (unsigned)(63 - __builtin_clzll(code)) / 3;
  return d < depth ? (int)d : -1;
}

/* The private caches of one unit: nl of them, from p[0]. */
static int open_private(const cs_config *c, rstep *p, unsigned nl) {
  for (unsigned d = 0; d < nl; d++)
    if (rstep_open(&p[d], private_level(c, d))) {
      while (d--) rstep_free(&p[d]);
      return -1;
    }
  return 0;
}

/* One read of a unit through its private caches: 1 hit, 0 miss, -1 error. */
static int private_read(const cs_config *c, unsigned depth, rstep *p, uint64_t code) {
  int d = code_depth(code, depth);
  if (d < 0) return -1;
  return rstep_read(&p[c->unified ? 0 : (unsigned)d], code);
}

/* Unit u's misses in its private caches, read by read in its own order:
**   1. make the unit's private caches, every way empty;
**   2. present each read to the cache of its depth; keep the misses;
**   3. check each cache against ref_level (rstep_close) and free it. */
int ref_unit_misses(const cs_config *c, const ref_trace *t, unsigned u, uint64_t **out,
                    size_t *n) {
  unsigned nl = c->unified ? 1 : t->depth;
  size_t cap = 0;
  int rc = 0;
  *out = NULL;
  *n = 0;
  rstep *p = calloc(nl, sizeof *p);
  if (!p || u >= t->units || open_private(c, p, nl)) {           /* 1 */
    free(p);
    return -1;
  }
  for (size_t i = 0; i < t->n[u] && !rc; i++) {                            /* 2 */
    int hit = private_read(c, t->depth, p, t->codes[u][i]);
    if (hit < 0 || (!hit && push(out, n, &cap, t->codes[u][i]))) rc = -1;
  }
  for (unsigned d = 0; d < nl; d++) {                                      /* 3 */
    ref_counts scratch;
    if (rstep_close(&p[d], &scratch)) rc = -1;
  }
  free(p);
  if (rc) { free(*out); *out = NULL; *n = 0; }
  return rc;
}

/* The config with its shared L2 over the trace:
**   1. check the ray boundaries; make every unit's private caches and the
**      L2, every way empty;
**   2. for r = 0, 1, ...: for each unit u in order that has a ray r, each
**      read of ray r goes to u's private cache of its depth, and on a miss
**      to the L2, counted in l2_out[u] (a unit whose rays are done is
**      skipped; the walk ends when no unit has a ray r);
**   3. each private cache's counts (ref_level over the reads it saw,
**      checked against the stepwise hits) into l1_out;
**   4. the L2's: per unit its requests and hits, and for all units
**      ref_level over the requests in the order they came. */
int ref_config_l2(const cs_config *c, const ref_trace_rays *tr, ref_counts *l1_out,
                  ref_counts *l2_out) {
  const ref_trace *t = &tr->t;
  const unsigned K = t->units, nl = c->unified ? 1 : t->depth;
  if (!c->has_l2) return -1;
  for (unsigned u = 0; u < K; u++) {                                       /* 1 */
    if (tr->ray_start[u][0] != 0 || tr->ray_start[u][tr->rays[u]] != t->n[u]) return -1;
    for (size_t r = 0; r < tr->rays[u]; r++)
      if (tr->ray_start[u][r] > tr->ray_start[u][r + 1]) return -1;
  }
  rstep *p = calloc((size_t)K * nl + 1, sizeof *p);
  if (!p) return -1;
  rstep *l2 = &p[(size_t)K * nl];
  unsigned opened = 0;                     /* units whose caches exist */
  while (opened < K && !open_private(c, &p[(size_t)opened * nl], nl)) opened++;
  int rc = opened < K ? -1 : 0;
  int l2_open = !rc && !rstep_open(l2, &c->l2);
  if (!l2_open) rc = -1;
  for (unsigned u = 0; u <= K; u++) memset(&l2_out[u], 0, sizeof l2_out[u]);

  int more = 1;                                                            /* 2 */
  for (size_t r = 0; more && !rc; r++) {
    more = 0;
    for (unsigned u = 0; u < K && !rc; u++) {
      if (r >= tr->rays[u]) continue;
      more = 1;
      for (size_t i = tr->ray_start[u][r]; i < tr->ray_start[u][r + 1] && !rc; i++) {
        uint64_t code = t->codes[u][i];
        int hit = private_read(c, t->depth, &p[(size_t)u * nl], code);
        if (hit < 0) { rc = -1; break; }
        if (hit) continue;
        int hit2 = rstep_read(l2, code);
        if (hit2 < 0) { rc = -1; break; }
        l2_out[u].accesses++;
        l2_out[u].hits += (uint64_t)hit2;
      }
    }
  }

  for (unsigned u = 0; u < opened; u++)                                    /* 3 */
    for (unsigned d = 0; d < nl; d++)
      if (rstep_close(&p[(size_t)u * nl + d], &l1_out[(size_t)u * nl + d])) rc = -1;

  for (unsigned u = 0; u < K; u++) l2_out[u].misses = l2_out[u].accesses - l2_out[u].hits;
  if (l2_open && rstep_close(l2, &l2_out[K])) rc = -1;                     /* 4 */
  free(p);
  return rc;
}
