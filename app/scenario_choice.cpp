#include "app/scenario_choice.hpp"

#include <memory>

#include "loader/trajectory_csv.hpp"

namespace cdpr {

Scenario choose_scenario(const std::string& name, const RigModel& model, const std::filesystem::path& trajectory_csv) {
  if (trajectory_csv.empty()) return make_scenario(name, model);
  const TrajectoryLimits limits{model.workspace_min_m, model.workspace_max_m, model.max_speed_mps,
                                model.max_accel_mps2};
  return waypoint_scenario(std::make_shared<const WaypointTrajectory>(load_waypoints_csv(trajectory_csv, limits)));
}

}  // namespace cdpr
