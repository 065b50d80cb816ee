/*
** exr.c: the EXR writer and reader (OpenEXR's C API, OpenEXRCore).
**
** The file layout is images.md sections 2 to 4: one scanline part, ZIP
** compression (16 scanlines per chunk), data window = display window =
** (0, 0) - (width-1, height-1), increasing y (row 0 is the top row), six
** channels, the standard camera attributes and the octrace.* attributes.
**
** Both directions run OpenEXR on our own I/O callbacks
** (exr_context_initializer_t), so that
**
**   - the writer's bytes go to the stdio stream of an fmt_afile (the
**     temporary file that fmt_afile_commit() renames into place), never to
**     the destination path itself, and a failed write leaves nothing;
**   - the reader reads with pread() on a descriptor it owns;
**   - OpenEXR's error messages land in our struct exr_io instead of on
**     stderr (its default handler prints; library code here must not), and
**     the errno of a failed system call is kept, so that a full disk is
**     reported as IMG_E_IO with its errno rather than as a vague OpenEXR
**     error.
**
** OpenEXR may call the write callback from any thread of a multi-threaded
** encode; this writer encodes and writes every chunk on the calling thread,
** so the callback needs no lock.  The read callback is pread(), which is
** thread safe anyway.
**
** The six channels are stored in the file's (alphabetical) order: Z,
** hit.x, hit.y, hit.z, reads, unit.  The table CHANNELS below ties each to
** its frame array.
*/
#include "img_int.h"

#include <assert.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <openexr.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* The compression of written files.  ZIP (zlib on blocks of 16 scanlines)
** is lossless, which the UINT channels need, and compresses the long runs
** of identical values in the miss and unit channels well.  ZIPS (one
** scanline per block) gives slightly larger files, NONE no compression;
** readers accept every compression.  Default EXR_COMPRESSION_ZIP. */
#define IMG_EXR_COMPRESSION EXR_COMPRESSION_ZIP

/* The largest ratio of a chunk's unpacked size to its packed size that the
** reader believes.  The header alone fixes the frame size, so without a
** bound a damaged header of a few bytes could make the reader allocate and
** clear a frame of up to 25 GiB that the file cannot fill.  Every chunk is
** checked against this ratio before the frame is allocated, which caps the
** frame at about IMG_EXR_MAX_RATIO times the file size.  No compression
** OpenEXR offers comes near it on the six channels: deflate (ZIP, ZIPS, and
** the lossless parts of PXR24 and DWAA/B) cannot exceed 1032:1, RLE 64:1,
** PIZ about 400:1.  Default 4096; raising it only loosens the cap. */
#define IMG_EXR_MAX_RATIO 4096u

/* ------------------------------------------------------------------------ */
/* Channels                                                                 */
/* ------------------------------------------------------------------------ */

enum { CH_Z, CH_HX, CH_HY, CH_HZ, CH_READS, CH_UNIT, CH_COUNT };

static const struct {
  const char *name;                      /* channel name in the file */
  exr_pixel_type_t type;                 /* its pixel type */
} CHANNELS[CH_COUNT] = {
  {"Z", EXR_PIXEL_FLOAT},
  {"hit.x", EXR_PIXEL_UINT},
  {"hit.y", EXR_PIXEL_UINT},
  {"hit.z", EXR_PIXEL_UINT},
  {"reads", EXR_PIXEL_UINT},
  {"unit", EXR_PIXEL_UINT},
};

/* The frame array of channel k (4 bytes per pixel, rows of width pixels). */
static void *channel_array(const img_frame *f, int k) {
  switch (k) {
  case CH_Z:     return f->z;
  case CH_HX:    return f->hit_x;
  case CH_HY:    return f->hit_y;
  case CH_HZ:    return f->hit_z;
  case CH_READS: return f->reads;
  case CH_UNIT:  return f->unit;
  }
  return NULL;
}

