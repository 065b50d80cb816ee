/*
** img.h: the public interface of octrace's image module (prefix img_).
**
** tracegen renders one frame per run.  Besides the node-access trace it
** keeps, for every pixel, what the pixel's ray found and what it cost, and
** writes two pictures of that: an OpenEXR file with the exact per-pixel
** values (for tools and tests) and a PNG preview (for people).  This module
** owns both files; formats/image/images.md is their specification.  The
** header has five parts:
**
**   1. Status codes.  Every function that can fail returns an img_status
**      and fills an optional img_error with a detail phrase (OpenEXR's or
**      libpng's own message where one of them failed); img_strerror() names
**      a status.  Nothing in the module prints or exits.
**   2. The frame buffer, img_frame: plain arrays, one per quantity, indexed
**      by pixel (row 0 is the top row).  Ray-casting threads write disjoint
**      pixels of it concurrently without locks.
**   3. Camera and run metadata, img_meta, stored in the EXR header, and the
**      standard OpenEXR camera matrices derived from it.
**   4. The EXR writer and reader (OpenEXR's C API, OpenEXRCore).
**   5. The PNG preview writer (libpng): shaded voxels or a heat map of node
**      reads per pixel.
**
** Every file is written atomically through fmt_afile (formats/fmt.h): to a
** temporary file that is renamed over the destination only when the whole
** file was written, so a failed or killed run never leaves a partial image.
*/
#ifndef OCTRACE_IMG_H
#define OCTRACE_IMG_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------ */
/* 1. Status codes                                                          */
/* ------------------------------------------------------------------------ */

typedef enum img_status {
  IMG_OK = 0,
  IMG_E_IO,          /* a system call failed; errno is in img_error */
  IMG_E_NOMEM,       /* out of memory */
  IMG_E_ARG,         /* an invalid argument: a NULL pointer, a metadata value
                        out of range, or a frame pixel that breaks the frame
                        rules (section 2) */
  IMG_E_LIMIT,       /* width or height beyond IMG_MAX_DIM */
  IMG_E_EXR,         /* OpenEXR failed; its message is in img_error.what */
  IMG_E_PNG,         /* libpng failed; its message is in img_error.what */
  IMG_E_FORMAT,      /* a readable EXR that is not an octrace frame: a channel
                        missing or of the wrong type, an attribute missing or
                        out of range, a pixel breaking the frame rules */
  IMG_E_VERSION      /* octrace.version is not one this build reads */
} img_status;

/* A static English phrase for a status, such as "OpenEXR error". */
const char *img_strerror(img_status s);

/* Details of a failure.  Filled by the functions that take one. */
typedef struct img_error {
  img_status status;             /* same value as returned */
  int sys_errno;                 /* errno for IMG_E_IO, else 0 */
  char what[192];                /* which check or step failed, or the
                                    library's message; "" when none */
} img_error;

/* Format err as one line: "<strerror>[: <what>][: <errno text>]".
** Returns buf. */
char *img_error_format(const img_error *err, char *buf, size_t n);

/* ------------------------------------------------------------------------ */
/* 2. The frame buffer                                                      */
/* ------------------------------------------------------------------------ */

/* Largest width or height of a frame.  The EXR format allows 2^31-1; this
** limit keeps every index and byte count far from overflow (a 32768 x 32768
** frame takes 25 GiB).  Default 32768. */
#define IMG_MAX_DIM 32768u

#define IMG_MISS_COORD 0xFFFFFFFFu /* hit_x/y/z of a pixel whose ray missed */
#define IMG_UNIT_NONE 0xFFFFFFFFu  /* unit of a pixel that no single unit
                                      traced: with octant assignment every
                                      unit reads part of every ray */

/* Which face of the hit voxel's box the ray entered through: the axis
** (0 x, 1 y, 2 z) times two, plus one for the face on the maximum side.
** IMG_FACE_XMIN is the face at the voxel's smallest x, whose outward
** normal is -x; and so on. */
enum img_face {
  IMG_FACE_XMIN = 0, IMG_FACE_XMAX = 1,
  IMG_FACE_YMIN = 2, IMG_FACE_YMAX = 3,
  IMG_FACE_ZMIN = 4, IMG_FACE_ZMAX = 5,
  IMG_FACE_UNKNOWN = 0xFE,       /* a hit with no entry face: the ray starts
                                    inside the voxel, or the frame was read
                                    from an EXR (which stores no face) */
  IMG_FACE_NONE = 0xFF           /* a miss */
};

