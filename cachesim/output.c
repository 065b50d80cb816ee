/*
** output.c: cachesim's long-form CSV, shared by the cachesim tool and the
** sweep runner, so that both write the same columns the same way.
**
**   cs_csv_columns()   the header of the result columns;
**   cs_csv_row()       one cs_result as those columns, after whatever
**                      columns the caller wrote before it;
**   cs_csv_field()     one text field, quoted when it needs to be;
**   cs_level_name()    "3", "total", "l2" or "unified".
**
** The 3C fields are empty when unknown; hit_rate and hit_rate_err have six
** decimals, byte counts one.
*/
#include "cs.h"

#include <inttypes.h>
#include <stdio.h>
#include <string.h>

const char *cs_csv_columns(void) {
  return "config,unit,level,accesses,hits,misses,compulsory,capacity,conflict,hit_rate,"
         "osm_reads,naive_reads,cache_bytes,osm_bytes,how,hit_rate_err";
}

const char *cs_level_name(int level, char *buf, size_t n) {
  if (level == CS_LEVEL_TOTAL) return "total";
  if (level == CS_LEVEL_L2) return "l2";
  if (level == CS_LEVEL_UNIFIED) return "unified";
  snprintf(buf, n, "%d", level);
  return buf;
}

void cs_csv_field(FILE *f, const char *s) {
  if (!strpbrk(s, ",\"\n\r")) { fputs(s, f); return; }
  fputc('"', f);
  for (; *s; s++) {
    if (*s == '"') fputc('"', f);
    fputc(*s, f);
  }
  fputc('"', f);
}

void cs_csv_row(FILE *f, const cs_result *r, const char *config) {
  char lb[16];
  cs_csv_field(f, config);
  if (r->unit == CS_UNIT_ALL) fputs(",all", f);
  else fprintf(f, ",%d", r->unit);
  fprintf(f, ",%s,%" PRIu64 ",%" PRIu64 ",%" PRIu64, cs_level_name(r->level, lb, sizeof lb),
          r->accesses, r->hits, r->misses);
  if (r->three_c)
    fprintf(f, ",%" PRIu64 ",%" PRId64 ",%" PRId64, r->compulsory, r->capacity, r->conflict);
  else
    fputs(",,,", f);
  double hr = r->accesses ? (double)r->hits / (double)r->accesses : 0.0;
  fprintf(f, ",%.6f,%" PRIu64 ",%" PRIu64 ",%.1f,%.1f,%s,%.6f\n", hr, r->osm_reads,
          r->naive_reads, r->cache_bytes, r->osm_bytes, cs_how_name(r->how), r->error);
}
