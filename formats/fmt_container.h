/*
** fmt_container.h: constants and shared checks of the trace container layer
** (trace_container.md), internal to the formats module.
**
** The writer (trace_write.c) and the reader (trace_read.c) both include it,
** so the two sides cannot disagree on a magic number, a frame size or a
** header rule: the writer refuses a header that the reader would reject.
*/
#ifndef OCTRACE_FMT_CONTAINER_H
#define OCTRACE_FMT_CONTAINER_H
#include "fmt.h"

static const uint8_t FMT_MAGIC[8] = {0x89, 'O', 'T', 'R', 0x0D, 0x0A, 0x1A, 0x0A};
static const uint8_t FMT_END_MAGIC[8] = {0x89, 'E', 'N', 'D', 0x0D, 0x0A, 0x1A, 0x0A};

/* Frame types as little-endian u32 of their four letters. */
#define FMT_FOURCC(a, b, c, d) \
  ((uint32_t)(a) | (uint32_t)(b) << 8 | (uint32_t)(c) << 16 | (uint32_t)(d) << 24)
#define FMT_T_HEAD FMT_FOURCC('H', 'E', 'A', 'D')
#define FMT_T_DATA FMT_FOURCC('D', 'A', 'T', 'A')
#define FMT_T_META FMT_FOURCC('m', 'e', 't', 'a')
#define FMT_T_FOOT FMT_FOURCC('F', 'O', 'O', 'T')

#define FMT_FRAME_OVERHEAD 16u      /* type + body_size + checksum */
#define FMT_FRAME_MAX_BODY 0x7fffffffu
#define FMT_HEAD_FIXED 156u         /* HEAD body bytes before scene_len */
#define FMT_DATA_FIXED 32u          /* DATA body bytes before the payload */
#define FMT_FOOT_FIXED 12u          /* FOOT body bytes before the index */
#define FMT_INDEX_ENTRY 40u         /* bytes per index entry */
#define FMT_TRAILER 16u             /* end marker bytes */
#define FMT_META_MAX_VALUE 65536u
#define FMT_RF_PREFIX 0x01u         /* DATA record_flags bit 0 */

/* 1 when the first letter makes a frame type critical, 0 skippable, -1 an
** invalid type byte. */
static inline int fmt_type_critical(uint32_t type) {
  unsigned c = type & 0xff;
  if (c >= 'A' && c <= 'Z') return 1;
  if (c >= 'a' && c <= 'z') return 0;
  return -1;
}

/* Bytes of unit stats per unit, and of the whole FOOT body. */
static inline uint64_t fmt_foot_body_size(uint64_t entries, uint32_t units, uint32_t depth) {
  return FMT_FOOT_FIXED + FMT_INDEX_ENTRY * entries + (uint64_t)units * (24 + 16 * depth) +
         8ull * depth;
}

/* Check a header's fields against trace_container.md.  Returns FMT_OK, or
** FMT_E_CORRUPT / FMT_E_RESERVED with *what naming the field. */
fmt_status fmt_header_check(const fmt_trace_header *h, const char **what);

/* Write the 8-byte frame prefix at buf and the checksum after the body;
** returns the frame's total size. */
size_t fmt_frame_seal(uint8_t *buf, uint32_t type, uint32_t body_size);
/* XXH64 of a frame's type, size and body (buf points at the type). */
uint64_t fmt_frame_sum(const uint8_t *buf, uint32_t body_size);

/* Meta keys: 1..255 bytes of [A-Za-z0-9_.-]. */
int fmt_meta_key_ok(const char *key, size_t len);
/* No NUL byte among n bytes. */
int fmt_no_nul(const char *s, size_t n);
#endif
