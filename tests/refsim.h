/*
** refsim.h: a deliberately naive reference cache simulator for the tests.
**
** The fast paths of cachesim (the runner in cachesim/run.c, the policy
** templates in cachesim/policy/) collapse repeated reads, share streams
** between configs, keep linked recency lists, hash maps and one-pass
** stack-distance trees, and decide many levels without simulating them.
** This reference does none of that.  It was written from the model and
** from the header comment of each policy file (each one is its policy's
** spec), not from the engine's code, so that when the two agree on every
** read of many traces the agreement means something:
**
**   - every unit has one private cache per depth (or one unified cache for
**     all depths), empty at the unit's first read;
**   - the line of node code c is c (1-node lines) or c >> 3 (8-node lines);
**   - the set of a line is the index function of cs_internal.h, rewritten
**     here from its comment;
**   - a cache is `sets` rows of `ways` entries, each entry a few plain
**     fields (tag, valid, a time stamp, a bit or a counter); a lookup is a
**     linear search of the row; an empty way, lowest first, is taken before
**     any victim is chosen;
**   - every read is replayed, repeats included (the fast path drops a
**     repeat of the line just read; agreement shows that is safe);
**   - the replacement decision is a switch on the policy's name, each case
**     a few lines of the most obvious code for the rule its spec states;
**   - randomized policies draw from the cache's splitmix64 generator
**     seeded with the level's seed, exactly where their spec says;
**   - OPT finds the next use of a line by scanning the raw stream forward;
**   - the 3C split: compulsory = first references to a line; a fully
**     associative LRU of the same number of lines, kept as an array in
**     recency order (move to front), gives the misses that are not
**     conflicts: capacity = its misses - compulsory, conflict = misses -
**     its misses;
**   - the shared L2 (ref_config_l2) is one more cache behind the units,
**     fed with their private misses in the order of the model
**     (cachesim/README.md): round-robin by ray, ray 0 of unit 0, ray 0 of
**     unit 1, ..., ray 0 of unit K-1, then ray 1 of each unit, and so on,
**     a unit whose rays are done dropping out.  Every private cache and
**     the L2 are replayed one read at a time in that order, each read
**     first through its unit's cache of its depth and, on a miss, through
**     the L2.  Its 3C split is over all the requests: compulsory = their
**     distinct lines, the fully associative LRU of the L2's size over the
**     same requests in the same order for the rest.
**
** It is quadratic in places on purpose: traces in the tests are small.
*/
#ifndef OCTRACE_TESTS_REFSIM_H
#define OCTRACE_TESTS_REFSIM_H

#include <stddef.h>
#include <stdint.h>

#include "cs.h"

/* What one cache did over its reads. */
typedef struct ref_counts {
  uint64_t accesses;             /* reads presented to the cache */
  uint64_t hits, misses;         /* hits + misses == accesses */
  uint64_t compulsory;           /* distinct lines (distinct nodes: bypass) */
  uint64_t fa_misses;            /* misses of a fully associative LRU of the
                                    same number of lines (bypass: accesses,
                                    infinite: compulsory) */
} ref_counts;

/* An in-memory trace: the reads of each unit, rays concatenated. */
typedef struct ref_trace {
  unsigned depth;                /* internal nodes at depths 0..depth-1 */
  unsigned units;
  uint64_t **codes;              /* codes[u][0..n[u]) */
  size_t *n;
} ref_trace;

/* Replay the reads codes[0..n) (node codes, all of which reach this
** cache) through one cache of level l.  Returns 0, or -1 when the level
** cannot be built (unknown policy, bad geometry, tree-PLRU with ways not
** a power of two, out of memory). */
int ref_level(const cs_level_cfg *l, const uint64_t *codes, size_t n, ref_counts *out);

/* Simulate config c over trace t.  out has t->units * t->depth entries,
** out[u * depth + d], for a per-depth config, or t->units entries, out[u],
** for a unified one.  A depth that is unset falls back to c->deflt.  A
** config with an L2 gives -1 (see ref_config_l2).  Returns 0 or -1 as
** ref_level. */
int ref_config(const cs_config *c, const ref_trace *t, ref_counts *out);

/* An in-memory trace with its rays, which the L2 model needs. */
typedef struct ref_trace_rays {
  ref_trace t;                   /* the reads of each unit */
  size_t **ray_start;            /* ray_start[u][0..rays[u]]: ray r of unit u
                                    is codes[u][ray_start[u][r] ..
                                    ray_start[u][r + 1]); the first entry is
                                    0, the last n[u] */
  size_t *rays;                  /* rays of each unit, empty rays included */
} ref_trace_rays;

/* Simulate config c, which has an L2, over trace t.  l1_out is laid out as
** ref_config's out (the private caches, which the L2 does not change).
** l2_out has t->t.units + 1 entries: l2_out[u] counts unit u's requests to
** the L2 (accesses = its private misses, hits, misses; compulsory and
** fa_misses are 0, the split being of the whole L2 only), and
** l2_out[units] the L2 over every request, with its 3C counts.  Returns -1
** as ref_level, when c has no L2, when a ray boundary is inconsistent,
** and for OPT anywhere (a replay one read at a time has no next uses). */
int ref_config_l2(const cs_config *c, const ref_trace_rays *t, ref_counts *l1_out,
                  ref_counts *l2_out);

/* The reads of unit u that miss its private caches under config c (its L2,
** if any, ignored), in the unit's order: the requests unit u alone would
** send to an L2.  *out is malloc'd (the caller frees it), *n its length.
** Returns 0, or -1 as ref_config_l2. */
int ref_unit_misses(const cs_config *c, const ref_trace *t, unsigned u, uint64_t **out,
                    size_t *n);

#endif /* OCTRACE_TESTS_REFSIM_H */
