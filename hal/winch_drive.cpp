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
