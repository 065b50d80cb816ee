/*
** curve.c: exact one-pass LRU miss curves.
**
** LRU has the inclusion property: at any moment the content of an LRU cache
** of C lines is the C most recently used lines, whatever C is.  One pass
** over a stream therefore yields the misses of every capacity at once,
** provided each access is labelled with its stack distance, the number of
** distinct other lines touched since the previous access to the same line.
** A fully associative LRU cache of C lines hits exactly the accesses of
** distance < C.  The same holds per set for a set-associative LRU cache,
** and across set counts when sets are chosen by the low bits of the line
** (bit selection): the lines of one set of 2^(s+1) sets are a subset of
** the lines of a set of 2^s sets, in the same recency order.
**
** This file has two engines, the curve builder and the public API:
**
**   1. cs_sd, the stack-distance engine.  Every access takes the next
**      "time slot"; a hash map (cs_map) keeps each line's last slot.  When
**      a line comes back, the slots after its last one belong to accesses
**      of other lines, and those lines are distinct except for the slots
**      that were themselves superseded by a later access of the same line
**      (the "dead" slots).  So the distance is (slots in between) - (dead
**      slots in between), and the engine keeps a bitmap of dead slots with
**      a Fenwick tree of per-64-slot counts over it: one tree update and
**      one range count per reuse, O(log(slots / 64)) each, and nothing at
**      all for a first reference.  A range count between two nearby slots
**      (the common case: octree traversals reuse what they just read)
**      touches only the bitmap words and the few tree nodes between them.
**      Memory is bounded by the footprint, not the stream length: when the
**      slots run out the live slots (one per distinct line) are renumbered
**      0..F-1 in time order and the bitmap and tree restart empty, with
**      CS_SD_SLACK slots per distinct line.  On big footprints the map
**      lookup (a cache miss per first reference) dominates; the batch
**      form cs_sd_access_n prefetches the map slots of the lines ahead.
**
**   2. cs_aa, the all-associativity engine.  For every set count 2^s it
**      keeps each set's LRU stack truncated to its ways, most recent
**      first (a plain array for few ways, a ring for many); a line found
**      at position p hits in every cache of that set count with more than
**      p ways.  A line that is the most recent of its set at 2^s sets is
**      so at every larger set count too (inclusion), where the access
**      changes nothing: each access finds that boundary from the coarse
**      end and works only on the set counts before it, fine to coarse,
**      each search starting where the finer one left off.  A first access
**      (known from a one-hash Bloom filter of the lines seen, whose clear
**      bit proves a line new, or from the stack distances when they are
**      computed anyway) searches nothing.
**      All stacks share one huge-page allocation: they are megabytes
**      touched at random, and small-page faults cost more than the work.
**
**   3. Curve building: per (unit, level) one cs_sd, a distance histogram
**      and optionally one cs_aa, fed from one decode pass of the unit's
**      chunks in blocks of lines buffered per level.  Units are
**      independent streams and run on worker threads.
**
**   4. The public API of cs.h part 5.
*/
#include <assert.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cs_internal.h"

/* ------------------------------------------------- 1. stack distances */

/* Time slots per distinct line after a compaction (the slots are then a
** power of two >= CS_SD_SLACK * footprint).  Default 4: a compaction costs
** about one pass over the map and comes at most once every 3 * footprint
** accesses, while the bitmap and tree cost (1/8 + 1/16) byte per slot,
** 0.75 to 1.5 bytes per distinct line.  Larger values make compactions
** rarer and the tree a little deeper. */
#define CS_SD_SLACK 4

/* Fewest time slots, a multiple of 64.  Default 1024. */
#define CS_SD_MIN_SLOTS 1024

/* Most time slots: the tree's 32-bit counts and the renumbering prefix
** sums must hold a count of slots.  2^31 slots serve a footprint of 2^29
** lines, whose map alone would take 16 GiB or more. */
#define CS_SD_MAX_SLOTS (1ull << 31)

struct cs_sd {
  cs_map *last;                  /* line -> slot of its last access */
  uint64_t *dead;                /* [words] bit j of word w set: slot 64w+j
                                    was superseded by a later access */
  uint32_t *tree;                /* [words + 1] Fenwick tree, 1-based: node i
                                    sums popcount(dead[w]) over w in
                                    [i - lowbit(i), i) */
  uint64_t slots;                /* time slots, a power of two, >= 64 */
  uint64_t words;                /* slots / 64 */
  uint64_t now;                  /* slot of the next access, < slots */
  int failed;                    /* an allocation failed */
};

static inline uint64_t sd_lowbit(uint64_t i) { return i & (~i + 1); }

/* Dead slots among the words [a, b) through the tree (a <= b).  The two
** prefix walks P(b) - P(a) meet at the common prefix of a and b, so nearby
** words cost few steps. */
static inline uint64_t sd_tree_range(const cs_sd *s, uint64_t a, uint64_t b) {
  uint64_t sum = 0;                /* wraps below zero and back: unsigned */
  while (a != b) {
    if (b > a) {
      sum += s->tree[b];
      b &= b - 1;
    } else {
      sum -= s->tree[a];
      a &= a - 1;
    }
  }
  return sum;
}

