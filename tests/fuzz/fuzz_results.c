/*
** fuzz_results.c: the sweep's results-file reader (sweeps/results.c).
**
** Each input is taken as a results file (the CSV that `sweep run`
** appends to) and given to the three readers of such files:
**
**   1. sw_results_load() without repair, which must either return the
**      complete points or refuse the file with a one-line message;
**   2. sw_results_load() with repair on a copy, which may rewrite the copy
**      but must then load cleanly a second time, with no row dropped;
**   3. sw_results_merge() of the input with itself into a scratch file,
**      which must succeed exactly when the input is a results file, and
**      whose output must then load with repair off and drop nothing.
**
** Inputs live in a memfd for step 1; steps 2 and 3 need a real directory
** (the repair and the merge write through fmt_afile), made once per run.
*/
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fuzz_memfd.h"
#include "sw.h"

static char dir[64];

static void one_line(const sw_diag *d) {
  if (strchr(d->msg, '\n') || !d->msg[0]) abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (!dir[0]) {
    snprintf(dir, sizeof dir, "/tmp/fuzz_results.XXXXXX");
    if (!mkdtemp(dir)) abort();
  }
  fuzz_memfd m;
  fuzz_memfd_open(&m, "results", data, size);
  uint64_t *done = NULL;
  size_t nd = 0, dropped = 0;
  sw_diag d;
  /* 1. */
  if (sw_results_load(m.path, 0, &done, &nd, &dropped, &d)) one_line(&d);
  for (size_t i = 1; i < nd; i++)
    if (done[i - 1] >= done[i]) abort();          /* sorted, no repeats */
  free(done);
  /* 2. */
  char copy[96], out[96];
  snprintf(copy, sizeof copy, "%s/in.csv", dir);
  snprintf(out, sizeof out, "%s/out.csv", dir);
  FILE *f = fopen(copy, "wb");
  if (!f || fwrite(data, 1, size, f) != size || fclose(f)) abort();
  if (sw_results_load(copy, 1, &done, &nd, &dropped, &d) == SW_OK) {
    free(done);
    if (sw_results_load(copy, 0, &done, &nd, &dropped, &d) != SW_OK || dropped) abort();
    free(done);
  } else {
    one_line(&d);
  }
  /* 3. */
  const char *in[2] = {m.path, m.path};
  size_t rows;
  unlink(out);
  if (sw_results_merge(in, 2, out, &rows, &d) == SW_OK) {
    if (sw_results_load(out, 0, &done, &nd, &dropped, &d) != SW_OK || dropped) abort();
    free(done);
  } else {
    one_line(&d);
    if (access(out, F_OK) == 0) abort();          /* no output after an error */
  }
  fuzz_memfd_close(&m);
  return 0;
}
