#include "core/common/exact_quotient.h"

#include <cstdint>
#include <random>

#include "gtest/gtest.h"

namespace discern {
namespace {

// The multiply equals the integer division across the stated range (sampled):
// small and large divisors (image widths, cell sides, up to 2^31 - 1), every
// value below 5000, values around the largest multiples, and random values.
TEST(ExactQuotient, EqualsIntegerDivisionAtTheEdgesAndAtRandom) {
  constexpr int kMax = 2147483647;
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> any_value(0, kMax);
  for (int d : {1, 2, 3, 7, 20, 40, 320, 640, 641, 1280, 65535, 65536, 1000003,
                kMax / 2, kMax - 1, kMax}) {
    const ExactQuotient q(d);
    for (int64_t v = 0; v < 5000; ++v)
      ASSERT_EQ(q(static_cast<int>(v)), v / d) << v << " / " << d;
    // Around multiples of d: the quotient changes exactly there.
    for (int64_t m = static_cast<int64_t>(kMax) / d; m > 0 && m > kMax / d - 3;
         --m) {
      for (int64_t v = m * d - 2; v <= m * d + 2; ++v) {
        if (v < 0 || v > kMax) continue;
        ASSERT_EQ(q(static_cast<int>(v)), v / d) << v << " / " << d;
      }
    }
    ASSERT_EQ(q(kMax), kMax / d);
    for (int i = 0; i < 20000; ++i) {
      const int v = any_value(rng);
      ASSERT_EQ(q(v), v / d) << v << " / " << d;
    }
  }
}

}  // namespace
}  // namespace discern