/* Dead slots in [l, r), l <= r. */
static inline uint64_t sd_dead(const cs_sd *s, uint64_t l, uint64_t r) {
  if (l >= r) return 0;
  uint64_t wl = l >> 6, wr = (r - 1) >> 6;
  uint64_t lo = ~0ull << (l & 63), hi = ~0ull >> (63 - ((r - 1) & 63));
  if (wl == wr) return cs_popcount64(s->dead[wl] & lo & hi);
  return cs_popcount64(s->dead[wl] & lo) +
         cs_popcount64(s->dead[wr] & hi) +
         sd_tree_range(s, wl + 1, wr);
}

/* Mark slot t dead. */
static inline void sd_kill(cs_sd *s, uint64_t t) {
  uint64_t w = t >> 6;
  assert(!(s->dead[w] >> (t & 63) & 1));
  s->dead[w] |= 1ull << (t & 63);
  for (uint64_t i = w + 1; i <= s->words; i += sd_lowbit(i)) s->tree[i]++;
}

#ifndef NDEBUG
/* Before a compaction: every tree node holds the dead count of its range,
** and the live slots of [0, now) are exactly one per line in the map. */
static int sd_check_before(const cs_sd *s) {
  for (uint64_t i = 1; i <= s->words; i++) {
    uint64_t n = 0;
    for (uint64_t w = i - sd_lowbit(i); w < i; w++)
      n += cs_popcount64(s->dead[w]);
    if (n != s->tree[i]) return 0;
  }
  return s->now - sd_dead(s, 0, s->now) == cs_map_size(s->last);
}

/* After a compaction: the map's slots are exactly 0..F-1, nothing is dead
** and now = F. */
static int sd_check_after(const cs_sd *s) {
  uint64_t f = cs_map_size(s->last), pos = 0;
  if (s->now != f || f >= s->slots) return 0;
  for (uint64_t w = 0; w < s->words; w++)
    if (s->dead[w]) return 0;
  for (uint64_t i = 1; i <= s->words; i++)
    if (s->tree[i]) return 0;
  uint8_t *seen = calloc(f ? f : 1, 1);
  if (!seen) return 1; /* cannot check without memory */
  int ok = 1;
  for (uint64_t *v; ok && (v = cs_map_next(s->last, &pos, NULL));) {
    if (*v >= f || seen[*v]) ok = 0;
    else seen[*v] = 1;
  }
  free(seen);
  return ok;
}
#endif

/* Allocate an empty bitmap and tree of `slots` slots into s. */
static int sd_alloc(cs_sd *s, uint64_t slots) {
  uint64_t words = slots / 64;
  uint64_t *dead = calloc((size_t)words, sizeof *dead);
  uint32_t *tree = calloc((size_t)words + 1, sizeof *tree);
  if (!dead || !tree) {
    free(dead);
    free(tree);
    return 0;
  }
  free(s->dead);
  free(s->tree);
  s->dead = dead;
  s->tree = tree;
  s->slots = slots;
  s->words = words;
  return 1;
}

/* Renumber the live slots when the slots run out.
**   1. tree[w] := live slots in the words [0, w), an exclusive prefix sum
**      that overwrites the Fenwick tree (rebuilt empty in step 4).
**   2. Each line's slot t becomes its rank among the live slots,
**      tree[t/64] + the live slots below t in its word.  Ranks keep the
**      time order, so every future distance is unchanged.
**   3. With F lines, grow to a power of two >= CS_SD_SLACK * F slots if
**      the current count is smaller.
**   4. Clear the bitmap and the tree (slots 0..F-1 are all live, the rest
**      unused); now = F.
** Out of memory in step 3 marks the engine failed and restarts it empty. */
static void sd_compact(cs_sd *s) {
  assert(sd_check_before(s));
  uint64_t f = cs_map_size(s->last);

  /* 1. */
  uint64_t run = 0;
  for (uint64_t w = 0; w < s->words; w++) {
    s->tree[w] = (uint32_t)run;
    run += 64 - cs_popcount64(s->dead[w]);
  }
  assert(run == f);

  /* 2. */
  uint64_t pos = 0;
  for (uint64_t *v; (v = cs_map_next(s->last, &pos, NULL));) {
    uint64_t t = *v, w = t >> 6;
    uint64_t below = ~s->dead[w] & ((1ull << (t & 63)) - 1);
    *v = s->tree[w] + cs_popcount64(below);
  }

  /* 3. */
  uint64_t want = s->slots;
  while (want < CS_SD_MAX_SLOTS && want / CS_SD_SLACK < f) want <<= 1;
  int ok = f < want, zeroed = 0;  /* f < want: at least one free slot */
  if (ok && want != s->slots) ok = zeroed = sd_alloc(s, want);
  if (!ok) {
    s->failed = 1;
    cs_map_clear(s->last);
    f = 0;
  }

  /* 4. */
  if (!zeroed) {
    memset(s->dead, 0, (size_t)s->words * sizeof *s->dead);
    memset(s->tree, 0, ((size_t)s->words + 1) * sizeof *s->tree);
  }
  s->now = f;
  assert(s->failed || sd_check_after(s));
}

