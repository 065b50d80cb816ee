/*
** fuzz_memfd.h: hands a fuzz input to a reader that takes a path.
**
** img_exr_read() and vox_scene_open() open a file by name.  Rather than
** write every input to disk, the fuzz targets copy it into an anonymous
** memory file (memfd_create) and pass the name /proc/self/fd/N, which
** open(2) and std::ifstream both follow to the same file.  Nothing
** touches the file system, and runs never see each other's inputs: each
** input gets its own memfd, closed by fuzz_memfd_close().
**
** A failure to create or fill the memfd is a broken test machine, not a
** finding; it aborts, so that it cannot pass for a rejected input.
*/
#ifndef OCTRACE_FUZZ_MEMFD_H
#define OCTRACE_FUZZ_MEMFD_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <unistd.h>

typedef struct fuzz_memfd {
  int fd;                        /* the memory file, holding the input */
  char path[32];                 /* "/proc/self/fd/<fd>" */
} fuzz_memfd;

/* Copy size bytes at data into a new memfd named name. */
static inline void fuzz_memfd_open(fuzz_memfd *m, const char *name,
                                   const uint8_t *data, size_t size) {
  m->fd = memfd_create(name, MFD_CLOEXEC);
  if (m->fd < 0) abort();
  for (size_t done = 0; done < size;) {
    ssize_t k = write(m->fd, data + done, size - done);
    if (k <= 0) abort();
    done += (size_t)k;
  }
  snprintf(m->path, sizeof m->path, "/proc/self/fd/%d", m->fd);
}

static inline void fuzz_memfd_close(fuzz_memfd *m) {
  close(m->fd);
  m->fd = -1;
}

#endif /* OCTRACE_FUZZ_MEMFD_H */
