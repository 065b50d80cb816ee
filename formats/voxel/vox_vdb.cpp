/*
** vox_vdb.cpp: the OpenVDB adapter behind vox_vdb.h.
**
** The only file of the module that knows OpenVDB.  It maps the brick set
** to and from a BoolGrid (one brick = one 8^3 leaf node, see vox_int.h) and
** the scene fields to and from grid metadata, following scene_vdb.md.  All
** policy (what is valid, hashing, atomic output) stays in C; exceptions
** never cross the C boundary: each entry point catches everything and
** returns VOX_E_VDB with the exception's message.
**
** Reading goes through a std::ifstream whose failbit and badbit throw.
** OpenVDB does not check its reads: past the end of a damaged file it goes
** on with whatever its variables held, and a corrupt child count then made
** it allocate node after node, 24 GB from a 10 KB file, until the kernel
** killed the process.  With the stream throwing, the first read past the
** end ends the decode.  io::File keeps its stream private, so StreamReader
** below does what io::File::readGrid(name) does, on our stream.
**
** OpenVDB also trusts the lengths inside a metadata table (file and grid
** metadata) and reads a typed value by its type's size whatever length
** the file declares, so one wrong length shifts everything after it and
** later lengths come from the wrong bytes: a 10 KB file once made it build
** strings of 1.7 GB (5 GB in all, 25 s).  StreamReader therefore walks
** every metadata table, and the grid's transform type name, just before
** OpenVDB reads them, as OpenVDB will read them, and refuses a length that
** runs past the grid's block offset (the file's end for the file
** metadata) or a typed value whose length is not its type's size.
**
** The tree itself OpenVDB decodes trusting the sizes inside it: a chunk
** whose stored length disagrees with the buffer OpenVDB made for it is
** read into that buffer anyway (io::unzipFromStream checks the length
** after the read, a heap overflow that fuzz_vdb found in the topology).
** So the grid carries grid_hash, an XXH64 of its bytes, and StreamReader
** hashes those bytes and compares before OpenVDB reads any of them: a
** damaged file (truncated, overwritten, bit-flipped) never reaches the
** decoder.  Only a file crafted with a matching hash still does
** (scene_vdb.md, section 8, "Trust").
**
** Writing goes to a std::ostringstream through a small io::Archive
** subclass, so that the file is written with grid offsets ("seekable", as
** io::File writes it) but to memory, then sealed: grid_hash, written as
** 16 '0's, gets the hash of the grid just written.  The C caller then
** replaces the random UUID of the header and hands the bytes to
** fmt_afile.
*/
#include "vox_vdb.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <ios>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <openvdb/openvdb.h>
#include <openvdb/io/Archive.h>
#include <openvdb/io/GridDescriptor.h>

#include <xxhash.h>

#include "fmt.h"
#include "vox_int.h"

