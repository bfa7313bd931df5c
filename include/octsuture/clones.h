// OCTSUTURE_CLONES: a per-sample kernel compiled for AVX2 and for the
// baseline, the one to run picked at load time by the CPU (GCC's function
// multi-versioning). The same operations in either, with no contraction
// (ISO C++), so the same results on every CPU.
#pragma once

#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
#define OCTSUTURE_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define OCTSUTURE_CLONES
#endif