cs_sd *cs_sd_create(uint64_t footprint_hint) {
  cs_sd *s = calloc(1, sizeof *s);
  if (!s) return NULL;
  uint64_t slots = CS_SD_MIN_SLOTS;
  while (slots < CS_SD_MAX_SLOTS && slots / CS_SD_SLACK < footprint_hint) slots <<= 1;
  s->last = cs_map_create(footprint_hint);
  if (!s->last || !sd_alloc(s, slots)) {
    cs_sd_free(s);
    return NULL;
  }
  return s;
}

void cs_sd_free(cs_sd *s) {
  if (!s) return;
  cs_map_free(s->last);
  free(s->dead);
  free(s->tree);
  free(s);
}

int cs_sd_failed(const cs_sd *s) { return s->failed; }

/* One access.
**   1. Find the line's last slot t, or insert the line at slot now.
**   2. A reuse: the distance is the slots in (t, now) minus the dead ones
**      among them; then t becomes dead and the line's slot is now.
**   3. Advance now; compact when the slots run out. */
static inline uint64_t sd_access(cs_sd *s, uint64_t line) {
  /* 1. */
  int fresh;
  uint64_t *v = cs_map_upsert(s->last, line, s->now, &fresh);
  if (!v) {
    s->failed = 1;
    return CS_SD_COLD;
  }

  /* 2. */
  uint64_t d = CS_SD_COLD;
  if (!fresh) {
    uint64_t t = *v;
    assert(t < s->now);
    *v = s->now;
    d = s->now - 1 - t - sd_dead(s, t + 1, s->now);
    sd_kill(s, t);
  }

  /* 3. */
  if (++s->now == s->slots) sd_compact(s);
  return d;
}

uint64_t cs_sd_access(cs_sd *s, uint64_t line) { return sd_access(s, line); }

/* How many accesses ahead cs_sd_access_n prefetches the map slot of a
** line.  Default 16: enough misses in flight to cover a DRAM access when
** the map outgrows the caches, few enough that the slots are still cached
** when used.  0 turns prefetching off. */
#define CS_SD_PREFETCH 16

/* Footprint (lines) below which cs_sd_access_n does not prefetch: the map
** of a smaller one (1 to 2 MiB) mostly stays in the caches, where a
** prefetch only costs its hash.  Default 32768. */
#define CS_SD_PREFETCH_MIN 32768

void cs_sd_access_n(cs_sd *s, const uint64_t *lines, size_t n, uint64_t *dist) {
  size_t i = 0;
  if (CS_SD_PREFETCH && n > CS_SD_PREFETCH && cs_map_size(s->last) >= CS_SD_PREFETCH_MIN) {
    for (size_t k = 0; k < CS_SD_PREFETCH; k++) cs_map_prefetch(s->last, lines[k]);
    for (; i + CS_SD_PREFETCH < n; i++) {
      cs_map_prefetch(s->last, lines[i + CS_SD_PREFETCH]);
      dist[i] = sd_access(s, lines[i]);
    }
  }
  for (; i < n; i++) dist[i] = sd_access(s, lines[i]);
}

/* ------------------------------------------- 2. all-associativity LRU */

typedef struct aa_level {
  void *tag;                     /* set k's stack at k * W: entries
                                    (uint32_t when narrow, else uint64_t)
                                    hold ~line, 0 = empty (empties only at
                                    the oldest end) */
  uint8_t *head;                 /* W > CS_AA_LINEAR_WAYS: [2^s] the ring
                                    head of each set (its most recent
                                    entry; older ones follow, wrapping);
                                    NULL: plain arrays, most recent at 0 */
  uint64_t *hist;                /* [W + 1 ... ways + 1] of cs_aa.hist */
  uint64_t mask;                 /* 2^s - 1 */
  unsigned W;                    /* ways */
  unsigned s;                    /* log2 of the set count */
} aa_level;

