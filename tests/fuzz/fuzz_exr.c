/*
** fuzz_exr.c: libFuzzer target for the EXR frame reader (img_exr_read).
**
** The input is a whole file.  It is handed to the reader through a memfd
** (fuzz_memfd.h), so the fuzzer exercises everything the reader does with
** a file: OpenEXR's header parser and chunk table on our pread callbacks,
** then our own checks of structure, channels, octrace.* attributes and
** pixels.  The seed corpus (corpus/exr) holds small frames written by
** img_exr_write() and damaged copies of them.
**
** Rejecting the input is the normal outcome.  What must never happen is a
** crash, a leak, a hang or a sanitizer report; and a frame the reader
** accepts must keep the reader's promises, checked here:
**   1. the metadata passes img_meta_check() and the frame img_frame_check()
**      against it (the reader runs both, so a failure here is a bug in the
**      reader's bookkeeping);
**   2. the face array is IMG_FACE_NONE exactly on misses (Z = +inf) and
**      IMG_FACE_UNKNOWN on hits.
** replay.c runs the same function over the committed corpus under ctest.
*/
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "fuzz_memfd.h"
#include "img.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  fuzz_memfd mf;
  img_frame *f = NULL;
  img_meta m;
  img_error e;
  fuzz_memfd_open(&mf, "fuzz_exr", data, size);
  if (img_exr_read(mf.path, &f, &m, &e) == IMG_OK) {
    if (!f || img_meta_check(&m, NULL) != IMG_OK ||                     /* 1 */
        img_frame_check(f, &m, NULL) != IMG_OK)
      abort();
    for (size_t i = 0; i < (size_t)f->width * f->height; i++) {         /* 2 */
      int miss = isinf(f->z[i]) && f->z[i] > 0;
      if (f->face[i] != (miss ? IMG_FACE_NONE : IMG_FACE_UNKNOWN)) abort();
    }
  } else if (f) {
    abort();                     /* a failed read must not hand out a frame */
  }
  img_frame_free(f);
  fuzz_memfd_close(&mf);
  return 0;
}
