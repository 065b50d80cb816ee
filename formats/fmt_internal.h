/*
** fmt_internal.h: helpers shared by the source files of the formats module.
**
** Nothing here is part of the public interface (that is fmt.h).  The header
** is included only by the .c files of formats/ and by white-box tests.  It holds:
**
**   1. fmt_seterr(), the one way library code fills an fmt_error, and
**      fmt_advise_huge(), which with fmt_huge_alloc() and fmt_grow() (fmt.h
**      part 5) is the one place that asks for transparent huge pages.
**   2. Test hooks: globals that a test may set to force a rarely taken path.
*/
#ifndef OCTRACE_FMT_INTERNAL_H
#define OCTRACE_FMT_INTERNAL_H

#include "fmt.h"

/* 1. Fill *err (when err is not NULL) and return st, so that a failure is
** reported in one statement:
**
**     if( n != want ) return fmt_seterr(err, FMT_E_TRUNCATED, off, -1, "header");
**
** offset and chunk are -1 when unknown.  what may be NULL; it is truncated
** to fit fmt_error.what.  For FMT_E_IO the current errno is stored in
** sys_errno, so call it right after the failing system call; for every other
** status sys_errno is 0.  errno itself is left unchanged. */
fmt_status fmt_seterr(fmt_error *err, fmt_status st, int64_t offset,
                      int64_t chunk, const char *what);

/* Advise transparent huge pages for the whole 4 KB pages of [p, p + bytes)
** when bytes is at least FMT_HUGE_BYTES (container.c): buffers that large
** (a decoder's codes, zstd's tables) are touched soon and all over, and in
** a VM a 4 KB page fault is dear.  Only advice: errors are ignored, and
** THP set to "never" makes it a no-op. */
void fmt_advise_huge(void *p, size_t bytes);

/* 2. Test hooks.  Not thread safe; only tests write them. */

/* Nonzero makes fmt_afile_open() skip O_TMPFILE and take its mkstemp()
** fallback, so that tests cover both paths.  Default 0. */
extern int fmt_afile_force_mkstemp;

#endif /* OCTRACE_FMT_INTERNAL_H */