struct cs_aa {
  unsigned nlev;                 /* set counts 2^0 .. 2^(nlev-1) */
  unsigned ways;                 /* the most ways of any set count, >= 1 */
  unsigned *lw;                  /* [nlev] ways kept at set count 2^s; 0: the
                                    set count is not simulated */
  aa_level *L;                   /* [nsim] the simulated set counts, fewest
                                    sets first */
  void *block;                   /* every level's tags and heads, in one
                                    allocation of block_bytes (huge pages) */
  size_t block_bytes;
  unsigned nsim;                 /* entries of L */
  int narrow;                    /* 32-bit entries (max_line < 2^32 - 1) */
  uint64_t max_line;             /* the largest line the caller promised */
  uint64_t *hist;                /* [nlev * (ways + 1)]: accesses found at
                                    position p (p = ways: not found) by a
                                    search; position-0 finds and first
                                    accesses (cold) are not searched for,
                                    and neither is counted here */
  uint64_t cold;                 /* first accesses: absent everywhere */
  uint64_t prev;                 /* the line accessed last (CS_NO_LINE at
                                    first): an access that repeats it is the
                                    most recent of its set at every set
                                    count, so it changes nothing and is
                                    skipped (the streams that feed the pass
                                    may keep their runs whole) */
  uint64_t *seen;                /* filter of the lines accessed so far:
                                    bit (l ^ l >> seen_shift) & seen_mask
                                    is set for every accessed line l, so a
                                    clear bit proves a first access (NULL:
                                    first accesses are found by
                                    searching).  The hash keeps the low
                                    bits as they are: lines read together
                                    are near in Morton order, and so are
                                    their bits (a mixing hash was measured
                                    8% slower, with no fewer collisions) */
  uint64_t seen_mask;            /* bits of seen - 1 */
  unsigned seen_shift;           /* log2 of the bits of seen */
  uint64_t *misses;              /* [nlev * ways], filled by cs_aa_misses */
};

/* Bytes of a level's tags and of its heads, each rounded to a cache line
** within the shared block. */
static size_t aa_tag_bytes(const cs_aa *a, const aa_level *l) {
  size_t entry = a->narrow ? sizeof(uint32_t) : sizeof(uint64_t);
  return (((size_t)l->mask + 1) * l->W * entry + 63) & ~(size_t)63;
}
static size_t aa_head_bytes(const aa_level *l) {
  return l->W > CS_AA_LINEAR_WAYS ? ((size_t)l->mask + 64) & ~(size_t)63 : 0;
}
static size_t aa_seen_bytes(const cs_aa *a) { return (size_t)(a->seen_mask / 64 + 1) * sizeof *a->seen; }

cs_aa *cs_aa_create_levels(unsigned nlev, const unsigned *ways, uint64_t max_line) {
  if (nlev == 0 || nlev > 41) return NULL;
  unsigned wmax = 0;
  uint64_t tags = 0;
  for (unsigned s = 0; s < nlev; s++) {
    if (ways[s] > 256) return NULL;
    if (ways[s] > wmax) wmax = ways[s];
    tags += (1ull << s) * ways[s];
  }
  if (wmax == 0 || tags > CS_AA_MAX_TAGS) return NULL;
  cs_aa *a = calloc(1, sizeof *a);
  if (!a) return NULL;
  a->nlev = nlev;
  a->ways = wmax;
  a->prev = CS_NO_LINE;
  a->max_line = max_line;
  a->narrow = max_line < UINT32_MAX;
  a->lw = calloc(nlev, sizeof *a->lw);
  a->L = calloc(nlev, sizeof *a->L);
  a->hist = calloc((size_t)nlev * (wmax + 1), sizeof *a->hist);
  a->misses = calloc((size_t)nlev * wmax, sizeof *a->misses);
  int ok = a->lw && a->L && a->hist && a->misses;
  for (unsigned s = 0; ok && s < nlev; s++) {
    a->lw[s] = ways[s];
    if (!ways[s]) continue;
    aa_level *l = &a->L[a->nsim++];
    l->s = s;
    l->W = ways[s];
    l->mask = (1ull << s) - 1;
    l->hist = a->hist + (size_t)s * (wmax + 1);
    a->block_bytes += aa_tag_bytes(a, l) + aa_head_bytes(l);
  }
  /* One block for all stacks, mapped lazily (cs_big_calloc), so memory is
  ** touched only where lines fall. */
  if (ok && !(a->block = cs_big_calloc(a->block_bytes))) ok = 0;
  char *at = a->block;
  for (unsigned i = 0; ok && i < a->nsim; i++) {
    aa_level *l = &a->L[i];
    l->tag = at;
    at += aa_tag_bytes(a, l);
    if (aa_head_bytes(l)) l->head = (uint8_t *)at;
    at += aa_head_bytes(l);
  }
  if (!ok) {
    cs_aa_free(a);
    return NULL;
  }
  return a;
}

cs_aa *cs_aa_create(unsigned max_log2_sets, unsigned max_ways, uint64_t max_line) {
  if (max_ways == 0 || max_log2_sets > 40) return NULL;
  unsigned w[41];
  for (unsigned s = 0; s <= max_log2_sets; s++) w[s] = max_ways;
  return cs_aa_create_levels(max_log2_sets + 1, w, max_line);
}

void cs_aa_free(cs_aa *a) {
  if (!a) return;
  cs_big_free(a->block, a->block_bytes);
  free(a->lw);
  free(a->L);
  free(a->hist);
  cs_big_free(a->seen, aa_seen_bytes(a));
  free(a->misses);
  free(a);
}

