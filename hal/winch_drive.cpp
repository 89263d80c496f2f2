#include "hal/winch_drive.hpp"

#include <cmath>
#include <cstdint>
#include <variant>

namespace cdpr {
namespace {

template <class M>
void keep(std::array<M, DriveAnswers::kCapacity>& kept, std::uint32_t& count, const M& m) noexcept {
  if (count < DriveAnswers::kCapacity) kept[count] = m;
  if (count < UINT32_MAX) ++count;
}

}  // namespace

bool WinchDrive::handle(std::size_t bus, const odrive::Decoded& d, std::int64_t rx_ns) noexcept {
  if (bus != bus_ || d.status == odrive::DecodeStatus::kNotOurs || d.node != node_id_) return false;
  if (d.status != odrive::DecodeStatus::kOk) {
    ++status_.frames_rejected;
    return true;
  }
  if (const auto* hb = std::get_if<odrive::Heartbeat>(&d.msg)) {
    status_.heartbeat_seen = true;
    status_.last_heartbeat_ns = rx_ns;
    status_.axis_state = hb->axis_state;
    status_.axis_error = hb->axis_error;
    ++status_.frames_used;
  } else if (const auto* enc = std::get_if<odrive::EncoderEstimates>(&d.msg)) {
    // decode_any already rejects non-finite floats; keep the guard local too.
    if (!std::isfinite(enc->pos_rev) || !std::isfinite(enc->vel_rev_per_s)) {
      ++status_.frames_rejected;
      return true;
    }
    status_.encoder_seen = true;
    status_.last_encoder_ns = rx_ns;
    status_.motor_turns = enc->pos_rev;
    status_.motor_turns_per_s = enc->vel_rev_per_s;
    ++status_.frames_used;
  } else if (const auto* err = std::get_if<odrive::ErrorStatus>(&d.msg)) {
    status_.axis_error = err->active_errors;
    status_.error_status_seen = true;
    status_.last_error_status_ns = rx_ns;
    status_.active_errors = err->active_errors;
    status_.disarm_reason = err->disarm_reason;
    ++status_.frames_used;
  } else if (const auto* t = std::get_if<odrive::Temperature>(&d.msg)) {
    status_.temperature_seen = true;
    status_.fet_C = t->fet_C;
    status_.motor_C = t->motor_C;
    ++status_.frames_used;
  } else if (const auto* b = std::get_if<odrive::BusVoltageCurrent>(&d.msg)) {
    status_.bus_seen = true;
    status_.last_bus_ns = rx_ns;
    status_.bus_V = b->voltage_V;
    status_.bus_A = b->current_A;
    ++status_.frames_used;
  } else if (const auto* w = std::get_if<odrive::Powers>(&d.msg)) {
    status_.powers_seen = true;
    status_.electrical_W = w->electrical_W;
    status_.mechanical_W = w->mechanical_W;
    ++status_.frames_used;
  } else if (const auto* v = std::get_if<odrive::Version>(&d.msg)) {
    keep(answers_.versions, answers_.version_count, *v);
    ++status_.frames_used;
  } else if (const auto* t = std::get_if<odrive::TxSdo>(&d.msg)) {
    keep(answers_.sdo, answers_.sdo_count, *t);
    ++status_.frames_used;
  } else if (const auto* a = std::get_if<odrive::Address>(&d.msg)) {
    keep(answers_.addresses, answers_.address_count, *a);
    ++status_.frames_used;
  } else {
    // Our own command ids echoed by another host, or answers we did not ask
    // for: addressed to this node, but not something the firmware uses.
    ++status_.frames_rejected;
  }
  return true;
}

}  // namespace cdpr