/* One frame: width*height pixels, pixel (x, y) at index y*width + x, row 0
** at the top of the image.  Every array is allocated by img_frame_create()
** and owned by the frame; the caller writes the values directly.  Threads
** may write disjoint pixels at the same time.
**
** The frame rules, checked by img_frame_check() and by both writers:
**   - a miss has z = +inf, hit_x = hit_y = hit_z = IMG_MISS_COORD and
**     face = IMG_FACE_NONE;
**   - a hit has a finite z >= 0, hit coordinates other than IMG_MISS_COORD
**     and a face 0..5 or IMG_FACE_UNKNOWN;
**   - reads may hold any value on hits and misses alike (a ray that
**     misses still reads nodes); unit is below the unit count, or
**     IMG_UNIT_NONE. */
typedef struct img_frame {
  uint32_t width, height;        /* pixels, 1..IMG_MAX_DIM each */
  float *z;                      /* distance along the ray from its origin to
                                    the hit voxel's entry point, world units;
                                    +inf on a miss */
  uint32_t *hit_x;               /* integer coordinates of the hit voxel at */
  uint32_t *hit_y;               /*   the octree's leaf depth, as in        */
  uint32_t *hit_z;               /*   fmt_morton_encode(); IMG_MISS_COORD   */
  uint32_t *reads;               /* node reads made by the pixel's ray */
  uint32_t *unit;                /* execution unit that traced the pixel,
                                    or IMG_UNIT_NONE */
  uint8_t *face;                 /* enum img_face: entry face, for shading */
} img_frame;

/* Allocate a width x height frame with every pixel a miss with 0 reads on
** unit 0.  IMG_E_ARG for a zero size, IMG_E_LIMIT beyond IMG_MAX_DIM. */
img_status img_frame_create(uint32_t width, uint32_t height, img_frame **out);
void img_frame_free(img_frame *f);

/* Reset every pixel to the state img_frame_create() gives. */
void img_frame_clear(img_frame *f);

static inline size_t img_index(const img_frame *f, uint32_t x, uint32_t y) {
  return (size_t)y * f->width + x;
}

/* ------------------------------------------------------------------------ */
/* 3. Metadata                                                              */
/* ------------------------------------------------------------------------ */

#define IMG_FORMAT_VERSION 1     /* octrace.version written by this build */
#define IMG_NAME_MAX 255         /* longest scene name, bytes */
#define IMG_WORD_MAX 63          /* longest traversal or precision name */

typedef enum img_projection {
  IMG_PROJ_PERSPECTIVE = 0,      /* pinhole; fov is the vertical angle, degrees */
  IMG_PROJ_ORTHO = 1             /* fov is the vertical view height, world units */
} img_projection;

/* The camera and the run parameters of a frame (the values of the trace
** header, formats/fmt.h fmt_trace_header, that an image needs).  A plain
** struct: the caller fills it for the writer; the reader fills one. */
typedef struct img_meta {
  double eye[3];                 /* camera position, world space, finite */
  double target[3];              /* point looked at; != eye */
  double up[3];                  /* up direction; not parallel to target-eye */
  double fov;                    /* see img_projection: (0, 180) degrees, or > 0 */
  int projection;                /* img_projection */
  char scene[IMG_NAME_MAX + 1];  /* scene name, NUL terminated, may be "" */
  int32_t depth;                 /* octree depth D, 1..21 */
  int32_t tile;                  /* tile edge in pixels, >= 1 */
  int32_t units;                 /* execution units K, 1..65535 */
  char traversal[IMG_WORD_MAX + 1]; /* e.g. "ordered", "shortstack:4" */
  char precision[IMG_WORD_MAX + 1]; /* e.g. "float", "fixed" */
} img_meta;

/* Neutral defaults: eye (0,0,-1) looking at the origin, up +y, 60 degrees,
** perspective, depth 1, tile 1, one unit, empty strings. */
void img_meta_init(img_meta *m);

/* IMG_OK when every field is in range (what names the first that is not). */
img_status img_meta_check(const img_meta *m, img_error *err);

/* Check the frame rules (section 2) for every pixel and, when m is not
** NULL, that every unit is below m->units (or IMG_UNIT_NONE) and every hit
** coordinate below 2^m->depth.  IMG_E_ARG names the first offending pixel as
** "pixel (x, y): ...". */
img_status img_frame_check(const img_frame *f, const img_meta *m, img_error *err);

