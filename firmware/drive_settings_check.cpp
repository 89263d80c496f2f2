// The drives' settings against the rig file. Behaviour: firmware/drive_settings_check.hpp.
#include "firmware/drive_settings_check.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace cdpr {
namespace {

using odrive::DriveSetting;

constexpr double kFloatMax = 3.4028234663852886e38;

double ms(double s) { return std::round(s * 1000.0); }

// Shortest text that reads back as the same double; whole numbers as integers.
std::string number(double v) {
  if (std::isfinite(v) && v == std::trunc(v) && std::fabs(v) < 1e15) return std::to_string(static_cast<long long>(v));
  for (int digits = 1; digits <= 17; ++digits) {
    std::ostringstream os;
    os.precision(digits);
    os << v;
    if (std::stod(os.str()) == v) return os.str();
  }
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

std::array<double, odrive::kDriveSettingCount> drive_setting_values(const DriveSettings& d, const CanConfig& can,
                                                                    std::size_t index) {
  const DriveConfig& drive = can.drives.at(index);
  std::array<double, odrive::kDriveSettingCount> v{};
  const auto put = [&v](DriveSetting s, double x) { v[static_cast<std::size_t>(s)] = x; };
  put(DriveSetting::kNodeId, drive.node_id);
  put(DriveSetting::kHeartbeatRateMs, ms(can.heartbeat_period_s));
  put(DriveSetting::kEncoderRateMs, ms(can.encoder_period_s));
  put(DriveSetting::kEnableWatchdog, can.watchdog_timeout_s > 0.0 ? 1.0 : 0.0);
  put(DriveSetting::kWatchdogTimeout, can.watchdog_timeout_s);  // 0 when off (then not checked)
  put(DriveSetting::kVelLimit, d.vel_limit_rev_per_s);
  put(DriveSetting::kEnableVelLimit, d.enable_vel_limit ? 1.0 : 0.0);
  put(DriveSetting::kEnableTorqueModeVelLimit, d.enable_torque_mode_vel_limit ? 1.0 : 0.0);
  put(DriveSetting::kEnableOverspeedError, d.enable_overspeed_error ? 1.0 : 0.0);
  put(DriveSetting::kVelLimitTolerance, d.vel_limit_tolerance);
  // An unbounded torque: the largest float (ODrive's inf is not an SDO float).
  const double torque_lim_Nm = std::isfinite(d.torque_lim_Nm) && d.torque_lim_Nm < 1e29 ? d.torque_lim_Nm : kFloatMax;
  put(DriveSetting::kTorqueSoftMin, -torque_lim_Nm);
  put(DriveSetting::kTorqueSoftMax, torque_lim_Nm);
  put(DriveSetting::kCurrentSoftMax, d.current_limit_A);
  put(DriveSetting::kTorqueConstant, d.torque_constant_Nm_per_A);
  put(DriveSetting::kControlMode, static_cast<double>(odrive::ControlMode::kPositionControl));  // ODrive defaults
  put(DriveSetting::kInputMode, static_cast<double>(odrive::InputMode::kPassthrough));
  put(DriveSetting::kPosGain, d.pos_gain_per_s);
  put(DriveSetting::kVelGain, d.vel_gain_Nm_s_per_rev);
  put(DriveSetting::kVelIntegratorGain, d.vel_integrator_gain_Nm_per_rev);
  put(DriveSetting::kVelIntegratorLimit, std::isfinite(d.vel_integrator_limit_Nm) && d.vel_integrator_limit_Nm < 1e29
                                             ? d.vel_integrator_limit_Nm
                                             : kFloatMax);
  put(DriveSetting::kInputVelScale, std::round(1.0 / d.input_vel_scale_rev_per_s_per_lsb));
  put(DriveSetting::kInputTorqueScale, std::round(1.0 / d.input_torque_scale_Nm_per_lsb));
  put(DriveSetting::kEncoderBandwidth, d.encoder_bandwidth_rad_s);
  return v;
}

ExpectedDriveSettings expected_drive_settings(const DriveSettings& d, const CanConfig& can, std::size_t index) {
  const std::array<double, odrive::kDriveSettingCount> v = drive_setting_values(d, can, index);
  ExpectedDriveSettings e{};
  const auto check = [&](DriveSetting s) { e[static_cast<std::size_t>(s)] = {true, v[static_cast<std::size_t>(s)]}; };
  for (DriveSetting s :
       {DriveSetting::kNodeId, DriveSetting::kHeartbeatRateMs, DriveSetting::kEncoderRateMs,
        DriveSetting::kEnableWatchdog, DriveSetting::kVelLimit, DriveSetting::kEnableVelLimit,
        DriveSetting::kEnableTorqueModeVelLimit, DriveSetting::kEnableOverspeedError, DriveSetting::kVelLimitTolerance,
        DriveSetting::kCurrentSoftMax, DriveSetting::kTorqueConstant, DriveSetting::kVelGain})
    check(s);
  if (can.watchdog_timeout_s > 0.0) check(DriveSetting::kWatchdogTimeout);
  if (std::isfinite(d.torque_lim_Nm) && d.torque_lim_Nm < 1e29) {
    check(DriveSetting::kTorqueSoftMin);
    check(DriveSetting::kTorqueSoftMax);
  }
  if (d.mode != DriveCommandMode::kTorque) {
    check(DriveSetting::kVelIntegratorGain);
    if (std::isfinite(d.vel_integrator_limit_Nm) && d.vel_integrator_limit_Nm < 1e29)
      check(DriveSetting::kVelIntegratorLimit);
    check(DriveSetting::kEncoderBandwidth);  // the drive's own loops run on its PLL's estimate
  }
  if (d.mode == DriveCommandMode::kPosition) {
    check(DriveSetting::kPosGain);
    check(DriveSetting::kInputVelScale);
    check(DriveSetting::kInputTorqueScale);
  }
  return e;
}

bool drive_setting_agrees(odrive::SdoType type, double expected, double actual) noexcept {
  if (type != odrive::SdoType::kFloat) return actual == expected;
  return std::fabs(actual - expected) <= 1e-9 + 1e-6 * std::fabs(expected);
}

std::vector<DriveSettingMismatch> compare_drive_settings(
    std::size_t drive, const odrive::DriveEndpoints& endpoints, const ExpectedDriveSettings& expected,
    const std::array<std::optional<double>, odrive::kDriveSettingCount>& actual) {
  std::vector<DriveSettingMismatch> out;
  for (std::size_t i = 0; i < odrive::kDriveSettingCount; ++i) {
    if (!expected[i].checked) continue;
    const auto s = static_cast<DriveSetting>(i);
    const odrive::EndpointRef& ep = endpoints.at(s);
    if (actual[i] && drive_setting_agrees(ep.type, expected[i].value, *actual[i])) continue;
    out.push_back({drive, s, ep.id, expected[i].value, actual[i]});
  }
  return out;
}

std::string drive_label(std::size_t drive, const CanConfig& can) {
  std::string s = "drive " + std::to_string(drive);
  if (drive < can.drives.size()) {
    const DriveConfig& d = can.drives[drive];
    s += " (node " + std::to_string(d.node_id);
    if (d.bus < can.buses.size()) s += ", bus " + can.buses[d.bus].name;
    s += ")";
  }
  return s;
}

namespace {

std::string triple(std::uint8_t a, std::uint8_t b, std::uint8_t c) {
  return std::to_string(a) + "." + std::to_string(b) + "." + std::to_string(c);
}

}  // namespace

std::string firmware_text(const odrive::Version& v) { return triple(v.fw_major, v.fw_minor, v.fw_revision); }
std::string hardware_text(const odrive::Version& v) { return triple(v.hw_major, v.hw_minor, v.hw_variant); }

std::string versions_text(const odrive::Version& v) {
  return "firmware " + firmware_text(v) + " on hardware " + hardware_text(v);
}

std::string versions_text(const odrive::DriveEndpoints& e) {
  return "firmware " + triple(e.fw[0], e.fw[1], e.fw[2]) + " on hardware " + triple(e.hw[0], e.hw[1], e.hw[2]);
}

std::string hex_text(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%llX", static_cast<unsigned long long>(v));
  return buf;
}

std::string describe(const DriveSettingMismatch& m, const CanConfig& can) {
  std::string s = drive_label(m.drive, can);
  s += ": " + std::string(odrive::endpoint_path(m.setting)) + " (endpoint " + std::to_string(m.endpoint_id) +
       "): expected " + number(m.expected) + ", got " + (m.actual ? number(*m.actual) : std::string("no valid answer"));
  return s;
}

}  // namespace cdpr
