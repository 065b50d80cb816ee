/*
** afile.c: atomic output files.
**
** Every file octrace writes goes through this API, so that a failed or
** killed run never leaves a partial file at the destination: the bytes go
** to a temporary file in the destination's directory (same file system, so
** rename() works), and only a successful fmt_afile_commit() renames it over
** the destination.  rename() replaces the destination atomically: readers
** see the whole old file or the whole new one.
**
** Two ways to get the temporary file, tried in this order:
**
**   1. open(dir, O_TMPFILE): an unnamed file in dir.  Nothing is visible in
**      the directory while writing, and a crash leaves no debris at all.  On
**      commit the file is given a unique temporary name with linkat() of
**      /proc/self/fd/N (AT_SYMLINK_FOLLOW), then renamed over the
**      destination.  linkat() cannot replace an existing name, which is why
**      the intermediate name is needed.
**   2. mkostemp() of "<dir>/.<base>.tmp.XXXXXX", when O_TMPFILE is not
**      supported (old kernel, or a file system such as some FUSE or network
**      mounts).  A crash then leaves that hidden temporary behind, but
**      still never a partial destination.  mkostemp() creates the file with
**      mode 0600, so it is changed to 0666 & ~umask, the mode the O_TMPFILE
**      path (and fopen) would have given.
**
** Commit makes the new contents durable before they become visible and the
** rename durable before it returns: fflush, fsync of the file, (linkat),
** close, rename, fsync of the directory.  A failed commit removes the
** temporary at once and leaves the handle in a failed state; only free is
** then allowed.  After a successful commit the stream is closed and
** fmt_afile_stream() returns NULL.
**
** Neither the owner nor the mode of a destination that already exists is
** carried over to the new file.
*/
#ifndef _GNU_SOURCE
#define _GNU_SOURCE 1                    /* O_TMPFILE, AT_EMPTY_PATH, mkostemp */
#endif
#include "fmt_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

int fmt_afile_force_mkstemp = 0;

/* Longest part of the destination's base name copied into a temporary
** name.  ".<base>.tmp.XXXXXX" must stay below NAME_MAX (255); the whole base
** name is not needed for uniqueness, only as a hint for a person who finds a
** stale temporary.  Default 200. */
#define AFILE_BASE_MAX 200

/* Attempts at a fresh random name for linkat() before giving up with
** EEXIST.  Each attempt draws 36 bits, so collisions need another writer
** of the same base name at the same moment.  Default 64. */
#define AFILE_LINK_TRIES 64

#define TMP_SUFFIX ".tmp.XXXXXX"         /* the six X are replaced */
#define TMP_XLEN 6

enum afile_state {
  AF_OPEN,                               /* writing; commit allowed */
  AF_COMMITTED,                          /* renamed into place, stream closed */
  AF_FAILED                              /* commit failed; only free allowed */
};

struct fmt_afile {
  FILE *fp;                              /* stream on the temporary, or NULL */
  char *path;                            /* the destination, as given */
  char *dir;                             /* its directory, for the dir fsync */
  char *tmp;                             /* "<dir>/.<base>.tmp.XXXXXX": the
                                            template, then the name in use */
  int named;                             /* 1 while tmp names the temporary
                                            file (mkstemp, or after linkat) */
  enum afile_state state;
};

/* The umask, read without changing it where possible: Linux 4.7 and later
** report it in /proc/self/status.  Elsewhere umask() has to set it to read
** it, which briefly affects other threads creating files. */
static mode_t current_umask(void) {
  FILE *st = fopen("/proc/self/status", "re");
  mode_t m;
  if (st) {
    char line[256];
    unsigned v;
    while (fgets(line, sizeof line, st)) {
      if (sscanf(line, "Umask: %o", &v) == 1) {
        fclose(st);
        return (mode_t)(v & 0777);
      }
    }
    fclose(st);
  }
  m = umask(022);
  umask(m);
  return m;
}