/* Index in CHANNELS of a channel name, or -1. */
static int channel_index(const char *name) {
  int k;
  for (k = 0; k < CH_COUNT; k++) {
    if (strcmp(CHANNELS[k].name, name) == 0) return k;
  }
  return -1;
}

/* ------------------------------------------------------------------------ */
/* I/O callbacks                                                            */
/* ------------------------------------------------------------------------ */

struct exr_io {
  FILE *fp;                              /* writer: the temporary's stream */
  uint64_t pos;                          /* writer: fp's position */
  int fd;                                /* reader: the file, or -1 */
  int64_t size;                          /* reader: file size in bytes */
  int sys_errno;                         /* errno of the first failed system
                                            call, or 0 */
  exr_result_t code;                     /* first error OpenEXR reported */
  char msg[160];                         /* its message; "" if none */
};

/* OpenEXR's error handler: keep the first message, print nothing. */
static void io_error(exr_const_context_t ctxt, exr_result_t code, const char *msg) {
  void *ud = NULL;
  struct exr_io *io;
  if (exr_get_user_data(ctxt, &ud) != EXR_ERR_SUCCESS || !ud) return;
  io = ud;
  if (io->msg[0]) return;
  io->code = code;
  snprintf(io->msg, sizeof io->msg, "%s", msg ? msg : "");
}

/* pwrite-like write to the stream: seek only when OpenEXR jumps (it goes
** back once, at exr_finish(), to fill in the chunk offset table). */
static int64_t io_write(exr_const_context_t ctxt, void *ud, const void *buf,
                        uint64_t sz, uint64_t offset,
                        exr_stream_error_func_ptr_t error_cb) {
  struct exr_io *io = ud;
  size_t n;
  if (offset != io->pos) {
    if (offset > (uint64_t)INT64_MAX || fseeko(io->fp, (off_t)offset, SEEK_SET) != 0) {
      if (!io->sys_errno) io->sys_errno = errno ? errno : EIO;
      error_cb(ctxt, EXR_ERR_WRITE_IO, "cannot seek to offset %llu",
               (unsigned long long)offset);
      return -1;
    }
    io->pos = offset;
  }
  n = fwrite(buf, 1, (size_t)sz, io->fp);
  io->pos += n;
  if (n != sz) {
    if (!io->sys_errno) io->sys_errno = errno ? errno : EIO;
    error_cb(ctxt, EXR_ERR_WRITE_IO, "write of %llu bytes at offset %llu failed",
             (unsigned long long)sz, (unsigned long long)offset);
    return -1;
  }
  return (int64_t)n;
}

static int64_t io_read(exr_const_context_t ctxt, void *ud, void *buf, uint64_t sz,
                       uint64_t offset, exr_stream_error_func_ptr_t error_cb) {
  struct exr_io *io = ud;
  uint64_t done = 0;
  while (done < sz) {
    ssize_t n = pread(io->fd, (char *)buf + done, (size_t)(sz - done),
                      (off_t)(offset + done));
    if (n < 0) {
      if (errno == EINTR) continue;
      if (!io->sys_errno) io->sys_errno = errno;
      error_cb(ctxt, EXR_ERR_READ_IO, "read at offset %llu failed",
               (unsigned long long)(offset + done));
      return -1;
    }
    if (n == 0) break;                   /* end of file: a short read */
    done += (uint64_t)n;
  }
  return (int64_t)done;
}

static int64_t io_size(exr_const_context_t ctxt, void *ud) {
  (void)ctxt;
  return ((struct exr_io *)ud)->size;
}

/* The status for a failed OpenEXR call rv during `step`. */
static img_status exr_fail(img_error *err, const struct exr_io *io, exr_result_t rv,
                           const char *step) {
  const char *msg = io->msg[0] ? io->msg : exr_get_default_error_message(rv);
  if (io->sys_errno) {
    errno = io->sys_errno;
    return img_seterrf(err, IMG_E_IO, "%s: %s", step, msg);
  }
  if (rv == EXR_ERR_OUT_OF_MEMORY) return img_seterr(err, IMG_E_NOMEM, step);
  return img_seterrf(err, IMG_E_EXR, "%s: %s", step, msg);
}

