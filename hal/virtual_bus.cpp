#include "hal/virtual_bus.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cdpr {

namespace {

constexpr std::int64_t kNsPerS = 1'000'000'000;

struct TxEntry {
  CanFrame frame{};
  std::int64_t enqueue_ns = 0;
  std::uint64_t seq = 0;  // global enqueue order
};

[[nodiscard]] bool sendable(const CanFrame& f) noexcept {
  if (f.is_error || f.dlc > 8) return false;
  return f.is_extended ? f.id <= 0x1FFF'FFFFu : f.id <= 0x7FFu;
}

// The arbitration field as it appears on the wire, most significant bit
// first; the lower key wins (dominant 0 bits). Standard: ID[10:0] RTR IDE=0.
// Extended: ID[28:18] SRR=1 IDE=1 ID[17:0] RTR.
[[nodiscard]] std::uint64_t arbitration_key(const CanFrame& f) noexcept {
  const std::uint64_t rtr = f.rtr ? 1u : 0u;
  if (!f.is_extended) return (std::uint64_t{f.id & 0x7FFu} << 21) | (rtr << 20);
  const std::uint64_t base = (f.id >> 18) & 0x7FFu;
  const std::uint64_t low = f.id & 0x3FFFFu;
  return (base << 21) | (1u << 20) | (1u << 19) | (low << 1) | rtr;
}

[[nodiscard]] std::int64_t bits_to_ns(std::int64_t bits, std::int64_t bitrate_bps) noexcept {
  return (bits * kNsPerS + bitrate_bps / 2) / bitrate_bps;
}

[[nodiscard]] const VirtualBusConfig& validated(const VirtualBusConfig& c) {
  if (c.endpoints < 2) throw std::invalid_argument("VirtualBus: at least 2 endpoints");
  if (c.bitrate_bps <= 0) throw std::invalid_argument("VirtualBus: bitrate_bps must be > 0");
  if (c.tx_capacity == 0 || c.rx_capacity == 0) throw std::invalid_argument("VirtualBus: queue capacity must be > 0");
  if (c.max_extra_latency_ns < 0 || c.extra_latency_ns < 0 || c.extra_latency_ns > c.max_extra_latency_ns)
    throw std::invalid_argument("VirtualBus: need 0 <= extra_latency_ns <= max_extra_latency_ns");
  return c;
}

// Frames in flight won arbitration at s_k < s and are delivered after s
// (s: the current arbitration instant), at most max latency + the longest
// frame after their start; consecutive starts are at least one shortest
// frame apart. So this many slots always suffice.
[[nodiscard]] std::size_t in_flight_capacity(const VirtualBusConfig& c) {
  CanFrame shortest;  // standard, no data: 55 bits
  CanFrame longest;   // extended, 8 bytes: 160 bits
  longest.is_extended = true;
  longest.dlc = 8;
  const std::int64_t t_min = std::max<std::int64_t>(1, bits_to_ns(worst_case_frame_bits(shortest), c.bitrate_bps));
  const std::int64_t t_max = bits_to_ns(worst_case_frame_bits(longest), c.bitrate_bps);
  return static_cast<std::size_t>((c.max_extra_latency_ns + t_max) / t_min) + 2;
}

}  // namespace

// ---------------------------------------------------------------------------

class VirtualBus::Endpoint final : public CanBus {
 public:
  Endpoint(VirtualBus& bus, std::size_t index, std::size_t tx_capacity, std::size_t rx_capacity)
      : bus_(bus),
        index_(index),
        name_("virtual:" + bus.name_ + "/" + std::to_string(index)),
        tx_(tx_capacity),
        rx_(rx_capacity) {}

  [[nodiscard]] std::string_view name() const noexcept override { return name_; }

