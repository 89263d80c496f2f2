#include "firmware/stop_planner.hpp"

#include <algorithm>

namespace cdpr {

void StopPlanner::plan_stop(bool along_path, double path_t_s, const TrajectorySample& from,
                            double decel_mps2) noexcept {
  on_path_ = along_path;
  if (on_path_) {
    // Before the first TRACKING period's control step (a fault raised at its
    // start) no reference has been flown yet: the path from its start.
    path_stop_.plan(path_, std::max(0.0, path_t_s), decel_mps2, stop_min_s_);
  } else {
    line_stop_.plan(from, decel_mps2, stop_min_s_);
  }
}

}  // namespace cdpr
