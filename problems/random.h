// Seeded random numbers whose sequence is fixed by the seed alone.
//
// std::normal_distribution's algorithm is left to the standard library, so its numbers may change
// with the library's version; here the uniform source is std::mt19937_64 (whose sequence the
// standard fixes) and the normal transform is the Marsaglia polar method written out below, so the
// same seed gives the same numbers, and the same bytes in every output, on every platform.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace longhaul {

class NormalGenerator {
 public:
  explicit NormalGenerator(std::uint64_t seed) : engine_(seed) {}

  // A standard normal draw.
  double operator()() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, r2;
    do {
      u = 2.0 * Uniform() - 1.0;
      v = 2.0 * Uniform() - 1.0;
      r2 = u * u + v * v;
    } while (r2 >= 1.0 || r2 == 0.0);
    const double scale = std::sqrt(-2.0 * std::log(r2) / r2);
    spare_ = v * scale;
    has_spare_ = true;
    return u * scale;
  }

  // A normal draw with the given mean and standard deviation.
  double operator()(double mean, double deviation) { return mean + deviation * (*this)(); }

  // A uniform draw in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace longhaul
