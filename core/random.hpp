// Seeded random numbers whose sequence is the same on every platform and standard library.
// The engine is xoshiro256** (Blackman & Vigna) seeded through splitmix64; uniforms take the top
// 53 bits; normals use the Marsaglia polar method written here, because std::normal_distribution
// is implementation-defined and differs between libstdc++ and libc++.
#pragma once

#include <cstdint>
#include <string_view>

namespace attsim {

class Random {
 public:
  explicit Random(std::uint64_t seed);
  // One stream per (run seed, process or component name): one seed fixes a whole run.
  Random(std::uint64_t seed, std::string_view stream_name);

  std::uint64_t nextU64();
  double uniform();                       // [0, 1)
  double uniform(double low, double high);
  double normal() {  // N(0, 1); every second one is the pair's spare, returned here inline
    if (has_spare_) {
      has_spare_ = false;
      return spare_normal_;
    }
    return normalPair();
  }
  double normal(double mean, double sigma) { return mean + sigma * normal(); }
  bool bernoulli(double p) { return uniform() < p; }

 private:
  double normalPair();  // draws a pair: returns one, keeps the other as the spare
  std::uint64_t state_[4];
  double spare_normal_ = 0.0;
  bool has_spare_ = false;
};

// FNV-1a 64-bit hash of a name, used to derive per-stream seeds.
std::uint64_t hashName(std::string_view name);

}  // namespace attsim
