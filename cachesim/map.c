/*
** map.c: cs_map, the hash map from 64-bit keys to 64-bit values that the
** cache simulator uses wherever it must find a line address fast (the
** stack-distance engine's last-access table, first-reference sets, next-use
** tables, the lookup of very associative caches).
**
** The table is open addressing with linear probing over a power-of-two
** array of (key, value) slots; a key of CS_NO_LINE marks an empty slot, so
** CS_NO_LINE itself cannot be stored.  Keys and values sit side by side
** because every lookup that finds its key reads its value next: four
** slots share one 64-byte cache line, so a probe run of up to four usually
** costs one miss.
**
** Keys are line addresses derived from Morton codes, whose low bits are
** highly structured (siblings differ only in the last three bits, a level's
** codes share their leading bits), so the home slot comes from a full
** 64-bit mixer (cs_mix64, the splitmix64 finalizer) of the key, masked.
**
** Deletion is by backward shift: the slots after the erased one are moved
** back over the hole while their home allows it, so the table never holds
** tombstones and probe runs stay as short as at insertion.
**
** Layout of this file:
**   1. the struct, the hash and the invariant checker
**   2. create, free, clear, growth
**   3. upsert, find, erase, iteration
**   4. big zeroed arrays (cs_big_calloc), which the tables' slots come
**      from too
*/
#include <assert.h>
#include <stdint.h>
#include <stdlib.h>
#include <sys/mman.h>

#include "cs_internal.h"

/* Growth threshold: the table doubles when an insertion would make it more
** than CS_MAP_LOAD_NUM / CS_MAP_LOAD_DEN full.  Default 5/8: expected
** probes are about 1.8 for a hit and 4 for a miss, within one or two cache
** lines; a higher load saves memory (16 bytes per slot) at the price of
** longer probe runs, a lower one the reverse. */
#define CS_MAP_LOAD_NUM 5
#define CS_MAP_LOAD_DEN 8

/* Smallest table, in slots (a power of two).  Default 16. */
#define CS_MAP_MIN_SLOTS 16

/* Arrays of at least this many bytes (tables, and every cs_big_calloc
** array) are aligned to it and marked for transparent huge pages (madvise
** MADV_HUGEPAGE, where the system has it).  Default 2 MiB, the x86-64
** huge page: a big table's random probes
** then miss the TLB far less, and filling it takes one page fault per 2 MiB
** instead of per 4 KiB (bench_curve: a 32 MiB table fills about twice as
** fast in a VM).  0 turns it off. */
#define CS_MAP_HUGE_BYTES (2u << 20)

/* ------------------------------------------------ 1. struct, hash, check */

typedef struct cs_map_slot {
  uint64_t key;                  /* CS_NO_LINE when the slot is empty */
  uint64_t val;                  /* the value; meaningless when empty */
} cs_map_slot;

struct cs_map {
  cs_map_slot *slot;             /* [mask + 1] slots */
  uint64_t mask;                 /* slots - 1; slots is a power of two */
  uint64_t size;                 /* occupied slots */
  uint64_t grow_at;              /* size beyond which an insertion grows */
};

static inline uint64_t map_home(const cs_map *m, uint64_t key) {
  return cs_mix64(key) & m->mask;
}

/* Slots needed to hold n keys under the load limit, a power of two. */
static uint64_t map_slots_for(uint64_t n) {
  uint64_t want = n / CS_MAP_LOAD_NUM * CS_MAP_LOAD_DEN + CS_MAP_LOAD_DEN;
  uint64_t s = CS_MAP_MIN_SLOTS;
  while (s < want && s < (1ull << 62)) s <<= 1;
  return s;
}

#ifndef NDEBUG
/* The invariants: size counts the occupied slots, and every key is
** reachable from its home, i.e. no empty slot lies between its home and
** its slot (cyclically).  O(slots * probe length); run after growth. */
static int map_check(const cs_map *m) {
  uint64_t n = 0;
  for (uint64_t i = 0; i <= m->mask; i++) {
    if (m->slot[i].key == CS_NO_LINE) continue;
    n++;
    for (uint64_t j = map_home(m, m->slot[i].key); j != i; j = (j + 1) & m->mask)
      if (m->slot[j].key == CS_NO_LINE) return 0;
  }
  return n == m->size && m->size <= m->grow_at;
}
#endif

