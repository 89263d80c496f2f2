// Replay: the firmware's estimator run on a recorded candump log
// (`winchctl --candump`, or `candump -l` on the rig's buses). Offline: it
// allocates, and a malformed file throws, naming the file and the line.
//
//   winchctl --config config/paper.yaml --replay run.log --log replay.csv [--can can0,can1] [--rate HZ]
//
// The frames are fed in file order to four WinchDrive objects made from the
// config (node ids, buses, winch parameters), exactly as the firmware's
// receive path hands them over. Interfaces map onto the config's buses:
//   * an explicit list (ReplayOptions::interfaces, `--can` of the replay): bus
//     b is interfaces[min(b, n - 1)], as `winchctl --can` maps them; frames on
//     other interfaces are counted and skipped;
//   * else, when every interface in the file is named like a config bus
//     (`winchctl --sim --candump` names them so): by name;
//   * else in order of first appearance in the file (bus b is the b-th
//     interface; fewer interfaces than buses: the last is shared, as with
//     `--can`; more: refused).
// Homing: at the first frame after which every drive has reported an encoder
// estimate, the ControlCycle is homed with the grab at the configured home
// (rig.home_m), as the firmware assumes at power-up. (The firmware also waits
// for every heartbeat; on a rig at rest the encoders read the same.)
// Evaluations, from the homing frame on:
//   * default: at every frame that completes a set of fresh encoder
//     estimates (every drive has reported once since the last evaluation),
//     stamped with that frame's time; a set still incomplete when an
//     estimate comes more than half an encoder period after its first is
//     evaluated as it is (stamped with its last estimate's time) before
//     that estimate starts the next, so one late or lost frame does not
//     shift every later set by a drive; the period of the control math is the
//     time since the last evaluation rounded to a whole number of the
//     config's can.encoder_period_s (the drives send cyclically; bus
//     arbitration only jitters the arrival);
//   * rate_hz > 0: at home + k / rate_hz on the log's clock, before the
//     first line stamped after that time, with period 1 / rate_hz.
// Each evaluation reads the drives' latest encoder turns and rates into the
// ControlCycle and calls ControlCycle::observe() with the tensions of the
// latest Set_Input_Torque frame seen for each drive (motor torque -> tension,
// control/winch_units.hpp; zero before the first): lengths, forward
// kinematics, velocity, and the disturbance observer of `controller` driven
// by the tensions the firmware commanded. The observer starts at homing
// (the firmware starts its own at TRACKING entry), so during TRACKING the
// two estimates agree once the start has decayed (time constant m / rho).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "control/controller.hpp"
#include "control/cycle.hpp"
#include "control/types.hpp"
#include "firmware/firmware_config.hpp"
#include "hal/candump.hpp"

namespace cdpr {

// A candump log file, line by line. Blank lines and lines starting with '#'
// are skipped; a malformed line throws std::runtime_error
// "FILE:LINE: MESSAGE (column C): THE LINE".
class CandumpFileReader {
 public:
  explicit CandumpFileReader(const std::filesystem::path& path);  // throws if it cannot be opened
  // The next frame line; false at the end of the file. entry.iface views the
  // reader's current line: valid until the next call.
  bool next(CandumpEntry& entry);
  [[nodiscard]] std::size_t line_number() const noexcept { return line_no_; }
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }

 private:
  std::filesystem::path path_;
  std::ifstream in_;
  std::string line_;
  std::size_t line_no_ = 0;
};

struct CandumpFileFrame {
  std::int64_t time_ns = 0;
  std::string iface;
  CanFrame frame{};
  std::size_t line = 0;  // 1-based line number in the file
};

// The whole file (tests, small logs). Throws as CandumpFileReader does.
[[nodiscard]] std::vector<CandumpFileFrame> read_candump_file(const std::filesystem::path& path);

struct ReplayOptions {
  std::vector<std::string>
      interfaces;        // config bus b -> interfaces[min(b, n-1)]; empty: by name, else first appearance
  double rate_hz = 0.0;  // > 0: fixed evaluation rate; 0: at every complete set of encoder estimates
  ControllerKind controller = ControllerKind::kDoNftsmc;  // whose observer (gain rho) runs
  CycleSettings cycle{};
};

struct ReplayRow {
  double t_s = 0.0;  // the log's time of this evaluation (CLOCK_MONOTONIC seconds for a winchctl recording)
  Vec4 length_m = Vec4::Zero();
  Vec3 p_WG_est_m = Vec3::Zero();
  Vec3 v_WG_est_mps = Vec3::Zero();
  double fk_residual_m = 0.0;
  std::uint8_t fk_flags = 0;
  Vec3 d_hat_N = Vec3::Zero();
  Vec4 tension_cmd_N = Vec4::Zero();  // latest commanded before this evaluation (acting now)
};

struct ReplaySummary {
  std::vector<std::string> bus_interfaces;   // config bus b -> the log's interface ("" if absent from the file)
  std::string mapping;                       // "explicit", "by name" or "first appearance"
  std::vector<std::string> file_interfaces;  // in order of first appearance
  std::uint64_t frames = 0;                  // frame lines read
  std::uint64_t frames_other_iface = 0;      // on an interface that carries no config bus
  std::uint64_t frames_used = 0;             // heartbeats, estimates, errors used by a drive
  std::uint64_t frames_commands = 0;         // host -> drive commands to one of the drives (torques included)
  std::uint64_t frames_torque = 0;           // Set_Input_Torque to one of the drives
  std::uint64_t frames_rejected = 0;         // for a drive, but malformed, non-finite or not a drive's message
  std::uint64_t frames_unclaimed = 0;        // for no drive of the config (other nodes, extended ids, error frames)
  std::uint64_t evaluations = 0;             // rows
  bool homed = false;
  double first_t_s = 0.0, last_t_s = 0.0, home_t_s = 0.0;
  double max_fk_residual_m = 0.0;
  ReplayRow last{};
};

// Runs the replay, handing each evaluation to on_row (may be empty). Throws
// std::runtime_error for a malformed file (file:line), an interface mapping
// that does not fit the config, or bad options.
ReplaySummary replay_candump(const FirmwareConfig& config, const std::filesystem::path& log,
                             const ReplayOptions& options, const std::function<void(const ReplayRow&)>& on_row);

// The replay CSV: t_s,L1_m..L4_m,xe_m,ye_m,ze_m,vxe_mps,vye_mps,vze_mps,
// fk_residual_m,dhx_N,dhy_N,dhz_N,T1_N..T4_N (names as in the firmware's
// log, except t_s: the log's time, see ReplayRow).
[[nodiscard]] const char* replay_csv_header() noexcept;
void write_replay_csv_row(std::FILE* f, const ReplayRow& r);

}  // namespace cdpr