  [[nodiscard]] SendResult send(const CanFrame& frame) noexcept override {
    bus_.advance();
    if (!sendable(frame)) {
      ++counters_.tx_errors;
      return SendResult::kInvalid;
    }
    if (state_ == BusState::kBusOff) {
      ++counters_.tx_dropped;
      return SendResult::kBusOff;
    }
    if (tx_.full()) {
      ++counters_.tx_dropped;
      return SendResult::kQueueFull;
    }
    tx_.push_back(TxEntry{frame, bus_.now_ns(), bus_.next_seq_++});
    return SendResult::kQueued;
  }

  [[nodiscard]] std::size_t drain(std::span<TimedFrame> out) noexcept override {
    bus_.advance();
    std::size_t n = 0;
    while (n < out.size() && pop(out[n])) ++n;
    return n;
  }

  [[nodiscard]] bool receive(TimedFrame& out, std::int64_t deadline_ns) noexcept override {
    bus_.advance();
    if (pop(out)) return true;
    if (!bus_.receive_sleeps_) return false;
    while (bus_.now_ns() < deadline_ns) {
      bus_.clock_.sleep_until(std::min(bus_.next_wake_ns(), deadline_ns));
      bus_.advance();
      if (pop(out)) return true;
    }
    return false;
  }

  [[nodiscard]] BusState state() const noexcept override {
    bus_.advance();
    return state_;
  }

  [[nodiscard]] const BusCounters& counters() const noexcept override {
    bus_.advance();
    return counters_;
  }

  // Everything in rx_ has been delivered (rx_time_ns <= now): see deliver_front().
  bool pop(TimedFrame& out) noexcept {
    if (rx_.empty()) return false;
    out = rx_.front();
    rx_.pop_front();
    ++counters_.rx_frames;
    counters_.rx_bits += worst_case_frame_bits(out.frame);
    return true;
  }

  VirtualBus& bus_;
  std::size_t index_;
  std::string name_;
  detail::FixedRing<TxEntry> tx_;  // enqueue times non-decreasing front to back
  detail::FixedRing<TimedFrame> rx_;
  BusState state_ = BusState::kErrorActive;
  BusCounters counters_{};
};

// ---------------------------------------------------------------------------

VirtualBus::VirtualBus(Clock& clock, const VirtualBusConfig& config)
    : clock_(clock),
      name_(validated(config).name),
      bitrate_bps_(config.bitrate_bps),
      max_extra_latency_ns_(config.max_extra_latency_ns),
      extra_latency_ns_(config.extra_latency_ns),
      min_frame_ns_(std::max<std::int64_t>(1, bits_to_ns(worst_case_frame_bits(CanFrame{}), config.bitrate_bps))),
      tx_order_(config.tx_order),
      receive_sleeps_(config.receive_wait == ReceiveWait::kSleep ||
                      (config.receive_wait == ReceiveWait::kAuto && dynamic_cast<VirtualClock*>(&clock) == nullptr)),
      in_flight_(in_flight_capacity(config)),
      start_ns_(clock.now_ns()),
      now_ns_(start_ns_),
      wire_free_ns_(start_ns_),
      last_deliver_ns_(start_ns_) {
  endpoints_.reserve(config.endpoints);
  for (std::size_t i = 0; i < config.endpoints; ++i)
    endpoints_.push_back(std::make_unique<Endpoint>(*this, i, config.tx_capacity, config.rx_capacity));
}

VirtualBus::~VirtualBus() = default;

CanBus& VirtualBus::endpoint(std::size_t i) {
  if (i >= endpoints_.size()) throw std::out_of_range("VirtualBus::endpoint: index out of range");
  return *endpoints_[i];
}

std::size_t VirtualBus::endpoint_count() const noexcept { return endpoints_.size(); }

std::int64_t VirtualBus::frame_time_ns(const CanFrame& f) const noexcept {
  return bits_to_ns(worst_case_frame_bits(f), bitrate_bps_);
}

// --- the wire ----------------------------------------------------------------

