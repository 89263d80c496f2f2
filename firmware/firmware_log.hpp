// The firmware's per-period CSV log: one row for every control period, from
// BOOT to the last period, written by a TelemetryLog writer thread (the loop
// only copies a row into the ring).
//
// Over a real bus the firmware logs only what it knows (estimates,
// references, commands, timing). `winchsim serve` writes the true state to
// its own log; both carry `mono_s`, CLOCK_MONOTONIC seconds, which two
// processes on one host share, so tools/join_logs.py can put the true state
// beside the firmware's row. `winchctl --sim` writes both in one file.
//
// Column names and meanings are those of `winchsim run` where they overlap
// (t_s is the trajectory time, xd_m.. the reference, T1_N.. the commanded
// tensions, dhx_N.. the observer's estimate, L1_m.. the measured lengths,
// xe_m.. the forward-kinematics estimate); `t_s` is `nan` before TRACKING.
// `k` is the period index: a dropped row shows as a gap in k, and the count
// of dropped rows is in the metrics JSON.
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>

#include "firmware/firmware.hpp"

namespace cdpr {

struct FirmwareLogRow {
  std::uint64_t k = 0;  // period index since the loop started
  double mono_s = 0.0;  // wake-up time (CLOCK_MONOTONIC; virtual time in --sim)
  double fw_t_s = 0.0;  // since the firmware's first period
  double t_s = 0.0;     // trajectory time; NaN before TRACKING
  std::uint8_t state = 0;
  std::uint16_t fault = 0;
  std::array<double, 3> p_WD_m{}, v_WD_mps{}, p_WG_est_m{}, v_WG_est_mps{}, d_hat_N{};
  std::array<double, 4> tension_cmd_N{}, torque_cmd_Nm{}, length_m{};
  double fk_residual_m = 0.0;
  bool tension_feasible = true;
  bool overran = false;
  double wake_us = 0.0;       // wake-up latency of this period (0 on a virtual clock)
  double rx_to_tx_us = -1.0;  // see FirmwareTelemetry
  // The drives' last diagnostics (DriveDiagnostics; NaN until answered).
  std::array<double, 4> fet_C{}, motor_C{}, bus_V{}, bus_A{}, electrical_W{}, mechanical_W{};
};

// The simulated rig's true state at the firmware's period (winchctl --sim).
// tension_N: the tensions the cables carry in the plant, at the start of the
// rig's step of this period (half a period before the firmware's instant),
// logged as Tt1_N.. right after the commanded T1_N..
struct TruthLogRow {
  std::array<double, 3> p_WG_m{}, v_WG_mps{}, d_true_N{};
  std::array<double, 4> tension_N{};
  bool held = false;  // resting on the home support (not yet lifted)
};

struct SimLogRow {
  FirmwareLogRow fw;
  TruthLogRow truth;
};

[[nodiscard]] FirmwareLogRow make_firmware_log_row(const FirmwareTelemetry& tm, std::uint64_t k, std::int64_t now_ns,
                                                   double wake_us) noexcept;

[[nodiscard]] const char* firmware_log_header() noexcept;
void write_firmware_log_row(std::FILE* f, const FirmwareLogRow& r);
// The firmware's columns with the true tensions Tt1_N..Tt4_N after T4_N,
// then x_m.. vx_mps.. dx_N.. held.
[[nodiscard]] const char* sim_log_header() noexcept;
void write_sim_log_row(std::FILE* f, const SimLogRow& r);

}  // namespace cdpr