int cs_aa_expect(cs_aa *a, uint64_t lines) {
  if (a->seen) return 0;
  uint64_t bits = 1ull << 12;
  while (bits < CS_AA_FILTER_MAX && bits / CS_AA_FILTER_BITS < lines) bits *= 2;
  a->seen_mask = bits - 1;
  a->seen_shift = (unsigned)__builtin_ctzll(bits);
  if (!(a->seen = cs_big_calloc(aa_seen_bytes(a)))) return 0;
  return 1;
}

/* Whether this is known to be the first access of line (and mark it seen
** in the filter); 0 when it is not, or when the filter cannot tell (a
** collision, or no filter). */
static inline int aa_first(cs_aa *a, uint64_t line) {
  if (!a->seen) return 0;
  uint64_t i = (line ^ line >> a->seen_shift) & a->seen_mask;
  uint64_t bit = 1ull << (i & 63), *w = &a->seen[i >> 6];
  int first = !(*w & bit);
  *w |= bit;
  return first;
}

/* Entries moved by a loop rather than memmove in the all-associativity
** stacks (aa_engine.inc, up()).  Default 12: on the benchmark batch the
** loop made the pass about 10% faster at that bound, most moves being of
** a few entries; a long move is memmove's, which is faster there. */
#define CS_AA_SHORT_MOVE 12

#define AA_KEY uint32_t
#define AA_(x) aa32_##x
#include "aa_engine.inc"
#undef AA_KEY
#undef AA_
#define AA_KEY uint64_t
#define AA_(x) aa64_##x
#include "aa_engine.inc"
#undef AA_KEY
#undef AA_

void cs_aa_access(cs_aa *a, uint64_t line) {
  cs_aa_access_n(a, &line, NULL, 1);
}

/* The loop of one key width; a repeat of the line before is skipped (see
** cs_aa.prev), and first accesses are told apart by dist when given, else
** by the filter. */
#define AA_LOOP(access)                                                     \
  do {                                                                     \
    uint64_t prev = a->prev;                                               \
    for (size_t i = 0; i < n; i++) {                                       \
      const uint64_t line = lines[i];                                      \
      if (line == prev) continue;                                          \
      prev = line;                                                         \
      access(a, line, dist ? dist[i] == CS_SD_COLD : aa_first(a, line));   \
    }                                                                      \
    a->prev = prev;                                                        \
  } while (0)

void cs_aa_access_n(cs_aa *a, const uint64_t *lines, const uint64_t *dist, size_t n) {
  if (a->narrow) AA_LOOP(aa32_access);
  else AA_LOOP(aa64_access);
}
#undef AA_LOOP

/* misses[s][w-1] = accesses found at a position >= w, or absent, first
** accesses included. */
const uint64_t *cs_aa_misses(const cs_aa *a) {
  const unsigned W = a->ways;
  for (unsigned i = 0; i < a->nsim; i++) {
    const unsigned s = a->L[i].s;
    const uint64_t *h = a->hist + s * (W + 1);
    uint64_t run = h[W] + a->cold;
    for (unsigned w = W; w >= 1; w--) {
      a->misses[s * W + (w - 1)] = run;
      run += h[w - 1];
    }
  }
  return a->misses;
}

/* ---------------------------------------------------- 3. curve building */

/* Lines buffered per level before they are replayed as one block through
** cs_sd_access_n (which prefetches) and cs_aa.  Default 4096: 32 KiB per
** level, enough for the prefetch to pay; the buffers of a worker take
** 21 * 32 KiB. */
#define CS_CURVE_BLOCK 4096

/* Largest footprint hint given to a new cs_sd, in lines.  The hint comes
** from the trace footer; capping it keeps a huge (or hostile) footer from
** allocating up front what the stream may never need, the engine grows
** anyway.  Default 2^24. */
#define CS_CURVE_MAX_HINT (1ull << 24)

typedef struct curve_entry {
  cs_fa_curve fa;                /* always present */
  cs_aa_curve aa;                /* when has_aa */
  int has_aa;
} curve_entry;

struct cs_curves {
  curve_entry *e;                /* [n] units in order, then levels */
  size_t n;
};

/* One (unit, level) while its stream is replayed. */
typedef struct level_acc {
  cs_sd *sd;                     /* NULL until the first access */
  cs_aa *aa;                     /* NULL when skipped */
  uint64_t accesses;             /* reads so far */
  uint64_t cold;                 /* first references */
  uint64_t *dist;                /* [cap] distance histogram */
  uint64_t cap;                  /* entries of dist */
  uint64_t top;                  /* max distance seen + 1; 0 if none */
  uint64_t *buf;                 /* [CS_CURVE_BLOCK] lines not replayed yet */
  size_t nbuf;                   /* entries of buf in use */
} level_acc;

