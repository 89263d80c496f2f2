// Request and answer with ODrives. Behaviour: firmware/drive_session.hpp.
#include "firmware/drive_session.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <variant>

#include "hal/odrive_sdo.hpp"

namespace cdpr {
namespace {

std::int64_t to_ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

template <class M>
const M* as(const HeardFrame& h) {
  return h.decoded.status == odrive::DecodeStatus::kOk ? std::get_if<M>(&h.decoded.msg) : nullptr;
}

}  // namespace

DriveSession::DriveSession(std::vector<CanBus*> buses, const Clock& clock, Wait wait,
                           const DriveSessionSettings& settings)
    : buses_(std::move(buses)), clock_(clock), wait_(std::move(wait)), settings_(settings) {
  if (buses_.empty()) throw std::invalid_argument("DriveSession: no bus");
  for (CanBus* b : buses_)
    if (b == nullptr) throw std::invalid_argument("DriveSession: a bus is null");
  if (!wait_) throw std::invalid_argument("DriveSession: no wait");
  settings_.tries = std::max(1, settings_.tries);
}

void DriveSession::pump(std::int64_t until_ns) {
  const std::int64_t step_ns = std::max<std::int64_t>(1, to_ns(settings_.step_s));
  std::array<TimedFrame, 64> buf{};
  for (;;) {
    for (std::size_t b = 0; b < buses_.size(); ++b) {
      for (std::size_t n; (n = buses_[b]->drain(buf)) > 0;)
        for (std::size_t k = 0; k < n; ++k) heard_.push_back({b, buf[k].rx_time_ns, odrive::decode_any(buf[k].frame)});
    }
    const std::int64_t now = clock_.now_ns();
    if (now >= until_ns) return;
    wait_(std::min(until_ns, now + step_ns));
  }
}

bool DriveSession::send(std::size_t bus, const CanFrame& f) {
  const std::int64_t give_up_ns = clock_.now_ns() + to_ns(1.0);
  for (;;) {
    const SendResult r = buses_.at(bus)->send(f);
    if (r == SendResult::kQueued) return true;
    if (r != SendResult::kQueueFull || clock_.now_ns() >= give_up_ns) return false;
    pump(clock_.now_ns() + to_ns(settings_.step_s));
  }
}

void DriveSession::listen(double seconds) { pump(clock_.now_ns() + to_ns(seconds)); }

template <class Match>
std::optional<std::size_t> DriveSession::await(std::size_t since, const Match& match) {
  const std::int64_t deadline_ns = clock_.now_ns() + to_ns(settings_.answer_timeout_s);
  for (;;) {
    for (std::size_t k = since; k < heard_.size(); ++k)
      if (match(heard_[k])) return k;
    since = heard_.size();
    if (clock_.now_ns() >= deadline_ns) return std::nullopt;
    pump(std::min(deadline_ns, clock_.now_ns() + to_ns(settings_.step_s)));
  }
}

// A Get_ message (RTR) and its answer, the same id.
template <class Answer>
std::optional<Answer> DriveSession::ask(std::size_t bus, std::uint8_t node, odrive::Cmd what) {
  for (int t = 0; t < settings_.tries; ++t) {
    const std::size_t mark = heard_.size();
    if (!send(bus, odrive::encode(node, odrive::Request{what}))) return std::nullopt;
    const auto k = await(
        mark, [&](const HeardFrame& h) { return h.bus == bus && h.decoded.node == node && as<Answer>(h) != nullptr; });
    if (k) return *as<Answer>(heard_[*k]);
  }
  return std::nullopt;
}

std::optional<odrive::Version> DriveSession::version(std::size_t bus, std::uint8_t node) {
  return ask<odrive::Version>(bus, node, odrive::Cmd::kGetVersion);
}

std::optional<odrive::ErrorStatus> DriveSession::errors(std::size_t bus, std::uint8_t node) {
  return ask<odrive::ErrorStatus>(bus, node, odrive::Cmd::kGetError);
}

std::optional<double> DriveSession::read(std::size_t bus, std::uint8_t node, const odrive::EndpointRef& ep) {
  for (int t = 0; t < settings_.tries; ++t) {
    const std::size_t mark = heard_.size();
    if (!send(bus, odrive::encode(node, odrive::RxSdo{odrive::SdoOpcode::kRead, ep.id, {}}))) return std::nullopt;
    const auto k = await(mark, [&](const HeardFrame& h) {
      const auto* tx = as<odrive::TxSdo>(h);
      return h.bus == bus && h.decoded.node == node && tx != nullptr && tx->endpoint_id == ep.id;
    });
    if (!k) continue;
    const odrive::TxSdo& tx = *as<odrive::TxSdo>(heard_[*k]);
    if (tx.value_bytes < odrive::sdo_type_bytes(ep.type)) return std::nullopt;
    return odrive::sdo_decode(ep.type, tx.value);
  }
  return std::nullopt;
}

bool DriveSession::write(std::size_t bus, std::uint8_t node, const odrive::EndpointRef& ep, double v, bool confirm) {
  odrive::RxSdo m{odrive::SdoOpcode::kWrite, ep.id, {}};
  if (!odrive::sdo_encode(ep.type, v, m.value)) return false;
  for (int t = 0; t < settings_.tries; ++t) {
    const std::size_t mark = heard_.size();
    if (!send(bus, odrive::encode(node, m))) return false;
    if (!confirm) return true;
    const auto k = await(mark, [&](const HeardFrame& h) {
      const auto* tx = as<odrive::TxSdo>(h);
      return h.bus == bus && h.decoded.node == node && tx != nullptr && tx->endpoint_id == ep.id;
    });
    if (k) return as<odrive::TxSdo>(heard_[*k])->value == m.value;
  }
  return false;
}

bool DriveSession::call(std::size_t bus, std::uint8_t node, std::uint16_t function_id) {
  return send(bus, odrive::encode(node, odrive::RxSdo{odrive::SdoOpcode::kWrite, function_id, {}}));
}

std::optional<odrive::Heartbeat> DriveSession::last_heartbeat(std::size_t bus, std::uint8_t node) const {
  for (auto it = heard_.rbegin(); it != heard_.rend(); ++it)
    if (it->bus == bus && it->decoded.node == node)
      if (const auto* hb = as<odrive::Heartbeat>(*it)) return *hb;
  return std::nullopt;
}

std::vector<NodeReport> DriveSession::scan(std::size_t bus, double listen_s, std::span<const std::uint8_t> also_ask) {
  const std::size_t mark = heard_.size();
  (void)send(bus, odrive::encode(odrive::kBroadcastNode, odrive::Request{odrive::Cmd::kAddress}));
  for (const std::uint8_t node : also_ask)
    (void)send(bus, odrive::encode(node, odrive::Request{odrive::Cmd::kGetVersion}));
  listen(listen_s);
  // One report per node id; at the broadcast node (drives without a node
  // id yet, 0.6.9 and later) one per serial number.
  std::vector<NodeReport> out;
  const auto report_for = [&out, bus](std::uint8_t node, std::optional<std::uint64_t> serial) -> NodeReport& {
    for (NodeReport& r : out)
      if (r.node == node && (node != odrive::kBroadcastNode || r.serial_number == serial)) return r;
    out.push_back({});
    out.back().bus = bus;
    out.back().node = node;
    return out.back();
  };
  for (std::size_t k = mark; k < heard_.size(); ++k) {
    const HeardFrame& h = heard_[k];
    if (h.bus != bus || h.decoded.status != odrive::DecodeStatus::kOk) continue;
    const auto* a = as<odrive::Address>(h);
    const bool from_drive = a != nullptr || std::holds_alternative<odrive::Heartbeat>(h.decoded.msg) ||
                            std::holds_alternative<odrive::Version>(h.decoded.msg) ||
                            std::holds_alternative<odrive::EncoderEstimates>(h.decoded.msg);
    if (!from_drive) continue;
    NodeReport& r =
        report_for(h.decoded.node, a != nullptr ? std::optional<std::uint64_t>(a->serial_number) : std::nullopt);
    if (const auto* hb = as<odrive::Heartbeat>(h)) r.heartbeat = *hb;
    if (const auto* v = as<odrive::Version>(h)) r.version = *v;
    if (a != nullptr) {
      r.serial_number = a->serial_number;
      ++r.address_answers;
    }
  }
  std::sort(out.begin(), out.end(), [](const NodeReport& x, const NodeReport& y) {
    return x.node != y.node ? x.node < y.node : x.serial_number < y.serial_number;
  });
  for (NodeReport& r : out) {
    if (r.node == odrive::kBroadcastNode) continue;  // no one drive to ask there
    if (!r.version) r.version = version(bus, r.node);
    r.errors = errors(bus, r.node);
  }
  return out;
}

}  // namespace cdpr
