// The check of every drive before arming (issue 12; docs/drives.md,
// "Checks at BOOT"): who answers on each node id, with which firmware and
// board, and whether its settings are the rig file's. Runs in BOOT, one
// step() per period, over the same buses as the loop; allocates only in its
// constructor, never throws, locks or logs.
//
// 1. Identify, all drives at once: a Get_Version request (RTR) to every
//    drive, and, on a bus where the rig file records a serial number, one
//    Address request at the broadcast node (every ODrive >= 0.6.9 on the
//    bus answers it with its node id and serial number). Answers are
//    collected over a window (window_s, at least two periods); a drive that
//    gave no version is asked again (tries in all, counted from its first
//    heartbeat: a drive not heard from yet is still booting, or its process
//    not up in a HIL session, and BOOT's own timeout ends that wait).
//    Address is asked once:
//    a second request would make every drive on the bus answer twice.
//    More than one version or address answer for one node in a window:
//    two drives answer for that node id.
// 2. Read, each drive on its own: one RxSdo read at a time of every setting
//    the rig file fixes (firmware/drive_settings_check.hpp), the endpoint
//    id and type from the endpoints file; the next read goes out in the
//    period its answer came. No answer within answer_timeout_s: asked
//    again (tries in all).
// 3. Compare: every setting that differs is kept (the refusal lists them
//    all), not only the first.
//
// A drive's check ends at its first protocol failure (below); the check is
// done when every drive's is. The firmware refuses to arm unless it passed.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "firmware/drive_io.hpp"
#include "firmware/drive_settings_check.hpp"
#include "firmware/firmware_config.hpp"
#include "hal/drive_endpoints.hpp"

namespace cdpr {

// Numbered, stable: the detail of FirmwareFault::kDriveCheck. Only append.
enum class DriveCheckFailure : std::uint8_t {
  kNone = 0,
  kNoVersion = 1,         // no answer to Get_Version
  kVersionMismatch = 2,   // Get_Version names another firmware or board than the endpoints file
  kDuplicateNode = 3,     // more than one answer to one request: two drives on one node id
  kNoAnswer = 4,          // no answer to an SDO read
  kWrongEndpoint = 5,     // an SDO answer for another endpoint than the one asked
  kShortAnswer = 6,       // an SDO answer with fewer value bytes than the endpoint's type
  kBadValue = 7,          // an SDO answer whose bytes are no value of the endpoint's type
  kUnexpectedAnswer = 8,  // an SDO answer while nothing was asked
  kSettingMismatch = 9,   // settings differ from the rig file's
  kNoSerial = 10,         // the rig file records a serial number; the drive gave none (Address, >= 0.6.9)
  kSerialMismatch = 11,   // the drive's serial number is not the one the rig file records
};

[[nodiscard]] const char* drive_check_failure_name(DriveCheckFailure f) noexcept;

struct DriveCheckSettings {
  double window_s = 0.01;          // collect Get_Version / Address answers this long (at least 2 periods)
  double answer_timeout_s = 0.02;  // an SDO read unanswered this long is asked again
  int tries = 3;                   // requests per question before it fails
};

// One drive's check, as far as it went.
struct DriveCheckRecord {
  DriveCheckFailure failure = DriveCheckFailure::kNone;
  bool done = false;
  bool version_seen = false;
  odrive::Version version{};
  bool serial_seen = false;
  std::uint64_t serial_number = 0;
  // The read a protocol failure happened at: its setting, the endpoint
  // asked and the one answered (kWrongEndpoint, kUnexpectedAnswer).
  odrive::DriveSetting setting{};
  std::uint16_t asked_endpoint = 0, got_endpoint = 0;
  std::uint8_t got_value_bytes = 0;  // kShortAnswer
  std::uint32_t requests = 0;        // of the question it failed at
  std::uint32_t answers = 0;         // to one request, at kDuplicateNode
  std::array<std::optional<double>, odrive::kDriveSettingCount> actual{};
  std::array<bool, odrive::kDriveSettingCount> differs{};
};

class DriveCheck {
 public:
  // Start-up only. Without config.drive_endpoints the check is disabled
  // (enabled() false) and passes at once.
  DriveCheck(const FirmwareConfig& config, double period_s, const DriveCheckSettings& settings = {});

  [[nodiscard]] bool enabled() const noexcept { return endpoints_.has_value(); }
  // One period (BOOT): take the drives' answers, send what is due.
  void step(DriveIo& io, std::int64_t now_ns) noexcept;

  [[nodiscard]] bool done() const noexcept { return !enabled() || done_; }
  [[nodiscard]] bool passed() const noexcept { return done() && first_failed() < 0; }
  // The first drive (cable order) whose check failed; -1: none (so far).
  [[nodiscard]] int first_failed() const noexcept;
  [[nodiscard]] const DriveCheckRecord& record(std::size_t i) const noexcept { return records_[i]; }
  [[nodiscard]] const ExpectedDriveSettings& expected(std::size_t i) const noexcept { return expected_[i]; }
  // Valid when enabled().
  [[nodiscard]] const odrive::DriveEndpoints& endpoints() const noexcept { return *endpoints_; }

 private:
  enum class Phase : std::uint8_t { kStart, kIdentify, kRead, kDone };
  struct Progress {
    Phase phase = Phase::kStart;
    std::int64_t asked_ns = 0;  // the last request
    int tries = 0;              // requests of the present question
    std::size_t next = 0;       // index into reads_ of the setting being read
    bool answered = false;      // the present read has its answer
    std::uint16_t last_answered = 0;
    bool any_answered = false;
    std::uint32_t spare_answers = 0;  // late answers to the repeats of the last answered read
    std::uint32_t versions = 0;       // this window's
    std::uint32_t addresses = 0;      // since the Address request
  };

  void identify(DriveIo& io, std::int64_t now_ns) noexcept;
  void end_identify(std::size_t i) noexcept;
  void read(DriveIo& io, std::size_t i, const DriveAnswers& a, std::int64_t now_ns) noexcept;
  void ask(DriveIo& io, std::size_t i, std::int64_t now_ns) noexcept;
  void fail(std::size_t i, DriveCheckFailure f) noexcept;
  void compare(std::size_t i) noexcept;

  std::optional<odrive::DriveEndpoints> endpoints_;
  CanConfig can_;
  DriveCheckSettings settings_;
  std::int64_t window_ns_, timeout_ns_;
  std::array<ExpectedDriveSettings, kNumCables> expected_{};
  // The settings each drive is asked for, in DriveSetting order.
  std::array<std::array<odrive::DriveSetting, odrive::kDriveSettingCount>, kNumCables> reads_{};
  std::array<std::size_t, kNumCables> read_count_{};
  std::array<DriveCheckRecord, kNumCables> records_{};
  std::array<Progress, kNumCables> progress_{};
  std::int64_t identify_since_ns_ = 0;
  int identify_tries_ = 0;
  bool done_ = false;
};

// The refusal, one line per finding (start-up code, after the loop):
//   drive 2 (node 2, bus B): axis0.config.can.encoder_msg_rate_ms (endpoint 232): expected 1, got 10
//   drive 0 (node 0, bus A): firmware 0.6.9 on hardware 6.2.0, but config/odrive/fw0.6.10-hw6.2.0.json is for 0.6.10
//   on 6.2.0
[[nodiscard]] std::vector<std::string> describe_drive_check(const DriveCheck& check, const CanConfig& can);

}  // namespace cdpr
