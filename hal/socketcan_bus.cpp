#include "hal/socketcan_bus.hpp"

#include <linux/can/raw.h>
#include <net/if.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "hal/odrive_can.hpp"

namespace cdpr {

namespace {

constexpr std::int64_t kNsPerS = 1'000'000'000;
constexpr int kMaxEintrRetries = 4;
constexpr int kMaxClockAttempts = 3;
constexpr std::int64_t kGoodClockBracketNs = 2'000;  // typical: 50 ns

[[nodiscard]] constexpr BusState state_from_counters(unsigned tec, unsigned rec) noexcept {
  const unsigned worst = std::max(tec, rec);
  if (worst >= 128) return BusState::kErrorPassive;
  if (worst >= 96) return BusState::kErrorWarning;
  return BusState::kErrorActive;
}

}  // namespace

std::vector<CanFilter> odrive_node_filters(std::span<const std::uint8_t> nodes) {
  std::vector<CanFilter> filters;
  filters.reserve(nodes.size());
  for (const std::uint8_t node : nodes) {
    if (!odrive::is_valid_node(node)) throw std::runtime_error("odrive_node_filters: node id above 63");
    filters.push_back(
        {static_cast<std::uint32_t>(node) << odrive::kCmdBits, odrive::kMaxStandardId & ~odrive::kCmdMask, false});
  }
  return filters;
}

namespace socketcan {

can_frame to_kernel(const CanFrame& f) noexcept {
  can_frame k{};
  k.can_id = f.id & (f.is_extended ? CAN_EFF_MASK : CAN_SFF_MASK);
  if (f.is_extended) k.can_id |= CAN_EFF_FLAG;
  if (f.rtr) k.can_id |= CAN_RTR_FLAG;
  const std::uint8_t len = f.dlc > 8 ? 8 : f.dlc;
  k.len = len;
  if (!f.rtr) std::copy_n(f.data.begin(), len, k.data);
  return k;
}

CanFrame from_kernel(const can_frame& k) noexcept {
  CanFrame f;
  const std::uint8_t len = k.len > 8 ? 8 : k.len;
  f.dlc = len;
  if ((k.can_id & CAN_ERR_FLAG) != 0) {
    f.is_error = true;
    f.id = k.can_id & CAN_ERR_MASK;
    std::copy_n(k.data, 8, f.data.begin());  // error details live in all 8 bytes
    return f;
  }
  f.is_extended = (k.can_id & CAN_EFF_FLAG) != 0;
  f.rtr = (k.can_id & CAN_RTR_FLAG) != 0;
  f.id = k.can_id & (f.is_extended ? CAN_EFF_MASK : CAN_SFF_MASK);
  if (!f.rtr) std::copy_n(k.data, len, f.data.begin());
  return f;
}

}  // namespace socketcan

// ------------------------------------------------------------ construction

SocketCanBus::SocketCanBus(std::string iface, const SocketCanOptions& options, SocketApi& api)
    : api_(api), iface_(std::move(iface)) {
  if (iface_.empty()) throw std::runtime_error("SocketCanBus: empty interface name");
  if (iface_.size() >= IFNAMSIZ)
    throw std::runtime_error(iface_ + ": interface name longer than " + std::to_string(IFNAMSIZ - 1) + " characters");
  if (options.filters.size() > socketcan::kMaxFilters)
    throw std::runtime_error(iface_ + ": more than " + std::to_string(socketcan::kMaxFilters) + " receive filters");
  if ((options.error_mask & ~CAN_ERR_MASK) != 0) throw std::runtime_error(iface_ + ": error mask outside CAN_ERR_MASK");

  // Everything that can fail without a syscall first: nothing to clean up yet.
  std::vector<can_filter> filters;
  filters.reserve(std::max<std::size_t>(options.filters.size(), 1));
  for (const CanFilter& f : options.filters) {
    const std::uint32_t limit = f.extended ? CAN_EFF_MASK : CAN_SFF_MASK;
    if (f.id > limit || f.mask > limit) throw std::runtime_error(iface_ + ": receive filter id/mask out of range");
    filters.push_back({f.id | (f.extended ? CAN_EFF_FLAG : 0u), f.mask | CAN_EFF_FLAG});
  }
  if (filters.empty()) filters.push_back({0, 0});  // accept all (the kernel's default, made explicit)

  const auto fail = [this](const char* what, int neg_err) {
    if (fd_ >= 0) {
      (void)api_.close(fd_);
      fd_ = -1;
    }
    throw std::system_error(-neg_err, std::generic_category(), iface_ + ": " + what);
  };

  const int fd = api_.socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) fail("socket(PF_CAN, SOCK_RAW, CAN_RAW)", fd);
  fd_ = fd;

