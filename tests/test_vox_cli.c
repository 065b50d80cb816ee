/*
** test_vox_cli.c: tests of the voxelize command (OCTRACE_BINDIR/voxelize).
**
**   - a catalogue scene and a file scene voxelize, and the output reads
**     back through vox_scene_open with the expected metadata;
**   - output bytes do not depend on --threads (1 vs 2, surface and solid)
**     nor on the run (two runs give identical files);
**   - error cases exit 1 (bad or empty mesh, depth 0 and 22, missing file,
**     unknown name, unwritable output, a scene estimated above
**     --max-voxels: the cube at depth 6 with a limit of 1000; not the
**     default limit, which a broken check would turn into a run out of
**     memory) or 2 (usage, a malformed --max-voxels), print exactly one line
**     starting "voxelize: ", and leave no output file; an existing output
**     file survives a failed run unchanged.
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

#include "t.h"
#include "vox.h"

#define VOXELIZE OCTRACE_BINDIR "/voxelize"
#define MESHES OCTRACE_TESTDATA "/data/meshes/"

extern char **environ;
static char tmpdir[256];
static char errtext[4096];

static const char *tmp(const char *name) {
  static char buf[64][512];   /* a ring: paths stay valid for 64 calls */
  static int k;
  k = (k + 1) & 63;
  snprintf(buf[k], sizeof buf[k], "%s/%s", tmpdir, name);
  return buf[k];
}

