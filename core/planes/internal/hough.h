// File: core/planes/internal/hough.h
//
// The second paper's 3D Hough transform for planes (Section 3, Eq. 1): the
// plane space is discretised in theta in [0, pi], phi in [-pi/2, pi/2] and rho;
// each point votes, for every (theta, phi) cell, for the rho bin of the plane
// through it with that normal, x cos(theta) sin(phi) + y sin(theta) sin(phi) +
// z cos(phi) = rho. The cell with the most votes is the major plane.

#ifndef DISCERN_CORE_PLANES_INTERNAL_HOUGH_H_
#define DISCERN_CORE_PLANES_INTERNAL_HOUGH_H_

#include <optional>
#include <vector>

#include "Eigen/Core"

namespace discern::planes_internal {

struct HoughPeak {
  Eigen::Vector4f
      plane;  // n . x + d = 0, |n| = 1, n towards the camera (d >= 0)
  double theta_rad = 0.0;
  double phi_rad = 0.0;
  double rho_m = 0.0;
  float votes = 0.0f;  // votes of the winning cell (each point's vote is split
                       // linearly between two rho bins)
};

// The strongest plane voted for by points[sample]. Steps must be > 0;
// std::nullopt without votes.
std::optional<HoughPeak> StrongestHoughPlane(
    const std::vector<Eigen::Vector3f>& points, const std::vector<int>& sample,
    double theta_step_rad, double phi_step_rad, double rho_step_m);

}  // namespace discern::planes_internal

#endif  // DISCERN_CORE_PLANES_INTERNAL_HOUGH_H_
