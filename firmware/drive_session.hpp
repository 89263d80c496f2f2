// Request and answer with ODrives over the buses, one question at a time,
// for the commands that run instead of the loop (`winchctl scan`,
// `winchctl configure-drives`; docs/commissioning.md): start-up code that
// blocks, allocates and throws, never used beside the loop. Time passes
// through a Wait the caller gives: a sleep on a real bus, the simulated
// rig's steps on a virtual clock.
//
// Each question is sent, then the buses are read until its answer or a
// timeout (answer_timeout_s), tries times in all: Get_Version and Get_Error
// (RTR, answered with the same id), an SDO read (RxSdo, answered by a TxSdo
// of the same endpoint), an SDO write (answered from firmware 0.6.11 on, by
// a TxSdo of the written value: ODriveResources' can_restore_config.py
// waits for it only there), a function call (a write to its id, no
// answer awaited). Every frame heard is kept, decoded, with its bus and
// time (heartbeats give the axis state).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "hal/can_bus.hpp"
#include "hal/clock.hpp"
#include "hal/drive_endpoints.hpp"
#include "hal/odrive_can.hpp"

namespace cdpr {

struct HeardFrame {
  std::size_t bus = 0;
  std::int64_t t_ns = 0;
  odrive::Decoded decoded;
};

// What one node said during a scan.
struct NodeReport {
  std::size_t bus = 0;
  std::uint8_t node = 0;
  std::optional<odrive::Version> version;
  std::optional<std::uint64_t> serial_number;  // Address (0.6.9 and later)
  std::optional<odrive::Heartbeat> heartbeat;  // the last one heard, if any
  std::optional<odrive::ErrorStatus> errors;   // Get_Error
  std::uint32_t address_answers = 0;           // > 1: more than one drive on this node id
};

struct DriveSessionSettings {
  double answer_timeout_s = 0.05;
  int tries = 3;
  double step_s = 0.001;  // how often the buses are read while waiting
};

// Whether a firmware answers an SDO write with a TxSdo (0.6.11 and later).
[[nodiscard]] constexpr bool confirms_writes(const odrive::Version& v) noexcept {
  return v.fw_major > 0 || v.fw_minor > 6 || (v.fw_minor == 6 && v.fw_revision >= 11);
}

class DriveSession {
 public:
  using Wait = std::function<void(std::int64_t until_ns)>;  // returns once the clock reads until_ns

  DriveSession(std::vector<CanBus*> buses, const Clock& clock, Wait wait, const DriveSessionSettings& settings = {});

  // A frame on `bus`; a full transmit queue is waited out (up to a second).
  // False: the bus refused it.
  bool send(std::size_t bus, const CanFrame& f);
  // Let `seconds` pass, keeping every frame heard meanwhile.
  void listen(double seconds);

  [[nodiscard]] std::optional<odrive::Version> version(std::size_t bus, std::uint8_t node);
  [[nodiscard]] std::optional<odrive::ErrorStatus> errors(std::size_t bus, std::uint8_t node);
  [[nodiscard]] std::optional<double> read(std::size_t bus, std::uint8_t node, const odrive::EndpointRef& ep);
  // Writes v; with confirm, true only once the TxSdo with that value came.
  [[nodiscard]] bool write(std::size_t bus, std::uint8_t node, const odrive::EndpointRef& ep, double v, bool confirm);
  // Calls a function endpoint (save_configuration, reboot, ...).
  bool call(std::size_t bus, std::uint8_t node, std::uint16_t function_id);

  // Every drive on `bus`: an Address request at the broadcast node (0.6.9
  // and later answer it, configured or not), Get_Version to each node of
  // also_ask (older firmware does not answer Address), listen_s of
  // listening (heartbeats of configured drives), then Get_Version and
  // Get_Error of every node heard. Sorted by node id.
  [[nodiscard]] std::vector<NodeReport> scan(std::size_t bus, double listen_s, std::span<const std::uint8_t> also_ask);

  [[nodiscard]] std::optional<odrive::Heartbeat> last_heartbeat(std::size_t bus, std::uint8_t node) const;
  [[nodiscard]] const std::vector<HeardFrame>& heard() const noexcept { return heard_; }
  [[nodiscard]] std::size_t bus_count() const noexcept { return buses_.size(); }
  [[nodiscard]] const Clock& clock() const noexcept { return clock_; }

 private:
  void pump(std::int64_t until_ns);
  // The index of the first frame heard from `since` on that `match` accepts, waiting up to the timeout.
  template <class Match>
  [[nodiscard]] std::optional<std::size_t> await(std::size_t since, const Match& match);
  template <class Answer>
  [[nodiscard]] std::optional<Answer> ask(std::size_t bus, std::uint8_t node, odrive::Cmd what);

  std::vector<CanBus*> buses_;
  const Clock& clock_;
  Wait wait_;
  DriveSessionSettings settings_;
  std::vector<HeardFrame> heard_;
};

}  // namespace cdpr