/* ------------------------------------------------------------------------ */
/* Writer                                                                   */
/* ------------------------------------------------------------------------ */

static const char *projection_name(int p) {
  return p == IMG_PROJ_ORTHO ? "ortho" : "perspective";
}

/* Declare the header: required attributes, channels, camera attributes and
** the octrace.* attributes.  Returns the first failing call's result and
** sets *step. */
static exr_result_t write_header(exr_context_t ctx, int part, const img_frame *f,
                                 const img_meta *m, const float w2c[16],
                                 const float w2n[16], float sww, const char **step) {
  exr_attr_box2i_t win;
  exr_attr_v2f_t swc;
  exr_attr_m44f_t mat;
  exr_attr_v3d_t v;
  exr_result_t rv;
  int k;

  win.min.x = 0;
  win.min.y = 0;
  win.max.x = (int32_t)f->width - 1;
  win.max.y = (int32_t)f->height - 1;
  swc.x = 0.0f;
  swc.y = 0.0f;
  *step = "required attributes";
  rv = exr_initialize_required_attr(ctx, part, &win, &win, 1.0f, &swc, sww,
                                    EXR_LINEORDER_INCREASING_Y, IMG_EXR_COMPRESSION);
  if (rv) return rv;

  *step = "channels";
  for (k = 0; k < CH_COUNT; k++) {
    rv = exr_add_channel(ctx, part, CHANNELS[k].name, CHANNELS[k].type,
                         EXR_PERCEPTUALLY_LINEAR, 1, 1);
    if (rv) return rv;
  }

  *step = "camera attributes";
  memcpy(mat.m, w2c, sizeof mat.m);
  if ((rv = exr_attr_set_m44f(ctx, part, "worldToCamera", &mat))) return rv;
  memcpy(mat.m, w2n, sizeof mat.m);
  if ((rv = exr_attr_set_m44f(ctx, part, "worldToNDC", &mat))) return rv;

  *step = "octrace attributes";
  if ((rv = exr_attr_set_int(ctx, part, "octrace.version", IMG_FORMAT_VERSION))) return rv;
  v.x = m->eye[0], v.y = m->eye[1], v.z = m->eye[2];
  if ((rv = exr_attr_set_v3d(ctx, part, "octrace.eye", &v))) return rv;
  v.x = m->target[0], v.y = m->target[1], v.z = m->target[2];
  if ((rv = exr_attr_set_v3d(ctx, part, "octrace.target", &v))) return rv;
  v.x = m->up[0], v.y = m->up[1], v.z = m->up[2];
  if ((rv = exr_attr_set_v3d(ctx, part, "octrace.up", &v))) return rv;
  if ((rv = exr_attr_set_double(ctx, part, "octrace.fov", m->fov))) return rv;
  if ((rv = exr_attr_set_string(ctx, part, "octrace.projection",
                                projection_name(m->projection))))
    return rv;
  if ((rv = exr_attr_set_string(ctx, part, "octrace.scene", m->scene))) return rv;
  if ((rv = exr_attr_set_int(ctx, part, "octrace.depth", m->depth))) return rv;
  if ((rv = exr_attr_set_int(ctx, part, "octrace.tile", m->tile))) return rv;
  if ((rv = exr_attr_set_int(ctx, part, "octrace.units", m->units))) return rv;
  if ((rv = exr_attr_set_string(ctx, part, "octrace.traversal", m->traversal))) return rv;
  return exr_attr_set_string(ctx, part, "octrace.precision", m->precision);
}