/* Run voxelize with the given arguments (NULL-terminated); stderr is kept
** in errtext.  Returns the exit status, or -1 if it did not exit. */
static int run(const char *const *args) {
  char *argv[32];
  int n = 0;
  argv[n++] = (char *)(uintptr_t)VOXELIZE;
  for (; *args && n < 31; args++) argv[n++] = (char *)(uintptr_t)*args;
  argv[n] = NULL;
  const char *errf = tmp("stderr.txt");
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, errf, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid;
  int rc = posix_spawn(&pid, VOXELIZE, &fa, NULL, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    fprintf(stderr, "cannot run %s: %s\n", VOXELIZE, strerror(rc));
    return -1;
  }
  int st;
  while (waitpid(pid, &st, 0) < 0 && errno == EINTR) {}
  FILE *f = fopen(errf, "r");
  size_t len = f ? fread(errtext, 1, sizeof errtext - 1, f) : 0;
  errtext[len] = 0;
  if (f) fclose(f);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static int exists(const char *p) {
  struct stat sb;
  return stat(p, &sb) == 0;
}

static int files_equal(const char *a, const char *b) {
  FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
  int eq = fa && fb;
  while (eq) {
    int ca = getc(fa), cb = getc(fb);
    if (ca != cb) eq = 0;
    if (ca == EOF) break;
  }
  if (fa) fclose(fa);
  if (fb) fclose(fb);
  return eq;
}

/* One line, "voxelize: " prefix, and no temporary files left behind. */
static void check_error(int got, int want, const char *out, const char *what) {
  if (!T_EQ_INT(got, want)) fprintf(stderr, "  case: %s\n", what);
  int lines = 0;
  for (const char *p = errtext; *p; p++) lines += *p == '\n';
  if (!T_CHECK(lines == 1 && strncmp(errtext, "voxelize: ", 10) == 0))
    fprintf(stderr, "  case: %s, stderr: %s\n", what, errtext);
  if (out) T_CHECK(!exists(out));
}

static void test_success(void) {
  const char *a = tmp("a.vdb"), *b = tmp("b.vdb"), *c = tmp("c.vdb");
  const char *r1[] = {"bunny", "-d", "8", "-o", a, "--threads", "1", "--quiet", NULL};
  const char *r2[] = {"bunny", "--depth", "8", "-o", b, "--threads", "2", NULL};
  const char *r3[] = {"bunny", "-d", "8", "-o", c, "--threads", "2", "--quiet", NULL};
  T_EQ_INT(run(r1), 0);
  T_EQ_INT(run(r2), 0);
  T_EQ_INT(run(r3), 0);
  T_CHECK(files_equal(a, b));   /* thread count */
  T_CHECK(files_equal(b, c));   /* run to run */
  vox_scene *s = NULL;
  vox_error e;
  if (T_EQ_INT(vox_scene_open(a, &s, &e), VOX_OK)) {
    T_EQ_U64(vox_scene_depth(s), 8);
    T_CHECK(strcmp(vox_scene_source(s), "bunny") == 0);
    T_CHECK(vox_scene_voxel_count(s) > 0 && !vox_scene_solid(s));
  }
  vox_scene_free(s);

  const char *s1[] = {"teapot", "-d", "7", "--solid", "-o", a, "--threads", "1", "--quiet", NULL};
  const char *s2[] = {"teapot", "-d", "7", "--solid", "-o", b, "--threads", "2", "--quiet", NULL};
  T_EQ_INT(run(s1), 0);
  T_EQ_INT(run(s2), 0);
  T_CHECK(files_equal(a, b));

  const char *f1[] = {MESHES "cube.off", "-d", "5", "--solid", "-o", a, "--quiet", NULL};
  T_EQ_INT(run(f1), 0);
  s = NULL;
  if (T_EQ_INT(vox_scene_open(a, &s, &e), VOX_OK)) {
    T_EQ_U64(vox_scene_voxel_count(s), 30 * 30 * 30);
    T_CHECK(vox_scene_solid(s));
    T_CHECK(strstr(vox_scene_source_file(s), "/data/meshes/cube.off") != NULL);
  }
  vox_scene_free(s);

  const char *l[] = {"--list", NULL};
  T_EQ_INT(run(l), 0);
  unlink(a);
  unlink(b);
  unlink(c);
}

static void test_errors(void) {
  const char *out = tmp("out.vdb");
  const char *zero = tmp("zero.off");
  FILE *f = fopen(zero, "w");
  if (f) fclose(f);
  struct { const char *args[10]; int want; const char *what; } cases[] = {
    {{zero, "-d", "5", "-o", out, NULL}, 1, "zero-byte mesh"},
    {{MESHES "empty.off", "-d", "5", "-o", out, NULL}, 1, "mesh without triangles"},
    {{MESHES "flat.off", "-d", "5", "-o", out, NULL}, 1, "zero extent"},
    {{MESHES "cube.off", "-d", "0", "-o", out, NULL}, 1, "depth 0"},
    {{MESHES "cube.off", "-d", "22", "-o", out, NULL}, 1, "depth 22"},
    {{MESHES "cube.off", "--threads", "65", "-d", "3", "-o", out, NULL}, 1, "threads 65"},
    {{MESHES "no-such.off", "-d", "5", "-o", out, NULL}, 1, "missing file"},
    {{"nosuchscene", "-d", "5", "-o", out, NULL}, 1, "unknown name"},
    {{OCTRACE_TESTDATA "/data", "-d", "5", "-o", out, NULL}, 1, "directory"},
    {{MESHES "cube.off", "-d", "3", "-o", "/nonexistent-dir/x.vdb", NULL}, 1, "unwritable"},
    {{MESHES "cube.off", "-d", "5", "-o", out, "--bogus", NULL}, 2, "unknown option"},
    {{MESHES "cube.off", "-d", "five", "-o", out, NULL}, 2, "malformed depth"},
    {{MESHES "cube.off", "-d", "5", NULL}, 2, "no output"},
    {{MESHES "cube.off", "-o", out, NULL}, 2, "no depth"},
    {{"-d", "5", "-o", out, NULL}, 2, "no input"},
    {{MESHES "cube.off", "extra", "-d", "5", "-o", out, NULL}, 2, "extra argument"},
    {{MESHES "cube.off", "-d", NULL}, 2, "option without argument"},
    {{MESHES "cube.off", "-d", "6", "--max-voxels", "1000", "-o", out, NULL}, 1,
     "above max-voxels"},
    {{MESHES "cube.off", "-d", "6", "--max-voxels", "-5", "-o", out, NULL}, 2,
     "negative max-voxels"},
    {{MESHES "cube.off", "-d", "6", "--max-voxels", "18446744073709551616", "-o", out, NULL}, 2,
     "max-voxels above 2^64 - 1"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    unlink(out);
    check_error(run(cases[i].args), cases[i].want, out, cases[i].what);
  }
  /* An existing output survives a failed run. */
  f = fopen(out, "w");
  if (f) {
    fputs("old", f);
    fclose(f);
  }
  const char *bad[] = {zero, "-d", "5", "-o", out, NULL};
  check_error(run(bad), 1, NULL, "existing output");
  char buf[8] = {0};
  f = fopen(out, "r");
  if (f) {
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    (void)n;
    fclose(f);
  }
  T_CHECK(strcmp(buf, "old") == 0);
  /* No temporary files left in the output directory. */
  unlink(out);
  unlink(zero);
  unlink(tmp("stderr.txt"));
  T_CHECK(rmdir(tmpdir) == 0);
}

int main(void) {
  snprintf(tmpdir, sizeof tmpdir, "/tmp/test_vox_cli.XXXXXX");
  if (!mkdtemp(tmpdir)) {
    perror("mkdtemp");
    return 1;
  }
  test_success();
  test_errors();
  return t_done();
}
