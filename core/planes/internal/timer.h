// File: core/planes/internal/timer.h
//
// Records wall-clock stage timings into a PlaneSegmentation's timings.

#ifndef DISCERN_CORE_PLANES_INTERNAL_TIMER_H_
#define DISCERN_CORE_PLANES_INTERNAL_TIMER_H_

#include <chrono>
#include <string>
#include <vector>

#include "core/common/scene.h"

namespace discern::planes_internal {

class StageTimer {
 public:
  explicit StageTimer(std::vector<StageTiming>& out)
      : out_(out), last_(std::chrono::steady_clock::now()) {}
  // Appends the time since the previous Lap (or construction) under `stage`.
  void Lap(std::string stage) {
    const auto now = std::chrono::steady_clock::now();
    out_.push_back(
        {std::move(stage),
         std::chrono::duration<double, std::milli>(now - last_).count()});
    last_ = now;
  }

 private:
  std::vector<StageTiming>& out_;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace discern::planes_internal

#endif  // DISCERN_CORE_PLANES_INTERNAL_TIMER_H_
