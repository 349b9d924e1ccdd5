#include "core/eval/internal/munkres.h"

#include <algorithm>
#include <numeric>
#include <random>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace discern::eval_internal {
namespace {

using ::testing::ElementsAre;
using ::testing::Pair;

using Matrix = std::vector<std::vector<double>>;

double Cost(const Matrix& c, const std::vector<std::pair<int, int>>& pairs) {
  double sum = 0.0;
  for (const auto& [i, j] : pairs) sum += c[i][j];
  return sum;
}

// The cheapest assignment of min(rows, cols) pairs, by trying every one.
double BruteForceMinimum(const Matrix& c) {
  const int rows = static_cast<int>(c.size());
  const int cols = static_cast<int>(c[0].size());
  const int n = std::max(rows, cols);
  std::vector<int> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  double best = 1e300;
  do {
    double sum = 0.0;
    for (int i = 0; i < rows; ++i) {
      if (perm[i] < cols) sum += c[i][perm[i]];
    }
    best = std::min(best, sum);
  } while (std::next_permutation(perm.begin(), perm.end()));
  return best;
}

// Maximising F = {{0.9, 0.8, 0}, {0.8, 0, 0}, {0, 0, 0.5}} as a cost of
// 0.9 - F: taking the best pair first (0.9) leaves the second row nothing;
// the optimum pairs (0, 1) and (1, 0) (1.6 instead of 0.9).
TEST(MinCostAssignment, FindsTheOptimumWhereGreedyFails) {
  const Matrix f = {{0.9, 0.8, 0.0}, {0.8, 0.0, 0.0}, {0.0, 0.0, 0.5}};
  Matrix cost = f;
  for (auto& row : cost) {
    for (double& v : row) v = 0.9 - v;
  }
  EXPECT_THAT(MinCostAssignment(cost),
              ElementsAre(Pair(0, 1), Pair(1, 0), Pair(2, 2)));
}

// Rectangular matrices get min(rows, cols) pairs: every row of a tall one
// cannot be served.
TEST(MinCostAssignment, AssignsTheSmallerSide) {
  EXPECT_THAT(MinCostAssignment({{3, 1, 2}}), ElementsAre(Pair(0, 1)));
  EXPECT_THAT(MinCostAssignment({{3}, {1}, {2}}), ElementsAre(Pair(1, 0)));
  EXPECT_TRUE(MinCostAssignment({}).empty());
}

// Among equally cheap assignments the reference module's scan order decides:
// all-zero rows star their first free zero, and step 4 primes the last
// uncovered zero of the first row that has one. Worked through by hand for
// {{0, 0, 0}, {0, 1, 1}, {0, 1, 1}} (cost 1 has several optima).
TEST(MinCostAssignment, BreaksTiesInTheReferenceOrder) {
  EXPECT_THAT(MinCostAssignment({{0, 0}, {0, 0}}),
              ElementsAre(Pair(0, 0), Pair(1, 1)));
  EXPECT_THAT(MinCostAssignment({{0, 0, 0}, {0, 1, 1}, {0, 1, 1}}),
              ElementsAre(Pair(0, 1), Pair(1, 0), Pair(2, 2)));
}

// Random matrices of every shape up to 6x6, with ties (costs on a coarse
// grid): always a minimum-cost assignment of the smaller side.
TEST(MinCostAssignment, MatchesBruteForceOnRandomMatrices) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> value(0, 6);
  for (int rows = 1; rows <= 6; ++rows) {
    for (int cols = 1; cols <= 6; ++cols) {
      for (int trial = 0; trial < 20; ++trial) {
        Matrix c(rows, std::vector<double>(cols));
        for (auto& row : c) {
          for (double& v : row) v = value(rng) / 6.0;
        }
        const std::vector<std::pair<int, int>> pairs = MinCostAssignment(c);
        ASSERT_EQ(pairs.size(), static_cast<size_t>(std::min(rows, cols)));
        std::vector<bool> row_used(rows, false), col_used(cols, false);
        for (const auto& [i, j] : pairs) {
          ASSERT_FALSE(row_used[i] || col_used[j]);
          row_used[i] = col_used[j] = true;
        }
        EXPECT_NEAR(Cost(c, pairs), BruteForceMinimum(c), 1e-9)
            << rows << "x" << cols << " trial " << trial;
      }
    }
  }
}

}  // namespace
}  // namespace discern::eval_internal
