// The drives' own settings against the rig file: what config/realistic.yaml
// asks of each drive per command mode, the float and integer comparisons,
// and the refusal's wording (drive, node, bus, endpoint path and id,
// expected, actual).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "firmware/drive_settings_check.hpp"
#include "loader/config.hpp"

namespace cdpr {
namespace {

using odrive::DriveSetting;
using odrive::SdoType;

const std::filesystem::path kSource = CDPR_SOURCE_DIR;

const ExpectedDriveSetting& at(const ExpectedDriveSettings& e, DriveSetting s) {
  return e[static_cast<std::size_t>(s)];
}

// Endpoint ids and types as a 0.6 file gives them (ids: 0.6.10, hw 6.2.0).
odrive::DriveEndpoints endpoints() {
  odrive::DriveEndpoints e;
  e.source = "test.json";
  const std::array<std::pair<int, SdoType>, odrive::kDriveSettingCount> table = {{
      {229, SdoType::kUint32}, {231, SdoType::kUint32}, {232, SdoType::kUint32}, {201, SdoType::kBool},
      {200, SdoType::kFloat},  {388, SdoType::kFloat},  {377, SdoType::kBool},   {378, SdoType::kBool},
      {381, SdoType::kBool},   {389, SdoType::kFloat},  {251, SdoType::kFloat},  {252, SdoType::kFloat},
      {271, SdoType::kFloat},  {259, SdoType::kFloat},  {382, SdoType::kUint8},  {383, SdoType::kUint8},
      {384, SdoType::kFloat},  {385, SdoType::kFloat},  {386, SdoType::kFloat},  {387, SdoType::kFloat},
      {239, SdoType::kUint32}, {240, SdoType::kUint32}, {243, SdoType::kFloat},
  }};
  for (std::size_t i = 0; i < table.size(); ++i)
    e.settings[i] = {static_cast<std::uint16_t>(table[i].first), table[i].second};
  return e;
}

// What a drive configured exactly as expected reports (floats as the drive
// stores them: rounded to float32).
std::array<std::optional<double>, odrive::kDriveSettingCount> reported(const ExpectedDriveSettings& e) {
  std::array<std::optional<double>, odrive::kDriveSettingCount> a{};
  for (std::size_t i = 0; i < e.size(); ++i) a[i] = static_cast<double>(static_cast<float>(e[i].value));
  return a;
}

TEST(DriveSettingsCheck, TheRealisticRigAsksEachDriveForItsNodeRatesWatchdogLimitsAndVelocityLoop) {
  const RigConfig cfg = load_rig_config(kSource / "config/realistic.yaml");
  ASSERT_EQ(cfg.model.drives.mode, DriveCommandMode::kVelocity);
  const ExpectedDriveSettings e = expected_drive_settings(cfg.model.drives, cfg.can, 2);
  EXPECT_EQ(at(e, DriveSetting::kNodeId).value, 2.0);
  EXPECT_EQ(at(e, DriveSetting::kHeartbeatRateMs).value, 100.0);
  EXPECT_EQ(at(e, DriveSetting::kEncoderRateMs).value, 1.0);  // not the drive's default 10 ms
  EXPECT_EQ(at(e, DriveSetting::kEnableWatchdog).value, 1.0);
  EXPECT_EQ(at(e, DriveSetting::kWatchdogTimeout).value, 0.05);
  EXPECT_EQ(at(e, DriveSetting::kVelLimit).value, 30.0);
  EXPECT_EQ(at(e, DriveSetting::kEnableTorqueModeVelLimit).value, 1.0);
  EXPECT_EQ(at(e, DriveSetting::kCurrentSoftMax).value, 64.0);
  EXPECT_EQ(at(e, DriveSetting::kTorqueConstant).value, 0.0551);
  EXPECT_EQ(at(e, DriveSetting::kTorqueSoftMax).value, 3.5);
  EXPECT_EQ(at(e, DriveSetting::kTorqueSoftMin).value, -3.5);
  EXPECT_EQ(at(e, DriveSetting::kVelGain).value, 0.1667);
  EXPECT_TRUE(at(e, DriveSetting::kVelIntegratorGain).checked);
  EXPECT_EQ(at(e, DriveSetting::kVelIntegratorGain).value, 0.0);
  EXPECT_EQ(at(e, DriveSetting::kEncoderBandwidth).value, 1000.0);  // the velocity loop runs on the PLL's estimate
  // Position mode's settings and the persisted modes are not asked.
  for (DriveSetting s : {DriveSetting::kPosGain, DriveSetting::kInputVelScale, DriveSetting::kInputTorqueScale,
                         DriveSetting::kControlMode, DriveSetting::kInputMode})
    EXPECT_FALSE(at(e, s).checked) << odrive::endpoint_path(s);
  EXPECT_THROW((void)expected_drive_settings(cfg.model.drives, cfg.can, 4), std::out_of_range);
}

TEST(DriveSettingsCheck, TorqueModeAsksNoIntegratorAndPositionModeItsGainAndFeedForwardScales) {
  RigConfig cfg = load_rig_config(kSource / "config/realistic.yaml");
  cfg.model.drives.mode = DriveCommandMode::kTorque;
  const ExpectedDriveSettings t = expected_drive_settings(cfg.model.drives, cfg.can, 0);
  EXPECT_TRUE(at(t, DriveSetting::kVelGain).checked);  // the torque-mode limiter's slope
  EXPECT_FALSE(at(t, DriveSetting::kVelIntegratorGain).checked);
  EXPECT_FALSE(at(t, DriveSetting::kPosGain).checked);
  EXPECT_FALSE(at(t, DriveSetting::kEncoderBandwidth).checked);  // torque mode runs no loop on it
  cfg.model.drives.mode = DriveCommandMode::kPosition;
  cfg.can.watchdog_timeout_s = 0.0;
  const ExpectedDriveSettings p = expected_drive_settings(cfg.model.drives, cfg.can, 0);
  EXPECT_EQ(at(p, DriveSetting::kPosGain).value, 20.0);
  EXPECT_EQ(at(p, DriveSetting::kInputVelScale).value, 1000.0);  // counts per rev/s for 0.001 rev/s per count
  EXPECT_EQ(at(p, DriveSetting::kInputTorqueScale).value, 1000.0);
  EXPECT_EQ(at(p, DriveSetting::kEnableWatchdog).value, 0.0);
  EXPECT_FALSE(at(p, DriveSetting::kWatchdogTimeout).checked);  // off: its timeout does not matter
}

TEST(DriveSettingsCheck, EverySettingHasAValueToWriteAndTheCheckedOnesAreThoseValues) {
  RigConfig cfg = load_rig_config(kSource / "config/realistic.yaml");
  cfg.model.drives.vel_integrator_limit_Nm = 1e30;  // unbounded
  const auto v = drive_setting_values(cfg.model.drives, cfg.can, 1);
  EXPECT_EQ(v[static_cast<std::size_t>(DriveSetting::kNodeId)], 1.0);
  EXPECT_EQ(v[static_cast<std::size_t>(DriveSetting::kPosGain)],
            20.0);  // written, though velocity mode runs no pos loop
  EXPECT_EQ(v[static_cast<std::size_t>(DriveSetting::kControlMode)], 3.0);  // POSITION_CONTROL, the ODrive default
  EXPECT_EQ(v[static_cast<std::size_t>(DriveSetting::kInputMode)], 1.0);    // PASSTHROUGH
  EXPECT_EQ(v[static_cast<std::size_t>(DriveSetting::kVelIntegratorLimit)], 3.4028234663852886e38);  // largest float
  const ExpectedDriveSettings e = expected_drive_settings(cfg.model.drives, cfg.can, 1);
  for (std::size_t i = 0; i < odrive::kDriveSettingCount; ++i) {
    if (e[i].checked) {
      EXPECT_EQ(e[i].value, v[i]) << odrive::endpoint_path(static_cast<DriveSetting>(i));
    }
  }
  EXPECT_FALSE(at(e, DriveSetting::kVelIntegratorLimit).checked);
}

TEST(DriveSettingsCheck, FloatsAgreeWithinTheirRoundingIntegersAndBoolsOnlyExactly) {
  EXPECT_TRUE(drive_setting_agrees(SdoType::kFloat, 0.1667, static_cast<float>(0.1667)));
  EXPECT_FALSE(drive_setting_agrees(SdoType::kFloat, 0.1667, 0.1668));
  EXPECT_TRUE(drive_setting_agrees(SdoType::kFloat, 0.0, 0.0));
  EXPECT_FALSE(drive_setting_agrees(SdoType::kFloat, 0.0, 1e-6));
  EXPECT_TRUE(drive_setting_agrees(SdoType::kUint32, 1.0, 1.0));
  EXPECT_FALSE(drive_setting_agrees(SdoType::kUint32, 1.0, 10.0));
  EXPECT_FALSE(drive_setting_agrees(SdoType::kBool, 1.0, 0.0));
}

TEST(DriveSettingsCheck, ADriveAsConfiguredPassesAndEachWrongSettingIsNamedWithEndpointExpectedAndActual) {
  const RigConfig cfg = load_rig_config(kSource / "config/realistic.yaml");
  const odrive::DriveEndpoints ep = endpoints();
  const ExpectedDriveSettings e = expected_drive_settings(cfg.model.drives, cfg.can, 2);
  auto actual = reported(e);
  EXPECT_TRUE(compare_drive_settings(2, ep, e, actual).empty());
  // The drive's defaults where issue 12 says they break the rig: a 10 ms
  // encoder rate, and no answer for the watchdog.
  actual[static_cast<std::size_t>(DriveSetting::kEncoderRateMs)] = 10.0;
  actual[static_cast<std::size_t>(DriveSetting::kEnableWatchdog)] = std::nullopt;
  const auto m = compare_drive_settings(2, ep, e, actual);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].setting, DriveSetting::kEncoderRateMs);  // DriveSetting order
  EXPECT_EQ(m[0].endpoint_id, 232);
  EXPECT_EQ(describe(m[0], cfg.can),
            "drive 2 (node 2, bus B): axis0.config.can.encoder_msg_rate_ms (endpoint 232): expected 1, got 10");
  EXPECT_EQ(describe(m[1], cfg.can),
            "drive 2 (node 2, bus B): axis0.config.enable_watchdog (endpoint 201): expected 1, got no valid answer");
  // A setting the rig file leaves open is never reported.
  actual = reported(e);
  actual[static_cast<std::size_t>(DriveSetting::kPosGain)] = 99.0;
  EXPECT_TRUE(compare_drive_settings(2, ep, e, actual).empty());
}

}  // namespace
}  // namespace cdpr
