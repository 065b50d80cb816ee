/*
** replay.c: runs a fuzz target's LLVMFuzzerTestOneInput over files.
**
**   fuzz_*_replay PATH...   (each PATH a file or a directory of files)
**
** Linked with a fuzz target instead of libFuzzer, it turns the committed
** corpus, crash reproducers included, into a plain ctest regression test
** that needs no clang.  Under the sanitizer build it checks memory errors
** too.  Prints "N passed, 0 failed" (an input passes by not crashing).
**
** The corpus holds inputs that once made a reader allocate without bound
** (fuzz_vdb: 24 GB from 12 KB).  So that such a regression fails as an
** allocation error instead of exhausting the machine, the address space
** is capped at REPLAY_AS_LIMIT, except under AddressSanitizer and
** ThreadSanitizer (sanitizer.h), whose shadow memory reserves terabytes of
** it.
*/
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include "sanitizer.h"

/* Address-space cap of a replay run.  Default 4 GiB: 20 times what the
** hungriest replay needs on the committed corpus (fuzz_vdb_replay runs in
** 200 MiB, OpenVDB and TBB threads included, and fails at 100 MiB). */
#define REPLAY_AS_LIMIT ((rlim_t)4 << 30)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static unsigned long runs;

static void run_file(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) { fprintf(stderr, "replay: %s: cannot open\n", path); exit(1); }
  size_t cap = 1 << 16, n = 0;
  uint8_t *buf = malloc(cap);
  size_t k;
  while ((k = fread(buf + n, 1, cap - n, f)) > 0) {
    n += k;
    if (n == cap) {
      uint8_t *g = realloc(buf, cap *= 2);
      if (!g) { fprintf(stderr, "replay: %s: out of memory\n", path); exit(1); }
      buf = g;
    }
  }
  fclose(f);
  LLVMFuzzerTestOneInput(buf, n);
  free(buf);
  runs++;
}

static void run_path(const char *path) {
  struct stat sb;
  if (stat(path, &sb)) { fprintf(stderr, "replay: %s: no such file\n", path); exit(1); }
  if (!S_ISDIR(sb.st_mode)) { run_file(path); return; }
  struct dirent **ents;
  int n = scandir(path, &ents, NULL, alphasort);
  for (int i = 0; i < n; i++) {
    if (ents[i]->d_name[0] != '.') {
      char p[4096];
      snprintf(p, sizeof p, "%s/%s", path, ents[i]->d_name);
      run_path(p);
    }
    free(ents[i]);
  }
  free(ents);
}

int main(int argc, char **argv) {
#ifndef T_SHADOW_SANITIZER
  struct rlimit rl;
  if (getrlimit(RLIMIT_AS, &rl) == 0 && rl.rlim_cur > REPLAY_AS_LIMIT) {
    rl.rlim_cur = REPLAY_AS_LIMIT;
    setrlimit(RLIMIT_AS, &rl);
  }
#endif
  for (int i = 1; i < argc; i++) run_path(argv[i]);
  if (!runs) { fprintf(stderr, "replay: no inputs\n"); return 1; }
  printf("%lu passed, 0 failed\n", runs);
  return 0;
}