/* The result of one unit. */
typedef struct unit_out {
  curve_entry *e;                /* [n] its levels with accesses */
  size_t n;
  cs_status st;                  /* CS_OK, or why it failed */
  int stopped;                   /* 1: left unfinished because another
                                    unit failed (st stays CS_OK) */
  char msg[200];                 /* the failure, one line */
} unit_out;

/* The shared state of one cs_curves_trace call. */
typedef struct curve_job {
  fmt_trace_reader *r;
  uint32_t units;                /* header.units */
  unsigned depth;                /* header.depth */
  uint32_t line_nodes;
  unsigned log2_sets, ways;      /* ways 0: no cs_aa */
  unit_out *out;                 /* [units] */
  atomic_uint next;              /* next unit to take */
  atomic_int stop;               /* set when a unit failed */
} curve_job;

static void level_acc_free(level_acc *a) {
  cs_sd_free(a->sd);
  cs_aa_free(a->aa);
  free(a->dist);
  free(a->buf);
  memset(a, 0, sizeof *a);
}

static void entry_free(curve_entry *e) {
  free(e->fa.dist); /* tail lives in the same block */
  free(e->aa.misses);
}

/* Count distance k in the histogram, growing it by doubling. */
static int level_count(level_acc *a, uint64_t k) {
  if (k >= a->cap) {
    uint64_t cap = a->cap ? a->cap : 64;
    while (cap <= k) cap *= 2;
    uint64_t *d = realloc(a->dist, (size_t)cap * sizeof *d);
    if (!d) return 0;
    memset(d + a->cap, 0, (size_t)(cap - a->cap) * sizeof *d);
    a->dist = d;
    a->cap = cap;
  }
  a->dist[k]++;
  if (k >= a->top) a->top = k + 1;
  return 1;
}

/* Replay the buffered lines of a level: their stack distances into the
** histogram, then the lines into the all-associativity engine.  dist is
** scratch of CS_CURVE_BLOCK entries.  Returns 0 out of memory. */
static int level_flush(level_acc *a, uint64_t *dist) {
  cs_sd_access_n(a->sd, a->buf, a->nbuf, dist);
  for (size_t i = 0; i < a->nbuf; i++) {
    if (dist[i] == CS_SD_COLD) a->cold++;
    else if (!level_count(a, dist[i])) return 0;
  }
  if (a->aa) cs_aa_access_n(a->aa, a->buf, dist, a->nbuf);
  a->nbuf = 0;
  return 1;
}

/* Turn a finished accumulator into an entry: the histogram trimmed to
** max_dist + 1 entries followed by the tail sums, and the aa misses. */
static int level_finish(const curve_job *j, uint32_t unit, unsigned level,
                        level_acc *a, curve_entry *e) {
  memset(e, 0, sizeof *e);
  uint64_t nd = a->top ? a->top : 1;
  uint64_t *block = calloc((size_t)(2 * nd + 1), sizeof *block);
  if (!block) return 0;
  if (a->top) memcpy(block, a->dist, (size_t)a->top * sizeof *block);
  uint64_t *tail = block + nd;   /* [nd + 1] */
  for (uint64_t k = nd; k-- > 0;) tail[k] = tail[k + 1] + block[k];
  e->fa.unit = (int)unit;
  e->fa.level = (int)level;
  e->fa.line_nodes = j->line_nodes;
  e->fa.accesses = a->accesses;
  e->fa.cold = a->cold;
  e->fa.max_dist = nd - 1;
  e->fa.dist = block;
  e->fa.tail = tail;
  assert(a->cold + tail[0] == a->accesses);
  if (a->aa) {
    size_t n = (size_t)(j->log2_sets + 1) * j->ways;
    e->aa.misses = malloc(n * sizeof *e->aa.misses);
    if (!e->aa.misses) {
      free(block);
      return 0;
    }
    memcpy(e->aa.misses, cs_aa_misses(a->aa), n * sizeof *e->aa.misses);
    e->aa.unit = (int)unit;
    e->aa.level = (int)level;
    e->aa.line_nodes = j->line_nodes;
    e->aa.accesses = a->accesses;
    e->aa.max_log2_sets = j->log2_sets;
    e->aa.max_ways = j->ways;
    e->has_aa = 1;
  }
  return 1;
}

