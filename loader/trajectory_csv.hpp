// Start-up loading of a waypoint trajectory from CSV. Throws cdpr::ConfigError
// whose message names the file, the line (where one applies) and the problem:
//   traj.csv:7: time 1.5 s is not after the previous row's 1.5 s (line 6)
//   traj.csv:5: speed 12.3 m/s at t = 2.000 s (between the rows at lines 4 and 5) exceeds max_speed_mps 10 ...
// (a spline-level error names the two rows around the offending time and
// takes the later one's line; "traj.csv: ..." only for whole-file errors).
// Never used inside the loop.
//
// Format (UTF-8 or ASCII, LF or CRLF):
//   # comment lines (first non-blank character '#') and blank lines are ignored
//   t_s,x_m,y_m,z_m          <- optional header, exactly these names, first content line
//   0.0, 0.0, 0.0, 1.0       <- rows: time (s), position of D in W (m)
// Times finite and strictly increasing, the first one >= 0 (motion starts at
// trajectory time 0; before the first row the spline holds it), at least 2
// rows spanning at most kMaxWaypointSpan_s (1 h), every position finite and
// inside the workspace box. The clamped cubic spline through the rows
// (WaypointTrajectory) is then checked with
// check_trajectory at 1 ms against the speed and acceleration limits (and
// the workspace, which the spline can overshoot between rows). Tension
// feasibility needs the whole rig: verify_trajectory
// (control/trajectory_verify.hpp) before motion.
#pragma once

#include <filesystem>
#include <string>

#include "control/trajectory.hpp"

namespace cdpr {

// Longest time span (last row's time - first row's) a file may cover: the
// spline is checked every 1 ms, so this bounds the start-up check to 3.6
// million samples (well under a second); a longer file is refused.
inline constexpr double kMaxWaypointSpan_s = 3600.0;

// Read and validate a waypoint file. Throws ConfigError ("<path>: cannot open
// file" when it cannot be read).
[[nodiscard]] WaypointTrajectory load_waypoints_csv(const std::filesystem::path& path, const TrajectoryLimits& limits);

// Parse from CSV text (tests, fuzzers); `name` stands in for the file name.
[[nodiscard]] WaypointTrajectory parse_waypoints_csv(const std::string& text, const std::string& name,
                                                     const TrajectoryLimits& limits);

}  // namespace cdpr
