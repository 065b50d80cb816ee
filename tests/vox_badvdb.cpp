/*
** vox_badvdb.cpp: see vox_badvdb.h.  Test code only.
*/
#include "vox_badvdb.h"

#include <cstdio>
#include <string>
#include <vector>

#include <openvdb/openvdb.h>

#include "vox_vdb.h"

namespace {
std::string hex(uint64_t h) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", (unsigned long long)h);
  return b;
}

/* Write grids to path with OpenVDB's own writer, then seal the file (its
** grid_hash, when the 'voxels' grid has one, hashes the grid as OpenVDB
** wrote it), so that each crafted file breaks only the rule it is made
** to. */
int write_sealed(const char *path, openvdb::GridPtrVec &v) {
  {
    openvdb::io::File o(path);
    o.write(v);
    o.close();
  }
  std::FILE *f = std::fopen(path, "rb");
  if (!f) return -1;
  std::vector<unsigned char> b;
  unsigned char chunk[65536];
  for (size_t n; (n = std::fread(chunk, 1, sizeof chunk, f)) > 0;)
    b.insert(b.end(), chunk, chunk + n);
  std::fclose(f);
  vox_error e;
  if (vox_vdb_seal(b.data(), b.size(), &e) != VOX_OK) return 0; /* nothing to seal */
  f = std::fopen(path, "wb");
  if (!f) return -1;
  const int ok = std::fwrite(b.data(), 1, b.size(), f) == b.size();
  return std::fclose(f) == 0 && ok ? 0 : -1;
}
} // namespace

extern "C" int vbad_rewrite(const char *src, const char *dst, int defect) {
  try {
    openvdb::initialize();
    openvdb::io::File in(src);
    in.open(false);
    openvdb::GridBase::Ptr g = in.readGrid("voxels");
    in.close();
    openvdb::BoolGrid::Ptr b = openvdb::gridPtrCast<openvdb::BoolGrid>(g);
    if (!b) return -1;
    int32_t depth = b->metaValue<int32_t>("depth");
    int64_t count = b->metaValue<int64_t>("voxel_count");
    openvdb::GridBase::Ptr out = b;
    switch (defect) {
    case VBAD_RENAME_GRID: b->setName("other"); break;
    case VBAD_FLOAT_GRID: {
      auto f = openvdb::FloatGrid::create(0.0f);
      f->setName("voxels");
      for (auto it = b->beginMeta(); it != b->endMeta(); ++it) f->insertMeta(it->first, *it->second);
      f->tree().setValueOn(openvdb::Coord(1, 1, 1), 1.0f);
      out = f;
      break;
    }
    case VBAD_NO_DEPTH: b->removeMeta("depth"); break;
    case VBAD_DEPTH_STRING: b->removeMeta("depth"); b->insertMeta("depth", openvdb::StringMetadata("10")); break;
    case VBAD_DEPTH_0: b->insertMeta("depth", openvdb::Int32Metadata(0)); break;
    case VBAD_DEPTH_22: b->insertMeta("depth", openvdb::Int32Metadata(22)); break;
    case VBAD_VERSION_1: b->insertMeta("octrace_scene_version", openvdb::Int32Metadata(1)); break;
    case VBAD_VERSION_3: b->insertMeta("octrace_scene_version", openvdb::Int32Metadata(3)); break;
    case VBAD_NO_GRID_HASH: b->removeMeta("grid_hash"); break;
    case VBAD_NO_HASH: b->removeMeta("voxel_hash"); break;
    case VBAD_HASH_FORMAT: b->insertMeta("voxel_hash", openvdb::StringMetadata("0x12345678")); break;
    case VBAD_HASH_VALUE: {
      std::string h = b->metaValue<std::string>("voxel_hash");
      h[15] = h[15] == '0' ? '1' : '0';
      b->insertMeta("voxel_hash", openvdb::StringMetadata(h));
      break;
    }
    case VBAD_EXTRA_VOXEL:
    case VBAD_EXTRA_COUNTED: {
      /* The first inactive voxel of the cube's outer layer. */
      openvdb::Coord c(0, 0, 0);
      if (b->tree().isValueOn(c)) return -1;
      b->tree().setValueOn(c, true);
      if (defect == VBAD_EXTRA_COUNTED)
        b->insertMeta("voxel_count", openvdb::Int64Metadata(count + 1));
      break;
    }
    case VBAD_OUTSIDE_HIGH: b->tree().setValueOn(openvdb::Coord(1 << depth, 0, 0), true); break;
    case VBAD_OUTSIDE_NEG: b->tree().setValueOn(openvdb::Coord(-1, 0, 0), true); break;
    case VBAD_XFORM: b->transform().preScale(2.0); break;
    case VBAD_NO_SIZE: b->removeMeta("root_size"); break;
    default: return -1;
    }
    openvdb::GridPtrVec v;
    v.push_back(out);
    return write_sealed(dst, v);
  } catch (...) {
    return -1;
  }
}

extern "C" int vbad_write_tile(const char *dst, unsigned d, uint64_t count, uint64_t hash) {
  try {
    openvdb::initialize();
    auto g = openvdb::BoolGrid::create(false);
    g->setName("voxels");
    g->tree().fill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(127)), true, true);
    if (g->tree().activeTileCount() == 0) return -1;
    double size = 1.0, h = size / (double)(1u << d);
    auto xf = openvdb::math::Transform::createLinearTransform(h);
    xf->postTranslate(openvdb::Vec3d(0.5 * h));
    g->setTransform(xf);
    g->insertMeta("octrace_scene_version", openvdb::Int32Metadata(2));
    g->insertMeta("depth", openvdb::Int32Metadata((int32_t)d));
    g->insertMeta("voxel_count", openvdb::Int64Metadata((int64_t)count));
    g->insertMeta("voxel_hash", openvdb::StringMetadata(hex(hash)));
    g->insertMeta("root_origin", openvdb::Vec3DMetadata(openvdb::Vec3d(0.0)));
    g->insertMeta("root_size", openvdb::DoubleMetadata(size));
    g->insertMeta("grid_hash", openvdb::StringMetadata(std::string(16, '0')));
    openvdb::GridPtrVec v;
    v.push_back(g);
    return write_sealed(dst, v);
  } catch (...) {
    return -1;
  }
}
