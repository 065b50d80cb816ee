/*
** fuzz_trace.c: libFuzzer targets for the trace decoders.
**
** Two entry points share this file, chosen at compile time:
**   FUZZ_TRACE    (default) the whole reader: the input is a trace file;
**                 it is opened from a memfd, verified, and every chunk is
**                 decoded.  Checksums make deep mutations rare, so the
**                 corpus starts from the golden files.
**   FUZZ_RECORDS  the record layer alone, past the checksums: the input is
**                 D (1 byte), P (1 byte), R and A (2 bytes each, little
**                 endian), then the stream.
** Either must never crash, leak, hang or trip a sanitizer; rejecting the
** input is the normal outcome.  replay.c runs the same function over the
** committed corpus under plain ctest.
*/
#include <stdint.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <unistd.h>

#include "fmt.h"
#include "fmt_records.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#ifdef FUZZ_RECORDS
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size < 6) return 0;
  unsigned D = 1 + data[0] % FMT_MORTON_MAX_DEPTH;
  int P = data[1] & 1;
  uint32_t R = (uint32_t)data[2] | (uint32_t)data[3] << 8;
  uint32_t A = (uint32_t)data[4] | (uint32_t)data[5] << 8;
  uint64_t *codes = malloc(((size_t)A + FMT_REC_SLACK) * sizeof *codes);
  uint32_t *rs = malloc(((size_t)R + 1) * sizeof *rs);
  const char *what = NULL;
  if (codes && rs &&
      fmt_rec_decode(data + 6, size - 6, D, P, R, A, codes, rs, &what) == FMT_OK) {
    /* A stream that decodes must hold only codes the scene can have, and
    ** ray offsets that are ordered. */
    for (uint32_t i = 0; i < A; i++)
      if (!fmt_morton_valid(codes[i]) || fmt_morton_depth(codes[i]) >= D) abort();
    for (uint32_t i = 0; i < R; i++)
      if (rs[i] > rs[i + 1]) abort();
  }
  free(codes);
  free(rs);
  return 0;
}
#else
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  int fd = memfd_create("fuzz_trace", MFD_CLOEXEC);
  if (fd < 0) abort();
  if (size && write(fd, data, size) != (ssize_t)size) abort();
  fmt_trace_reader *r;
  fmt_error e;
  if (fmt_tr_open_fd(fd, &r, &e) == FMT_OK) {
    fmt_tr_verify(r, 1, &e);
    fmt_decoder *d = fmt_decoder_create();
    for (size_t i = 0; d && i < fmt_tr_chunk_count(r); i++) {
      fmt_chunk c;
      fmt_tr_decode(r, i, d, &c, &e);
    }
    fmt_decoder_free(d);
    fmt_tr_free(r);
  }
  close(fd);
  return 0;
}
#endif
