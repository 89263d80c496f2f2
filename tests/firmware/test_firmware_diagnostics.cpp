// The drives' diagnostics through the whole firmware against the emulated
// ODrives: temperatures, bus voltage and current and powers asked at a low
// rate and kept; a motor over its limit landed while its drive still gives
// torque; the motor supply cut on every drive reported as such; a drive's
// own account (Get_Error) of the fault it caused.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "app/sim_run.hpp"
#include "loader/config.hpp"
#include "rig_configs.hpp"

namespace cdpr {
namespace {

FirmwareSimResult run(const std::function<void(RigConfig&)>& edit, const RigFaults& faults, double tracking_s = 4.0,
                      bool brakes = false) {
  RigConfig cfg = testing::rig_with_tuned_gains("paper", brakes);
  if (edit) edit(cfg);
  const Scenario sc = make_scenario("paper-smooth", cfg.model);
  FirmwareSimOptions opt;
  opt.firmware.tracking_duration_s = tracking_s;
  opt.keep_log = false;
  opt.faults = faults;
  opt.max_run_s = tracking_s + 10.0;
  return run_firmware_sim(cfg, sc, opt);
}

TEST(FirmwareDiagnostics, EveryDrivesTemperaturesBusAndPowersAreAskedAtALowRateAndKept) {
  const FirmwareSimResult r = run({}, {});
  ASSERT_EQ(r.final_state, FirmwareState::kStopped) << firmware_fault_name(r.fault);
  const DiagnosticsSummary& d = r.diagnostics;
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(d.max_motor_C[i], 40.0) << i;  // sim.drives.motor_temperature_C
    EXPECT_EQ(d.max_fet_C[i], 40.0) << i;
    EXPECT_EQ(d.min_bus_V[i], 24.0) << i;  // sim.drives.bus_voltage_V
    EXPECT_EQ(d.max_bus_V[i], 24.0) << i;
    EXPECT_GT(d.max_electrical_W[i], 0.1) << i;  // the winches lift the grab: mechanical power
  }
}

TEST(FirmwareDiagnostics, WithoutAPeriodNothingIsAsked) {
  const FirmwareSimResult r = run([](RigConfig& c) { c.can.diagnostics_period_s = 0.0; }, {}, 1.0);
  ASSERT_EQ(r.final_state, FirmwareState::kStopped);
  EXPECT_TRUE(std::isnan(r.diagnostics.max_motor_C[0]));
}

TEST(FirmwareDiagnostics, AMotorOverItsLimitIsLandedWhileItsDriveStillGivesTorque) {
  RigFaults f;
  f.motor_heating_axis = 2;
  f.motor_heating_from_s = 2.0;
  f.motor_heating_C_per_s = 40.0;  // 40 C to 80 C in a second
  const FirmwareSimResult r = run([](RigConfig& c) { c.safety.motor_temperature_max_C = 80.0; }, f);
  EXPECT_EQ(r.fault, FirmwareFault::kMotorTemperature);
  EXPECT_EQ(r.fault_drive, 2);
  EXPECT_EQ(r.reaction, FaultReaction::kLand);
  EXPECT_EQ(r.final_state, FirmwareState::kFault);
  EXPECT_FALSE(r.floor_hit);  // landed, not dropped
  EXPECT_GE(r.fault_at_s, 3.0);
  EXPECT_LT(r.fault_at_s, 3.0 + 0.2);  // within two diagnostics periods of the limit
  ASSERT_TRUE(r.fault_errors.has_value());
  EXPECT_EQ(r.fault_errors->active_errors, 0u);  // the drive itself had not cut out
}

TEST(FirmwareDiagnostics, TheMotorSupplyCutOnEveryDriveIsMotorPowerLostNotOneDrivesError) {
  for (const bool brakes : {false, true}) {
    RigFaults f;
    f.motor_power_cut_at_s = 3.0;
    const FirmwareSimResult r = run([](RigConfig& c) { c.safety.bus_voltage_min_V = 12.0; }, f, 4.0, brakes);
    EXPECT_EQ(r.fault, FirmwareFault::kMotorPowerLost) << brakes << " " << firmware_fault_name(r.fault);
    EXPECT_EQ(r.fault_drive, -1) << brakes;
    EXPECT_EQ(r.final_state, FirmwareState::kFault) << brakes;
    EXPECT_EQ(r.reaction, brakes ? FaultReaction::kDisarmOnBrakes : FaultReaction::kDisarm) << brakes;
    EXPECT_LT(r.fault_reaction_s, 0.2) << brakes;  // disarmed at once, not held open loop
  }
}

TEST(FirmwareDiagnostics, OneDrivesOwnUnderVoltageStaysThatDrivesError) {
  RigFaults f;
  f.error_axis = 1;
  f.error_at_s = 3.0;
  f.error_code = static_cast<std::uint32_t>(odrive::ODriveError::kDcBusUnderVoltage);
  const FirmwareSimResult r = run({}, f);
  EXPECT_EQ(r.fault, FirmwareFault::kDriveError);
  EXPECT_EQ(r.fault_drive, 1);
}

TEST(FirmwareDiagnostics, ADriveFaultCarriesTheDrivesOwnActiveErrorsAndDisarmReason) {
  RigFaults f;
  f.error_axis = 3;
  f.error_at_s = 3.0;  // DRV_FAULT: the drive disarms itself
  const FirmwareSimResult r = run({}, f, 4.0, /*brakes=*/true);
  EXPECT_EQ(r.fault, FirmwareFault::kDriveError);
  ASSERT_TRUE(r.fault_errors.has_value());
  EXPECT_TRUE(odrive::has_error(r.fault_errors->active_errors, odrive::ODriveError::kDrvFault));
  // The reason of its own disarm, not the Estop that followed it.
  EXPECT_EQ(r.fault_errors->disarm_reason, static_cast<std::uint32_t>(odrive::ODriveError::kDrvFault));
}

}  // namespace
}  // namespace cdpr