/* The standard OpenEXR camera matrices of images.md section 3, as stored
** in the file: worldToCamera and worldToNDC, 4x4 row-major, for row
** vectors (p' = p M, translation in m[12..14]).  Also the screen window
** width.  IMG_E_ARG when m fails img_meta_check() or a size is 0. */
img_status img_camera_matrices(const img_meta *m, uint32_t width, uint32_t height,
                               float world_to_camera[16], float world_to_ndc[16],
                               float *screen_window_width, img_error *err);

/* ------------------------------------------------------------------------ */
/* 4. EXR                                                                   */
/* ------------------------------------------------------------------------ */

/* Write f and m to path as one scanline EXR part with ZIP compression and
** channels Z (FLOAT), hit.x, hit.y, hit.z, reads, unit (UINT); see
** images.md.  f must pass img_frame_check(f, m) and m img_meta_check().
** Nothing appears at path unless the whole file was written. */
img_status img_exr_write(const char *path, const img_frame *f, const img_meta *m,
                         img_error *err);

/* Read an EXR written by img_exr_write(): every channel and every octrace
** attribute.  *out is a new frame (free with img_frame_free); its face
** array holds IMG_FACE_UNKNOWN on hits and IMG_FACE_NONE on misses.  m may
** be NULL.  Extra channels and attributes are ignored; any compression
** OpenEXR reads is accepted. */
img_status img_exr_read(const char *path, img_frame **out, img_meta *m,
                        img_error *err);

/* ------------------------------------------------------------------------ */
/* 5. PNG previews                                                          */
/* ------------------------------------------------------------------------ */

typedef enum img_png_mode {
  IMG_PNG_SHADED = 0,            /* grey voxels lit by a light at the camera */
  IMG_PNG_HEAT = 1               /* node reads per pixel through a colormap */
} img_png_mode;

typedef enum img_heat_norm {     /* which reads value maps to the top colour */
  IMG_HEAT_P99 = 0,              /* the 99th percentile (nearest rank) of the
                                    nonzero reads: a few expensive pixels do
                                    not wash out the rest */
  IMG_HEAT_MAX = 1               /* the largest reads value */
} img_heat_norm;

/* Height of the heat-map legend: IMG_LEGEND_GAP background rows, then
** IMG_LEGEND_BAR rows of the colormap from left (0 reads) to right (the
** scale).  Defaults 2 and 10. */
#define IMG_LEGEND_GAP 2u
#define IMG_LEGEND_BAR 10u

/* Preview options; img_png_opts_default() gives the defaults. */
typedef struct img_png_opts {
  int mode;                      /* img_png_mode; default IMG_PNG_SHADED */
  int heat_norm;                 /* img_heat_norm; default IMG_HEAT_P99 */
  int legend;                    /* heat mode: nonzero appends the legend
                                    rows below the image; default 0 */
} img_png_opts;

void img_png_opts_default(img_png_opts *o);

/* Background colour of the previews: misses (shaded mode) and pixels with
** no reads (heat mode).  Its blue exceeds its red, so it never equals a
** shaded grey. */
#define IMG_BG_R 18
#define IMG_BG_G 20
#define IMG_BG_B 30

/* Write an 8-bit RGB PNG preview of f (images.md section 5).  m may be NULL;
** it places the light (at the camera) and names the scene in a text chunk.
** o NULL means the defaults.  Nothing appears at path unless the whole file
** was written. */
img_status img_png_write(const char *path, const img_frame *f, const img_meta *m,
                         const img_png_opts *o, img_error *err);

/* The reads value that the heat map paints with the top colour: the
** nonzero reads' 99th percentile or maximum; 0 when every pixel has 0
** reads. */
uint32_t img_heat_scale(const img_frame *f, int heat_norm);

/* Colormap index 0..255 of a pixel with r reads under scale s (s > 0,
** r > 0): min(255, floor(256 r / s)).  Nondecreasing in r. */
static inline unsigned img_heat_index(uint32_t r, uint32_t s) {
  uint64_t i = (uint64_t)r * 256u / s;
  return i > 255u ? 255u : (unsigned)i;
}

/* Colour i (0..255) of the heat map's colormap (viridis, dark purple to
** yellow; perceived lightness rises with i, up to 8-bit rounding). */
void img_colormap(unsigned i, uint8_t rgb[3]);

#ifdef __cplusplus
}
#endif
#endif /* OCTRACE_IMG_H */
