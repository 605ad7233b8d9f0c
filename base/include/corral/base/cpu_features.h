// What the CPU running this process can execute, for the SIMD kernels'
// run-time choice between their scalar reference and SIMD forms (perception's
// and the PNG reader's). Asked once per process; false off x86-64 GCC/Clang
// builds.
#pragma once

namespace corral::internal {

#if defined(__x86_64__) && defined(__GNUC__)
inline bool HasSse41() {
  static const bool has = __builtin_cpu_supports("sse4.1");
  return has;
}

inline bool HasAvx2() {
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
}

// AVX-512 F, BW and VL: what the masked byte and word forms need.
inline bool HasAvx512() {
  static const bool has = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                          __builtin_cpu_supports("avx512vl");
  return has;
}
#else
inline bool HasSse41() { return false; }
inline bool HasAvx2() { return false; }
inline bool HasAvx512() { return false; }
#endif

}  // namespace corral::internal
