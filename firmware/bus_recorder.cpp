#include "firmware/bus_recorder.hpp"

#include <stdexcept>
#include <string>

namespace cdpr {

void write_candump_record(std::FILE* f, const CandumpRecord& r) {
  std::array<char, kCandumpLineMaxChars> line{};
  const std::size_t n = format_candump_line(line, r.time_ns, std::string_view(r.iface.data()), r.frame);
  // A frame a bus queued or delivered is always a valid classic frame; a
  // line that cannot be written is a bug, reported as a write failure.
  if (n == 0) throw std::runtime_error("candump: a frame that has no candump line");
  if (std::fwrite(line.data(), 1, n, f) != n) throw std::runtime_error("candump: write failed");
}

RecordingBus::RecordingBus(CanBus& inner, std::string_view iface, const Clock& clock, CandumpRecorder& recorder)
    : inner_(inner), clock_(clock), recorder_(recorder) {
  if (!is_valid_candump_iface(iface)) {
    throw std::invalid_argument("candump: interface name '" + std::string(iface) +
                                "' is not usable in a candump log (1..15 characters, no space, '#', '(' or ')')");
  }
  iface.copy(record_.iface.data(), iface.size());
}

void RecordingBus::record(std::int64_t time_ns, const CanFrame& frame) noexcept {
  CandumpRecord r = record_;
  r.time_ns = time_ns;
  r.frame = frame;
  (void)recorder_.push(r);  // a drop is counted by the ring
}

SendResult RecordingBus::send(const CanFrame& frame) noexcept {
  const SendResult res = inner_.send(frame);
  if (res == SendResult::kQueued) record(clock_.now_ns(), frame);
  return res;
}

std::size_t RecordingBus::drain(std::span<TimedFrame> out) noexcept {
  const std::size_t n = inner_.drain(out);
  for (std::size_t i = 0; i < n; ++i) record(out[i].rx_time_ns, out[i].frame);
  return n;
}

bool RecordingBus::receive(TimedFrame& out, std::int64_t deadline_ns) noexcept {
  const bool got = inner_.receive(out, deadline_ns);
  if (got) record(out.rx_time_ns, out.frame);
  return got;
}

CandumpRecorder::CandumpRecorder(const std::filesystem::path& path, bool wait_when_full, std::size_t ring_frames)
    : wait_when_full_(wait_when_full), log_(path, "", &write_candump_record, ring_frames) {}

CanBus& CandumpRecorder::wrap(CanBus& bus, const Clock& clock, std::string_view iface) {
  const std::string_view name = iface.empty() ? bus.name() : iface;
  if (!is_valid_candump_iface(name)) {
    throw std::invalid_argument(log_.path().string() + ": interface name '" + std::string(name) +
                                "' is not usable in a candump log (1..15 characters, no space, '#', '(' or ')')");
  }
  buses_.push_back(std::make_unique<RecordingBus>(bus, name, clock, *this));
  return *buses_.back();
}

}  // namespace cdpr
