/*
** lsan_openvdb.c: a LeakSanitizer suppression for one leak inside OpenVDB.
**
** RootNode::readTopology (openvdb/tree/RootNode.h, OpenVDB 10.0) allocates
** each child of the root with new and inserts it into the root's table only
** after the child's own readTopology returns.  When that throws on a
** damaged file (a read past the end, "Expected to read a 4096-byte chunk"),
** the child and everything below it are lost: about 270 KB per failed read.
** The scene reader (formats/voxel/vox_vdb.cpp) catches the exception but
** cannot reach the pointer.  Reproducers: tests/fuzz/corpus/vdb/
** octa-d2.flip-zip.vdb and fix-root-child-count.vdb.
**
** Programs that read damaged scene files on purpose (test_vox, fuzz_vdb and
** fuzz_vdb_replay) link this file.  LeakSanitizer calls
** __lsan_default_suppressions() at start-up; without it the function is
** never called.  The pattern names that one function: every frame of the
** leaked allocations' stacks lies below it.
*/
const char *__lsan_default_suppressions(void);

const char *__lsan_default_suppressions(void) {
  return "leak:openvdb::*::tree::RootNode<*>::readTopology\n";
}
