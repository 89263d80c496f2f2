// The CAN bus as the firmware sees it: one interface, implemented by
// SocketCanBus (a kernel CAN_RAW socket: can0, vcan0) and by VirtualBus (an
// in-process bus for deterministic, faster-than-real-time simulation).
//
// Rules for implementations: send() never blocks (a full transmit queue is
// counted and reported, not waited on); drain() never blocks; only
// receive() may wait, and only until its absolute deadline. No heap
// allocation after construction. No exceptions after construction.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>

#include "hal/can_frame.hpp"

namespace cdpr {

// ISO 11898 fault confinement state of the controller behind the bus.
enum class BusState : std::uint8_t {
  kErrorActive = 0,   // normal
  kErrorWarning = 1,  // an error counter passed 96
  kErrorPassive = 2,  // an error counter passed 127
  kBusOff = 3,        // transmit error counter passed 255: the node is off the bus
};

[[nodiscard]] constexpr std::string_view bus_state_name(BusState s) noexcept {
  switch (s) {
    case BusState::kErrorActive: return "error-active";
    case BusState::kErrorWarning: return "error-warning";
    case BusState::kErrorPassive: return "error-passive";
    case BusState::kBusOff: return "bus-off";
  }
  return "unknown";
}

enum class SendResult : std::uint8_t {
  kQueued = 0,     // handed to the kernel / virtual wire
  kQueueFull = 1,  // ENOBUFS / EAGAIN: dropped and counted (tx_dropped)
  kBusOff = 2,     // controller is bus-off: dropped and counted
  kError = 3,      // any other failure: dropped and counted (tx_errors)
  kInvalid = 4,    // frame not sendable (is_error set, dlc > 8, id out of range)
};

struct BusCounters {
  std::uint64_t tx_frames = 0;
  std::uint64_t tx_dropped = 0;       // queue full (ENOBUFS/EAGAIN) or bus-off
  std::uint64_t tx_errors = 0;        // other send failures
  std::uint64_t rx_frames = 0;        // data/RTR frames delivered
  std::uint64_t rx_overflow = 0;      // frames the receive queue lost (SO_RXQ_OVFL)
  std::uint64_t rx_error_frames = 0;  // error frames received (CAN_ERR_FLAG)
  std::uint64_t bus_off_events = 0;
  std::uint64_t error_passive_events = 0;
  std::uint64_t controller_overflow_events = 0;  // CAN_ERR_CRTL_RX/TX_OVERFLOW
  // Worst-case wire bits (worst_case_frame_bits) of the frames counted in
  // tx_frames / rx_frames: bus load = (tx_bits + rx_bits) / (bitrate * time)
  // for the traffic this end sees.
  std::uint64_t tx_bits = 0;
  std::uint64_t rx_bits = 0;
};

class CanBus {
 public:
  virtual ~CanBus() = default;

  // Name of the interface ("vcan0", "virtual:A"), for logs.
  [[nodiscard]] virtual std::string_view name() const noexcept = 0;

  // Queue one frame; never blocks.
  [[nodiscard]] virtual SendResult send(const CanFrame& frame) noexcept = 0;

  // Move up to out.size() frames that have already arrived into `out`;
  // never blocks. Error frames update state and counters and are not
  // returned. Returns the number of frames written.
  [[nodiscard]] virtual std::size_t drain(std::span<TimedFrame> out) noexcept = 0;

  // Wait until a frame arrives or the absolute deadline (ns, the bus's
  // clock) passes. Returns true and fills `out` if a frame arrived.
  [[nodiscard]] virtual bool receive(TimedFrame& out, std::int64_t deadline_ns) noexcept = 0;

  [[nodiscard]] virtual BusState state() const noexcept = 0;
  [[nodiscard]] virtual const BusCounters& counters() const noexcept = 0;
};

}  // namespace cdpr
