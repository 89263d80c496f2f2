#include "app/preflight.hpp"

#include <cstdio>
#include <string>
#include <vector>

#include "control/trajectory_verify.hpp"
#include "firmware/bus_budget.hpp"
#include "firmware/firmware.hpp"

namespace cdpr::winchctl {

bool law_accepted(const RigConfig& cfg, ControllerKind law, const char* who) {
  if (law_has_position_feedback(law) || cfg.model.drives.mode != DriveCommandMode::kTorque) return true;
  std::fprintf(stderr,
               "%s: controller %s closes no loop on the position: it runs only with a drive-loop command mode "
               "(the rig file's drives.command_mode velocity or position; this one is torque)\n",
               who, std::string(controller_name(law)).c_str());
  return false;
}

bool trajectory_accepted(const RigConfig& cfg, const Trajectory& trajectory, double duration_s, double rate_hz,
                         const std::string& what) {
  const TrajectoryVerdict v = verify_trajectory(cfg.model, trajectory, duration_s, 1.0 / rate_hz);
  if (!v.ok) {
    std::fprintf(stderr, "winchctl: %s: trajectory refused before any motion: %s\n", what.c_str(), v.message.c_str());
    return false;
  }
  const FirmwareSettings fw_defaults;
  StopPathSettings st;
  st.stop_decel_mps2 = fw_defaults.stop_decel_mps2;
  st.fault_stop_decel_mps2 = cfg.safety.fault_stop_decel_mps2;
  st.stop_min_s = fw_defaults.stop_min_s;
  st.landing_m = landing_pose_m(cfg);
  st.landing_speed_mps = cfg.safety.landing_speed_mps;
  st.workspace_margin_m = cfg.safety.workspace_margin_m;
  st.vertical_weight = fw_defaults.cycle.vertical_weight;
  st.force_shortfall_max_N = cfg.safety.stop_force_tolerance * cfg.model.mass_kg * cfg.model.gravity_mps2;
  const TrajectoryVerdict sv = verify_stop_paths(cfg.model, st, trajectory, duration_s, 0.01);
  if (!sv.ok) {
    std::fprintf(stderr,
                 "winchctl: %s: trajectory refused before any motion: not every stop from it can be flown: %s\n",
                 what.c_str(), sv.message.c_str());
    return false;
  }
  if (sv.max_force_shortfall_N > 0.0)
    std::printf(
        "stop paths: every stop can be flown; the hardest misses m (a + g) by %.3f N (%.1f %% of the weight; "
        "at most %.0f %%), on a stop (or the landing after it) from t = %.3f s\n",
        sv.max_force_shortfall_N, 100.0 * sv.max_force_shortfall_N / (cfg.model.mass_kg * cfg.model.gravity_mps2),
        100.0 * cfg.safety.stop_force_tolerance, sv.max_force_shortfall_time_s);
  return true;
}

bool bus_load_accepted(const CanConfig& can, double rate_hz, std::span<const std::size_t> iface_of_bus,
                       std::span<const std::string> iface_names, DriveCommandMode mode) {
  bool over = false;
  for (const BusBudget& b : bus_budget(can, rate_hz, iface_of_bus, iface_names, mode)) {
    std::printf("bus %s: %d drive(s), worst-case load %.1f %% of %u bit/s at %.0f Hz\n", b.name.c_str(), b.drives,
                100.0 * b.load, b.bitrate_bps, rate_hz);
    over = over || b.load > kMaxBusLoad;
  }
  if (over) {
    std::fprintf(stderr,
                 "winchctl: worst-case bus load above %.0f %%: lower --rate, use two interfaces or split the drives "
                 "over two buses\n",
                 100.0 * kMaxBusLoad);
  }
  return !over;
}

}  // namespace cdpr::winchctl