namespace {

/* Compression of the written file.  Default zlib plus active-mask
** compression: both deterministic (Blosc is too, but adds a dependency on
** its thread setting); ACTIVE_MASK drops the inactive values, which carry
** no information in a BoolGrid.  COMPRESS_NONE makes files about 3 times
** larger and a little faster to read. */
const uint32_t VDB_COMPRESSION = openvdb::io::COMPRESS_ZIP | openvdb::io::COMPRESS_ACTIVE_MASK;

/* Relative tolerance when checking a read transform against root_size and
** root_origin.  Default 1e-9: far above the rounding of the transform's
** own arithmetic, far below anything a real disagreement would show. */
const double XFORM_TOL = 1e-9;

const char *const GRID_NAME = "voxels";
const int32_t SCENE_VERSION = 2;
/* The metadata key of the scene version (scene_vdb.md section 6). */
const char *const SCENE_VERSION_KEY = "octrace_scene_version";

/* The metadata key of the grid checksum (scene_vdb.md section 6): XXH64,
** seed 0, of the grid's bytes from its grid offset to its end offset
** (header, metadata, transform, topology, leaf buffers), with the 16 hex
** digits of its own value taken as '0's.  The writer stores 16 '0's, then
** seals the serialized file (seal_bytes); the reader checks it before
** OpenVDB reads the grid, whose tree decoder trusts the sizes inside. */
const char *const GRID_HASH_KEY = "grid_hash";

/* Bytes hashed per read when the reader checks the grid.  Default 1 MiB:
** large enough that the stream's overhead vanishes, small enough to stay
** in the cache. */
const size_t HASH_CHUNK = (size_t)1 << 20;

/* io::Archive writes seekable streams only for files; this exposes the
** protected stream writer. */
class MemArchive : public openvdb::io::Archive {
public:
  void writeTo(std::ostream &os, const openvdb::GridCPtrVec &grids) const {
    Archive::write(os, grids, /*seekable=*/true, openvdb::MetaMap());
  }
};

/* A file that breaks a rule StreamReader checks (VOX_E_FORMAT). */
struct FormatError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/* A well-formed OpenVDB file that is not a scene of this version
** (VOX_E_FORMAT, reported without "corrupt"). */
struct SceneError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string hex64(uint64_t h) {
  static const char *d = "0123456789abcdef";
  std::string s(16, '0');
  for (int i = 15; i >= 0; i--, h >>= 4) s[(size_t)i] = d[h & 15];
  return s;
}

int parse_hex64(const std::string &s, uint64_t *out) {
  if (s.size() != 16) return 0;
  uint64_t v = 0;
  for (char c : s) {
    int x = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
    if (x < 0) return 0;
    v = v << 4 | (uint64_t)x;
  }
  *out = v;
  return 1;
}

/* What StreamReader finds of a grid before OpenVDB reads it. */
struct GridInfo {
  uint64_t grid_pos = 0, block_pos = 0, end_pos = 0; /* its offsets */
  int has_version = 0;             /* octrace_scene_version, an int32 */
  int32_t version = 0;
  int64_t hash_at = -1;            /* file offset of grid_hash's 16 digits */
  std::string hash_hex;            /* their value */
};

/*
** Reads one grid as io::File::readGrid(name) does, on a stream the caller
** owns (see the file header):
**   1. the header, then the stream tagged with the file's format version,
**      library version and compression, as io::File::open tags its own;
**   2. the file metadata (checked, read, dropped) and every grid
**      descriptor (checked, read), skipping each grid (a file without
**      grid offsets, which no octrace writer makes, is refused: its grids
**      cannot be checked before OpenVDB reads them);
**   3. the first grid whose name is `name` (a null pointer when none): its
**      header (compression flags, metadata, transform type name) is
**      checked, its scene version must be SCENE_VERSION and its bytes must
**      hash to its grid_hash, and then OpenVDB reads it at its offset.  An
**      instance (a grid sharing another grid's tree) is refused; the
**      pre-check of vox_scene.c rejects such files already.
** locate() does steps 1 and 2 and reads the grid's header only, for the
** writer's seal.
*/
class StreamReader : public openvdb::io::Archive {
public:
  openvdb::GridBase::Ptr read(std::istream &is, const std::string &name) {
    const openvdb::io::GridDescriptor *gd = open(is, name);
    if (!gd) return nullptr;
    /* 3. */
    GridInfo gi;
    header(is, *gd, &gi);
    if (!gi.has_version)
      throw SceneError(std::string("metadata '") + SCENE_VERSION_KEY + "' missing or not int32");
    if (gi.version != SCENE_VERSION)
      throw SceneError("scene version " + std::to_string(gi.version) + " (this build reads " +
                        std::to_string(SCENE_VERSION) + "; voxelize the scene again)");
    uint64_t want = 0;
    if (gi.hash_at < 0 || !parse_hex64(gi.hash_hex, &want))
      throw SceneError("metadata 'grid_hash' missing or not 16 lowercase hex digits");
    const uint64_t got = hash_grid(is, gi);
    if (got != want)
      throw FormatError("the grid's bytes (" + std::to_string(gi.end_pos - gi.grid_pos) +
                        " at byte " + std::to_string(gi.grid_pos) + ") hash to " + hex64(got) +
                        ", not its grid_hash " + gi.hash_hex + ": the file is damaged");
    openvdb::GridBase::Ptr grid = openvdb::GridBase::createGrid(gd->gridType());
    gd->seekToGrid(is);
    readGrid(grid, *gd, is);
    return grid;
  }

