/*
** vox_catalog.c: the catalogue of scenes that Debian packages install, and
** the cache that holds meshes extracted from archives.
**
** The catalogue lets `voxelize bunny -d 10 -o b.vdb` work on a fresh
** machine with the packages of install-deps.sh.  Each entry names a file
** of a Debian package; three of them are members of the CGAL demo data
** archive, which is extracted member by member into the cache directory on
** first use:
**
**   1. the cache directory is $OCTRACE_CACHE, else $XDG_CACHE_HOME/octrace,
**      else $HOME/.cache/octrace, created with mkdir -p;
**   2. the cached copy is <cache>/<basename of member>; if it exists it is
**      used as is (it can only exist complete, see step 4; delete the
**      directory to force a fresh extraction);
**   3. otherwise /bin/tar is started with posix_spawn (no shell, fixed argv,
**      PATH=/usr/bin:/bin and LC_ALL=C as its whole environment, stdin and
**      stderr on /dev/null) to write the one member to a pipe;
**      libarchive would do the same in-process, but only its runtime
**      library is installed, not libarchive-dev;
**   4. the pipe is copied into an fmt_afile (temporary file in the cache
**      directory), which is committed (fsync + rename) only when tar exits
**      with status 0 and wrote at least one byte.  Concurrent first uses
**      each write their own temporary file; the last rename wins and both
**      are complete.
**
** The teapot.  teapots.DAE (assimp-testmodels) holds three teapots, nodes
** Teapot01, Teapot02 and Teapot03, each instancing its own mesh of 992
** triangles (the thesis's count): all three are triangulations of the same
** Utah teapot at different sizes (Teapot01 about 100 units long with only a
** translation; Teapot02 a third of that; Teapot03 with a 2.23 scale and a
** simpler UV layout, hence fewer vertices).  The entry selects node
** Teapot01 by name, so that only its subtree is imported; the triangle
** count check (992) guards the selection.  `assimp info teapots.DAE` or
** walking aiScene.mRootNode shows the node tree.
*/
#include <errno.h>
#include <fcntl.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "fmt.h"
#include "vox_int.h"

/* The tar program used for extraction, by absolute path (never looked up
** in PATH).  Default "/bin/tar" (GNU tar on Debian). */
#define VOX_TAR_PATH "/bin/tar"

/* The CGAL demo data archive. */
#define CGAL_DATA "/usr/share/doc/libcgal-dev/data.tar.gz"

static const vox_catalog_entry catalog[] = {
  {"teapot", "Utah teapot, node Teapot01 of teapots.DAE (992 triangles)",
   "assimp-testmodels", "/usr/share/assimp/models/Collada/teapots.DAE", NULL,
   "Teapot01", 992},
  {"bunny", "Stanford bunny (bunny00.off, closed, 75408 triangles)", "libcgal-demo",
   CGAL_DATA, "data/meshes/bunny00.off", NULL, 75408},
  {"dragon", "Chinese dragon, 10k vertices (19994 triangles, 6 open edges)",
   "libcgal-demo", CGAL_DATA, "data/meshes/ChineseDragon-10kv.off", NULL, 19994},
  {"armadillo", "Armadillo, stands in for the thesis's Buddha (52000 triangles)",
   "libcgal-demo", CGAL_DATA, "data/meshes/armadillo.off", NULL, 52000},
};

size_t vox_catalog_count(void) { return sizeof catalog / sizeof catalog[0]; }

const vox_catalog_entry *vox_catalog_get(size_t i) {
  return i < vox_catalog_count() ? &catalog[i] : NULL;
}

const vox_catalog_entry *vox_catalog_find(const char *name) {
  for (size_t i = 0; i < vox_catalog_count(); i++)
    if (strcmp(catalog[i].name, name) == 0) return &catalog[i];
  return NULL;
}

static char *join(const char *a, const char *b) {
  size_t n = strlen(a) + strlen(b) + 2;
  char *r = malloc(n);
  if (r) snprintf(r, n, "%s/%s", a, b);
  return r;
}

/* 1. */
vox_status vox_cache_dir(char **dir, vox_error *err) {
  const char *e;
  *dir = NULL;
  if ((e = getenv("OCTRACE_CACHE")) && *e) *dir = vox_strdup(e);
  else if ((e = getenv("XDG_CACHE_HOME")) && *e) *dir = join(e, "octrace");
  else if ((e = getenv("HOME")) && *e) *dir = join(e, ".cache/octrace");
  else return vox_fail(err, VOX_E_CATALOG, "no cache directory: set OCTRACE_CACHE or HOME");
  return *dir ? VOX_OK : vox_fail(err, VOX_E_NOMEM, "cache path");
}

