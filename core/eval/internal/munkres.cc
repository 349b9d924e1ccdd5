#include "core/eval/internal/munkres.h"

#include <algorithm>
#include <cstdint>
#include <limits>

namespace discern::eval_internal {
namespace {

// The Munkres steps on an n x n matrix. Marks: 0 none, 1 star, 2 prime. The
// scan orders (row-major; within a row, the last uncovered zero of the first
// row that has one) are those of the reference module, because they decide
// which of several optimal assignments comes out.
class Solver {
 public:
  explicit Solver(std::vector<std::vector<double>> c)
      : c_(std::move(c)),
        n_(static_cast<int>(c_.size())),
        mark_(n_, std::vector<uint8_t>(n_, 0)),
        row_covered_(n_, false),
        col_covered_(n_, false) {}

  // Runs to completion; mark_ then holds n stars, one per row and column.
  void Run() {
    ReduceRows();
    StarGreedily();
    while (!CoverStarredColumns()) {
      int row = -1;
      int col = -1;
      while (!PrimeZeros(row, col)) AdjustByUncoveredMinimum();
      Augment(row, col);
    }
  }

  bool starred(int i, int j) const { return mark_[i][j] == 1; }

 private:
  // Step 1: subtract each row's minimum from the row.
  void ReduceRows() {
    for (std::vector<double>& row : c_) {
      const double m = *std::min_element(row.begin(), row.end());
      for (double& v : row) v -= m;
    }
  }

  // Step 2: star every zero with no starred zero in its row or column.
  void StarGreedily() {
    for (int i = 0; i < n_; ++i) {
      for (int j = 0; j < n_; ++j) {
        if (c_[i][j] == 0 && !row_covered_[i] && !col_covered_[j]) {
          mark_[i][j] = 1;
          row_covered_[i] = true;
          col_covered_[j] = true;
        }
      }
    }
    ClearCovers();
  }

  // Step 3: cover the columns holding a star; true when all n are covered.
  bool CoverStarredColumns() {
    int count = 0;
    for (int i = 0; i < n_; ++i) {
      for (int j = 0; j < n_; ++j) {
        if (mark_[i][j] == 1) {
          col_covered_[j] = true;
          ++count;
        }
      }
    }
    return count >= n_;
  }

  // Step 4: prime uncovered zeros; a primed zero whose row holds a star covers
  // that row and uncovers the star's column. Returns true with (row, col) of a
  // primed zero whose row has no star (go to step 5), false when no uncovered
  // zero is left (go to step 6).
  bool PrimeZeros(int& row, int& col) {
    while (true) {
      FindUncoveredZero(row, col);
      if (row < 0) return false;
      mark_[row][col] = 2;
      const int star_col = FindInRow(row, 1);
      if (star_col < 0) return true;
      row_covered_[row] = true;
      col_covered_[star_col] = false;
    }
  }

  // Step 5: from the primed zero (row, col), alternate star in its column and
  // prime in the star's row; flip stars and primes along the path, then clear
  // covers and primes.
  void Augment(int row, int col) {
    std::vector<std::pair<int, int>> path{{row, col}};
    while (true) {
      const int star_row = FindInColumn(path.back().second, 1);
      if (star_row < 0) break;
      path.emplace_back(star_row, path.back().second);
      path.emplace_back(star_row, FindInRow(star_row, 2));
    }
    for (const auto& [i, j] : path) mark_[i][j] = mark_[i][j] == 1 ? 0 : 1;
    ClearCovers();
    for (std::vector<uint8_t>& r : mark_) {
      for (uint8_t& m : r) {
        if (m == 2) m = 0;
      }
    }
  }

  // Step 6: add the smallest uncovered value to the covered rows and subtract
  // it from the uncovered columns (two separate updates, as the reference
  // does them, so that the rounding is the same).
  void AdjustByUncoveredMinimum() {
    double m = std::numeric_limits<double>::max();
    for (int i = 0; i < n_; ++i) {
      for (int j = 0; j < n_; ++j) {
        if (!row_covered_[i] && !col_covered_[j] && m > c_[i][j]) m = c_[i][j];
      }
    }
    for (int i = 0; i < n_; ++i) {
      for (int j = 0; j < n_; ++j) {
        if (row_covered_[i]) c_[i][j] += m;
        if (!col_covered_[j]) c_[i][j] -= m;
      }
    }
  }

  // The first row with an uncovered zero, and in it the last such column;
  // (-1, -1) when there is none.
  void FindUncoveredZero(int& row, int& col) const {
    row = -1;
    col = -1;
    for (int i = 0; i < n_ && row < 0; ++i) {
      if (row_covered_[i]) continue;
      for (int j = 0; j < n_; ++j) {
        if (c_[i][j] == 0 && !col_covered_[j]) {
          row = i;
          col = j;
        }
      }
    }
  }

  int FindInRow(int row, uint8_t mark) const {
    for (int j = 0; j < n_; ++j) {
      if (mark_[row][j] == mark) return j;
    }
    return -1;
  }

  int FindInColumn(int col, uint8_t mark) const {
    for (int i = 0; i < n_; ++i) {
      if (mark_[i][col] == mark) return i;
    }
    return -1;
  }

  void ClearCovers() {
    std::fill(row_covered_.begin(), row_covered_.end(), false);
    std::fill(col_covered_.begin(), col_covered_.end(), false);
  }

  std::vector<std::vector<double>> c_;
  int n_;
  std::vector<std::vector<uint8_t>> mark_;
  std::vector<bool> row_covered_;
  std::vector<bool> col_covered_;
};

}  // namespace

std::vector<std::pair<int, int>> MinCostAssignment(
    const std::vector<std::vector<double>>& cost) {
  const int rows = static_cast<int>(cost.size());
  const int cols = rows == 0 ? 0 : static_cast<int>(cost[0].size());
  if (rows == 0 || cols == 0) return {};
  const int n = std::max(rows, cols);
  std::vector<std::vector<double>> square(n, std::vector<double>(n, 0.0));
  for (int i = 0; i < rows; ++i)
    std::copy(cost[i].begin(), cost[i].end(), square[i].begin());
  Solver solver(std::move(square));
  solver.Run();
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      if (solver.starred(i, j)) pairs.emplace_back(i, j);
    }
  }
  return pairs;
}

}  // namespace discern::eval_internal
