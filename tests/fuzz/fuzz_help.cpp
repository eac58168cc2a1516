// `--help` of every fuzzer (libFuzzer would take it for an unknown flag and start fuzzing): what
// the target fuzzes and how ctest runs it. Linked into each target by hinf_fuzzer().
#include <cstdio>
#include <cstdlib>
#include <cstring>

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) {
  for (int k = 1; k < *argc; ++k) {
    if (std::strcmp((*argv)[k], "--help") == 0 || std::strcmp((*argv)[k], "-h") == 0) {
      std::printf("usage: %s [libFuzzer flags] [corpus dirs or inputs]\n"
                  "A libFuzzer target of hinf-drive (tests/fuzz/CMakeLists.txt says what each one fuzzes); ctest\n"
                  "runs it as fuzz.<target> for HINF_FUZZ_SECONDS on its seed corpus tests/fuzz/corpus/<target>.\n"
                  "libFuzzer's own flags: -help=1. Exit status: 0 no crash found; non-zero: a crash, its input\n"
                  "saved with -artifact_prefix.\n",
                  (*argv)[0]);
      std::exit(0);
    }
  }
  return 0;
}