// The instant of the next arbitration: the wire is free and at least one frame
// is queued. False if nothing is queued.
bool VirtualBus::arbitration_time(std::int64_t& s_ns) const noexcept {
  bool any = false;
  std::int64_t earliest = std::numeric_limits<std::int64_t>::max();
  for (const auto& ep : endpoints_) {
    if (ep->tx_.empty()) continue;
    any = true;
    earliest = std::min(earliest, ep->tx_.front().enqueue_ns);
  }
  if (any) s_ns = std::max(wire_free_ns_, earliest);
  return any;
}

void VirtualBus::advance() noexcept {
  now_ns_ = std::max(now_ns_, clock_.now_ns());
  for (;;) {
    std::int64_t s = 0;
    // Arbitration at s is decided only once time is past s: a frame sent at
    // exactly s (by a call still to come at now == s) takes part in it.
    const bool arbitrate_next = arbitration_time(s) && s < now_ns_;
    if (!in_flight_.empty()) {
      const std::int64_t d = in_flight_.front().deliver_ns;
      if (d <= now_ns_ && (!arbitrate_next || d <= s)) {
        deliver_front();
        continue;
      }
    }
    if (arbitrate_next && !in_flight_.full()) {  // never full: see in_flight_capacity()
      arbitrate(s);
      continue;
    }
    return;
  }
}

void VirtualBus::arbitrate(std::int64_t s_ns) noexcept {
  Endpoint* winner = nullptr;
  std::size_t winner_pos = 0;
  std::uint64_t best_key = 0;
  std::uint64_t best_seq = 0;
  for (const auto& ep : endpoints_) {
    const std::size_t n = tx_order_ == TxOrder::kFifo ? std::min<std::size_t>(1, ep->tx_.size()) : ep->tx_.size();
    for (std::size_t k = 0; k < n; ++k) {
      const TxEntry& e = ep->tx_.at(k);
      if (e.enqueue_ns > s_ns) break;  // queued after the wire became free
      const std::uint64_t key = arbitration_key(e.frame);
      if (winner == nullptr || key < best_key || (key == best_key && e.seq < best_seq)) {
        winner = ep.get();
        winner_pos = k;
        best_key = key;
        best_seq = e.seq;
      }
    }
  }
  if (winner == nullptr) return;  // cannot happen: s is at or after the earliest enqueue

  const TxEntry entry = winner->tx_.at(winner_pos);
  winner->tx_.erase(winner_pos);
  ++winner->counters_.tx_frames;
  winner->counters_.tx_bits += worst_case_frame_bits(entry.frame);

  const std::int64_t t_ns = frame_time_ns(entry.frame);
  const std::int64_t end_ns = s_ns + t_ns;
  wire_free_ns_ = end_ns;
  bits_ += worst_case_frame_bits(entry.frame);
  busy_started_ns_ += t_ns;
  ++frames_;
  if (draw_loss()) {
    ++frames_lost_;
    return;
  }
  const std::int64_t deliver_ns = std::max(end_ns + extra_latency_ns_, last_deliver_ns_);
  last_deliver_ns_ = deliver_ns;
  in_flight_.push_back(InFlight{entry.frame, entry.enqueue_ns, deliver_ns, winner->index_});
}

void VirtualBus::deliver_front() noexcept {
  const InFlight f = in_flight_.front();
  in_flight_.pop_front();
  for (const auto& ep : endpoints_) {
    if (ep->index_ == f.sender || ep->state_ == BusState::kBusOff) continue;
    if (ep->rx_.full()) {
      ++ep->counters_.rx_overflow;
      continue;
    }
    ep->rx_.push_back(TimedFrame{f.frame, f.deliver_ns});
  }
  const std::int64_t latency_ns = f.deliver_ns - f.enqueue_ns;
  std::int64_t& slot = f.frame.is_extended ? max_latency_ext_ns_ : max_latency_std_ns_[f.frame.id & 0x7FFu];
  slot = std::max(slot, latency_ns);
}

