/*
** tg_check.h: the shared check of tracegen's render tests.
**
** tgc_check_trace() decodes every chunk of a trace written by tg_render and
** compares each ray with a direct tg_trace_ray of the pixel that
** tg_unit_pixel names (with octant assignment: that ray's reads of the
** unit).  It returns the number of rays that differ or could not be
** checked, and adds the reads it saw to *total.  test_tg and
** test_traversals both use it.
*/
#ifndef OCTRACE_TG_CHECK_H
#define OCTRACE_TG_CHECK_H
#include <stdlib.h>
#include <string.h>

#include "fmt.h"
#include "t.h"
#include "tg.h"

static inline unsigned long tgc_check_trace(const tg_svo *s, const tg_config *cfg,
                                            fmt_trace_reader *r, uint64_t *total) {
  const unsigned D = tg_svo_depth(s), K = cfg->units;
  size_t cap = tg_max_reads(s, &cfg->method);
  uint64_t *reads = malloc(cap * sizeof *reads), *mine = malloc(cap * sizeof *mine);
  fmt_decoder *dec = fmt_decoder_create();
  unsigned long bad = 0;
  if (!reads || !mine || !dec) bad++;
  for (unsigned u = 0; u < K && !bad; u++) {
    T_EQ_U64(fmt_tr_unit_stats(r, u)->rays, tg_unit_rays(cfg, u));
    size_t first, count;
    fmt_tr_unit_chunks(r, u, &first, &count);
    for (size_t ci = first; ci < first + count; ci++) {
      fmt_chunk c;
      fmt_error e;
      if (fmt_tr_decode(r, ci, dec, &c, &e)) { bad++; continue; }
      for (uint32_t k = 0; k < c.ray_count; k++) {
        unsigned px, py;
        tg_unit_pixel(cfg, u, c.first_ray + k, &px, &py);
        tg_ray ray;
        tg_camera_ray(&cfg->camera, &cfg->place, D, cfg->width, cfg->height, px, py, &ray);
        size_t n, m = 0;
        tg_hit h;
        if (tg_trace_ray(s, &cfg->method, &ray, reads, cap, &n, &h) != TG_OK) { bad++; continue; }
        for (size_t q = 0; q < n; q++)
          if (cfg->assign != FMT_ASSIGN_OCTANT || (reads[q] & 7) % K == u) mine[m++] = reads[q];
        *total += m;
        size_t got = c.ray_start[k + 1] - c.ray_start[k];
        if (got != m || memcmp(mine, c.codes + c.ray_start[k], m * sizeof *mine)) bad++;
      }
    }
  }
  fmt_decoder_free(dec);
  free(reads);
  free(mine);
  return bad;
}
#endif
