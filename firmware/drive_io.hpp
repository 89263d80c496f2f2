// The firmware's side of the buses: the four drives (hal/winch_drive.hpp)
// on their config buses, every frame received handed to the drive it is
// addressed to (or counted as unclaimed or rejected), frames sent and their
// failures counted, the buses' states read for the safety monitor, and the
// drives' encoder estimates turned into one EncoderSample, a missing one
// bridged by prediction. Several config buses may share one CanBus: it is
// drained and read once, through its first config bus. Allocates only in
// its constructor; everything else is noexcept and allocation-free.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "control/cycle.hpp"
#include "control/types.hpp"
#include "firmware/safety_monitor.hpp"
#include "hal/can_bus.hpp"
#include "hal/can_config.hpp"
#include "hal/winch_drive.hpp"

namespace cdpr {

// The frame counters (a part of FirmwareCounters).
struct FrameCounters {
  std::uint64_t frames_rx = 0;
  std::uint64_t frames_unclaimed = 0;  // not for any of our drives (other nodes, unknown ids)
  std::uint64_t frames_rejected = 0;   // for our drives but malformed / non-finite
  std::uint64_t send_failures = 0;
};

// This period's encoder sample and whether a drive's estimate in it is a
// prediction (it missed a period's estimates: the safety monitor's
// geometric rules hold their timers).
struct EncoderReading {
  EncoderSample sample{};
  bool estimate_missing = false;
};

class DriveIo {
 public:
  // buses[i] is the config's bus i. Start-up only: throws
  // std::invalid_argument when a drive is on a bus that is not connected.
  // period_s, encoder_bridge_cycles and compensate_sample_age: the
  // encoder sample's bridging and age (read_encoders()). The counters
  // outlive this.
  DriveIo(const CanConfig& can, std::span<CanBus* const> buses, double period_s, int encoder_bridge_cycles,
          bool compensate_sample_age, FrameCounters& counters);

  void receive_all() noexcept;
  void send(std::size_t bus, const CanFrame& f) noexcept;
  void send_torques(const Vec4& torque_Nm) noexcept;  // one Set_Input_Torque per drive
  // One Set_Controller_Mode(mode, passthrough) per drive.
  void send_mode(odrive::ControlMode mode) noexcept;
  // The drive-loop setpoints, one per drive: Set_Input_Vel (velocity mode)
  // or Set_Input_Pos in the drives' feed-forward scales (position mode).
  // False when a Set_Input_Pos value does not fit its message: nothing is
  // sent to that drive (never wrapped) and the caller faults.
  [[nodiscard]] bool send_setpoints(DriveCommandMode mode, const Vec4& turns, const Vec4& turns_per_s,
                                    const Vec4& torque_Nm, const odrive::FeedForwardScale& scale) noexcept;
  [[nodiscard]] std::span<const BusReading> read_buses() noexcept;
  [[nodiscard]] EncoderReading read_encoders(std::int64_t now_ns) const noexcept;

  [[nodiscard]] const std::array<WinchDrive, kNumCables>& drives() const noexcept { return drives_; }
  // An RTR request for a Get_ message to drive i.
  void request(std::size_t i, odrive::Cmd what) noexcept { send(drives_[i].bus(), drives_[i].request_frame(what)); }
  // Drive i's answers to the BOOT check's requests since the last take.
  [[nodiscard]] DriveAnswers take_answers(std::size_t i) noexcept { return drives_[i].take_answers(); }
  [[nodiscard]] std::size_t bus_count() const noexcept { return buses_.size(); }
  // The first drive for which ready(drive) is false; kNumCables: none.
  template <class Ready>
  [[nodiscard]] int first_drive_not(Ready ready) const noexcept {
    int i = 0;
    while (i < kNumCables && ready(drives_[static_cast<std::size_t>(i)])) ++i;
    return i;
  }

 private:
  [[nodiscard]] bool claim(std::size_t bus, const TimedFrame& f) noexcept;  // false: no drive of ours

  std::vector<CanBus*> buses_;
  std::array<WinchDrive, kNumCables> drives_;
  std::vector<TimedFrame> rx_buffer_;
  // distinct_bus_[b]: config bus b is the first on its CanBus.
  std::vector<bool> distinct_bus_;
  std::vector<BusReading> bus_readings_;
  double period_s_, encoder_period_s_;
  int encoder_bridge_cycles_;
  bool compensate_sample_age_;
  FrameCounters& counters_;
};

}  // namespace cdpr
