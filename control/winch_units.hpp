// Unit conversions between motor-side quantities (what a drive reports and
// accepts) and cable-side quantities (what the control math uses). Pure.
//
// Sign convention: with direction = +1 positive motor turns pay cable out
// (lengthen the cable); direction = -1 reverses that. A cable tension T >= 0
// pulls cable off the drum, so holding it needs a motor torque of
//   torque_Nm = -direction * T * drum_radius / gear_ratio.
#pragma once

#include <numbers>

#include "control/rig_model.hpp"
#include "control/types.hpp"

namespace cdpr {

// What the four winch encoders report (ODrive: pos_estimate, vel_estimate).
struct EncoderSample {
  Vec4 motor_turns = Vec4::Zero();
  Vec4 motor_turns_per_s = Vec4::Zero();
  // How old the sample is when the cycle runs, as measured by whoever read it
  // (the firmware: from the frames' receive times), s; 0: not measured. The
  // law sees the position predicted forward by this plus the known fixed
  // delay CycleSettings::latency_compensation_s.
  double age_s = 0.0;
};

// Cable length change per motor turn, signed by direction, m / turn.
[[nodiscard]] inline double metres_per_motor_turn(const WinchParams& w) noexcept {
  return w.direction * 2.0 * std::numbers::pi * w.drum_radius_m / w.gear_ratio;
}

[[nodiscard]] inline double motor_torque_for_tension_Nm(const WinchParams& w, double tension_N) noexcept {
  return -w.direction * tension_N * w.drum_radius_m / w.gear_ratio;
}

[[nodiscard]] inline double tension_for_motor_torque_N(const WinchParams& w, double torque_Nm) noexcept {
  return -w.direction * torque_Nm * w.gear_ratio / w.drum_radius_m;
}

// Every cable's tension as its winch's motor torque (the cycle, the
// firmware's open-loop tensions, the runner's start).
[[nodiscard]] inline Vec4 motor_torques_for_tensions_Nm(const RigModel& model, const Vec4& tension_N) noexcept {
  Vec4 torque_Nm;
  for (int i = 0; i < kNumCables; ++i)
    torque_Nm(i) = motor_torque_for_tension_Nm(model.winch[static_cast<std::size_t>(i)], tension_N(i));
  return torque_Nm;
}

}  // namespace cdpr