  const auto set = [&](int level, int opt, const void* value, socklen_t len, const char* what) {
    const int rc = api_.setsockopt(fd_, level, opt, value, len);
    if (rc < 0) fail(what, rc);
  };
  const auto set_int = [&](int level, int opt, int value, const char* what) {
    set(level, opt, &value, sizeof value, what);
  };

  set(SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(), static_cast<socklen_t>(filters.size() * sizeof(can_filter)),
      "setsockopt(CAN_RAW_FILTER)");

  const can_err_mask_t err_mask = options.error_mask;
  set(SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask, "setsockopt(CAN_RAW_ERR_FILTER)");
  set_int(SOL_CAN_RAW, CAN_RAW_LOOPBACK, options.local_loopback ? 1 : 0, "setsockopt(CAN_RAW_LOOPBACK)");
  set_int(SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, options.receive_own ? 1 : 0, "setsockopt(CAN_RAW_RECV_OWN_MSGS)");
  set_int(SOL_SOCKET, SO_RXQ_OVFL, 1, "setsockopt(SO_RXQ_OVFL)");
  if (options.kernel_timestamps) set_int(SOL_SOCKET, SO_TIMESTAMPNS, 1, "setsockopt(SO_TIMESTAMPNS)");
  if (options.send_buffer_bytes > 0) set_int(SOL_SOCKET, SO_SNDBUF, options.send_buffer_bytes, "setsockopt(SO_SNDBUF)");
  if (options.receive_buffer_bytes > 0)
    set_int(SOL_SOCKET, SO_RCVBUF, options.receive_buffer_bytes, "setsockopt(SO_RCVBUF)");

  const int index = api_.interface_index(fd_, iface_.c_str());
  if (index < 0) fail("SIOCGIFINDEX", index);
  if (index == 0) fail("SIOCGIFINDEX", -ENODEV);  // 0 would bind to every interface
  ifindex_ = index;

  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifindex_;
  const int rc = api_.bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  if (rc < 0) fail("bind", rc);

  rx_iov_.iov_base = &rx_frame_;
  rx_iov_.iov_len = sizeof rx_frame_;
  rx_msg_.msg_iov = &rx_iov_;
  rx_msg_.msg_iovlen = 1;
}

SocketCanBus::~SocketCanBus() {
  if (fd_ >= 0) (void)api_.close(fd_);
}

// ------------------------------------------------------------------ send

SendResult SocketCanBus::send(const CanFrame& frame) noexcept {
  if (!socketcan::is_sendable(frame)) {
    ++counters_.tx_errors;
    return SendResult::kInvalid;
  }
  if (state_ == BusState::kBusOff) {
    ++counters_.tx_dropped;
    return SendResult::kBusOff;
  }
  const can_frame k = socketcan::to_kernel(frame);
  ssize_t n = api_.send(fd_, &k, sizeof k, MSG_DONTWAIT);
  for (int i = 0; n == -EINTR && i < kMaxEintrRetries; ++i) n = api_.send(fd_, &k, sizeof k, MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(sizeof k)) {
    ++counters_.tx_frames;
    counters_.tx_bits += worst_case_frame_bits(frame);
    return SendResult::kQueued;
  }
  switch (n) {
    case -ENOBUFS:
    case -EAGAIN:
#if EWOULDBLOCK != EAGAIN
    case -EWOULDBLOCK:
#endif
      ++counters_.tx_dropped;
      return SendResult::kQueueFull;
    case -ENETDOWN: ++counters_.tx_dropped; return SendResult::kBusOff;
    default: ++counters_.tx_errors; return SendResult::kError;
  }
}

