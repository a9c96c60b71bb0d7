#include "core/random.hpp"

#include <gtest/gtest.h>

namespace attsim {
namespace {

TEST(Random, SameSeedSameSequence) {
  Random a(42), b(42);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.nextU64(), b.nextU64());
}

}  // namespace
}  // namespace attsim
