// File: core/eval/internal/munkres.h
//
// Minimum-cost assignment (Kuhn-Munkres, the Hungarian method) of a
// rectangular cost matrix, in the step formulation that the UOIS evaluation
// code runs (chrisdxie/uois src/evaluation.py calls the `munkres` module of
// B. Clapper, version 1.0.6, shipped as NVlabs/UnseenObjectClustering
// lib/utils/munkres.py): the matrix is padded with zeros to a square, rows are
// reduced by their minima, zeros are starred and primed in the same scan
// orders, so that among equally cheap assignments the same one is chosen.
//
//   std::vector<std::pair<int, int>> pairs = MinCostAssignment({{5, 9, 1},
//                                                               {10, 3, 2},
//                                                               {8, 7, 4}});
//   // {(0, 0), (1, 1), (2, 2)}: cost 12

#ifndef DISCERN_CORE_EVAL_INTERNAL_MUNKRES_H_
#define DISCERN_CORE_EVAL_INTERNAL_MUNKRES_H_

#include <utility>
#include <vector>

namespace discern::eval_internal {

// `cost` is rows x cols (every row the same length, finite values). Returns
// the (row, column) pairs of a minimum-cost assignment of min(rows, cols)
// pairs, by increasing row; empty for an empty matrix. Worst case O(n^4) for
// n = max(rows, cols) (each of at most n augmentations rescans the matrix for
// zeros), which stays small for the object counts of a frame; memory
// 9 n^2 bytes.
std::vector<std::pair<int, int>> MinCostAssignment(
    const std::vector<std::vector<double>>& cost);

}  // namespace discern::eval_internal

#endif  // DISCERN_CORE_EVAL_INTERNAL_MUNKRES_H_