/* Encode and write every chunk, top to bottom. */
static exr_result_t write_chunks(exr_context_t ctx, int part, const img_frame *f,
                                 const char **step) {
  exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
  exr_result_t rv;
  int32_t lines;
  int y, c, started = 0;
  size_t row = (size_t)f->width * 4;

  *step = "scanlines per chunk";
  rv = exr_get_scanlines_per_chunk(ctx, part, &lines);
  if (rv) return rv;
  for (y = 0; y < (int)f->height; y += lines) {
    exr_chunk_info_t ci;
    *step = "chunk info";
    if ((rv = exr_write_scanline_chunk_info(ctx, part, y, &ci))) break;
    *step = "encoder setup";
    rv = started ? exr_encoding_update(ctx, part, &ci, &enc)
                 : exr_encoding_initialize(ctx, part, &ci, &enc);
    if (rv) break;
    started = 1;
    for (c = 0; c < enc.channel_count; c++) {
      exr_coding_channel_info_t *ch = &enc.channels[c];
      int k = channel_index(ch->channel_name);
      assert(k >= 0);                    /* the part has only our channels */
      if (k < 0) {
        rv = EXR_ERR_INVALID_ARGUMENT;
        break;
      }
      ch->encode_from_ptr = (const uint8_t *)channel_array(f, k) + (size_t)ci.start_y * row;
      ch->user_pixel_stride = 4;
      ch->user_line_stride = (int32_t)row;
      ch->user_bytes_per_element = 4;
      ch->user_data_type = ch->data_type;
    }
    if (rv) break;
    if (y == 0 && (rv = exr_encoding_choose_default_routines(ctx, part, &enc))) break;
    *step = "encode chunk";
    if ((rv = exr_encoding_run(ctx, part, &enc))) break;
  }
  if (started) {
    exr_result_t r2 = exr_encoding_destroy(ctx, &enc);
    if (!rv) rv = r2;
  }
  return rv;
}

/*
** Write f and m to path.  Steps:
**
**   1. Check the arguments, the frame rules and the metadata; compute the
**      camera matrices.  Nothing is created when this fails.
**   2. Open the atomic file (its temporary, in path's directory).
**   3. Start an OpenEXR write context on our callbacks; path is only the
**      name in OpenEXR's messages.
**   4. Declare one scanline part and its header; write the header.
**   5. Encode and write the chunks.
**   6. exr_finish() writes the chunk offset table; any failure so far
**      frees the context and the atomic file, which removes the temporary.
**   7. Commit: rename the temporary over path.
*/
img_status img_exr_write(const char *path, const img_frame *f, const img_meta *m,
                         img_error *err) {
  float w2c[16], w2n[16], sww;
  fmt_afile *af = NULL;
  fmt_error fe;
  fmt_status fs;
  struct exr_io io;
  exr_context_initializer_t ini = EXR_DEFAULT_CONTEXT_INITIALIZER;
  exr_context_t ctx = NULL;
  exr_result_t rv;
  const char *step = "start write";
  img_status st;
  int part = 0;

  if (!path || !f || !m) return img_seterr(err, IMG_E_ARG, "NULL argument"); /* 1 */
  if ((st = img_frame_check(f, m, err)) != IMG_OK) return st;
  if ((st = img_camera_matrices(m, f->width, f->height, w2c, w2n, &sww, err)) != IMG_OK)
    return st;

  fs = fmt_afile_open(path, &af, &fe);                               /* 2 */
  if (fs != FMT_OK) return img_from_fmt(err, fs, &fe);

  memset(&io, 0, sizeof io);                                         /* 3 */
  io.fp = fmt_afile_stream(af);
  io.fd = -1;
  ini.user_data = &io;
  ini.write_fn = io_write;
  ini.error_handler_fn = io_error;
  rv = exr_start_write(&ctx, path, EXR_WRITE_FILE_DIRECTLY, &ini);

  if (!rv) {                                                         /* 4 */
    step = "add part";
    rv = exr_add_part(ctx, NULL, EXR_STORAGE_SCANLINE, &part);
  }
  if (!rv) rv = write_header(ctx, part, f, m, w2c, w2n, sww, &step);
  if (!rv) {
    step = "write header";
    rv = exr_write_header(ctx);
  }
  if (!rv) rv = write_chunks(ctx, part, f, &step);                   /* 5 */

  if (ctx) {                                                         /* 6 */
    exr_result_t r2 = exr_finish(&ctx);
    if (!rv && r2) {
      rv = r2;
      step = "finish";
    }
  }
  if (rv) {
    st = exr_fail(err, &io, rv, step);
    fmt_afile_free(af);
    return st;
  }

  fs = fmt_afile_commit(af, &fe);                                    /* 7 */
  fmt_afile_free(af);
  if (fs != FMT_OK) return img_from_fmt(err, fs, &fe);
  return IMG_OK;
}

