// One of a few values, drawn with a seeded attsim::Random: for tests that put each field of a
// message on either side of the bounds a check applies (listing a value twice weights it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <initializer_list>

#include "core/random.hpp"

namespace attsim_test {

class RandomPick {
 public:
  explicit RandomPick(std::uint64_t seed) : random_(seed) {}
  double operator()(std::initializer_list<double> values) {
    const auto n = static_cast<std::uint64_t>(values.size());
    return *(values.begin() + static_cast<std::ptrdiff_t>(random_.nextU64() % n));
  }
  attsim::Random& random() { return random_; }

 private:
  attsim::Random random_;
};

}  // namespace attsim_test