// --------------------------------------------------------------- receive

SocketCanBus::Read SocketCanBus::read_one(CanFrame& frame, std::int64_t& stamp_realtime_ns) noexcept {
  rx_msg_.msg_control = rx_control_.data();
  rx_msg_.msg_controllen = rx_control_.size();
  rx_msg_.msg_flags = 0;
  rx_msg_.msg_name = nullptr;
  rx_msg_.msg_namelen = 0;
  ssize_t n = api_.recvmsg(fd_, &rx_msg_, MSG_DONTWAIT);
  for (int i = 0; n == -EINTR && i < kMaxEintrRetries; ++i) n = api_.recvmsg(fd_, &rx_msg_, MSG_DONTWAIT);
  if (n == -EAGAIN || n == -EWOULDBLOCK) return Read::kEmpty;
  if (n < 0) {
    ++stats_.rx_read_errors;
    return Read::kFailed;
  }

  stamp_realtime_ns = -1;
  for (cmsghdr* c = CMSG_FIRSTHDR(&rx_msg_); c != nullptr; c = CMSG_NXTHDR(&rx_msg_, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t))) {
      std::uint32_t drops = 0;
      std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
      counters_.rx_overflow += static_cast<std::uint32_t>(drops - last_drop_count_);  // wrap-safe delta
      last_drop_count_ = drops;
    } else if (c->cmsg_type == SCM_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      stamp_realtime_ns = static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
    }
  }

  if (n != static_cast<ssize_t>(sizeof(can_frame)) || (rx_msg_.msg_flags & MSG_TRUNC) != 0) {
    ++stats_.rx_bad_frames;  // CAN FD / XL frames are not enabled; anything else is not ours
    return Read::kSkipped;
  }
  if ((rx_frame_.can_id & CAN_ERR_FLAG) != 0) {
    handle_error_frame(rx_frame_);
    return Read::kErrorFrame;
  }
  frame = socketcan::from_kernel(rx_frame_);
  return Read::kData;
}

void SocketCanBus::set_state(BusState s) noexcept {
  if (s == state_) return;
  if (s == BusState::kBusOff) ++counters_.bus_off_events;
  if (s == BusState::kErrorPassive) ++counters_.error_passive_events;
  state_ = s;
}

