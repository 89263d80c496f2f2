// drives: (-> RigModel::drives, DriveSettings) and its checks against the
// rig's limits, once every section is read.
#include <algorithm>
#include <cmath>
#include <string>

#include "control/winch_units.hpp"
#include "loader/sections.hpp"

namespace cdpr::yaml {

namespace {

DriveCommandMode command_mode(const Reader& r, const YAML::Node& v, const std::string& p) {
  const std::string name = r.text(v, p);
  if (name == "torque") return DriveCommandMode::kTorque;
  if (name == "velocity") return DriveCommandMode::kVelocity;
  if (name == "position") return DriveCommandMode::kPosition;
  r.fail(p, "must be torque, velocity or position", name);
}

}  // namespace

void read_drives(Reader& r, const YAML::Node& n, const std::string& path, DriveSettings& d) {
  d.emulated = true;
  r.map(n, path,
        {{"command_mode", [&](const YAML::Node& v, const std::string& p) { d.mode = command_mode(r, v, p); }},
         {"pos_gain_per_s", r.num(d.pos_gain_per_s, in_cc(0, 1e4))},
         {"vel_gain_Nm_s_per_rev", r.num(d.vel_gain_Nm_s_per_rev, in_cc(0, 1e3))},
         {"vel_integrator_gain_Nm_per_rev", r.num(d.vel_integrator_gain_Nm_per_rev, in_cc(0, 1e5))},
         {"vel_integrator_limit_Nm", r.num(d.vel_integrator_limit_Nm, ge(0))},
         {"vel_limit_rev_per_s", r.num(d.vel_limit_rev_per_s, in_oc(0, 1e4))},
         {"vel_limit_tolerance", r.num(d.vel_limit_tolerance, in_cc(1, 100))},
         {"enable_vel_limit", r.bool_into(d.enable_vel_limit)},
         {"enable_torque_mode_vel_limit", r.bool_into(d.enable_torque_mode_vel_limit)},
         {"enable_overspeed_error", r.bool_into(d.enable_overspeed_error)},
         {"current_limit_A", r.num(d.current_limit_A, in_oc(0, 1e4))},
         {"torque_constant_Nm_per_A", r.num(d.torque_constant_Nm_per_A, in_oc(0, 100))},
         {"torque_lim_Nm", r.num(d.torque_lim_Nm, gt(0))},
         {"input_vel_scale_rev_per_s_per_lsb", r.num(d.input_vel_scale_rev_per_s_per_lsb, in_oc(0, 1e3))},
         {"input_torque_scale_Nm_per_lsb", r.num(d.input_torque_scale_Nm_per_lsb, in_oc(0, 1e3))},
         {"encoder_bandwidth_rad_s", r.num(d.encoder_bandwidth_rad_s, in_oc(0, 1e6))}});
}

// The drives must give what the rig asks of them: the torque of the
// highest tension and the turn rate of the fastest motion, without their
// torque-mode velocity limiter cutting the torque or their overspeed check
// disarming them.
void check_drives(const Reader& r, const RigConfig& c) {
  const DriveSettings& d = c.model.drives;
  if (!d.emulated) return;
  double torque_Nm = 0.0, rate_rev_per_s = 0.0;
  for (const WinchParams& w : c.model.winch) {
    torque_Nm = std::max(torque_Nm, std::fabs(motor_torque_for_tension_Nm(w, c.model.tension_max_N)));
    rate_rev_per_s = std::max(rate_rev_per_s, c.model.max_speed_mps / std::fabs(metres_per_motor_turn(w)));
  }
  if (d.torque_limit_Nm() < torque_Nm) {
    r.fail("drives.current_limit_A",
           "with torque_constant_Nm_per_A and torque_lim_Nm must give the torque of rig.tension.max_N (" +
               std::to_string(torque_Nm) + " N m)",
           std::to_string(d.torque_limit_Nm()) + " N m");
  }
  if (d.enable_overspeed_error && d.vel_limit_tolerance * d.vel_limit_rev_per_s <= rate_rev_per_s) {
    r.fail("drives.vel_limit_rev_per_s",
           "times vel_limit_tolerance must exceed the motor rate at rig.limits.max_speed_mps (" +
               std::to_string(rate_rev_per_s) + " rev/s), or the drives disarm on overspeed",
           std::to_string(d.vel_limit_rev_per_s));
  }
  // Torque mode (the command mode, or the torque states of any mode): the
  // limiter caps |torque| at (vel_limit - |vel|) vel_gain.
  if (d.enable_torque_mode_vel_limit &&
      (d.vel_limit_rev_per_s - rate_rev_per_s) * d.vel_gain_Nm_s_per_rev < torque_Nm) {
    r.fail("drives.vel_limit_rev_per_s",
           "with enable_torque_mode_vel_limit the drives cut the torque to (vel_limit - rate) x vel_gain below that "
           "of rig.tension.max_N at rig.limits.max_speed_mps: raise it or set enable_torque_mode_vel_limit: false",
           std::to_string(d.vel_limit_rev_per_s));
  }
  // Position mode: Set_Input_Pos carries the feed-forwards as int16 counts.
  if (d.mode == DriveCommandMode::kPosition) {
    if (rate_rev_per_s / d.input_vel_scale_rev_per_s_per_lsb > 32767.0) {
      r.fail("drives.input_vel_scale_rev_per_s_per_lsb",
             "times 32767 must reach the motor rate at rig.limits.max_speed_mps (" + std::to_string(rate_rev_per_s) +
                 " rev/s): Set_Input_Pos carries it as an int16",
             std::to_string(d.input_vel_scale_rev_per_s_per_lsb));
    }
    if (torque_Nm / d.input_torque_scale_Nm_per_lsb > 32767.0) {
      r.fail("drives.input_torque_scale_Nm_per_lsb",
             "times 32767 must reach the torque of rig.tension.max_N (" + std::to_string(torque_Nm) +
                 " N m): Set_Input_Pos carries it as an int16",
             std::to_string(d.input_torque_scale_Nm_per_lsb));
    }
  }
  if (d.enable_vel_limit && d.mode != DriveCommandMode::kTorque && d.vel_limit_rev_per_s <= rate_rev_per_s) {
    r.fail("drives.vel_limit_rev_per_s",
           "must exceed the motor rate at rig.limits.max_speed_mps (" + std::to_string(rate_rev_per_s) +
               " rev/s): the drives clamp their velocity setpoint to it",
           std::to_string(d.vel_limit_rev_per_s));
  }
}

}  // namespace cdpr::yaml