/* ---------------------------------------------------- 2. create and grow */

static cs_map_slot *map_alloc(uint64_t slots) {
  if (slots > SIZE_MAX / sizeof(cs_map_slot)) return NULL;
  cs_map_slot *s = cs_big_calloc((size_t)slots * sizeof(cs_map_slot));
  if (!s) return NULL;
  for (uint64_t i = 0; i < slots; i++) s[i].key = CS_NO_LINE;
  return s;
}

static void map_release(cs_map_slot *s, uint64_t slots) {
  cs_big_free(s, (size_t)slots * sizeof(cs_map_slot));
}

static void map_set_slots(cs_map *m, cs_map_slot *s, uint64_t slots) {
  m->slot = s;
  m->mask = slots - 1;
  m->grow_at = slots / CS_MAP_LOAD_DEN * CS_MAP_LOAD_NUM;
}

cs_map *cs_map_create(uint64_t expect) {
  cs_map *m = calloc(1, sizeof *m);
  if (!m) return NULL;
  uint64_t slots = map_slots_for(expect);
  cs_map_slot *s = map_alloc(slots);
  if (!s) {
    free(m);
    return NULL;
  }
  map_set_slots(m, s, slots);
  return m;
}

void cs_map_free(cs_map *m) {
  if (!m) return;
  map_release(m->slot, m->mask + 1);
  free(m);
}

void cs_map_clear(cs_map *m) {
  for (uint64_t i = 0; i <= m->mask; i++) m->slot[i].key = CS_NO_LINE;
  m->size = 0;
}

uint64_t cs_map_size(const cs_map *m) { return m->size; }

/* Double the table and reinsert every key.  Returns 0 out of memory (the
** map is then unchanged). */
static int map_grow(cs_map *m) {
  uint64_t slots = (m->mask + 1) * 2;
  cs_map_slot *s = map_alloc(slots);
  if (!s) return 0;
  cs_map_slot *old = m->slot;
  uint64_t old_slots = m->mask + 1;
  map_set_slots(m, s, slots);
  for (uint64_t i = 0; i < old_slots; i++) {
    if (old[i].key == CS_NO_LINE) continue;
    uint64_t h = map_home(m, old[i].key);
    while (s[h].key != CS_NO_LINE) h = (h + 1) & m->mask;
    s[h] = old[i];
  }
  map_release(old, old_slots);
  assert(map_check(m));
  return 1;
}

/* ------------------------------------------------- 3. the operations */

/* Find or insert.
**   1. Probe from the key's home to the key (found: return its value) or
**      to the first empty slot.
**   2. If the insertion would pass the load limit, grow and probe again
**      for the empty slot.
**   3. Fill the slot. */
uint64_t *cs_map_upsert(cs_map *m, uint64_t key, uint64_t init, int *fresh) {
  assert(key != CS_NO_LINE);
  if (key == CS_NO_LINE) return NULL;

  /* 1. */
  uint64_t h = map_home(m, key);
  for (;;) {
    uint64_t k = m->slot[h].key;
    if (k == key) {
      if (fresh) *fresh = 0;
      return &m->slot[h].val;
    }
    if (k == CS_NO_LINE) break;
    h = (h + 1) & m->mask;
  }

  /* 2. */
  if (m->size >= m->grow_at) {
    if (!map_grow(m)) return NULL;
    h = map_home(m, key);
    while (m->slot[h].key != CS_NO_LINE) h = (h + 1) & m->mask;
  }

  /* 3. */
  m->slot[h].key = key;
  m->slot[h].val = init;
  m->size++;
  if (fresh) *fresh = 1;
  return &m->slot[h].val;
}

