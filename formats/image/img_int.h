/*
** img_int.h: helpers shared by the source files of the image module.
**
** Nothing here is part of the public interface (that is img.h); only the .c
** files of formats/image/ include it.  It holds:
**
**   1. img_seterr() and img_seterrf(), the one way library code fills an
**      img_error, and img_from_fmt(), which carries a failure of the
**      formats module's atomic files over into one.
**   2. The camera basis that the EXR matrices and the PNG light share.
*/
#ifndef OCTRACE_IMG_INT_H
#define OCTRACE_IMG_INT_H

#include "img.h"
#include "fmt.h"

/* 1. Fill *err (when err is not NULL) and return st, so that a failure is
** reported in one statement.  For IMG_E_IO the current errno is stored in
** sys_errno, so call it right after the failing system call; errno itself
** is left unchanged.  what (or the formatted text) is truncated to fit. */
img_status img_seterr(img_error *err, img_status st, const char *what);
img_status img_seterrf(img_error *err, img_status st, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Map a failure of fmt_afile_* (status st, details in fe) to an img
** status, fill err from fe, and return the status. */
img_status img_from_fmt(img_error *err, fmt_status st, const fmt_error *fe);

/* 2. The camera basis of images.md section 3, in world space: fwd is the
** unit vector from eye to target, right = normalize(fwd x up), and
** up = right x fwd.  m must pass img_meta_check(). */
typedef struct img_basis {
  double right[3];               /* camera +x: image right */
  double up[3];                  /* camera +y: image up */
  double fwd[3];                 /* camera +z: viewing direction */
} img_basis;

void img_camera_basis(const img_meta *m, img_basis *b);

#endif /* OCTRACE_IMG_INT_H */