/* ------------------------------------------------------------------------ */
/* Reader                                                                   */
/* ------------------------------------------------------------------------ */

/* Turn a failed check (IMG_E_ARG from img_meta_check or img_frame_check)
** on values read from a file into IMG_E_FORMAT, prefixing its detail. */
static img_status as_format(img_error *err, const char *prefix) {
  char detail[sizeof err->what];
  if (!err) return IMG_E_FORMAT;
  memcpy(detail, err->what, sizeof detail);
  detail[sizeof detail - 1] = 0;
  return img_seterrf(err, IMG_E_FORMAT, "%s: %.160s", prefix, detail);
}

/* Copy string attribute `name` into buf (cap bytes with the NUL). */
static img_status get_string(exr_context_t ctx, const struct exr_io *io,
                             const char *name, char *buf, size_t cap, img_error *err) {
  const char *s = NULL;
  int32_t len = 0;
  exr_result_t rv = exr_attr_get_string(ctx, 0, name, &len, &s);
  if (rv == EXR_ERR_NO_ATTR_BY_NAME)
    return img_seterrf(err, IMG_E_FORMAT, "attribute %s missing", name);
  if (rv == EXR_ERR_ATTR_TYPE_MISMATCH)
    return img_seterrf(err, IMG_E_FORMAT, "attribute %s is not a string", name);
  if (rv) return exr_fail(err, io, rv, name);
  if (len < 0 || (size_t)len >= cap || (len > 0 && !s))
    return img_seterrf(err, IMG_E_FORMAT, "attribute %s: %d bytes, at most %u allowed",
                       name, (int)len, (unsigned)(cap - 1));
  if (len > 0) memcpy(buf, s, (size_t)len);
  buf[len] = 0;
  if (strlen(buf) != (size_t)len)
    return img_seterrf(err, IMG_E_FORMAT, "attribute %s holds a NUL byte", name);
  return IMG_OK;
}

/* Map the result of an attribute getter to a status. */
static img_status attr_status(exr_result_t rv, const struct exr_io *io, const char *name,
                              const char *type, img_error *err) {
  if (rv == EXR_ERR_SUCCESS) return IMG_OK;
  if (rv == EXR_ERR_NO_ATTR_BY_NAME)
    return img_seterrf(err, IMG_E_FORMAT, "attribute %s missing", name);
  if (rv == EXR_ERR_ATTR_TYPE_MISMATCH)
    return img_seterrf(err, IMG_E_FORMAT, "attribute %s is not of type %s", name, type);
  return exr_fail(err, io, rv, name);
}