  /* Steps 1 and 2 and the header of grid `name`: 0 when there is none. */
  int locate(std::istream &is, const std::string &name, GridInfo *gi) {
    const openvdb::io::GridDescriptor *gd = open(is, name);
    if (!gd) return 0;
    header(is, *gd, gi);
    return 1;
  }

private:
  openvdb::io::StreamMetadata::Ptr meta_;   /* tags the stream while reading */
  std::vector<openvdb::io::GridDescriptor> grids_;
  uint64_t size_ = 0;                       /* bytes in the file */

  /* Steps 1 and 2; the descriptor of the first grid named name, or null. */
  const openvdb::io::GridDescriptor *open(std::istream &is, const std::string &name) {
    /* 1. */
    is.seekg(0, std::ios_base::end);
    size_ = (uint64_t)is.tellg();
    is.seekg(0);
    readHeader(is);
    meta_.reset(new openvdb::io::StreamMetadata);
    meta_->setSeekable(inputHasGridOffsets());
    openvdb::io::setStreamMetadataPtr(is, meta_, /*transfer=*/false);
    setFormatVersion(is);
    setLibraryVersion(is);
    setDataCompression(is);
    /* 2. */
    const std::streampos meta = is.tellg();
    check_meta(is, size_, "file metadata", nullptr);
    is.seekg(meta);
    openvdb::MetaMap().readMeta(is);
    if (!inputHasGridOffsets()) throw FormatError("grids stored without offsets");
    const int32_t n = readGridCount(is);
    for (int32_t i = 0; i < n; i++) {
      openvdb::io::GridDescriptor gd;
      check_descriptor(is, size_);
      gd.read(is);
      gd.seekToEnd(is);
      grids_.push_back(gd);
    }
    for (const openvdb::io::GridDescriptor &gd : grids_)
      if (gd.gridName() == name) {
        if (gd.isInstance())
          OPENVDB_THROW(openvdb::IoError, "grid " << name << " is an instance of another grid");
        return &gd;
      }
    return nullptr;
  }