/* The slot index of key, or CS_NO_LINE when absent. */
static uint64_t map_slot_of(const cs_map *m, uint64_t key) {
  if (key == CS_NO_LINE) return CS_NO_LINE;
  for (uint64_t h = map_home(m, key);; h = (h + 1) & m->mask) {
    uint64_t k = m->slot[h].key;
    if (k == key) return h;
    if (k == CS_NO_LINE) return CS_NO_LINE;
  }
}

uint64_t *cs_map_find(const cs_map *m, uint64_t key) {
  uint64_t i = map_slot_of(m, key);
  return i == CS_NO_LINE ? NULL : &m->slot[i].val;
}

/* Erase by backward shift.
**   1. Find the key's slot i; absent keys change nothing.
**   2. Walk the run after i.  An entry at j whose home h is not in (i, j]
**      (cyclically) may move back to the hole at i, since its probe path
**      from h then still covers i; it moves and its old slot becomes the
**      hole.  Entries whose home lies in (i, j] must stay.
**   3. The walk ends at an empty slot; the last hole becomes empty. */
int cs_map_erase(cs_map *m, uint64_t key) {
  /* 1. */
  uint64_t i = map_slot_of(m, key);
  if (i == CS_NO_LINE) return 0;

  /* 2. */
  for (uint64_t j = (i + 1) & m->mask;; j = (j + 1) & m->mask) {
    uint64_t k = m->slot[j].key;
    if (k == CS_NO_LINE) break;
    uint64_t h = map_home(m, k);
    if (((j - h) & m->mask) >= ((j - i) & m->mask)) {
      m->slot[i] = m->slot[j];
      i = j;
    }
  }

  /* 3. */
  m->slot[i].key = CS_NO_LINE;
  m->size--;
  return 1;
}

void cs_map_prefetch(const cs_map *m, uint64_t key) {
  __builtin_prefetch(&m->slot[map_home(m, key)], 1);
}

uint64_t *cs_map_next(const cs_map *m, uint64_t *pos, uint64_t *key) {
  for (uint64_t i = *pos; i <= m->mask; i++) {
    if (m->slot[i].key == CS_NO_LINE) continue;
    *pos = i + 1;
    if (key) *key = m->slot[i].key;
    return &m->slot[i].val;
  }
  *pos = m->mask + 1;
  return NULL;
}

/* ------------------------------------------------ 4. big zeroed arrays */

/* Arrays of at least CS_MAP_HUGE_BYTES come straight from mmap, zeroed by
** the kernel and marked for transparent huge pages: the all-associativity
** stacks and bitmaps are tens of megabytes touched at random, and in a VM
** a 4 KiB page fault costs several microseconds, so first touches in
** small pages would cost more than the simulation (measured: half the time
** of a 64-config batch).  Smaller arrays are calloc's. */
void *cs_big_calloc(size_t bytes) {
  if (CS_MAP_HUGE_BYTES == 0 || bytes < CS_MAP_HUGE_BYTES) return calloc(bytes ? bytes : 1, 1);
  /* Map one huge page more than asked and trim both ends, so the array
  ** starts on a huge-page boundary and every 2 MiB of it can be one page. */
  const size_t H = CS_MAP_HUGE_BYTES, len = (bytes + H - 1) / H * H;
  if (len > SIZE_MAX - H) return NULL;
  char *p = mmap(NULL, len + H, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) return NULL;
  size_t lead = (H - (uintptr_t)p % H) % H;
  if (lead) munmap(p, lead);
  if (H - lead) munmap(p + lead + len, H - lead);
  p += lead;
#ifdef MADV_HUGEPAGE
  madvise(p, len, MADV_HUGEPAGE);          /* a hint: failure is harmless */
#endif
  return p;
}

void cs_big_free(void *p, size_t bytes) {
  if (!p) return;
  if (CS_MAP_HUGE_BYTES == 0 || bytes < CS_MAP_HUGE_BYTES) free(p);
  else munmap(p, (bytes + CS_MAP_HUGE_BYTES - 1) / CS_MAP_HUGE_BYTES * CS_MAP_HUGE_BYTES);
}
