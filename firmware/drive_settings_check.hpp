// What each drive's own settings must be for the rig file to hold, and the
// comparison of what a drive reports (read over SDO at BOOT, issue 12)
// against it, with a refusal that names drive, setting, endpoint, expected
// and actual value. Start-up code: strings allowed, never in the loop.
//
// From the rig file (docs/drives.md, docs/config.md):
//   node id                     can.drives[i].node_id
//   heartbeat / encoder rate    can.heartbeat_period_s, can.encoder_period_s (ms on the drive)
//   watchdog on, its timeout    can.watchdog_timeout_s (0: off, timeout not checked)
//   vel_limit and its switches  drives.vel_limit_rev_per_s, enable_vel_limit,
//                               enable_torque_mode_vel_limit, enable_overspeed_error, vel_limit_tolerance
//   torque soft limits          -/+ drives.torque_lim_Nm (when finite)
//   current soft max, Kt        drives.current_limit_A, torque_constant_Nm_per_A
//   vel_gain                    in every mode: the torque-mode limiter's slope, the velocity loop's gain
//   vel_integrator gain, limit  velocity and position mode (the limit when finite)
//   encoder bandwidth           velocity and position mode (drives.encoder_bandwidth_rad_s)
//   pos_gain, feed-forward scales  position mode (Set_Input_Pos's counts per unit)
// Not compared: the persisted control and input modes (the firmware sets
// both with Set_Controller_Mode at ARMING and at every change of state).
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "control/rig_model.hpp"
#include "hal/can_config.hpp"
#include "hal/drive_endpoints.hpp"

namespace cdpr {

struct ExpectedDriveSetting {
  bool checked = false;  // false: the rig file does not fix it (see above)
  double value = 0.0;    // in the drive's unit (ms for the rates, counts per unit for the scales)
};

using ExpectedDriveSettings = std::array<ExpectedDriveSetting, odrive::kDriveSettingCount>;

// Every setting of drive `index` (cable order) as the rig file has it, in
// the drive's units: what `winchctl configure-drives` writes and what the
// emulated drives report by default. Where the rig file leaves a setting
// open: the ODrive defaults for the persisted modes (POSITION_CONTROL,
// PASSTHROUGH), 0 for the timeout of a watchdog that is off; an unbounded
// limit is the largest float. Throws std::out_of_range for an index beyond can.drives.
[[nodiscard]] std::array<double, odrive::kDriveSettingCount> drive_setting_values(const DriveSettings& drives,
                                                                                  const CanConfig& can,
                                                                                  std::size_t index);

// Of those, the ones drive `index` must report (checked), by the rules
// above. Throws std::out_of_range for an index beyond can.drives.
[[nodiscard]] ExpectedDriveSettings expected_drive_settings(const DriveSettings& drives, const CanConfig& can,
                                                            std::size_t index);

// Whether a reported value is the expected one: exact for bools and
// integers, within the float's rounding (1e-6 relative, 1e-9 absolute) for
// floats.
[[nodiscard]] bool drive_setting_agrees(odrive::SdoType type, double expected, double actual) noexcept;

struct DriveSettingMismatch {
  std::size_t drive = 0;  // cable index
  odrive::DriveSetting setting{};
  std::uint16_t endpoint_id = 0;
  double expected = 0.0;
  std::optional<double> actual;  // nothing: the drive did not answer, or not with a value of the type
};

// The mismatches of one drive's reported values (actual[i]: setting i as
// read, nothing when unread) against `expected`, in DriveSetting order.
[[nodiscard]] std::vector<DriveSettingMismatch> compare_drive_settings(
    std::size_t drive, const odrive::DriveEndpoints& endpoints, const ExpectedDriveSettings& expected,
    const std::array<std::optional<double>, odrive::kDriveSettingCount>& actual);

// "drive 2 (node 2, bus B): axis0.config.can.encoder_msg_rate_ms (endpoint 232): expected 1, got 10"
[[nodiscard]] std::string describe(const DriveSettingMismatch& m, const CanConfig& can);

// The pieces of every message about a drive (BOOT's refusal, winchctl scan
// and configure-drives): "drive 2 (node 2, bus B)"; "firmware 0.6.10 on
// hardware 6.2.0" of a Get_Version answer or of an endpoints file; a
// number in upper-case hex without a prefix, as odrivetool prints serial
// numbers ("3868345A3539") and error bits.
[[nodiscard]] std::string drive_label(std::size_t drive, const CanConfig& can);
[[nodiscard]] std::string firmware_text(const odrive::Version& v);
[[nodiscard]] std::string hardware_text(const odrive::Version& v);
[[nodiscard]] std::string versions_text(const odrive::Version& v);
[[nodiscard]] std::string versions_text(const odrive::DriveEndpoints& e);
[[nodiscard]] std::string hex_text(std::uint64_t v);

}  // namespace cdpr