void SocketCanBus::handle_error_frame(const can_frame& k) noexcept {
  ++counters_.rx_error_frames;
  const std::uint32_t cls = k.can_id & CAN_ERR_MASK;
  const std::uint8_t ctrl = (cls & CAN_ERR_CRTL) != 0 ? k.data[1] : 0;
  if ((ctrl & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW)) != 0) ++counters_.controller_overflow_events;
  if ((cls & CAN_ERR_TX_TIMEOUT) != 0) ++stats_.tx_timeouts;
  if ((cls & CAN_ERR_CNT) != 0) {
    stats_.tx_error_counter = k.data[6];
    stats_.rx_error_counter = k.data[7];
  }

  if ((cls & CAN_ERR_BUSOFF) != 0) {
    set_state(BusState::kBusOff);
  } else if ((ctrl & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0) {
    set_state(BusState::kErrorPassive);
  } else if ((ctrl & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0) {
    set_state(BusState::kErrorWarning);
  } else if ((ctrl & CAN_ERR_CRTL_ACTIVE) != 0) {
    set_state(BusState::kErrorActive);
  } else if ((cls & CAN_ERR_RESTARTED) != 0) {
    set_state(BusState::kErrorActive);
  } else if ((cls & CAN_ERR_CNT) != 0 && state_ != BusState::kBusOff) {
    set_state(state_from_counters(k.data[6], k.data[7]));
  }
}

SocketCanBus::ClockSample SocketCanBus::sample_clocks() noexcept {
  // monotonic, realtime, monotonic: the realtime reading is referred to the
  // midpoint. A bracket widened by preemption is retried; the narrowest wins.
  ClockSample best{0, 0};
  std::int64_t best_width = -1;
  for (int attempt = 0; attempt < kMaxClockAttempts; ++attempt) {
    const std::int64_t m0 = api_.monotonic_ns();
    const std::int64_t r = api_.realtime_ns();
    const std::int64_t m1 = api_.monotonic_ns();
    const std::int64_t width = m1 - m0;
    if (best_width < 0 || width < best_width) {
      best_width = width;
      best.realtime_minus_monotonic_ns = r - (m0 + width / 2);
    }
    best.monotonic_ns = m1;  // the latest reading: every stamp read so far predates it
    if (width <= kGoodClockBracketNs) break;
  }
  return best;
}

std::int64_t SocketCanBus::to_monotonic(std::int64_t stamp_realtime_ns, const ClockSample& s) noexcept {
  std::int64_t t;
  if (stamp_realtime_ns < 0) {
    ++stats_.rx_timestamp_missing;
    t = s.monotonic_ns;
  } else {
    t = stamp_realtime_ns - s.realtime_minus_monotonic_ns;
    if (t > s.monotonic_ns) {
      ++stats_.rx_timestamp_clamped;
      t = s.monotonic_ns;
    }
  }
  if (t < last_rx_time_ns_) {
    if (stamp_realtime_ns >= 0) ++stats_.rx_timestamp_clamped;
    t = last_rx_time_ns_;
  }
  last_rx_time_ns_ = t;
  return t;
}

std::size_t SocketCanBus::drain(std::span<TimedFrame> out) noexcept {
  std::size_t n = 0;
  std::size_t budget = out.size() + kMaxErrorFramesPerCall;
  while (n < out.size() && budget > 0) {
    --budget;
    std::int64_t stamp = -1;
    const Read r = read_one(out[n].frame, stamp);
    if (r == Read::kEmpty || r == Read::kFailed) break;
    if (r != Read::kData) continue;
    out[n].rx_time_ns = stamp;  // realtime for now: converted below, after the last read
    ++n;
  }
  if (n == 0) return 0;
  const ClockSample s = sample_clocks();
  for (std::size_t i = 0; i < n; ++i) {
    out[i].rx_time_ns = to_monotonic(out[i].rx_time_ns, s);
    counters_.rx_bits += worst_case_frame_bits(out[i].frame);
  }
  counters_.rx_frames += n;
  return n;
}

bool SocketCanBus::receive(TimedFrame& out, std::int64_t deadline_ns) noexcept {
  std::size_t budget = kMaxErrorFramesPerCall;
  for (;;) {
    const std::int64_t now = api_.monotonic_ns();
    const std::int64_t remaining_ns = deadline_ns > now ? deadline_ns - now : 0;
    const timespec timeout{static_cast<time_t>(remaining_ns / kNsPerS), static_cast<long>(remaining_ns % kNsPerS)};
    if (budget == 0) {
      // Only errors or error frames so far: sleep out the rest (no fds), keeping the contract.
      if (remaining_ns > 0 && api_.ppoll(nullptr, 0, &timeout) == -EINTR) continue;
      return false;
    }
    pollfd pfd{fd_, POLLIN, 0};
    const int rc = api_.ppoll(&pfd, 1, &timeout);
    if (rc == -EINTR) continue;  // the deadline is absolute: recompute and wait again
    if (rc <= 0) return false;   // 0: deadline passed; < 0 (EINVAL, ENOMEM): cannot wait
    if ((pfd.revents & POLLNVAL) != 0) return false;
    --budget;
    std::int64_t stamp = -1;
    const Read r = read_one(out.frame, stamp);
    if (r == Read::kData) {
      out.rx_time_ns = to_monotonic(stamp, sample_clocks());
      ++counters_.rx_frames;
      counters_.rx_bits += worst_case_frame_bits(out.frame);
      return true;
    }
  }
}

}  // namespace cdpr
