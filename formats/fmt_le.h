/*
** fmt_le.h: little-endian field helpers (internal to the formats module).
**
** Every on-disk integer of octrace is little-endian, and every real is the
** little-endian image of its IEEE 754 binary64 bits.  All serialization goes
** field by field through these helpers: no struct is ever written or read
** whole, so the files do not depend on the compiler's padding or the host's
** byte order.  The put functions write at p and return p advanced; the get
** functions read at p.  Callers check bounds before calling.
*/
#ifndef OCTRACE_FMT_LE_H
#define OCTRACE_FMT_LE_H
#include <stdint.h>
#include <string.h>

static inline uint8_t *fmt_put_u8(uint8_t *p, uint8_t v) { p[0] = v; return p + 1; }
static inline uint8_t *fmt_put_u16(uint8_t *p, uint16_t v) {
  p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); return p + 2;
}
static inline uint8_t *fmt_put_u32(uint8_t *p, uint32_t v) {
  for (int i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i));
  return p + 4;
}
static inline uint8_t *fmt_put_u64(uint8_t *p, uint64_t v) {
  for (int i = 0; i < 8; i++) p[i] = (uint8_t)(v >> (8 * i));
  return p + 8;
}
static inline uint8_t *fmt_put_f64(uint8_t *p, double v) {
  uint64_t u;
  memcpy(&u, &v, 8);
  return fmt_put_u64(p, u);
}
static inline uint8_t *fmt_put_bytes(uint8_t *p, const void *src, size_t n) {
  if (n) memcpy(p, src, n);
  return p + n;
}

static inline uint16_t fmt_get_u16(const uint8_t *p) {
  return (uint16_t)(p[0] | (unsigned)p[1] << 8);
}
static inline uint32_t fmt_get_u32(const uint8_t *p) {
  return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static inline uint64_t fmt_get_u64(const uint8_t *p) {
  return (uint64_t)fmt_get_u32(p) | (uint64_t)fmt_get_u32(p + 4) << 32;
}
static inline double fmt_get_f64(const uint8_t *p) {
  uint64_t u = fmt_get_u64(p);
  double v;
  memcpy(&v, &u, 8);
  return v;
}

/* LEB128 varint: returns bytes written (1..10); p needs 10 bytes of room. */
static inline size_t fmt_put_varint(uint8_t *p, uint64_t v) {
  size_t n = 0;
  while (v >= 0x80) { p[n++] = (uint8_t)(v | 0x80); v >>= 7; }
  p[n++] = (uint8_t)v;
  return n;
}

/* Parse a varint in [p, end).  Returns bytes used, or 0 when it is
** truncated, longer than 10 bytes, overflows 64 bits, or is overlong (a
** zero final byte after the first), per trace_records.md. */
static inline size_t fmt_get_varint(const uint8_t *p, const uint8_t *end, uint64_t *out) {
  uint64_t v = 0;
  for (size_t i = 0; i < 10; i++) {
    if (p + i >= end) return 0;
    uint8_t b = p[i];
    if (i == 9 && b > 1) return 0;
    v |= (uint64_t)(b & 0x7f) << (7 * i);
    if (!(b & 0x80)) {
      if (i > 0 && b == 0) return 0;
      *out = v;
      return i + 1;
    }
  }
  return 0;
}
#endif
