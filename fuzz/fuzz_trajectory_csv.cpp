// libFuzzer target: the waypoint CSV loader (loader/trajectory_csv.hpp) on
// arbitrary text, through parse_waypoints_csv, the code path
// load_waypoints_csv uses after reading the file, with the paper rig's limits
// (config/paper.yaml; its workspace contains realistic.yaml's).
//
// Properties (a violation aborts):
// * it returns a trajectory or throws ConfigError (the only exception
//   loader/trajectory_csv.hpp documents) whose message starts with the file
//   name; any other exception, a crash, UB or a hang is a bug;
// * the loader's work is bounded: no input takes longer than tools/fuzz.sh's
//   -timeout (30 s) under ASan;
// * a trajectory that loads has >= 2 waypoints with strictly increasing
//   finite times inside the workspace, spans at most kMaxWaypointSpan_s, and
//   samples finite before, at, between and after its ends. (Its 1 ms
//   check_trajectory pass is the loader's own call, not repeated here.)
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <string_view>

#include "control/rig_model.hpp"
#include "control/trajectory.hpp"
#include "fuzz/fuzz_check.hpp"
#include "loader/config.hpp"
#include "loader/trajectory_csv.hpp"

namespace {

using namespace cdpr;

TrajectoryLimits paper_limits() {
  const RigModel m = paper_rig();
  return {m.workspace_min_m, m.workspace_max_m, m.max_speed_mps, m.max_accel_mps2};
}

bool finite(const TrajectorySample& s) {
  return s.p_WD_m.allFinite() && s.v_WD_mps.allFinite() && s.a_WD_mps2.allFinite();
}

void check_loaded(const WaypointTrajectory& tr, const TrajectoryLimits& limits) {
  const auto w = tr.waypoints();
  CDPR_FUZZ_CHECK(w.size() >= 2);
  for (std::size_t i = 0; i < w.size(); ++i) {
    CDPR_FUZZ_CHECK(std::isfinite(w[i].t_s) && w[i].p_WD_m.allFinite());
    if (i > 0) CDPR_FUZZ_CHECK(w[i].t_s > w[i - 1].t_s);
    for (int k = 0; k < 3; ++k) {
      CDPR_FUZZ_CHECK(w[i].p_WD_m[k] >= limits.workspace_min_m[k] && w[i].p_WD_m[k] <= limits.workspace_max_m[k]);
    }
  }
  const double t0 = w.front().t_s, t1 = w.back().t_s;
  CDPR_FUZZ_CHECK(tr.end_time_s() == t1);
  CDPR_FUZZ_CHECK(t1 - t0 <= kMaxWaypointSpan_s);  // what bounds the loader's 1 ms check
  CDPR_FUZZ_CHECK(finite(tr.sample(t0 - 1.0)) && finite(tr.sample(t0)) && finite(tr.sample(0.5 * (t0 + t1))));
  CDPR_FUZZ_CHECK(finite(tr.sample(t1)) && finite(tr.sample(t1 + 1.0)));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string name = "fuzz/trajectory.csv";
  const std::string text(reinterpret_cast<const char*>(data), size);
  const TrajectoryLimits limits = paper_limits();
  try {
    check_loaded(parse_waypoints_csv(text, name, limits), limits);
  } catch (const ConfigError& e) {
    CDPR_FUZZ_CHECK(std::string_view(e.what()).starts_with(name + ":"));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "parse_waypoints_csv threw something other than ConfigError: %s\n", e.what());
    std::abort();
  }
  return 0;
}