static vox_status mkdir_p(char *path, vox_error *err) {
  for (char *p = path + 1;; p++) {
    if (*p == '/' || *p == 0) {
      char c = *p;
      *p = 0;
      int r = mkdir(path, 0755);
      int e = errno;
      struct stat sb;
      if (r != 0 && !(e == EEXIST && stat(path, &sb) == 0 && S_ISDIR(sb.st_mode))) {
        vox_status s = vox_fail_errno(err, e, "cache directory %s", path);
        *p = c;
        return s;
      }
      *p = c;
      if (!c) return VOX_OK;
    }
  }
}

/* 3-4: run tar, copy its output into the afile at dst, commit. */
static vox_status extract(const vox_catalog_entry *e, const char *dst,
                          vox_error *err) {
  fmt_afile *af = NULL;
  fmt_error fe;
  if (fmt_afile_open(dst, &af, &fe) != FMT_OK)
    return vox_fail_errno(err, fe.sys_errno ? fe.sys_errno : EIO, "cache file %s", dst);
  FILE *out = fmt_afile_stream(af);

  int pfd[2];
  if (pipe2(pfd, O_CLOEXEC) != 0) {
    int en = errno;
    fmt_afile_free(af);
    return vox_fail_errno(err, en, "pipe");
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&fa, pfd[1], 1);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  /* posix_spawn wants mutable strings: give it copies. */
  char a0[] = "tar", a1[] = "-x", a2[] = "-z", a3[] = "-f", a5[] = "-O", a6[] = "--";
  char e0[] = "PATH=/usr/bin:/bin", e1[] = "LC_ALL=C";
  char *file = vox_strdup(e->file), *member = vox_strdup(e->member);
  char *argv[] = {a0, a1, a2, a3, file, a5, a6, member, NULL};
  char *envp[] = {e0, e1, NULL};
  pid_t pid;
  int rc = file && member ? posix_spawn(&pid, VOX_TAR_PATH, &fa, NULL, argv, envp) : ENOMEM;
  posix_spawn_file_actions_destroy(&fa);
  free(file);
  free(member);
  close(pfd[1]);
  if (rc != 0) {
    close(pfd[0]);
    fmt_afile_free(af);
    return vox_fail_errno(err, rc, "cannot run %s", VOX_TAR_PATH);
  }

  char buf[1 << 16];
  uint64_t total = 0;
  int werr = 0;
  for (;;) {
    ssize_t r = read(pfd[0], buf, sizeof buf);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) {
      if (r < 0) werr = errno;
      break;
    }
    if (!werr && fwrite(buf, 1, (size_t)r, out) != (size_t)r) werr = errno ? errno : EIO;
    total += (uint64_t)r;
  }
  close(pfd[0]);
  int wst = 0;
  while (waitpid(pid, &wst, 0) < 0 && errno == EINTR) {}

  vox_status s = VOX_OK;
  if (werr) s = vox_fail_errno(err, werr, "writing %s", dst);
  else if (!WIFEXITED(wst) || WEXITSTATUS(wst) != 0)
    s = vox_fail(err, VOX_E_CATALOG, "%s could not extract %s from %s (status %d)",
                 VOX_TAR_PATH, e->member, e->file,
                 WIFEXITED(wst) ? WEXITSTATUS(wst) : -1);
  else if (total == 0)
    s = vox_fail(err, VOX_E_CATALOG, "%s: member %s is empty", e->file, e->member);
  else if (fmt_afile_commit(af, &fe) != FMT_OK)
    s = vox_fail_errno(err, fe.sys_errno ? fe.sys_errno : EIO, "cache file %s", dst);
  fmt_afile_free(af);
  return s;
}

vox_status vox_catalog_resolve(const vox_catalog_entry *e, char **path,
                               vox_error *err) {
  *path = NULL;
  struct stat sb;
  if (stat(e->file, &sb) != 0)
    return vox_fail(err, VOX_E_CATALOG, "%s: %s (Debian package %s)", e->file,
                    strerror(errno), e->package);
  if (!e->member) {
    *path = vox_strdup(e->file);
    return *path ? VOX_OK : vox_fail(err, VOX_E_NOMEM, "path");
  }
  /* 1. */
  char *dir = NULL;
  vox_status s = vox_cache_dir(&dir, err);
  if (s) return s;
  if ((s = mkdir_p(dir, err))) {
    free(dir);
    return s;
  }
  /* 2. */
  const char *base = strrchr(e->member, '/');
  char *dst = join(dir, base ? base + 1 : e->member);
  free(dir);
  if (!dst) return vox_fail(err, VOX_E_NOMEM, "path");
  if (stat(dst, &sb) == 0 && S_ISREG(sb.st_mode) && sb.st_size > 0) {
    *path = dst;
    return VOX_OK;
  }
  /* 3-4. */
  if ((s = extract(e, dst, err))) {
    free(dst);
    return s;
  }
  *path = dst;
  return VOX_OK;
}
