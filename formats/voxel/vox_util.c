/*
** vox_util.c: status strings, error filling, small helpers and the thread
** runner of the voxel module.
**
** The thread runner is deliberately tiny: workers pull their work from a
** shared atomic counter that the caller sets up, so the runner only starts
** n - 1 pthreads, runs share 0 on the calling thread and joins.  A thread
** that cannot be started costs speed, never correctness: its share of the
** counter is taken by the others.
*/
#include <errno.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "vox_int.h"

const char *vox_strerror(vox_status s) {
  switch (s) {
  case VOX_OK: return "success";
  case VOX_E_IO: return "input/output error";
  case VOX_E_NOMEM: return "out of memory";
  case VOX_E_ARG: return "invalid argument";
  case VOX_E_MESH: return "cannot read mesh";
  case VOX_E_EMPTY: return "mesh has no triangles";
  case VOX_E_DEGENERATE: return "degenerate mesh";
  case VOX_E_NAME: return "unknown catalogue name";
  case VOX_E_CATALOG: return "catalogue entry unavailable";
  case VOX_E_VDB: return "OpenVDB error";
  case VOX_E_FORMAT: return "not a valid octrace scene";
  case VOX_E_HASH: return "voxel hash mismatch";
  case VOX_E_LIMIT: return "scene too large";
  case VOX_E_INTERNAL: return "internal error";
  }
  return "unknown status";
}

static vox_status vfail(vox_error *err, vox_status s, int e, const char *fmt,
                        va_list ap) __attribute__((format(printf, 4, 0)));
static vox_status vfail(vox_error *err, vox_status s, int e, const char *fmt,
                        va_list ap) {
  if (err) {
    err->status = s;
    err->sys_errno = e;
    if (fmt) vsnprintf(err->what, sizeof err->what, fmt, ap);
    else err->what[0] = 0;
  }
  return s;
}

vox_status vox_fail(vox_error *err, vox_status s, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vfail(err, s, 0, fmt, ap);
  va_end(ap);
  return s;
}

vox_status vox_fail_errno(vox_error *err, int e, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vfail(err, VOX_E_IO, e, fmt, ap);
  va_end(ap);
  return VOX_E_IO;
}

char *vox_error_format(const vox_error *e, char *buf, size_t n) {
  if (!n) return buf;
  if (e->status == VOX_E_IO && e->sys_errno) {
    if (e->what[0]) snprintf(buf, n, "%s: %s", e->what, strerror(e->sys_errno));
    else snprintf(buf, n, "%s", strerror(e->sys_errno));
  } else if (e->what[0]) {
    snprintf(buf, n, "%s: %s", vox_strerror(e->status), e->what);
  } else {
    snprintf(buf, n, "%s", vox_strerror(e->status));
  }
  return buf;
}

char *vox_strdup(const char *s) {
  if (!s) s = "";
  size_t n = strlen(s) + 1;
  char *d = malloc(n);
  if (d) memcpy(d, s, n);
  return d;
}

unsigned vox_threads_resolve(unsigned threads) {
  if (threads == 0) {
    long c = sysconf(_SC_NPROCESSORS_ONLN);
    threads = c > 0 ? (unsigned)c : 1;
  }
  if (threads > VOX_MAX_THREADS) threads = VOX_MAX_THREADS;
  return threads;
}

void vox_run_threads(unsigned n, void *(*fn)(void *), void *args, size_t stride) {
  pthread_t tid[VOX_MAX_THREADS];
  int started[VOX_MAX_THREADS] = {0};
  if (n > VOX_MAX_THREADS) n = VOX_MAX_THREADS;
  for (unsigned i = 1; i < n; i++)
    started[i] = pthread_create(&tid[i], NULL, fn, (char *)args + i * stride) == 0;
  if (n) fn(args);
  for (unsigned i = 1; i < n; i++)
    if (started[i]) pthread_join(tid[i], NULL);
}
