// Compiled into every program of the sanitizer tree (ESSGRAPH_SANITIZE, see the top-level CMakeLists.txt):
// the tests, the essgraph tool and the fuzz harnesses run with the same settings under ctest, under
// scripts/fuzz.sh, as a test's subprocess or by hand. UBSan is already fatal (-fno-sanitize-recover=all);
// ASan's defaults are kept, LeakSanitizer included.

/// UBSan: the stack of a report, not only its line.
extern "C" const char* __ubsan_default_options() { return "print_stacktrace=1"; }

/// LeakSanitizer: the suppressions below are not listed at every leak check (libFuzzer checks after any
/// input that allocated more than it freed).
extern "C" const char* __lsan_default_options() { return "print_suppressions=0"; }

/// LeakSanitizer: known leaks that are not essgraph's.
/// - OpenMesh's stream multiplexer: mostream::connect allocates a target that disconnect never frees
///   (OpenMesh 9.0, Core/System/mostream.hh). ReadMeshFile (core/src/data/mesh_io.cpp) routes OpenMesh's
///   error stream into its own message for the duration of a PLY read, which leaks 16-64 bytes per read.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:OpenMesh::multiplex_streambuf\n"
         "leak:libOpenMeshCore.so\n";
}
