// Start-up loading of a rig file (YAML). Throws cdpr::ConfigError whose
// message names the file, the key path and what is wrong, e.g.
//   config/paper.yaml: rig.tension.min_N: must be > 0 (got -1)
// Never used inside the loop.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "control/controller.hpp"
#include "control/rig_model.hpp"

namespace cdpr {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What the simulated rig does differently from the model the controller
// uses (the model error the observer must absorb).
struct ModelError {
  double mass_fraction = 0.0;         // true mass = model mass * (1 + mass_fraction)
  double drum_radius_fraction = 0.0;  // true drum radius = nominal * (1 + fraction) (winch plant)
};

// Sensor path of the simulated rig (applies to every plant).
struct SensorParams {
  bool quantise_encoders = false;          // round motor turns to encoder counts
  double encoder_pll_bandwidth_rad_s = 0;  // > 0: velocity from an ODrive-style PLL on the
                                           // (quantised) position; 0: exact turn rate
  int measurement_delay_periods = 0;       // encoder samples reach the controller k periods late
  int command_delay_periods = 0;           // torque commands act k periods late
};

struct SimParams {
  double substep_s = 5e-4;  // RK4 step of the winch plant (the ideal plant uses max(this, 1 ms))
  ModelError model_error{};
  SensorParams sensors{};
  // The floor of the simulated rig (SimulatedRig; `winchsim run`, the
  // paper's experiment, has none): contact height in W.
  double floor_z_m = 0.0;
};

// The CAN side of the rig: which bus each winch drive is on (config `can:`).
struct CanBusConfig {
  std::string name = "A";  // config name; `--can IFACE[,IFACE]` maps buses in order
  std::uint32_t bitrate_bps = 1'000'000;
};

struct DriveConfig {
  std::uint8_t node_id = 0;  // ODrive CANSimple node id, 0..63, unique per bus
  std::size_t bus = 0;       // index into CanConfig::buses
};

struct CanConfig {
  std::vector<CanBusConfig> buses{CanBusConfig{"A", 1'000'000}, CanBusConfig{"B", 1'000'000}};
  // Drives in cable order A1..A4. Default: nodes 0, 1 on bus A; 2, 3 on bus B.
  std::array<DriveConfig, kNumCables> drives{DriveConfig{0, 0}, DriveConfig{1, 0}, DriveConfig{2, 1},
                                             DriveConfig{3, 1}};
  double heartbeat_period_s = 0.1;    // drives' heartbeat rate (ODrive default 100 ms)
  double heartbeat_timeout_s = 0.35;  // firmware: a drive silent this long is lost
  double encoder_period_s = 0.001;    // drives' cyclic Get_Encoder_Estimates period (encoder_msg_rate_ms)
  double watchdog_timeout_s = 0.05;   // drives idle the axis if setpoints stop this long (0 = off)
};

// Fault detection thresholds and reactions (config `safety:`, docs/safety.md).
struct SafetyConfig {
  // Where the grab is set down at the end of a run and after a fault with
  // trustworthy feedback. Unset: below home on the workspace floor.
  bool landing_set = false;
  Vec3 landing_m = Vec3::Zero();
  double landing_speed_mps = 1.0;  // peak speed of the landing path
  double unload_s = 0.5;           // landed: tensions ramp to zero over this, then disarm
  double fault_hold_s = 0.5;       // a fault with trustworthy feedback: hold this long, then land
  // A fault without trustworthy feedback on a rig where not every winch has
  // a brake: the tensions that hold the grab's weight at its last trusted
  // position are held (open loop) this long, then every drive is disarmed.
  double open_loop_hold_s = 0.5;
  // A fault with trustworthy feedback stops the reference at this
  // deceleration (the end of a trajectory uses the gentler 5 m/s^2).
  double fault_stop_decel_mps2 = 15.0;
  // Before motion (winchctl): a stop may miss the force m (a + g) it wants
  // by at most this fraction of the grab's weight where the cables cannot
  // reach it (its deceleration then errs by at most this many g).
  double stop_force_tolerance = 0.05;
  int encoder_bridge_cycles = 20;      // missing estimates bridged by prediction this many periods, then FAULT
  double infeasible_max_s = 0.25;      // tensions infeasible (saturated) longer than this while TRACKING: FAULT
  double workspace_margin_m = 0.1;     // FK estimate outside the workspace box by more: FAULT
  double speed_margin = 1.25;          // estimated speed above limits.max_speed_mps times this: FAULT
  double slack_rate_mps = 0.05;        // a cable at its tension floor paying out faster than this ...
  double slack_s = 0.05;               // ... for this long is slack: FAULT
  int send_failure_periods = 10;       // consecutive periods in which a bus refused a frame: FAULT
  std::uint64_t rx_overflow_max = 32;  // frames lost to receive-queue overflow: FAULT above
  double error_passive_max_s = 0.5;    // a bus error-passive this long: FAULT
  int overrun_periods = 20;            // consecutive loop overruns: FAULT
  double fk_residual_max_m = 5e-3;     // lengths that do not meet in one point by more than this ...
  double fk_residual_s = 0.1;          // ... for this long (a slipping drum, a wrong length): FAULT
};

struct RigConfig {
  std::filesystem::path source;  // file it was loaded from
  RigModel model{};
  ControllerGains gains{};  // defaults, overridden by the `controllers:` section
  SimParams sim{};
  CanConfig can{};
  SafetyConfig safety{};
};

// The landing pose in effect: safety.landing_m, or below home on the floor.
[[nodiscard]] inline Vec3 landing_pose_m(const RigConfig& c) noexcept {
  return c.safety.landing_set ? c.safety.landing_m
                              : Vec3(c.model.p_WHome.x(), c.model.p_WHome.y(), c.model.workspace_min_m.z());
}

// Load and validate a rig file. Throws ConfigError (file + key + problem).
[[nodiscard]] RigConfig load_rig_config(const std::filesystem::path& path);

// Parse from YAML text (tests, fuzzers); `name` stands in for the file name.
[[nodiscard]] RigConfig parse_rig_config(const std::string& yaml_text, const std::string& name);

// Override gains from a gains file (as written by `winchsim tune`):
// a YAML map with the same `controllers:` section. Throws ConfigError;
// `gains` is left unchanged when it throws.
void load_gains_file(const std::filesystem::path& path, ControllerGains& gains);

// Parse a gains file from YAML text (tests, fuzzers); `name` stands in for the
// file name. Same checks, errors and guarantee as load_gains_file.
void parse_gains(const std::string& yaml_text, const std::string& name, ControllerGains& gains);

}  // namespace cdpr
