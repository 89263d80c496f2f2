#include "hal/winch_drive.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <limits>

namespace cdpr {
namespace {

using odrive::AxisState;

odrive::Decoded rx(const CanFrame& f) { return odrive::decode_any(f); }

TEST(WinchDrive, HeartbeatSetsAxisStateErrorAndTime) {
  WinchDrive d(2, 1);
  EXPECT_FALSE(d.alive(0, 1'000'000));
  odrive::Heartbeat hb;
  hb.axis_state = AxisState::kClosedLoopControl;
  EXPECT_TRUE(d.handle(1, rx(odrive::encode(2, hb)), 5'000'000));
  EXPECT_TRUE(d.closed_loop());
  EXPECT_TRUE(d.alive(5'300'000, 350'000));
  EXPECT_FALSE(d.alive(6'000'000, 350'000));
  hb.axis_error = static_cast<std::uint32_t>(odrive::ODriveError::kWatchdogTimerExpired);
  hb.axis_state = AxisState::kIdle;
  EXPECT_TRUE(d.handle(1, rx(odrive::encode(2, hb)), 6'000'000));
  EXPECT_FALSE(d.closed_loop());
  EXPECT_EQ(d.status().axis_error, hb.axis_error);
}

TEST(WinchDrive, EncoderEstimatesAreStoredInMotorTurns) {
  WinchDrive d(0, 0);
  EXPECT_TRUE(d.handle(0, rx(odrive::encode(0, odrive::EncoderEstimates{12.5f, -0.25f})), 1'000));
  EXPECT_TRUE(d.status().encoder_seen);
  EXPECT_DOUBLE_EQ(d.status().motor_turns, 12.5);
  EXPECT_DOUBLE_EQ(d.status().motor_turns_per_s, -0.25);
  EXPECT_TRUE(d.encoder_fresh(2'000, 5'000));
  EXPECT_FALSE(d.encoder_fresh(10'000, 5'000));
}

TEST(WinchDrive, FramesForAnotherNodeOrBusAreNotTaken) {
  WinchDrive d(1, 0);
  EXPECT_FALSE(d.handle(0, rx(odrive::encode(2, odrive::EncoderEstimates{1.0f, 0.0f})), 0));
  EXPECT_FALSE(d.handle(1, rx(odrive::encode(1, odrive::EncoderEstimates{1.0f, 0.0f})), 0));  // other bus
  EXPECT_FALSE(d.status().encoder_seen);
}

TEST(WinchDrive, NonFiniteOrMalformedFramesAreCountedAndNeverUsed) {
  WinchDrive d(1, 0);
  CanFrame f = odrive::encode(1, odrive::EncoderEstimates{1.0f, 0.0f});
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(f.data.data(), &nan, 4);
  EXPECT_TRUE(d.handle(0, rx(f), 0));
  CanFrame short_frame = odrive::encode(1, odrive::EncoderEstimates{2.0f, 0.0f});
  short_frame.dlc = 5;
  EXPECT_TRUE(d.handle(0, rx(short_frame), 0));
  EXPECT_FALSE(d.status().encoder_seen);
  EXPECT_EQ(d.status().frames_rejected, 2u);
  EXPECT_EQ(d.status().frames_used, 0u);
}

TEST(WinchDrive, TorqueFrameCarriesTheMotorTorqueForItsNode) {
  // The drive speaks Nm: the tension -> torque conversion is the firmware's
  // (control/winch_units.hpp, tested in tests/control).
  WinchDrive d(3, 0);
  const double torque = -0.2468;
  const odrive::Decoded back = rx(d.torque_frame(torque));
  ASSERT_EQ(back.status, odrive::DecodeStatus::kOk);
  EXPECT_EQ(back.node, 3);
  EXPECT_FLOAT_EQ(std::get<odrive::SetInputTorque>(back.msg).torque_Nm, static_cast<float>(torque));
}

TEST(WinchDrive, ArmingFramesAreTheOdriveCommands) {
  WinchDrive d(4, 0);
  EXPECT_EQ(rx(d.clear_errors_frame()).cmd, odrive::Cmd::kClearErrors);
  const auto mode = rx(d.torque_mode_frame());
  ASSERT_EQ(mode.status, odrive::DecodeStatus::kOk);
  EXPECT_EQ(std::get<odrive::SetControllerMode>(mode.msg).control_mode, odrive::ControlMode::kTorqueControl);
  EXPECT_EQ(std::get<odrive::SetControllerMode>(mode.msg).input_mode, odrive::InputMode::kPassthrough);
  EXPECT_EQ(std::get<odrive::SetAxisState>(rx(d.closed_loop_frame()).msg).requested_state,
            AxisState::kClosedLoopControl);
  EXPECT_EQ(std::get<odrive::SetAxisState>(rx(d.idle_frame()).msg).requested_state, AxisState::kIdle);
  EXPECT_EQ(rx(d.estop_frame()).cmd, odrive::Cmd::kEstop);
}

}  // namespace
}  // namespace cdpr