// After advance(): the earliest instant at which a frame could become
// visible, strictly after now.
std::int64_t VirtualBus::next_wake_ns() const noexcept {
  if (!in_flight_.empty()) return std::max(in_flight_.front().deliver_ns, now_ns_ + 1);
  std::int64_t s = 0;
  if (arbitration_time(s)) return std::max(s + min_frame_ns_, now_ns_ + 1);
  return std::numeric_limits<std::int64_t>::max();
}

bool VirtualBus::draw_loss() noexcept {
  if (drop_probability_ <= 0.0) return false;
  // SplitMix64: tiny, fast and identical on every platform.
  rng_state_ += 0x9E37'79B9'7F4A'7C15ull;
  std::uint64_t z = rng_state_;
  z = (z ^ (z >> 30)) * 0xBF58'476D'1CE4'E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D0'49BB'1331'11EBull;
  z ^= z >> 31;
  const double u = static_cast<double>(z >> 11) * 0x1.0p-53;  // [0, 1)
  return u < drop_probability_;
}

// --- fault hooks ---------------------------------------------------------------

void VirtualBus::set_drop_probability(double p, std::uint64_t seed) noexcept {
  advance();
  drop_probability_ = std::isnan(p) ? 0.0 : std::clamp(p, 0.0, 1.0);
  rng_state_ = seed;
}

void VirtualBus::set_extra_latency_ns(std::int64_t latency_ns) noexcept {
  advance();
  extra_latency_ns_ = std::clamp<std::int64_t>(latency_ns, 0, max_extra_latency_ns_);
}

void VirtualBus::force_state(std::size_t endpoint, BusState state) noexcept {
  if (endpoint >= endpoints_.size()) return;
  advance();
  Endpoint& ep = *endpoints_[endpoint];
  if (ep.state_ == state) return;
  if (state == BusState::kBusOff) {
    ++ep.counters_.bus_off_events;
    ep.counters_.tx_dropped += ep.tx_.size();
    ep.tx_.clear();
  }
  if (state == BusState::kErrorPassive) ++ep.counters_.error_passive_events;
  ep.state_ = state;
}

// --- statistics ------------------------------------------------------------------

std::uint64_t VirtualBus::bits_on_wire() noexcept {
  advance();
  return bits_;
}

std::int64_t VirtualBus::busy_ns() noexcept {
  advance();
  // Only the last frame that won arbitration can still be on the wire.
  return busy_started_ns_ - std::max<std::int64_t>(0, wire_free_ns_ - now_ns_);
}

std::uint64_t VirtualBus::frames_on_wire() noexcept {
  advance();
  return frames_;
}

std::uint64_t VirtualBus::frames_lost_on_wire() noexcept {
  advance();
  return frames_lost_;
}

BusLoadMark VirtualBus::load_mark() noexcept {
  const std::int64_t busy = busy_ns();
  return BusLoadMark{now_ns_, busy, bits_};
}

double VirtualBus::utilisation_since(const BusLoadMark& mark) noexcept {
  const std::int64_t busy = busy_ns();
  const std::int64_t elapsed = now_ns_ - mark.time_ns;
  if (elapsed <= 0) return 0.0;
  return static_cast<double>(busy - mark.busy_ns) / static_cast<double>(elapsed);
}

double VirtualBus::utilisation() noexcept { return utilisation_since(BusLoadMark{start_ns_, 0, 0}); }

std::int64_t VirtualBus::max_latency_ns(std::uint32_t id, bool is_extended) noexcept {
  advance();
  if (is_extended) return max_latency_ext_ns_;
  return id <= 0x7FFu ? max_latency_std_ns_[id] : 0;
}

std::int64_t VirtualBus::max_latency_ns() noexcept {
  advance();
  return std::max(max_latency_ext_ns_, *std::max_element(max_latency_std_ns_.begin(), max_latency_std_ns_.end()));
}

void VirtualBus::reset_latency_stats() noexcept {
  advance();
  max_latency_std_ns_.fill(0);
  max_latency_ext_ns_ = 0;
}

}  // namespace cdpr