/* Replace the TMP_XLEN characters at s with pseudo-random letters and
** digits.  Not for secrecy, only to avoid names already taken; every call
** mixes in the clock, the process and a counter. */
static void random_name(char *s, const void *salt) {
  static const char abc[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789";
  static _Atomic unsigned long counter;  /* distinct per call, across threads */
  struct timespec ts;
  uint64_t z;
  int i;
  clock_gettime(CLOCK_REALTIME, &ts);
  z = (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
  z ^= (uint64_t)getpid() << 40 ^ (uint64_t)(uintptr_t)salt;
  z ^= (uint64_t)(atomic_fetch_add_explicit(&counter, 1, memory_order_relaxed) + 1) *
       0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;  /* splitmix64 finalizer */
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  z ^= z >> 31;
  for (i = 0; i < TMP_XLEN; i++) {
    s[i] = abc[z % 62];
    z /= 62;
  }
}

/* fsync the directory dir, so that a rename in it survives a crash.  EINVAL
** (file systems that cannot sync a directory) is not an error. */
static int fsync_dir(const char *dir) {
  int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  int rc, e;
  if (fd < 0) return -1;
  rc = fsync(fd);
  e = errno;
  close(fd);
  if (rc != 0 && e == EINVAL) rc = 0;
  errno = e;
  return rc;
}

/* Close the stream and remove a named temporary, keeping errno. */
static void discard(fmt_afile *f) {
  int e = errno;
  if (f->fp) fclose(f->fp);
  f->fp = NULL;
  if (f->named) unlink(f->tmp);
  f->named = 0;
  errno = e;
}

void fmt_afile_free(fmt_afile *f) {
  if (!f) return;
  discard(f);                            /* a no-op after a commit */
  free(f->path);
  free(f->dir);
  free(f->tmp);
  free(f);
}

/*
** Open the temporary for path.  Steps:
**
**   1. Split path at its last '/' into the directory and the base name;
**      reject an empty base name, "." and "..".
**   2. Build the temporary name template "<dir>/.<base>.tmp.XXXXXX".
**   3. Try open(dir, O_TMPFILE).
**   4. If that fails, mkostemp() the template and fix its mode.  A missing
**      or unwritable directory fails here with FMT_E_IO.
**   5. Put a stdio stream on the descriptor.
*/
fmt_status fmt_afile_open(const char *path, fmt_afile **out, fmt_error *err) {
  fmt_afile *f;
  const char *slash, *base;
  size_t plen, dlen, blen;
  int fd = -1;

  if (out) *out = NULL;
  if (!path || !out) return fmt_seterr(err, FMT_E_ARG, -1, -1, "NULL argument");

  slash = strrchr(path, '/');                                      /* 1 */
  base = slash ? slash + 1 : path;
  if (!*base || strcmp(base, ".") == 0 || strcmp(base, "..") == 0)
    return fmt_seterr(err, FMT_E_ARG, -1, -1, "output path names no file");

  f = calloc(1, sizeof *f);
  if (!f) return fmt_seterr(err, FMT_E_NOMEM, -1, -1, "atomic file");
  f->state = AF_OPEN;
  plen = strlen(path);
  dlen = (size_t)(base - path);          /* directory part with its '/' */
  blen = strlen(base);
  if (blen > AFILE_BASE_MAX) blen = AFILE_BASE_MAX;
  f->path = malloc(plen + 1);
  f->dir = malloc(dlen + 2);
  f->tmp = malloc(dlen + 1 + blen + sizeof TMP_SUFFIX);
  if (!f->path || !f->dir || !f->tmp) {
    fmt_afile_free(f);
    return fmt_seterr(err, FMT_E_NOMEM, -1, -1, "atomic file");
  }
  memcpy(f->path, path, plen + 1);
  if (dlen == 0) {
    strcpy(f->dir, ".");
  } else if (dlen == 1) {
    strcpy(f->dir, "/");
  } else {
    memcpy(f->dir, path, dlen - 1);      /* without the trailing '/' */
    f->dir[dlen - 1] = 0;
  }
  memcpy(f->tmp, path, dlen);                                      /* 2 */
  f->tmp[dlen] = '.';
  memcpy(f->tmp + dlen + 1, base, blen);
  memcpy(f->tmp + dlen + 1 + blen, TMP_SUFFIX, sizeof TMP_SUFFIX);

#ifdef O_TMPFILE
  if (!fmt_afile_force_mkstemp)                                    /* 3 */
    fd = open(f->dir, O_TMPFILE | O_RDWR | O_CLOEXEC, 0666);
#endif
  if (fd < 0) {                                                    /* 4 */
    fd = mkostemp(f->tmp, O_CLOEXEC);
    if (fd < 0) {
      fmt_seterr(err, FMT_E_IO, -1, -1, "create temporary file");
      fmt_afile_free(f);
      return FMT_E_IO;
    }
    f->named = 1;
    if (fchmod(fd, 0666 & ~current_umask()) != 0) {
      fmt_seterr(err, FMT_E_IO, -1, -1, "set mode of temporary file");
      close(fd);
      fmt_afile_free(f);
      return FMT_E_IO;
    }
  }

  f->fp = fdopen(fd, "w+b");                                       /* 5 */
  if (!f->fp) {
    fmt_status st = errno == ENOMEM ? FMT_E_NOMEM : FMT_E_IO;
    fmt_seterr(err, st, -1, -1, "open stream on temporary file");
    close(fd);
    fmt_afile_free(f);
    return st;
  }
  *out = f;
  return FMT_OK;
}

FILE *fmt_afile_stream(fmt_afile *f) {
  return f ? f->fp : NULL;
}

/* Give the unnamed (O_TMPFILE) temporary a fresh name from the template.
** Returns 0, or -1 with errno set. */
static int link_unnamed(fmt_afile *f) {
  char proc[40];
  char *x = f->tmp + strlen(f->tmp) - TMP_XLEN;
  int fd = fileno(f->fp);
  int i;
  snprintf(proc, sizeof proc, "/proc/self/fd/%d", fd);
  for (i = 0; i < AFILE_LINK_TRIES; i++) {
    random_name(x, f);
    if (linkat(AT_FDCWD, proc, AT_FDCWD, f->tmp, AT_SYMLINK_FOLLOW) == 0)
      return 0;
    if (errno == ENOENT) {
      /* No /proc?  AT_EMPTY_PATH does the same where the process has
      ** CAP_DAC_READ_SEARCH.  Report the first error if it fails too. */
      int e = errno;
#ifdef AT_EMPTY_PATH
      if (linkat(fd, "", AT_FDCWD, f->tmp, AT_EMPTY_PATH) == 0) return 0;
      if (errno == EEXIST) continue;
#endif
      errno = e;
      return -1;
    }
    if (errno != EEXIST) return -1;
  }
  errno = EEXIST;
  return -1;
}

/*
** Make the temporary the destination.  Steps:
**
**   1. Only an open handle may commit.
**   2. fflush the stream; an earlier write error sticks in ferror().
**   3. fsync the file, so that its data are on disk before its name is.
**   4. An unnamed temporary gets its temporary name (linkat).
**   5. Close the stream (close can report a deferred write error).
**   6. rename() the temporary over the destination.  From here on the
**      commit has happened.
**   7. fsync the directory, so that the rename is on disk.
**
** A failure in 2..6 discards the temporary and leaves the handle failed.
** A failure in 7 returns FMT_E_IO although the file is in place.
*/
fmt_status fmt_afile_commit(fmt_afile *f, fmt_error *err) {
  const char *what;
  if (!f) return fmt_seterr(err, FMT_E_ARG, -1, -1, "NULL atomic file");
  if (f->state != AF_OPEN)                                         /* 1 */
    return fmt_seterr(err, FMT_E_STATE, -1, -1,
                      f->state == AF_COMMITTED ? "already committed"
                                               : "commit after a failed commit");
  what = "write";                                                  /* 2 */
  if (fflush(f->fp) != 0) goto fail;
  if (ferror(f->fp)) {
    errno = EIO;                         /* the original errno is gone */
    goto fail;
  }
  what = "fsync";                                                  /* 3 */
  if (fsync(fileno(f->fp)) != 0) goto fail;
  if (!f->named) {                                                 /* 4 */
    what = "name temporary file";
    if (link_unnamed(f) != 0) goto fail;
    f->named = 1;
  }
  what = "close";                                                  /* 5 */
  {
    int rc = fclose(f->fp);
    f->fp = NULL;
    if (rc != 0) goto fail;
  }
  what = "rename over destination";                                /* 6 */
  if (rename(f->tmp, f->path) != 0) goto fail;
  f->named = 0;
  f->state = AF_COMMITTED;
  if (fsync_dir(f->dir) != 0)                                      /* 7 */
    return fmt_seterr(err, FMT_E_IO, -1, -1, "fsync directory");
  return FMT_OK;

fail:
  fmt_seterr(err, FMT_E_IO, -1, -1, what);
  discard(f);
  f->state = AF_FAILED;
  return FMT_E_IO;
}

/*
** fmt_read_file: the whole of a (text) file, as the config, sweep-file and
** results readers need it.  The buffer doubles from 16 KiB until the file
** ends, and a file past max_bytes is refused before more is read.
*/
fmt_status fmt_read_file(const char *path, size_t max_bytes, char **buf, size_t *len,
                         fmt_error *err) {
  *buf = NULL;
  *len = 0;
  FILE *f = fopen(path, "rb");
  if (!f) return fmt_seterr(err, FMT_E_IO, -1, -1, "open");
  size_t cap = 1 << 14, n = 0, k;
  char *b = malloc(cap + 1);
  fmt_status st = b ? FMT_OK : fmt_seterr(err, FMT_E_NOMEM, -1, -1, NULL);
  while (!st && (k = fread(b + n, 1, cap - n, f)) > 0) {
    n += k;
    if (n > max_bytes) {
      st = fmt_seterr(err, FMT_E_LIMIT, -1, -1, "file size");
      break;
    }
    if (n == cap) {
      char *nb = realloc(b, 2 * cap + 1);
      if (!nb) { st = fmt_seterr(err, FMT_E_NOMEM, -1, -1, NULL); break; }
      b = nb;
      cap *= 2;
    }
  }
  if (!st && ferror(f)) st = fmt_seterr(err, FMT_E_IO, -1, -1, "read");
  fclose(f);
  if (st) { free(b); return st; }
  b[n] = 0;
  *buf = b;
  *len = n;
  return FMT_OK;
}