/* Replay one unit.
**   1. Decode its chunks in order; each code's line goes to the buffer of
**      its depth, whose engines are created at the level's first access
**      with the footer's footprint as the size hint.
**   2. A full buffer is replayed (level_flush): stack distances into the
**      histogram or cold misses, lines into the all-associativity engine.
**      Each level is its own stream, so replaying it in blocks changes
**      nothing but the speed.
**   3. Flush what is left, turn every level with accesses into an entry,
**      in depth order, and free the engines before the next unit. */
static void curves_unit(curve_job *j, uint32_t u, fmt_decoder *dec) {
  unit_out *o = &j->out[u];
  level_acc acc[CS_MAX_LEVELS];
  memset(acc, 0, sizeof acc);
  const fmt_unit_stats *us = fmt_tr_unit_stats(j->r, u);
  size_t first, count;
  fmt_tr_unit_chunks(j->r, u, &first, &count);
  o->st = CS_OK;
  uint64_t *dist = malloc(CS_CURVE_BLOCK * sizeof *dist);
  if (!dist) o->st = CS_E_NOMEM;

  /* 1. */
  for (size_t ci = first; ci < first + count && o->st == CS_OK; ci++) {
    if (atomic_load_explicit(&j->stop, memory_order_relaxed)) {
      o->stopped = 1;
      break;
    }
    fmt_chunk c;
    fmt_error err;
    /* A window of whole rays at a time (memory stays at a window). */
    fmt_status fs = fmt_tr_window_begin(j->r, ci, dec, 0, &err);
    while (fs == FMT_OK && o->st == CS_OK &&
           (fs = fmt_tr_window_next(j->r, dec, &c, &err)) == FMT_OK && c.ray_count) {
      for (uint32_t i = 0; i < c.access_count; i++) {
        uint64_t code = c.codes[i];
        unsigned d = fmt_morton_depth(code);
        if (d >= j->depth) {
          o->st = CS_E_TRACE;
          snprintf(o->msg, sizeof o->msg, "chunk %zu: a read at depth %u in a trace of depth %u",
                   ci, d, j->depth);
          break;
        }
        level_acc *a = &acc[d];
        if (!a->sd) {
          uint64_t hint = us ? us->level_footprint[d] : 0;
          if (hint > CS_CURVE_MAX_HINT) hint = CS_CURVE_MAX_HINT;
          a->sd = cs_sd_create(hint);
          a->buf = malloc(CS_CURVE_BLOCK * sizeof *a->buf);
          if (a->sd && j->ways)
            a->aa = cs_aa_create(j->log2_sets, j->ways, cs_max_line(d, j->line_nodes));
          if (!a->sd || !a->buf || (j->ways && !a->aa)) {
            o->st = CS_E_NOMEM;
            break;
          }
        }
        a->buf[a->nbuf++] = cs_line_of(code, j->line_nodes);
        a->accesses++;

        /* 2. */
        if (a->nbuf == CS_CURVE_BLOCK && !level_flush(a, dist)) {
          o->st = CS_E_NOMEM;
          break;
        }
      }
    }
    if (fs != FMT_OK && o->st == CS_OK) {
      char buf[160];
      o->st = fs == FMT_E_NOMEM ? CS_E_NOMEM : CS_E_TRACE;
      snprintf(o->msg, sizeof o->msg, "%s", fmt_error_format(&err, buf, sizeof buf));
    }
  }

  /* 3. */
  for (unsigned d = 0; d < j->depth && o->st == CS_OK && !o->stopped; d++) {
    if (acc[d].nbuf && !level_flush(&acc[d], dist)) o->st = CS_E_NOMEM;
    if (acc[d].sd && cs_sd_failed(acc[d].sd)) o->st = CS_E_NOMEM;
  }
  free(dist);
  size_t nlev = 0;
  for (unsigned d = 0; d < j->depth; d++) nlev += acc[d].accesses > 0;
  if (o->st == CS_OK && !o->stopped && nlev) {
    o->e = calloc(nlev, sizeof *o->e);
    if (!o->e) o->st = CS_E_NOMEM;
  }
  for (unsigned d = 0; d < j->depth && o->st == CS_OK && !o->stopped; d++) {
    if (!acc[d].accesses) continue;
    if (!level_finish(j, u, d, &acc[d], &o->e[o->n])) o->st = CS_E_NOMEM;
    else o->n++;
    level_acc_free(&acc[d]);
  }
  for (unsigned d = 0; d < CS_MAX_LEVELS; d++) level_acc_free(&acc[d]);
  if (o->st == CS_E_NOMEM && !o->msg[0])
    snprintf(o->msg, sizeof o->msg, "out of memory computing the curves of unit %u", u);
  if (o->st != CS_OK) atomic_store(&j->stop, 1);
}

static void *curves_worker(void *arg) {
  curve_job *j = arg;
  fmt_decoder *dec = fmt_decoder_create();
  for (;;) {
    unsigned u = atomic_fetch_add(&j->next, 1u);
    if (u >= j->units) break;
    if (!dec) {
      j->out[u].st = CS_E_NOMEM;
      snprintf(j->out[u].msg, sizeof j->out[u].msg, "out of memory creating a trace decoder");
      atomic_store(&j->stop, 1);
      continue;
    }
    curves_unit(j, u, dec);
  }
  fmt_decoder_free(dec);
  return NULL;
}

/* ------------------------------------------------------- 4. public API */

void cs_curves_free(cs_curves *c) {
  if (!c) return;
  for (size_t i = 0; i < c->n; i++) entry_free(&c->e[i]);
  free(c->e);
  free(c);
}