/* Read the octrace.* attributes into m and check them. */
static img_status read_meta(exr_context_t ctx, const struct exr_io *io, img_meta *m,
                            img_error *err) {
  static const char *const vec_names[3] = {"octrace.eye", "octrace.target", "octrace.up"};
  double *vec[3];
  char proj[32];
  int32_t ver = 0;
  exr_attr_v3d_t v;
  img_status st;
  int k;

  img_meta_init(m);
  vec[0] = m->eye, vec[1] = m->target, vec[2] = m->up;
  st = attr_status(exr_attr_get_int(ctx, 0, "octrace.version", &ver), io,
                   "octrace.version", "int", err);
  if (st) return st;
  if (ver != IMG_FORMAT_VERSION)
    return img_seterrf(err, IMG_E_VERSION, "octrace.version %d, this build reads %d",
                       (int)ver, IMG_FORMAT_VERSION);
  for (k = 0; k < 3; k++) {
    st = attr_status(exr_attr_get_v3d(ctx, 0, vec_names[k], &v), io, vec_names[k],
                     "v3d", err);
    if (st) return st;
    vec[k][0] = v.x, vec[k][1] = v.y, vec[k][2] = v.z;
  }
  st = attr_status(exr_attr_get_double(ctx, 0, "octrace.fov", &m->fov), io,
                   "octrace.fov", "double", err);
  if (st) return st;
  if ((st = get_string(ctx, io, "octrace.projection", proj, sizeof proj, err))) return st;
  if (strcmp(proj, "perspective") == 0) {
    m->projection = IMG_PROJ_PERSPECTIVE;
  } else if (strcmp(proj, "ortho") == 0) {
    m->projection = IMG_PROJ_ORTHO;
  } else {
    return img_seterrf(err, IMG_E_FORMAT, "octrace.projection \"%s\" unknown", proj);
  }
  if ((st = get_string(ctx, io, "octrace.scene", m->scene, sizeof m->scene, err))) return st;
  st = attr_status(exr_attr_get_int(ctx, 0, "octrace.depth", &m->depth), io,
                   "octrace.depth", "int", err);
  if (st) return st;
  st = attr_status(exr_attr_get_int(ctx, 0, "octrace.tile", &m->tile), io,
                   "octrace.tile", "int", err);
  if (st) return st;
  st = attr_status(exr_attr_get_int(ctx, 0, "octrace.units", &m->units), io,
                   "octrace.units", "int", err);
  if (st) return st;
  st = get_string(ctx, io, "octrace.traversal", m->traversal, sizeof m->traversal, err);
  if (st) return st;
  st = get_string(ctx, io, "octrace.precision", m->precision, sizeof m->precision, err);
  if (st) return st;
  if (img_meta_check(m, err) != IMG_OK) return as_format(err, "octrace attributes");
  return IMG_OK;
}

/* Before the frame exists: read every chunk's info (OpenEXR checks its
** offset and leader against the file) and reject a chunk whose unpacked
** size exceeds IMG_EXR_MAX_RATIO times its packed size. */
static img_status check_chunks(exr_context_t ctx, const struct exr_io *io,
                               const exr_attr_box2i_t *dw, img_error *err) {
  exr_result_t rv;
  int32_t lines;
  int64_t y;
  if ((rv = exr_get_scanlines_per_chunk(ctx, 0, &lines)))
    return exr_fail(err, io, rv, "scanlines per chunk");
  if (lines < 1) return exr_fail(err, io, EXR_ERR_CORRUPT_CHUNK, "scanlines per chunk");
  for (y = dw->min.y; y <= dw->max.y; y += lines) {
    exr_chunk_info_t ci;
    if ((rv = exr_read_scanline_chunk_info(ctx, 0, (int)y, &ci)))
      return exr_fail(err, io, rv, "chunk info");
    if (ci.unpacked_size / IMG_EXR_MAX_RATIO > ci.packed_size)
      return img_seterrf(err, IMG_E_FORMAT,
                         "chunk at scanline %d: %llu bytes cannot unpack to %llu",
                         (int)y, (unsigned long long)ci.packed_size,
                         (unsigned long long)ci.unpacked_size);
  }
  return IMG_OK;
}

