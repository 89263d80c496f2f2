#include "firmware/bus_budget.hpp"

#include <algorithm>

#include "hal/odrive_can.hpp"

namespace cdpr {

std::vector<BusBudget> bus_budget(const CanConfig& can, double rate_hz, std::span<const std::size_t> iface_of_bus,
                                  std::span<const std::string> iface_names, DriveCommandMode mode) {
  const std::size_t n_bus = can.buses.size();
  auto iface = [&](std::size_t b) { return iface_of_bus.empty() ? b : iface_of_bus[b]; };
  std::size_t n_iface = 0;
  for (std::size_t b = 0; b < n_bus; ++b) n_iface = std::max(n_iface, iface(b) + 1);
  std::vector<BusBudget> out(n_iface);
  for (std::size_t i = 0; i < n_iface; ++i) {
    out[i].name = i < iface_names.size() ? iface_names[i] : std::string();
    out[i].bitrate_bps = 0;
  }
  for (std::size_t b = 0; b < n_bus; ++b) {
    BusBudget& o = out[iface(b)];
    if (o.name.empty()) o.name = can.buses[b].name;
    // One interface carries one bitrate; take the lowest if they differ.
    o.bitrate_bps = o.bitrate_bps == 0 ? can.buses[b].bitrate_bps : std::min(o.bitrate_bps, can.buses[b].bitrate_bps);
  }
  const double setpoint_bits =
      mode == DriveCommandMode::kTorque     ? worst_case_frame_bits(odrive::encode(0, odrive::SetInputTorque{}))
      : mode == DriveCommandMode::kVelocity ? worst_case_frame_bits(odrive::encode(0, odrive::SetInputVel{}))
                                            : worst_case_frame_bits(odrive::encode(0, odrive::SetInputPos{}));
  const double estimate_bits = worst_case_frame_bits(odrive::encode(0, odrive::EncoderEstimates{}));
  const double heartbeat_bits = worst_case_frame_bits(odrive::encode(0, odrive::Heartbeat{}));
  // Diagnostics: per drive and diagnostics period three requests (RTR, no
  // data) and their answers (8 bytes each).
  const double request_bits = worst_case_frame_bits(odrive::encode(0, odrive::Request{odrive::Cmd::kGetTemperature}));
  const double diagnostics_bits =
      can.diagnostics_period_s > 0.0
          ? (3.0 * request_bits + worst_case_frame_bits(odrive::encode(0, odrive::Temperature{})) +
             worst_case_frame_bits(odrive::encode(0, odrive::BusVoltageCurrent{})) +
             worst_case_frame_bits(odrive::encode(0, odrive::Powers{}))) /
                can.diagnostics_period_s
          : 0.0;
  for (const DriveConfig& d : can.drives) {
    BusBudget& o = out[iface(d.bus)];
    ++o.drives;
    o.bits_per_s += setpoint_bits * rate_hz + estimate_bits / can.encoder_period_s +
                    heartbeat_bits / can.heartbeat_period_s + diagnostics_bits;
  }
  for (BusBudget& o : out) o.load = o.bitrate_bps > 0 ? o.bits_per_s / o.bitrate_bps : 0.0;
  return out;
}

}  // namespace cdpr