/* Compute the curves.
**   1. Check the arguments and the all-associativity size limit.
**   2. Run the units on min(threads, units) workers (0: one per core);
**      one worker runs in the caller's thread.
**   3. Report the failure of the lowest failed unit, if any (units that
**      stopped because another failed do not count).
**   4. Concatenate the units' entries in unit order. */
cs_status cs_curves_trace(fmt_trace_reader *r, uint32_t line_nodes,
                          unsigned max_log2_sets, unsigned max_ways,
                          unsigned threads, cs_curves **out, cs_diag *diag) {
  /* 1. */
  if (out) *out = NULL;
  if (!r || !out) return cs_fail(diag, CS_E_ARG, "cs_curves_trace: no trace or no output");
  if (line_nodes != 1 && line_nodes != 8)
    return cs_fail(diag, CS_E_ARG, "line_nodes must be 1 or 8, not %u", line_nodes);
  if (max_ways) {
    uint64_t nsets = max_log2_sets > 40 ? UINT64_MAX : (2ull << max_log2_sets) - 1;
    if (nsets > CS_AA_MAX_TAGS / max_ways)
      return cs_fail(diag, CS_E_LIMIT,
                     "all-associativity curves up to 2^%u sets and %u ways exceed "
                     "the limit of %llu tags per level",
                     max_log2_sets, max_ways, (unsigned long long)CS_AA_MAX_TAGS);
  }
  const fmt_trace_header *h = fmt_tr_header(r);
  curve_job j;
  memset(&j, 0, sizeof j);
  j.r = r;
  j.units = h->units;
  j.depth = h->depth < CS_MAX_LEVELS ? h->depth : CS_MAX_LEVELS;
  j.line_nodes = line_nodes;
  j.log2_sets = max_log2_sets;
  j.ways = max_ways;
  atomic_init(&j.next, 0u);
  atomic_init(&j.stop, 0);
  j.out = calloc(j.units ? j.units : 1, sizeof *j.out);
  if (!j.out) return cs_fail(diag, CS_E_NOMEM, "out of memory");

  /* 2. */
  unsigned nt = threads;
  if (nt == 0) {
    long c = sysconf(_SC_NPROCESSORS_ONLN);
    nt = c > 0 ? (unsigned)c : 1;
  }
  if (nt > j.units) nt = j.units;
  if (nt < 1) nt = 1;
  pthread_t *tid = nt > 1 ? calloc(nt - 1, sizeof *tid) : NULL;
  unsigned started = 0;
  if (tid)
    while (started < nt - 1 && pthread_create(&tid[started], NULL, curves_worker, &j) == 0)
      started++;
  curves_worker(&j);
  for (unsigned i = 0; i < started; i++) pthread_join(tid[i], NULL);
  free(tid);

  /* 3. */
  cs_status st = CS_OK;
  size_t total = 0;
  for (uint32_t u = 0; u < j.units; u++) {
    if (j.out[u].st != CS_OK && st == CS_OK)
      st = cs_fail(diag, j.out[u].st, "unit %u: %s", u, j.out[u].msg);
    total += j.out[u].n;
  }

  /* 4. */
  cs_curves *c = NULL;
  if (st == CS_OK) {
    c = calloc(1, sizeof *c);
    if (c) c->e = calloc(total ? total : 1, sizeof *c->e);
    if (!c || !c->e) {
      st = cs_fail(diag, CS_E_NOMEM, "out of memory");
    } else {
      for (uint32_t u = 0; u < j.units; u++) {
        if (j.out[u].n) memcpy(c->e + c->n, j.out[u].e, j.out[u].n * sizeof *c->e);
        c->n += j.out[u].n;
        j.out[u].n = 0;
      }
    }
  }
  for (uint32_t u = 0; u < j.units; u++) {
    for (size_t i = 0; i < j.out[u].n; i++) entry_free(&j.out[u].e[i]);
    free(j.out[u].e);
  }
  free(j.out);
  if (st != CS_OK) {
    cs_curves_free(c);
    return st;
  }
  *out = c;
  return CS_OK;
}

size_t cs_curves_count(const cs_curves *c) { return c ? c->n : 0; }

const cs_fa_curve *cs_curves_fa(const cs_curves *c, size_t i) {
  return c && i < c->n ? &c->e[i].fa : NULL;
}

const cs_aa_curve *cs_curves_aa(const cs_curves *c, size_t i) {
  return c && i < c->n && c->e[i].has_aa ? &c->e[i].aa : NULL;
}

uint64_t cs_fa_misses(const cs_fa_curve *f, uint64_t capacity) {
  uint64_t k = capacity > f->max_dist ? f->max_dist + 1 : capacity;
  if (f->tail) return f->cold + f->tail[k];
  uint64_t m = f->cold;
  for (; k <= f->max_dist; k++) m += f->dist[k];
  return m;
}
