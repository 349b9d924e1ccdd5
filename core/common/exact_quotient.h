// File: core/common/exact_quotient.h
//
// v / d for 0 <= v < 2^31 and a fixed divisor 1 <= d < 2^31 by one multiply
// with a double inverse instead of an integer division (which costs tens of
// cycles; the hot per-pixel loops take the row of a pixel index, or the cell
// of a coordinate, millions of times a frame). Exact: (v + 0.5) / d is at
// least 0.5 / d from an integer, while (v + 0.5) * (1.0 / d) in double is
// within a relative 2^-52 of it, i.e. within 2^-21 / d for quotients below
// 2^31 / d, so its truncation is v / d.
//
//   const ExactQuotient row_of(width);
//   const int y = row_of(pixel), x = pixel - y * width;

#ifndef DISCERN_CORE_COMMON_EXACT_QUOTIENT_H_
#define DISCERN_CORE_COMMON_EXACT_QUOTIENT_H_

#include <cassert>

namespace discern {

class ExactQuotient {
 public:
  // d in [1, 2^31) (asserted in debug builds).
  explicit ExactQuotient(int d) : inverse_(1.0 / d) { assert(d >= 1); }
  // v / d for v in [0, 2^31); a negative v does not give v / d (-d gives 0).
  int operator()(int v) const { return static_cast<int>((v + 0.5) * inverse_); }

 private:
  double inverse_;
};

}  // namespace discern

#endif  // DISCERN_CORE_COMMON_EXACT_QUOTIENT_H_