  /* The grid's offsets, and its header checked and searched (check_grid). */
  void header(std::istream &is, const openvdb::io::GridDescriptor &gd, GridInfo *gi) const {
    gi->grid_pos = (uint64_t)gd.getGridPos();
    gi->block_pos = (uint64_t)gd.getBlockPos();
    gi->end_pos = (uint64_t)gd.getEndPos();
    if (!(gi->grid_pos <= gi->block_pos && gi->block_pos <= gi->end_pos && gi->end_pos <= size_))
      throw FormatError("grid offsets " + std::to_string(gi->grid_pos) + ", " +
                        std::to_string(gi->block_pos) + ", " + std::to_string(gi->end_pos) +
                        " out of order or past byte " + std::to_string(size_));
    gd.seekToGrid(is);
    check_grid(is, gi->block_pos, gi);
  }

public:
  /* The grid hash: XXH64 of the bytes [grid_pos, end_pos), the 16 digits
  ** at hash_at read as '0's. */
  static uint64_t hash_grid(std::istream &is, const GridInfo &gi) {
    XXH64_state_t *st = XXH64_createState();
    if (!st) throw std::bad_alloc();
    struct Guard {
      XXH64_state_t *s;
      ~Guard() { XXH64_freeState(s); }
    } guard{st};
    XXH64_reset(st, 0);
    std::vector<char> buf(HASH_CHUNK);
    const uint64_t at = (uint64_t)gi.hash_at;
    is.seekg((std::streamoff)gi.grid_pos);
    for (uint64_t pos = gi.grid_pos; pos < gi.end_pos;) {
      if (pos == at) {
        XXH64_update(st, "0000000000000000", 16);
        is.seekg(16, std::ios_base::cur);
        pos += 16;
        continue;
      }
      const uint64_t stop = pos < at ? at : gi.end_pos;
      const size_t n = stop - pos < buf.size() ? (size_t)(stop - pos) : buf.size();
      is.read(buf.data(), (std::streamsize)n);
      XXH64_update(st, buf.data(), n);
      pos += n;
    }
    return XXH64_digest(st);
  }

private:
  static uint32_t u32(std::istream &is) {
    unsigned char b[4];
    is.read(reinterpret_cast<char *>(b), 4);
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
  }
  /* Fail unless n more bytes lie before offset end. */
  static void need(std::istream &is, uint64_t end, uint64_t n, const char *what) {
    const uint64_t pos = (uint64_t)is.tellg();
    if (pos > end || n > end - pos)
      throw FormatError(std::string(what) + ": " + std::to_string(n) + " bytes at byte " +
                        std::to_string(pos) + " run past byte " + std::to_string(end));
  }
  /* A uint32-length field: checked, then read into *out or skipped. */
  static void field(std::istream &is, uint64_t end, const char *what, std::string *out) {
    need(is, end, 4, what);
    const uint32_t len = u32(is);
    need(is, end, len, what);
    if (out) {
      out->assign(len, '\0');
      if (len) is.read(&(*out)[0], len);
    } else {
      is.seekg(len, std::ios_base::cur);
    }
  }
  /* Walk the metadata table at the stream's position as MetaMap::readMeta
  ** reads it (count; per entry name, type, uint32 length, value): every
  ** length before end, every registered type but string with the length
  ** of its value, every bool 0 or 1 (OpenVDB copies the byte as a bool,
  ** undefined behaviour for any other value).  With gi, the scene version
  ** and the grid hash (and where its digits lie) are kept when present
  ** with their types. */
  static void check_meta(std::istream &is, uint64_t end, const char *what, GridInfo *gi) {
    need(is, end, 4, what);
    const uint32_t n = u32(is);
    std::string key, type;
    for (uint32_t i = 0; i < n; i++) {
      field(is, end, what, &key);
      field(is, end, what, &type);
      need(is, end, 4, what);
      const uint32_t len = u32(is);
      need(is, end, len, what);
      if (type != "string" && openvdb::Metadata::isRegisteredType(type)) {
        const openvdb::Index32 want = openvdb::Metadata::createMetadata(type)->size();
        if (len != want)
          throw FormatError(std::string(what) + " '" + key.substr(0, 64) + "': " +
                            std::to_string(len) + " bytes for a " + type + " of " +
                            std::to_string(want));
      }
      if (type == "bool" && len == 1) {
        const int b = is.get();
        if (b > 1)
          throw FormatError(std::string(what) + " '" + key.substr(0, 64) + "': bool value " +
                            std::to_string(b));
        continue;
      }
      if (gi && key == SCENE_VERSION_KEY && type == "int32") {
        gi->has_version = 1;
        gi->version = (int32_t)u32(is);
        continue;
      }
      if (gi && key == GRID_HASH_KEY && type == "string" && len == 16) {
        gi->hash_at = (int64_t)is.tellg();
        gi->hash_hex.assign(16, '\0');
        is.read(&gi->hash_hex[0], 16);
        continue;
      }
      is.seekg(len, std::ios_base::cur);
    }
  }
  /* Check the grid descriptor at the stream's position as
  ** GridDescriptor::read reads it (the unique name, the type name and, from
  ** file format 223 on, the instance parent's name, each a uint32 length
  ** and its bytes; then three int64 offsets) against end, and go back:
  ** OpenVDB sizes each name's string from its length before it reads a
  ** byte of it (the VDB fuzz target found a 1.3 KB file that asked for
  ** 1.9 GB there). */
  void check_descriptor(std::istream &is, uint64_t end) const {
    const std::streampos start = is.tellg();
    field(is, end, "grid descriptor", nullptr);
    field(is, end, "grid descriptor", nullptr);
    if (fileVersion() >= openvdb::OPENVDB_FILE_VERSION_GRID_INSTANCING)
      field(is, end, "grid descriptor", nullptr);
    need(is, end, 24, "grid descriptor");
    is.seekg(start);
  }
  /* Check the grid header at the stream's position (Archive::readGrid's
  ** order: compression flags, metadata, transform) against end, and go
  ** back. */
  void check_grid(std::istream &is, uint64_t end, GridInfo *gi) const {
    const std::streampos start = is.tellg();
    if (fileVersion() >= openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION) {
      need(is, end, 4, "grid compression");
      is.seekg(4, std::ios_base::cur);
    }
    check_meta(is, end, "grid metadata", gi);
    if (fileVersion() >= openvdb::OPENVDB_FILE_VERSION_GRID_INSTANCING)
      field(is, end, "grid transform", nullptr);
    is.seekg(start);
  }
};

void init_once() {
  static bool done = [] {
    openvdb::initialize();
    return true;
  }();
  (void)done;
}

vox_status fail_exc(vox_error *err, const char *where, const char *msg) {
  return vox_fail(err, VOX_E_VDB, "%s: %s", where, msg);
}

/* Typed metadata lookup: 1 when present with type M. */
template <class M, class T>
int get_meta(const openvdb::GridBase &g, const char *key, T *out) {
  typename M::ConstPtr m = g.getMetadata<M>(key);
  if (!m) return 0;
  *out = m->value();
  return 1;
}

openvdb::Vec3d v3(const double *p) { return openvdb::Vec3d(p[0], p[1], p[2]); }

/* Store the grid hash of the serialized file `bytes` in its grid_hash
** value (scene_vdb.md section 6): find the grid and its offsets as the
** reader does, hash its bytes, write the 16 digits in place. */
vox_status seal_bytes(std::string &bytes, vox_error *err) {
  std::istringstream in(bytes, std::ios_base::in | std::ios_base::binary);
  in.exceptions(std::ios_base::failbit | std::ios_base::badbit);
  StreamReader r;
  GridInfo gi;
  if (!r.locate(in, GRID_NAME, &gi))
    return vox_fail(err, VOX_E_FORMAT, "no grid named '%s'", GRID_NAME);
  if (gi.hash_at < 0)
    return vox_fail(err, VOX_E_FORMAT, "grid '%s' has no 16-character '%s'", GRID_NAME,
                    GRID_HASH_KEY);
  bytes.replace((size_t)gi.hash_at, 16, hex64(StreamReader::hash_grid(in, gi)));
  return VOX_OK;
}

/*
** Encode:
**   1. one leaf per brick, bits permuted from Morton order to OpenVDB's
**      x-major leaf offset (x << 6 | y << 3 | z), leaves added in key order;
**   2. the transform (uniform scale h = size / N, translation to the centre
**      of voxel 0) and the metadata of scene_vdb.md section 6, grid_hash
**      as 16 '0's;
**   3. serialize to memory and seal (seal_bytes).
*/
vox_status encode(const vox_scene *s, unsigned char **buf, size_t *len,
                  vox_error *err) {
  const unsigned D = s->depth, lb = vox_brick_levels(D);
  auto grid = openvdb::BoolGrid::create(false);
  grid->setName(GRID_NAME);
  grid->setCreator(std::string("octrace voxelize ") + OCTRACE_VERSION);
  auto &tree = grid->tree();
  vox_tables_init();

  /* 1. */
  for (size_t i = 0; i < s->set.n; i++) {
    const vox_brick &b = s->set.b[i];
    uint32_t bx, by, bz;
    fmt_morton_decode(b.key, &bx, &by, &bz);
    openvdb::Coord origin((int32_t)(bx << lb), (int32_t)(by << lb), (int32_t)(bz << lb));
    /* A full brick (common in solid scenes) is a full leaf. */
    uint64_t all = ~0ull;
    for (unsigned w = 0; w < 8; w++) all &= b.m[w];
    const bool full = lb == 3 && all == ~0ull;
    auto *leaf = new openvdb::BoolTree::LeafNodeType(origin, full, full);
    if (!full)
      for (unsigned w = 0; w < 8; w++)
        for (uint64_t m = b.m[w]; m; m &= m - 1) {
          unsigned pos = vox_unlocal[w << 6 | (unsigned)__builtin_ctzll(m)];
          leaf->setValueOn((pos & 7) << 6 | (pos >> 3 & 7) << 3 | pos >> 6, true);
        }
    tree.addLeaf(leaf);
  }

  /* 2. */
  double n = std::ldexp(1.0, (int)D), h = s->size / n;
  auto xf = openvdb::math::Transform::createLinearTransform(h);
  xf->postTranslate(openvdb::Vec3d(s->origin[0] + 0.5 * h, s->origin[1] + 0.5 * h,
                                   s->origin[2] + 0.5 * h));
  grid->setTransform(xf);
  grid->insertMeta(SCENE_VERSION_KEY, openvdb::Int32Metadata(SCENE_VERSION));
  grid->insertMeta("octrace_version", openvdb::StringMetadata(OCTRACE_VERSION));
  grid->insertMeta("depth", openvdb::Int32Metadata((int32_t)D));
  grid->insertMeta("voxel_count", openvdb::Int64Metadata((int64_t)s->count));
  grid->insertMeta("voxel_hash", openvdb::StringMetadata(hex64(s->hash)));
  grid->insertMeta("root_origin", openvdb::Vec3DMetadata(v3(s->origin)));
  grid->insertMeta("root_size", openvdb::DoubleMetadata(s->size));
  grid->insertMeta("solid", openvdb::BoolMetadata(s->solid != 0));
  grid->insertMeta("triangles", openvdb::Int64Metadata((int64_t)s->triangles));
  grid->insertMeta("mesh_bbox_min", openvdb::Vec3DMetadata(v3(s->mesh_lo)));
  grid->insertMeta("mesh_bbox_max", openvdb::Vec3DMetadata(v3(s->mesh_hi)));
  grid->insertMeta("source", openvdb::StringMetadata(s->source));
  grid->insertMeta("source_file", openvdb::StringMetadata(s->source_file));
  grid->insertMeta(GRID_HASH_KEY, openvdb::StringMetadata(std::string(16, '0')));

  /* 3. */
  std::ostringstream os(std::ios_base::out | std::ios_base::binary);
  MemArchive a;
  a.setCompression(VDB_COMPRESSION);
  a.setGridStatsMetadataEnabled(true);
  openvdb::GridCPtrVec grids;
  grids.push_back(grid);
  a.writeTo(os, grids);
  if (!os) return vox_fail(err, VOX_E_VDB, "serializing the grid");
  std::string bytes = os.str();
  vox_status st = seal_bytes(bytes, err);
  if (st) return st;
  *buf = (unsigned char *)std::malloc(bytes.size() ? bytes.size() : 1);
  if (!*buf) return vox_fail(err, VOX_E_NOMEM, "file buffer");
  std::memcpy(*buf, bytes.data(), bytes.size());
  *len = bytes.size();
  return VOX_OK;
}

/*
** Decode:
**   1. read the file through a stream that throws on a failed read (see
**      the file header), find grid "voxels", require a BoolGrid;
**   2. read and type-check the metadata; depth in 1..21;
**   3. collect the active voxels (leaf by leaf, plus any active tiles),
**      each checked to lie in [0, 2^D)^3, into a brick table, then sort;
**   4. check the transform against root_origin and root_size.
*/
vox_status decode(const char *path, vox_scene *s, uint64_t *count, uint64_t *hash,
                  vox_error *err) {
  /* 1. */
  std::ifstream is(path, std::ios_base::in | std::ios_base::binary);
  if (!is) return vox_fail(err, VOX_E_VDB, "cannot open for reading");
  is.exceptions(std::ios_base::failbit | std::ios_base::badbit);
  StreamReader reader;
  openvdb::GridBase::Ptr base = reader.read(is, GRID_NAME);
  if (!base) return vox_fail(err, VOX_E_FORMAT, "no grid named '%s'", GRID_NAME);
  openvdb::BoolGrid::Ptr grid = openvdb::gridPtrCast<openvdb::BoolGrid>(base);
  if (!grid)
    return vox_fail(err, VOX_E_FORMAT, "grid '%s' has type %s, not BoolGrid", GRID_NAME,
                    base->type().c_str());

  /* 2. */
  int32_t depth = 0;
  int64_t cnt = 0, tris = 0;
  std::string hs, src, srcf;
  openvdb::Vec3d org, lo(0.0), hi(0.0);
  double size = 0;
  bool solid = false;
  /* The scene version and the tree hash were checked before the tree was
  ** read (StreamReader::read). */
  if (!get_meta<openvdb::Int32Metadata>(*grid, "depth", &depth))
    return vox_fail(err, VOX_E_FORMAT, "metadata 'depth' missing or not int32");
  if (depth < 1 || depth > VOX_MAX_DEPTH)
    return vox_fail(err, VOX_E_FORMAT, "depth %d outside 1..%d", (int)depth, VOX_MAX_DEPTH);
  if (!get_meta<openvdb::Int64Metadata>(*grid, "voxel_count", &cnt) || cnt < 0)
    return vox_fail(err, VOX_E_FORMAT, "metadata 'voxel_count' missing or not int64 >= 0");
  if (!get_meta<openvdb::StringMetadata>(*grid, "voxel_hash", &hs) || !parse_hex64(hs, hash))
    return vox_fail(err, VOX_E_FORMAT,
                    "metadata 'voxel_hash' missing or not 16 lowercase hex digits");
  if (!get_meta<openvdb::Vec3DMetadata>(*grid, "root_origin", &org) ||
      !std::isfinite(org[0]) || !std::isfinite(org[1]) || !std::isfinite(org[2]))
    return vox_fail(err, VOX_E_FORMAT, "metadata 'root_origin' missing or not a finite vec3d");
  if (!get_meta<openvdb::DoubleMetadata>(*grid, "root_size", &size) ||
      !std::isfinite(size) || !(size > 0))
    return vox_fail(err, VOX_E_FORMAT, "metadata 'root_size' missing or not a double > 0");
  get_meta<openvdb::BoolMetadata>(*grid, "solid", &solid);
  get_meta<openvdb::Int64Metadata>(*grid, "triangles", &tris);
  get_meta<openvdb::Vec3DMetadata>(*grid, "mesh_bbox_min", &lo);
  get_meta<openvdb::Vec3DMetadata>(*grid, "mesh_bbox_max", &hi);
  get_meta<openvdb::StringMetadata>(*grid, "source", &src);
  get_meta<openvdb::StringMetadata>(*grid, "source_file", &srcf);
  *count = (uint64_t)cnt;

  /* 3. */
  const unsigned D = (unsigned)depth, lb = vox_brick_levels(D);
  const int64_t N = (int64_t)1 << D;
  vox_btab tab;
  if (vox_btab_init(&tab, D)) return vox_fail(err, VOX_E_NOMEM, "brick table");
  struct Guard {
    vox_btab *t;
    ~Guard() { vox_btab_free(t); }
  } guard{&tab};
  const auto &tree = grid->tree();
  for (auto it = tree.cbeginLeaf(); it; ++it) {
    const openvdb::Coord o = it->origin();
    const auto &mask = it->getValueMask();
    if (mask.isOff()) continue;
    if (o.x() < 0 || o.y() < 0 || o.z() < 0 || o.x() >= N || o.y() >= N || o.z() >= N)
      return vox_fail(err, VOX_E_FORMAT, "active voxel near (%d, %d, %d) outside [0, %lld)^3",
                      o.x(), o.y(), o.z(), (long long)N);
    if (lb == 3) {                  /* the leaf is one brick, word by word */
      const uint64_t key = fmt_morton_encode((uint32_t)o.x() >> 3, (uint32_t)o.y() >> 3,
                                             (uint32_t)o.z() >> 3, D - 3);
      vox_brick *b = vox_btab_get(&tab, key);
      if (!b) return vox_fail(err, VOX_E_NOMEM, "brick table");
      uint64_t w[8];
      for (unsigned k = 0; k < 8; k++) w[k] = mask.template getWord<openvdb::Index64>(k);
      vox_brick_or_xyz(b->m, w);
      continue;
    }
    for (auto v = mask.beginOn(); v; ++v) {   /* depth < 3: voxel by voxel */
      unsigned off = v.pos();
      unsigned x = off >> 6, y = off >> 3 & 7, z = off & 7;
      if (x >= N || y >= N || z >= N)
        return vox_fail(err, VOX_E_FORMAT, "active voxel (%u, %u, %u) outside [0, %lld)^3",
                        x, y, z, (long long)N);
      if (vox_btab_set(&tab, x, y, z)) return vox_fail(err, VOX_E_NOMEM, "brick table");
    }
  }
  if (tree.activeTileCount() > 0) {
    auto it = tree.cbeginValueOn();
    it.setMaxDepth(it.getLeafDepth() - 1);
    for (; it; ++it) {
      if (!it.isTileValue()) continue;
      openvdb::CoordBBox bb;
      it.getBoundingBox(bb);
      const openvdb::Coord a = bb.min(), z = bb.max();
      if (a.x() < 0 || a.y() < 0 || a.z() < 0 || z.x() >= N || z.y() >= N || z.z() >= N)
        return vox_fail(err, VOX_E_FORMAT, "active tile at (%d, %d, %d) outside [0, %lld)^3",
                        a.x(), a.y(), a.z(), (long long)N);
      for (int32_t i = a.x(); i <= z.x(); i++)
        for (int32_t j = a.y(); j <= z.y(); j++)
          for (int32_t k = a.z(); k <= z.z(); k++)
            if (vox_btab_set(&tab, (uint32_t)i, (uint32_t)j, (uint32_t)k))
              return vox_fail(err, VOX_E_NOMEM, "brick table");
    }
  }
  vox_btab *tp = &tab;
  if (vox_bset_from_tabs(&tp, 1, D, &s->set)) return vox_fail(err, VOX_E_NOMEM, "voxel set");

  /* 4. */
  const openvdb::math::Transform &xf = grid->transform();
  const double h = size / (double)N;
  const openvdb::Vec3d vs = xf.voxelSize();
  const openvdb::Vec3d w0 = xf.indexToWorld(openvdb::Vec3d(-0.5, -0.5, -0.5));
  bool ok = xf.isLinear();
  for (int d = 0; d < 3 && ok; d++)
    ok = std::fabs(vs[d] - h) <= XFORM_TOL * h &&
         std::fabs(w0[d] - org[d]) <= XFORM_TOL * size;
  if (!ok) {
    vox_bset_clear(&s->set);
    return vox_fail(err, VOX_E_FORMAT,
                    "transform disagrees with root_origin and root_size");
  }

  s->depth = D;
  s->set.depth = D;
  s->solid = solid ? 1 : 0;
  s->size = size;
  s->triangles = tris > 0 ? (uint64_t)tris : 0;
  for (int d = 0; d < 3; d++) {
    s->origin[d] = org[d];
    s->mesh_lo[d] = lo[d];
    s->mesh_hi[d] = hi[d];
  }
  char *a = vox_strdup(src.c_str()), *b = vox_strdup(srcf.c_str());
  if (!a || !b) {
    std::free(a);
    std::free(b);
    vox_bset_clear(&s->set);
    return vox_fail(err, VOX_E_NOMEM, "source strings");
  }
  std::free(s->source);
  std::free(s->source_file);
  s->source = a;
  s->source_file = b;
  return VOX_OK;
}

} // namespace