/* Decode every chunk into f (whose size is the data window's). */
static exr_result_t read_chunks(exr_context_t ctx, const exr_attr_box2i_t *dw,
                                img_frame *f, const char **step) {
  exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
  exr_result_t rv;
  int32_t lines;
  int y, c, started = 0;
  size_t row = (size_t)f->width * 4;

  *step = "scanlines per chunk";
  if ((rv = exr_get_scanlines_per_chunk(ctx, 0, &lines))) return rv;
  if (lines < 1) return EXR_ERR_CORRUPT_CHUNK;
  for (y = dw->min.y; y <= dw->max.y; y += lines) {
    exr_chunk_info_t ci;
    *step = "chunk info";
    if ((rv = exr_read_scanline_chunk_info(ctx, 0, y, &ci))) break;
    *step = "decoder setup";
    rv = started ? exr_decoding_update(ctx, 0, &ci, &dec)
                 : exr_decoding_initialize(ctx, 0, &ci, &dec);
    if (rv) break;
    started = 1;
    for (c = 0; c < dec.channel_count; c++) {
      exr_coding_channel_info_t *ch = &dec.channels[c];
      int k = channel_index(ch->channel_name);
      if (k < 0 || ci.start_y < dw->min.y ||
          ci.start_y + ci.height - 1 > dw->max.y) {
        ch->decode_to_ptr = NULL;        /* a channel we do not read */
        continue;
      }
      ch->decode_to_ptr = (uint8_t *)channel_array(f, k) +
                          (size_t)(ci.start_y - dw->min.y) * row;
      ch->user_pixel_stride = 4;
      ch->user_line_stride = (int32_t)row;
      ch->user_bytes_per_element = 4;
      ch->user_data_type = ch->data_type;
    }
    *step = "decoder routines";
    if ((rv = exr_decoding_choose_default_routines(ctx, 0, &dec))) break;
    *step = "decode chunk";
    if ((rv = exr_decoding_run(ctx, 0, &dec))) break;
  }
  if (started) {
    exr_result_t r2 = exr_decoding_destroy(ctx, &dec);
    if (!rv) rv = r2;
  }
  return rv;
}

