// Named scenarios of the closed-loop runner: where the grab starts, the
// reference it follows, the disturbance acting on it, how long it runs.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "control/rig_model.hpp"
#include "control/trajectory.hpp"
#include "sim/disturbance.hpp"

namespace cdpr {

struct Scenario {
  std::string name;
  Vec3 p_WG_start_m = Vec3::Zero();  // plant start, at rest; the firmware is told this position at power-up
  double duration_s = 20.0;
  double settle_s = 5.0;  // steady-state metrics over t >= settle_s
  DisturbanceParams disturbance{};
  const Trajectory* trajectory = nullptr;
  std::vector<std::shared_ptr<const Trajectory>> storage;  // owns the pieces of `trajectory`
};

// Names: paper, paper-smooth, payload, hold; tuning only: tune-lissajous,
// tune-steps, tune-recovery (the paper rig's), tune-box-lissajous,
// tune-box-steps (any rig: scaled to its workspace box and limits).
// Throws std::invalid_argument on an unknown name (listing the known ones).
[[nodiscard]] Scenario make_scenario(const std::string& name, const RigModel& model);

// A waypoint trajectory (a CSV file, loaded by loader/trajectory_csv.hpp) as
// a scenario named "csv": it starts at rest at the first waypoint, runs to
// the last one plus 2 s, no disturbance, steady state from t = 0. Throws
// std::invalid_argument without waypoints.
[[nodiscard]] Scenario waypoint_scenario(std::shared_ptr<const WaypointTrajectory> waypoints);

[[nodiscard]] std::vector<std::string> scenario_names();

// paper-smooth's reference: a quintic from rest at `home` to the paper's
// sinusoid at its own time 1 s (velocity zero there, acceleration matched),
// lasting move_s, then the sinusoid. Pieces are appended to `storage`.
[[nodiscard]] const Trajectory* make_paper_smooth_trajectory(const Vec3& home_m, double move_s,
                                                             std::vector<std::shared_ptr<const Trajectory>>& storage);

}  // namespace cdpr