extern "C" vox_status vox_vdb_encode(const vox_scene *s, unsigned char **buf,
                                     size_t *len, vox_error *err) {
  *buf = NULL;
  *len = 0;
  try {
    init_once();
    return encode(s, buf, len, err);
  } catch (const std::bad_alloc &) {
    return vox_fail(err, VOX_E_NOMEM, "writing the grid");
  } catch (const std::exception &e) {
    return fail_exc(err, "writing the grid", e.what());
  } catch (...) {
    return fail_exc(err, "writing the grid", "unknown exception");
  }
}

extern "C" vox_status vox_vdb_seal(unsigned char *buf, size_t len, vox_error *err) {
  try {
    init_once();
    std::string bytes(reinterpret_cast<const char *>(buf), len);
    vox_status st = seal_bytes(bytes, err);
    if (!st) std::memcpy(buf, bytes.data(), len);
    return st;
  } catch (const std::bad_alloc &) {
    return vox_fail(err, VOX_E_NOMEM, "sealing the file");
  } catch (const FormatError &e) {
    return vox_fail(err, VOX_E_FORMAT, "corrupt OpenVDB file: %s", e.what());
  } catch (const std::exception &e) {
    return fail_exc(err, "sealing", e.what());
  } catch (...) {
    return fail_exc(err, "sealing", "unknown exception");
  }
}

extern "C" vox_status vox_vdb_decode(const char *path, vox_scene *s, uint64_t *count,
                                     uint64_t *hash, vox_error *err) {
  try {
    init_once();
    return decode(path, s, count, hash, err);
  } catch (const std::bad_alloc &) {
    vox_bset_clear(&s->set);
    return vox_fail(err, VOX_E_NOMEM, "reading the grid (or a corrupt size field)");
  } catch (const std::ios_base::failure &) {
    vox_bset_clear(&s->set);
    return vox_fail(err, VOX_E_FORMAT, "corrupt grid: OpenVDB read past the end of the file");
  } catch (const FormatError &e) {
    vox_bset_clear(&s->set);
    return vox_fail(err, VOX_E_FORMAT, "corrupt OpenVDB file: %s", e.what());
  } catch (const SceneError &e) {
    vox_bset_clear(&s->set);
    return vox_fail(err, VOX_E_FORMAT, "%s", e.what());
  } catch (const std::exception &e) {
    vox_bset_clear(&s->set);
    return fail_exc(err, "reading", e.what());
  } catch (...) {
    vox_bset_clear(&s->set);
    return fail_exc(err, "reading", "unknown exception");
  }
}
