/*
** test_afile.c: unit tests of atomic output files (fmt.h part 3) and of the
** status strings they report through (fmt.h part 1).
**
** Every test works in its own subdirectory of a fresh mkdtemp() directory
** (under $TMPDIR, else /tmp) and lists it with opendir() to prove that no
** temporary is left behind.  The file tests run twice: once on the normal
** path (O_TMPFILE where the file system has it) and once with the test hook
** fmt_afile_force_mkstemp set, so the mkstemp() fallback is covered too.
**
**   1. Status phrases, fmt_error_format() layouts, fmt_vline().
**   2. Commit: the file appears only on commit, whole, with mode 0666 &
**      ~umask, and nothing else remains in the directory.
**   3. Free without commit: no destination, no temporaries.
**   4. Replacing a file: the old contents stay until commit; commit swaps
**      in a new inode (a reader holding the old file still sees it).
**   5. A writer killed with SIGKILL leaves the old file intact.
**   6. Errors: missing directory, a file used as a directory, unwritable
**      directory, bad arguments, commit out of order, a failing rename.
**   7. A relative path and a very long base name.
*/
#include "fmt.h"
#include "fmt_internal.h"
#include "t.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <signal.h>
#include <stdarg.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static char root[4096];                  /* the mkdtemp() directory */
static int has_tmpfile;                  /* the file system takes O_TMPFILE */

/* ---- helpers -------------------------------------------------------- */

/* A new empty directory root/<name>; its path goes to out. */
/* out = dir/name; a path that does not fit is a failed check (and is
** cut to an empty string). */
static void join(char *out, size_t n, const char *dir, const char *name) {
  int k = snprintf(out, n, "%s/%s", dir, name);
  if (!T_CHECK(k >= 0 && (size_t)k < n)) out[0] = 0;
}

static void make_sub(char *out, size_t n, const char *name) {
  join(out, n, root, name);
  if (!T_CHECK(mkdir(out, 0777) == 0)) perror(out);
}

/* Number of entries in dir other than "." and "..", and how many of them
** start with prefix (may be NULL). */
static int count_entries(const char *dir, const char *prefix, int *with_prefix) {
  DIR *d = opendir(dir);
  struct dirent *e;
  int n = 0;
  if (with_prefix) *with_prefix = 0;
  if (!T_CHECK(d != NULL)) return -1;
  while ((e = readdir(d)) != NULL) {
    if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
    n++;
    if (prefix && with_prefix && strncmp(e->d_name, prefix, strlen(prefix)) == 0)
      (*with_prefix)++;
  }
  closedir(d);
  return n;
}

static int write_file(const char *path, const void *p, size_t n) {
  FILE *f = fopen(path, "wb");
  int ok;
  if (!f) return 0;
  ok = fwrite(p, 1, n, f) == n;
  return fclose(f) == 0 && ok;
}

/* The whole file in a malloc'ed buffer (NULL if it cannot be read). */
static unsigned char *read_file(const char *path, size_t *n) {
  FILE *f = fopen(path, "rb");
  unsigned char *buf = NULL;
  size_t cap = 0, len = 0, k;
  if (!f) return NULL;
  do {
    if (len == cap) {
      unsigned char *nb = realloc(buf, cap = cap ? 2 * cap : 4096);
      if (!nb) { free(buf); fclose(f); return NULL; }
      buf = nb;
    }
    k = fread(buf + len, 1, cap - len, f);
    len += k;
  } while (k > 0);
  fclose(f);
  *n = len;
  return buf;
}

/* True when path holds exactly the n bytes at p. */
static int file_is(const char *path, const void *p, size_t n) {
  size_t got = 0;
  unsigned char *b = read_file(path, &got);
  int ok = b && got == n && memcmp(b, p, n) == 0;
  free(b);
  return ok;
}

static int absent(const char *path) {
  struct stat st;
  return stat(path, &st) != 0 && errno == ENOENT;
}

static unsigned char *random_bytes(size_t n) {
  unsigned char *p = malloc(n);
  size_t i;
  if (p)
    for (i = 0; i < n; i++) p[i] = (unsigned char)t_rand64();
  return p;
}

