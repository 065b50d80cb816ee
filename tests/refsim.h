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
**     its misses.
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
** for a unified one.  A depth that is unset falls back to c->deflt.  An
** L2 is not modelled (-1).  Returns 0 or -1 as ref_level. */
int ref_config(const cs_config *c, const ref_trace *t, ref_counts *out);

#endif /* OCTRACE_TESTS_REFSIM_H */