/*
** Read path into a new frame.  Steps:
**
**   1. Open the file and start an OpenEXR read context on our callbacks
**      (chunk reconstruction off: a damaged file is an error, not guessed
**      at).
**   2. Structure: one scanline part, a data window within IMG_MAX_DIM.
**   3. Channels: each of the six present with its type, unsampled.
**   4. Attributes: octrace.version first, then the others, range-checked.
**   5. Chunks: each one's info readable and its unpacked size within
**      IMG_EXR_MAX_RATIO of its packed size, before any pixel memory.
**   6. Decode the pixels; derive face (UNKNOWN on hits, NONE on misses).
**   7. Check the frame rules against the metadata.
*/
img_status img_exr_read(const char *path, img_frame **out, img_meta *m,
                        img_error *err) {
  struct exr_io io;
  struct stat sb;
  exr_context_initializer_t ini = EXR_DEFAULT_CONTEXT_INITIALIZER;
  exr_context_t ctx = NULL;
  exr_result_t rv;
  exr_storage_t storage;
  exr_attr_box2i_t dw;
  const exr_attr_chlist_t *chl = NULL;
  img_frame *f = NULL;
  img_meta meta;
  img_status st = IMG_OK;
  const char *step = "open";
  int count = 0, k, i;
  size_t n;
  int64_t w, h;

  if (out) *out = NULL;
  if (!path || !out) return img_seterr(err, IMG_E_ARG, "NULL argument");

  memset(&io, 0, sizeof io);                                         /* 1 */
  io.fd = open(path, O_RDONLY | O_CLOEXEC);
  if (io.fd < 0) return img_seterr(err, IMG_E_IO, "open");
  if (fstat(io.fd, &sb) != 0) {
    st = img_seterr(err, IMG_E_IO, "fstat");
    close(io.fd);
    return st;
  }
  io.size = (int64_t)sb.st_size;
  ini.user_data = &io;
  ini.read_fn = io_read;
  ini.size_fn = io_size;
  ini.error_handler_fn = io_error;
  ini.max_image_width = (int)IMG_MAX_DIM;
  ini.max_image_height = (int)IMG_MAX_DIM;
  ini.flags = EXR_CONTEXT_FLAG_DISABLE_CHUNK_RECONSTRUCTION;
  rv = exr_start_read(&ctx, path, &ini);
  if (rv) {
    st = exr_fail(err, &io, rv, "read header");
    goto done;
  }

  step = "structure";                                                /* 2 */
  if ((rv = exr_get_count(ctx, &count))) goto exr_error;
  if (count != 1) {
    st = img_seterrf(err, IMG_E_FORMAT, "%d parts, expected 1", count);
    goto done;
  }
  if ((rv = exr_get_storage(ctx, 0, &storage))) goto exr_error;
  if (storage != EXR_STORAGE_SCANLINE) {
    st = img_seterr(err, IMG_E_FORMAT, "not a scanline image");
    goto done;
  }
  if ((rv = exr_get_data_window(ctx, 0, &dw))) goto exr_error;
  w = (int64_t)dw.max.x - dw.min.x + 1;
  h = (int64_t)dw.max.y - dw.min.y + 1;
  if (w < 1 || h < 1) {
    st = img_seterr(err, IMG_E_FORMAT, "empty data window");
    goto done;
  }
  if (w > (int64_t)IMG_MAX_DIM || h > (int64_t)IMG_MAX_DIM) {
    st = img_seterrf(err, IMG_E_LIMIT, "%lldx%lld pixels", (long long)w, (long long)h);
    goto done;
  }

  step = "channels";                                                 /* 3 */
  if ((rv = exr_get_channels(ctx, 0, &chl))) goto exr_error;
  for (k = 0; k < CH_COUNT; k++) {
    const exr_attr_chlist_entry_t *e = NULL;
    for (i = 0; i < chl->num_channels; i++) {
      if (strcmp(chl->entries[i].name.str, CHANNELS[k].name) == 0) e = &chl->entries[i];
    }
    if (!e) {
      st = img_seterrf(err, IMG_E_FORMAT, "channel %s missing", CHANNELS[k].name);
      goto done;
    }
    if (e->pixel_type != CHANNELS[k].type) {
      st = img_seterrf(err, IMG_E_FORMAT, "channel %s is not %s", CHANNELS[k].name,
                       CHANNELS[k].type == EXR_PIXEL_FLOAT ? "FLOAT" : "UINT");
      goto done;
    }
    if (e->x_sampling != 1 || e->y_sampling != 1) {
      st = img_seterrf(err, IMG_E_FORMAT, "channel %s is subsampled", CHANNELS[k].name);
      goto done;
    }
  }

  if ((st = read_meta(ctx, &io, &meta, err))) goto done;             /* 4 */

  if ((st = check_chunks(ctx, &io, &dw, err))) goto done;            /* 5 */

  st = img_frame_create((uint32_t)w, (uint32_t)h, &f);               /* 6 */
  if (st) {
    img_seterr(err, st, "frame");
    goto done;
  }
  if ((rv = read_chunks(ctx, &dw, f, &step))) goto exr_error;
  for (n = 0; n < (size_t)f->width * f->height; n++) {
    f->face[n] = isinf(f->z[n]) && f->z[n] > 0 ? IMG_FACE_NONE : IMG_FACE_UNKNOWN;
  }

  if (img_frame_check(f, &meta, err) != IMG_OK)                      /* 7 */
    st = as_format(err, "pixels");
  goto done;

exr_error:
  st = exr_fail(err, &io, rv, step);
done:
  if (ctx) exr_finish(&ctx);
  close(io.fd);
  if (st != IMG_OK) {
    img_frame_free(f);
    return st;
  }
  if (m) *m = meta;
  *out = f;
  return IMG_OK;
}
