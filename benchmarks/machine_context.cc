// Linked into every benchmark executable: the machine a table comes from, in Google Benchmark's
// context (the header of the console output and the "context" object of --benchmark_format=json),
// so that figures from different CPUs are never compared unknowingly:
//   cpu_model       /proc/cpuinfo's "model name"
//   cpu_simd        which of AVX-512F, AVX2 and FMA the CPU has
//   build_isa       what the project's code was compiled for (-march; baseline x86-64 = SSE2)
//   clones_isa      the clone that the run-time dispatch (the Monte Carlo's x86-64-v4 |
//                   avx2 (+ fma since issue 15's session 5) | baseline, the fast integrator's
//                   target_clones avx512f | avx2 | default) picks on this CPU: the highest level
//                   supported (bench_uncertainty adds monte_carlo_isa, the Monte Carlo's own
//                   dispatcher's answer)
#include <benchmark/benchmark.h>

#include <fstream>
#include <string>

namespace {

std::string CpuModel() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpuinfo, line)) {
    if (line.rfind("model name", 0) == 0) {
      const std::size_t colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(' ', colon + 1));
    }
  }
  return "unknown";
}

std::string CpuSimd() {
  __builtin_cpu_init();
  std::string simd;
  if (__builtin_cpu_supports("avx512f")) simd += "avx512f ";
  if (__builtin_cpu_supports("avx2")) simd += "avx2 ";
  if (__builtin_cpu_supports("fma")) simd += "fma ";
  return simd.empty() ? "sse2 only" : simd.substr(0, simd.size() - 1);
}

constexpr const char* BuildIsa() {
#if defined(__AVX512F__)
  return "avx512f (-march)";
#elif defined(__AVX2__)
  return "avx2 (-march)";
#elif defined(__SSE4_2__)
  return "sse4.2 (-march)";
#else
  return "x86-64 baseline (sse2)";
#endif
}

std::string ClonesIsa() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("x86-64-v4")) return "x86-64-v4 (avx512)";
  if (__builtin_cpu_supports("avx512f")) return "monte carlo: avx2, fast integrator: avx512f";
  if (__builtin_cpu_supports("avx2")) return "avx2";
  return "default (sse2)";
}

const bool kRegistered = [] {
  benchmark::AddCustomContext("cpu_model", CpuModel());
  benchmark::AddCustomContext("cpu_simd", CpuSimd());
  benchmark::AddCustomContext("build_isa", BuildIsa());
  benchmark::AddCustomContext("clones_isa", ClonesIsa());
  return true;
}();

}  // namespace