/* Write n bytes through the stream in uneven pieces. */
static int put(fmt_afile *f, const unsigned char *p, size_t n) {
  FILE *s = fmt_afile_stream(f);
  size_t off = 0;
  if (!s) return 0;
  while (off < n) {
    size_t k = 1 + (size_t)t_randn(7000);
    if (k > n - off) k = n - off;
    if (fwrite(p + off, 1, k, s) != k) return 0;
    off += k;
  }
  return 1;
}

static int rm_one(const char *p, const struct stat *sb, int flag, struct FTW *ftw) {
  (void)sb; (void)flag; (void)ftw;
  return remove(p);
}

/* ---- 1. status strings ---------------------------------------------- */

/* fmt_vline through a variadic front, as its callers use it. */
static char *vline(char *dst, size_t cap, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static char *vline(char *dst, size_t cap, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  char *r = fmt_vline(dst, cap, fmt, ap);
  va_end(ap);
  return r;
}

static void test_status(void) {
  char buf[256], want[256];
  fmt_error e;
  int s, t;
  for (s = FMT_OK; s <= FMT_E_STATE; s++) {
    const char *p = fmt_strerror((fmt_status)s);
    T_CHECK(p != NULL && p[0] != 0);
    T_CHECK(strcmp(p, "unknown error") != 0);
    for (t = FMT_OK; t < s; t++)
      T_CHECK(strcmp(p, fmt_strerror((fmt_status)t)) != 0);
  }
  T_CHECK(strcmp(fmt_strerror((fmt_status)(FMT_E_STATE + 1)), "unknown error") == 0);
  T_CHECK(strcmp(fmt_strerror((fmt_status)-1), "unknown error") == 0);
  T_CHECK(strcmp(fmt_strerror(FMT_E_CHECKSUM), "checksum mismatch") == 0);
  T_CHECK(strcmp(fmt_strerror(FMT_E_MAGIC),
                 "wrong magic number (not an octrace trace)") == 0);
  T_CHECK(strcmp(fmt_strerror(FMT_E_TRUNCATED), "file truncated") == 0);
  T_CHECK(strcmp(fmt_strerror(FMT_E_NO_FOOTER), "missing footer") == 0);

  /* fmt_seterr fills every field and returns the status */
  errno = EBADF;
  T_EQ_INT(fmt_seterr(&e, FMT_E_CHECKSUM, 1024, 3, "header checksum"),
           FMT_E_CHECKSUM);
  T_EQ_INT(errno, EBADF);
  T_EQ_INT(e.status, FMT_E_CHECKSUM);
  T_EQ_INT(e.offset, 1024);
  T_EQ_INT(e.chunk, 3);
  T_EQ_INT(e.sys_errno, 0);              /* errno only for FMT_E_IO */
  T_CHECK(strcmp(fmt_error_format(&e, buf, sizeof buf),
                 "checksum mismatch: header checksum (chunk 3, offset 1024)") == 0);
  T_EQ_INT(fmt_seterr(NULL, FMT_E_LIMIT, -1, -1, "x"), FMT_E_LIMIT);

  fmt_seterr(&e, FMT_E_TRUNCATED, 7, -1, NULL);
  T_CHECK(strcmp(fmt_error_format(&e, buf, sizeof buf),
                 "file truncated (offset 7)") == 0);
  fmt_seterr(&e, FMT_E_CORRUPT, -1, 2, "ray count");
  snprintf(want, sizeof want, "%s: ray count (chunk 2)", fmt_strerror(FMT_E_CORRUPT));
  T_CHECK(strcmp(fmt_error_format(&e, buf, sizeof buf), want) == 0);
  fmt_seterr(&e, FMT_E_NO_FOOTER, -1, -1, "");
  T_CHECK(strcmp(fmt_error_format(&e, buf, sizeof buf), "missing footer") == 0);

  /* FMT_E_IO keeps errno and formats its text */
  errno = ENOENT;
  fmt_seterr(&e, FMT_E_IO, 12, -1, "open");
  T_EQ_INT(e.sys_errno, ENOENT);
  T_EQ_INT(errno, ENOENT);
  snprintf(want, sizeof want, "%s: open: %s (offset 12)", fmt_strerror(FMT_E_IO),
           strerror(ENOENT));
  T_CHECK(strcmp(fmt_error_format(&e, buf, sizeof buf), want) == 0);
  errno = 0;
  fmt_seterr(&e, FMT_E_IO, -1, -1, "read");
  snprintf(want, sizeof want, "%s: read", fmt_strerror(FMT_E_IO));
  T_CHECK(strcmp(fmt_error_format(&e, buf, sizeof buf), want) == 0);

  /* what is truncated to its field; output to the buffer */
  memset(want, 'w', 200);
  want[200] = 0;
  fmt_seterr(&e, FMT_E_ARG, -1, -1, want);
  T_EQ_INT(strlen(e.what), sizeof e.what - 1);
  fmt_seterr(&e, FMT_E_CHECKSUM, 1024, 3, "header checksum");
  fmt_error_format(&e, want, sizeof want);
  T_CHECK(strcmp(fmt_error_format(&e, buf, 10), "checksum ") == 0);
  T_CHECK(strncmp(buf, want, 9) == 0);
  buf[0] = 'x';
  T_CHECK(fmt_error_format(&e, buf, 1)[0] == 0);
  buf[0] = 'x';
  T_CHECK(fmt_error_format(&e, buf, 0) == buf && buf[0] == 'x');
  T_CHECK(strcmp(fmt_error_format(NULL, buf, sizeof buf), "no error information") == 0);

  /* fmt_vline: control bytes of the formatted text become '?', cut to the
  ** buffer; a NULL or empty buffer is left alone */
  T_CHECK(strcmp(vline(buf, sizeof buf, "%s: %s", "a\nb.trace", "x\ty\r\x7f\x01z"),
                 "a?b.trace: x?y???z") == 0);
  T_CHECK(strcmp(vline(buf, 5, "%s", "a\n\ncdef"), "a??c") == 0);
  T_CHECK(strcmp(vline(buf, sizeof buf, "%d%%", 100), "100%") == 0);
  buf[0] = 'x';
  T_CHECK(vline(buf, 0, "%s", "y") == buf && buf[0] == 'x');
  T_CHECK(vline(NULL, 8, "%s", "y") == NULL);
}

/* ---- 2. commit ------------------------------------------------------- */

static void test_commit(const char *tag) {
  char sub[4096], dst[4096];
  size_t n = 300000;
  unsigned char *data = random_bytes(n);
  fmt_afile *f = NULL;
  fmt_error err;
  struct stat st;
  int entries, temps;

  snprintf(dst, sizeof dst, "commit-%s", tag);
  make_sub(sub, sizeof sub, dst);
  join(dst, sizeof dst, sub, "out.bin");
  T_EQ_INT(fmt_afile_open(dst, &f, &err), FMT_OK);
  if (!T_CHECK(f != NULL && data != NULL)) { free(data); return; }
  T_CHECK(put(f, data, n));
  T_CHECK(fflush(fmt_afile_stream(f)) == 0);
  T_CHECK(absent(dst));                  /* nothing at the destination yet */
  entries = count_entries(sub, ".out.bin.tmp.", &temps);
  if (fmt_afile_force_mkstemp || !has_tmpfile) {
    T_EQ_INT(entries, 1);                /* the named temporary only */
    T_EQ_INT(temps, 1);
  } else {
    T_EQ_INT(entries, 0);                /* O_TMPFILE: nothing visible */
  }
  T_EQ_INT(fmt_afile_commit(f, &err), FMT_OK);
  T_CHECK(fmt_afile_stream(f) == NULL);  /* commit closed the stream */
  T_CHECK(file_is(dst, data, n));
  T_CHECK(stat(dst, &st) == 0 && (st.st_mode & 07777) == 0644);  /* umask 022 */
  T_EQ_INT(count_entries(sub, NULL, NULL), 1);
  /* committing again is out of order and changes nothing */
  T_EQ_INT(fmt_afile_commit(f, &err), FMT_E_STATE);
  T_EQ_INT(err.status, FMT_E_STATE);
  fmt_afile_free(f);
  T_CHECK(file_is(dst, data, n));
  T_EQ_INT(count_entries(sub, NULL, NULL), 1);

  /* an empty file commits too */
  join(dst, sizeof dst, sub, "empty");
  T_EQ_INT(fmt_afile_open(dst, &f, NULL), FMT_OK);
  T_EQ_INT(fmt_afile_commit(f, NULL), FMT_OK);
  fmt_afile_free(f);
  T_CHECK(file_is(dst, "", 0));
  T_EQ_INT(count_entries(sub, NULL, NULL), 2);
  free(data);
}

/* ---- 3. free without commit ------------------------------------------ */

static void test_abort(const char *tag) {
  char sub[4096], dst[4096];
  unsigned char *data = random_bytes(100000);
  fmt_afile *f = NULL;

  snprintf(dst, sizeof dst, "abort-%s", tag);
  make_sub(sub, sizeof sub, dst);
  join(dst, sizeof dst, sub, "out.bin");
  T_EQ_INT(fmt_afile_open(dst, &f, NULL), FMT_OK);
  if (!T_CHECK(f != NULL && data != NULL)) { free(data); return; }
  T_CHECK(put(f, data, 100000));
  T_CHECK(fflush(fmt_afile_stream(f)) == 0);
  fmt_afile_free(f);
  T_CHECK(absent(dst));
  T_EQ_INT(count_entries(sub, NULL, NULL), 0);
  fmt_afile_free(NULL);                  /* free accepts NULL */
  T_CHECK(fmt_afile_stream(NULL) == NULL);
  free(data);
}

/* ---- 4. replacing an existing file ----------------------------------- */

static void test_replace(const char *tag) {
  static const char old[] = "old contents\n";
  char sub[4096], dst[4096], back[sizeof old];
  size_t n = 50000;
  unsigned char *data = random_bytes(n);
  fmt_afile *f = NULL;
  struct stat before, after;
  int fd;

  snprintf(dst, sizeof dst, "replace-%s", tag);
  make_sub(sub, sizeof sub, dst);
  join(dst, sizeof dst, sub, "trace.oct");
  T_CHECK(write_file(dst, old, sizeof old - 1));
  T_CHECK(stat(dst, &before) == 0);
  fd = open(dst, O_RDONLY);              /* a reader of the old file */
  T_CHECK(fd >= 0);

  /* 4a. free without commit leaves the old file alone */
  T_EQ_INT(fmt_afile_open(dst, &f, NULL), FMT_OK);
  T_CHECK(put(f, data, n));
  fmt_afile_free(f);
  T_CHECK(file_is(dst, old, sizeof old - 1));
  T_EQ_INT(count_entries(sub, NULL, NULL), 1);

  /* 4b. commit replaces it, and only then */
  T_EQ_INT(fmt_afile_open(dst, &f, NULL), FMT_OK);
  if (!T_CHECK(f != NULL && data != NULL)) { free(data); close(fd); return; }
  T_CHECK(put(f, data, n));
  T_CHECK(fflush(fmt_afile_stream(f)) == 0);
  T_CHECK(file_is(dst, old, sizeof old - 1));
  T_EQ_INT(fmt_afile_commit(f, NULL), FMT_OK);
  T_CHECK(file_is(dst, data, n));
  T_CHECK(stat(dst, &after) == 0);
  T_CHECK(after.st_ino != before.st_ino);        /* a new file, renamed in */
  T_CHECK(fd >= 0 && pread(fd, back, sizeof old - 1, 0) == (ssize_t)(sizeof old - 1) &&
          memcmp(back, old, sizeof old - 1) == 0);
  fmt_afile_free(f);
  T_EQ_INT(count_entries(sub, NULL, NULL), 1);
  if (fd >= 0) close(fd);
  free(data);
}

/* ---- 5. a writer killed before commit -------------------------------- */

static void test_kill(const char *tag) {
  static const char old[] = "survivor";
  char sub[4096], dst[4096];
  int status = 0, temps = 0;
  pid_t pid;

  snprintf(dst, sizeof dst, "kill-%s", tag);
  make_sub(sub, sizeof sub, dst);
  join(dst, sizeof dst, sub, "out");
  T_CHECK(write_file(dst, old, sizeof old - 1));
  fflush(NULL);
  pid = fork();
  if (pid == 0) {
    fmt_afile *f = NULL;
    static unsigned char big[1 << 16];
    int i;
    if (fmt_afile_open(dst, &f, NULL) != FMT_OK) _exit(3);
    for (i = 0; i < 64; i++) fwrite(big, 1, sizeof big, fmt_afile_stream(f));
    fflush(fmt_afile_stream(f));
    raise(SIGKILL);
    _exit(4);
  }
  T_CHECK(pid > 0);
  if (pid <= 0) return;
  T_CHECK(waitpid(pid, &status, 0) == pid);
  T_CHECK(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  T_CHECK(file_is(dst, old, sizeof old - 1));
  if (fmt_afile_force_mkstemp || !has_tmpfile) {
    /* the fallback's one documented leftover: a hidden temporary */
    T_EQ_INT(count_entries(sub, ".out.tmp.", &temps), 2);
    T_EQ_INT(temps, 1);
  } else {
    T_EQ_INT(count_entries(sub, NULL, NULL), 1);  /* O_TMPFILE: no debris */
  }
}

/* ---- 6. errors ------------------------------------------------------- */

static void test_errors(const char *tag) {
  char sub[4096], path[4096], line[512], want[512];
  fmt_afile *f = (fmt_afile *)&f;        /* must be reset to NULL */
  fmt_error err;
  int temps = -1, expect_entries = geteuid() != 0 ? 3 : 2;

  snprintf(path, sizeof path, "errors-%s", tag);
  make_sub(sub, sizeof sub, path);

  /* 6a. the directory does not exist */
  join(path, sizeof path, sub, "no-such-dir/out");
  memset(&err, 0, sizeof err);
  T_EQ_INT(fmt_afile_open(path, &f, &err), FMT_E_IO);
  T_CHECK(f == NULL);
  T_EQ_INT(err.status, FMT_E_IO);
  T_EQ_INT(err.sys_errno, ENOENT);
  T_EQ_INT(err.offset, -1);
  T_EQ_INT(err.chunk, -1);
  T_CHECK(err.what[0] != 0);
  snprintf(want, sizeof want, "%s: %s: %s", fmt_strerror(FMT_E_IO), err.what,
           strerror(ENOENT));
  T_CHECK(strcmp(fmt_error_format(&err, line, sizeof line), want) == 0);
  T_EQ_INT(fmt_afile_open(path, &f, NULL), FMT_E_IO);   /* err may be NULL */

  /* 6b. a regular file where the directory should be */
  join(path, sizeof path, sub, "plain");
  T_CHECK(write_file(path, "x", 1));
  join(path, sizeof path, sub, "plain/out");
  T_EQ_INT(fmt_afile_open(path, &f, &err), FMT_E_IO);
  T_EQ_INT(err.sys_errno, ENOTDIR);
  T_CHECK(f == NULL);

  /* 6c. a directory we may not write (root may write anywhere) */
  if (geteuid() != 0) {
    join(path, sizeof path, sub, "ro");
    T_CHECK(mkdir(path, 0555) == 0);
    join(path, sizeof path, sub, "ro/out");
    T_EQ_INT(fmt_afile_open(path, &f, &err), FMT_E_IO);
    T_EQ_INT(err.sys_errno, EACCES);
    T_CHECK(f == NULL);
    join(path, sizeof path, sub, "ro");
    T_EQ_INT(count_entries(path, NULL, NULL), 0);
    chmod(path, 0755);
  }

  /* 6d. bad arguments */
  T_EQ_INT(fmt_afile_open(NULL, &f, &err), FMT_E_ARG);
  T_EQ_INT(err.status, FMT_E_ARG);
  T_EQ_INT(fmt_afile_open("x", NULL, &err), FMT_E_ARG);
  join(path, sizeof path, sub, "");      /* "<sub>/": no file name */
  T_EQ_INT(fmt_afile_open(path, &f, &err), FMT_E_ARG);
  join(path, sizeof path, sub, "..");
  T_EQ_INT(fmt_afile_open(path, &f, &err), FMT_E_ARG);
  T_EQ_INT(fmt_afile_open("", &f, &err), FMT_E_ARG);
  T_CHECK(f == NULL);
  T_EQ_INT(fmt_afile_commit(NULL, &err), FMT_E_ARG);

  /* 6e. the rename fails (the destination is a non-empty directory): the
  ** temporary is removed at once and the handle refuses a second commit */
  join(path, sizeof path, sub, "isdir");
  T_CHECK(mkdir(path, 0777) == 0);
  join(want, sizeof want, path, "keep");
  T_CHECK(write_file(want, "k", 1));
  T_EQ_INT(fmt_afile_open(path, &f, &err), FMT_OK);
  if (T_CHECK(f != NULL)) {
    T_CHECK(fputs("data", fmt_afile_stream(f)) >= 0);
    T_EQ_INT(fmt_afile_commit(f, &err), FMT_E_IO);
    T_EQ_INT(err.status, FMT_E_IO);
    T_CHECK(err.sys_errno == EISDIR || err.sys_errno == ENOTEMPTY ||
            err.sys_errno == EEXIST);
    count_entries(sub, ".isdir.tmp.", &temps);
    T_EQ_INT(temps, 0);
    T_CHECK(file_is(want, "k", 1));
    T_EQ_INT(fmt_afile_commit(f, &err), FMT_E_STATE);
    fmt_afile_free(f);
  }
  /* sub holds "plain" and "isdir" (and "ro" when not root) */
  T_EQ_INT(count_entries(sub, NULL, NULL), expect_entries);
}

/* ---- 7. relative path, long name ------------------------------------- */

static void test_names(const char *tag) {
  char sub[4096], name[300], path[4096 + 300];
  fmt_afile *f = NULL;
  int here;

  snprintf(path, sizeof path, "names-%s", tag);
  make_sub(sub, sizeof sub, path);

  /* 7a. a bare file name lives in the current directory */
  here = open(".", O_RDONLY | O_DIRECTORY);
  T_CHECK(here >= 0 && chdir(sub) == 0);
  T_EQ_INT(fmt_afile_open("rel.txt", &f, NULL), FMT_OK);
  T_CHECK(f && fputs("relative", fmt_afile_stream(f)) >= 0);
  T_EQ_INT(fmt_afile_commit(f, NULL), FMT_OK);
  fmt_afile_free(f);
  T_CHECK(here >= 0 && fchdir(here) == 0);
  if (here >= 0) close(here);
  join(path, sizeof path, sub, "rel.txt");
  T_CHECK(file_is(path, "relative", 8));

  /* 7b. a base name of 250 bytes: ".<base>.tmp.XXXXXX" would pass NAME_MAX */
  memset(name, 'n', 250);
  name[250] = 0;
  join(path, sizeof path, sub, name);
  T_EQ_INT(fmt_afile_open(path, &f, NULL), FMT_OK);
  T_CHECK(f && fputs("long", fmt_afile_stream(f)) >= 0);
  T_EQ_INT(fmt_afile_commit(f, NULL), FMT_OK);
  fmt_afile_free(f);
  T_CHECK(file_is(path, "long", 4));
  T_EQ_INT(count_entries(sub, NULL, NULL), 2);
}

int main(void) {
  const char *tmp = getenv("TMPDIR");
  int fd, mode;

  umask(022);
  snprintf(root, sizeof root, "%s/octrace-test-afile-XXXXXX",
           tmp && *tmp ? tmp : "/tmp");
  if (!mkdtemp(root)) {
    perror(root);
    return 1;
  }
#ifdef O_TMPFILE
  fd = open(root, O_TMPFILE | O_RDWR, 0600);
  has_tmpfile = fd >= 0;
  if (fd >= 0) close(fd);
#else
  (void)fd;
#endif
  printf("O_TMPFILE %s in %s\n", has_tmpfile ? "supported" : "not supported", root);

  test_status();
  for (mode = 0; mode < 2; mode++) {
    const char *tag = mode ? "mkstemp" : "default";
    fmt_afile_force_mkstemp = mode;
    test_commit(tag);
    test_abort(tag);
    test_replace(tag);
    test_kill(tag);
    test_errors(tag);
    test_names(tag);
  }
  fmt_afile_force_mkstemp = 0;

  T_CHECK(nftw(root, rm_one, 16, FTW_DEPTH | FTW_PHYS) == 0);
  T_CHECK(absent(root));
  return t_done();
}
