#include "hal/candump.hpp"

#include <array>

namespace cdpr {
namespace {

constexpr std::uint32_t kMaxStandardId = 0x7FF;
constexpr std::uint32_t kMaxExtendedId = 0x1FFFFFFF;
constexpr std::int64_t kNsPerS = 1'000'000'000;
// int64 nanoseconds hold 9.2e9 s; keep whole seconds below that.
constexpr std::uint64_t kMaxSeconds = 9'000'000'000ULL;

constexpr std::array<char, 16> kHexUpper = {'0', '1', '2', '3', '4', '5', '6', '7',
                                            '8', '9', 'A', 'B', 'C', 'D', 'E', 'F'};

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

bool is_digit(char c) noexcept { return c >= '0' && c <= '9'; }
bool is_blank(char c) noexcept { return c == ' ' || c == '\t'; }
bool is_line_end(char c) noexcept { return c == '\r' || c == '\n'; }

CandumpParse fail(const char* what, std::size_t index) noexcept {
  CandumpParse p;
  p.error = what;
  p.column = index + 1;
  return p;
}

// A writer that refuses to run past the end of its buffer.
struct Out {
  std::span<char> buf;
  std::size_t n = 0;
  bool ok = true;
  void put(char c) noexcept {
    if (n < buf.size())
      buf[n++] = c;
    else
      ok = false;
  }
  void put(std::string_view s) noexcept {
    for (char c : s) put(c);
  }
  void hex(std::uint64_t v, int digits) noexcept {
    for (int d = digits - 1; d >= 0; --d) put(kHexUpper[(v >> (4 * d)) & 0xF]);
  }
  void dec(std::uint64_t v, int min_digits) noexcept {
    std::array<char, 20> tmp{};
    int k = 0;
    do {
      tmp[static_cast<std::size_t>(k++)] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0);
    for (int pad = k; pad < min_digits; ++pad) put('0');
    while (k > 0) put(tmp[static_cast<std::size_t>(--k)]);
  }
};

// A cursor over one line and the first problem found in it. Each field's
// reader advances i past its field, or records the problem and returns false.
struct Scan {
  std::string_view s;
  std::size_t i = 0;
  const char* error = "";
  std::size_t at = 0;

  [[nodiscard]] bool more() const noexcept { return i < s.size(); }
  [[nodiscard]] bool next_is(char c) const noexcept { return i < s.size() && s[i] == c; }
  [[nodiscard]] bool next_blank() const noexcept { return i < s.size() && is_blank(s[i]); }
  [[nodiscard]] bool next_ends_field() const noexcept { return i >= s.size() || is_blank(s[i]) || is_line_end(s[i]); }
  void skip_blanks() noexcept {
    while (next_blank()) ++i;
  }
  [[nodiscard]] bool fail(const char* what, std::size_t index) noexcept {
    error = what;
    at = index;
    return false;
  }
};

// (seconds.microseconds)
bool read_timestamp(Scan& c, std::int64_t& time_ns) noexcept {
  if (!c.next_is('(')) return c.fail("timestamp: a candump line begins with '('", c.i);
  ++c.i;
  const std::size_t sec_begin = c.i;
  std::uint64_t sec = 0;
  while (c.more() && is_digit(c.s[c.i])) {
    if (c.i - sec_begin >= 19) return c.fail("timestamp: too many digits of seconds", c.i);
    sec = sec * 10 + static_cast<std::uint64_t>(c.s[c.i] - '0');
    ++c.i;
  }
  if (c.i == sec_begin) return c.fail("timestamp: expected the seconds (digits) after '('", c.i);
  if (sec > kMaxSeconds) return c.fail("timestamp: seconds out of range", sec_begin);
  if (!c.next_is('.')) return c.fail("timestamp: expected '.' between seconds and microseconds", c.i);
  ++c.i;
  const std::size_t usec_begin = c.i;
  std::uint64_t usec = 0;
  while (c.more() && is_digit(c.s[c.i])) {
    if (c.i - usec_begin >= 6) return c.fail("timestamp: expected exactly 6 digits of microseconds", c.i);
    usec = usec * 10 + static_cast<std::uint64_t>(c.s[c.i] - '0');
    ++c.i;
  }
  if (c.i - usec_begin != 6) return c.fail("timestamp: expected exactly 6 digits of microseconds", c.i);
  if (!c.next_is(')')) return c.fail("timestamp: expected ')' after the microseconds", c.i);
  ++c.i;
  time_ns = static_cast<std::int64_t>(sec) * kNsPerS + static_cast<std::int64_t>(usec) * 1000;
  return true;
}

// The interface name, after blanks; a frame must follow it.
bool read_iface(Scan& c, std::string_view& iface) noexcept {
  if (!c.next_blank()) return c.fail("expected a space and the interface name after the timestamp", c.i);
  c.skip_blanks();
  const std::size_t if_begin = c.i;
  while (!c.next_ends_field()) ++c.i;
  iface = c.s.substr(if_begin, c.i - if_begin);
  if (iface.empty()) return c.fail("expected the interface name after the timestamp", if_begin);
  if (!c.more() || is_line_end(c.s[c.i])) {
    if (iface.find('#') != std::string_view::npos)
      return c.fail("expected the interface name between the timestamp and the frame", if_begin);
    return c.fail("expected the frame after the interface name", c.i);
  }
  if (iface.size() > kCandumpIfaceMaxChars)
    return c.fail("interface name longer than 15 characters (canplayer refuses it)", if_begin);
  if (!is_valid_candump_iface(iface)) return c.fail("interface name with a character canplayer cannot use", if_begin);
  return true;
}

// <id>#, after blanks: 3 digits standard, 8 extended or (with the flag) error.
bool read_id(Scan& c, CanFrame& f) noexcept {
  if (!c.next_blank()) return c.fail("expected a space and the frame after the interface name", c.i);
  c.skip_blanks();
  const std::size_t id_begin = c.i;
  std::uint64_t id = 0;
  while (c.more() && hex_value(c.s[c.i]) >= 0) {
    if (c.i - id_begin >= 8) return c.fail("frame: the id has more than 8 hex digits", c.i);
    id = (id << 4) | static_cast<std::uint64_t>(hex_value(c.s[c.i]));
    ++c.i;
  }
  const std::size_t id_digits = c.i - id_begin;
  if (id_digits == 0) return c.fail("frame: expected the id in hex", id_begin);
  if (!c.next_is('#')) {
    if (!c.next_ends_field()) return c.fail("frame: not a hex digit in the id", c.i);
    return c.fail("frame: expected '#' after the id", c.i);
  }
  if (id_digits != 3 && id_digits != 8)
    return c.fail("frame: the id must have 3 hex digits (11-bit) or 8 (29-bit)", id_begin);
  if (id_digits == 3) {
    if (id > kMaxStandardId) return c.fail("frame: 3-digit (11-bit) id above 7FF", id_begin);
    f.id = static_cast<std::uint32_t>(id);
  } else if ((id & kCandumpErrorFlag) != 0) {
    if (id > (kCandumpErrorFlag | kMaxExtendedId))
      return c.fail("frame: error-frame id with flag bits above 29", id_begin);
    f.is_error = true;
    f.id = static_cast<std::uint32_t>(id & kMaxExtendedId);
  } else {
    if (id > kMaxExtendedId) return c.fail("frame: 8-digit (29-bit) id above 1FFFFFFF", id_begin);
    f.is_extended = true;
    f.id = static_cast<std::uint32_t>(id);
  }
  ++c.i;  // '#'
  return true;
}

// R{len} after the '#'.
bool read_rtr(Scan& c, CanFrame& f) noexcept {
  if (f.is_error) return c.fail("frame: an error frame is never an RTR frame", c.i);
  f.rtr = true;
  ++c.i;
  if (c.more() && is_digit(c.s[c.i])) {
    if (c.s[c.i] > '8') return c.fail("frame: RTR length above 8", c.i);
    f.dlc = static_cast<std::uint8_t>(c.s[c.i] - '0');
    ++c.i;
  }
  if (c.next_is('_')) return c.fail("frame: a raw DLC suffix ('_9'..'_F') is not supported", c.i);
  return true;
}

// 0..8 bytes of two hex digits, optionally separated by '.'.
bool read_data_bytes(Scan& c, CanFrame& f) noexcept {
  std::size_t bytes = 0;
  while (!c.next_ends_field()) {
    const std::size_t i = c.i;
    if (c.s[i] == '.') {  // optional separator between bytes
      ++c.i;
      continue;
    }
    if (c.s[i] == '_') return c.fail("frame: a raw DLC suffix ('_9'..'_F') is not supported", i);
    const int hi = hex_value(c.s[i]);
    if (hi < 0) return c.fail("frame: not a hex digit in the data", i);
    ++c.i;
    if (c.next_ends_field() || c.next_is('.')) return c.fail("frame: odd number of hex digits in the data", i);
    const int lo = hex_value(c.s[i + 1]);
    if (lo < 0) return c.fail("frame: not a hex digit in the data", i + 1);
    if (bytes == f.data.size()) return c.fail("frame: more than 8 data bytes", i);
    f.data[bytes++] = static_cast<std::uint8_t>(hi << 4 | lo);
    ++c.i;
  }
  f.dlc = static_cast<std::uint8_t>(bytes);
  return true;
}

// What follows "<id>#": an RTR or the data; CAN FD is refused.
bool read_data(Scan& c, CanFrame& f) noexcept {
  if (c.next_is('#')) return c.fail("frame: CAN FD frames ('##') are not supported (Classical CAN only)", c.i);
  if (c.next_is('R') || c.next_is('r')) return read_rtr(c, f);
  return read_data_bytes(c, f);
}

// Only whitespace (and the line end) may follow.
bool read_line_end(Scan& c) noexcept {
  while (c.more() && (is_blank(c.s[c.i]) || is_line_end(c.s[c.i]))) ++c.i;
  if (c.more()) return c.fail("unexpected text after the frame", c.i);
  return true;
}

}  // namespace

bool is_valid_candump_iface(std::string_view name) noexcept {
  if (name.empty() || name.size() > kCandumpIfaceMaxChars) return false;
  for (char c : name) {
    if (c <= ' ' || c > '~' || c == '#' || c == '(' || c == ')') return false;
  }
  return true;
}

CandumpParse parse_candump_line(std::string_view s) noexcept {
  Scan c{s};
  CandumpParse p;
  CandumpEntry& e = p.entry;
  if (!read_timestamp(c, e.time_ns) || !read_iface(c, e.iface) || !read_id(c, e.frame) || !read_data(c, e.frame) ||
      !read_line_end(c))
    return fail(c.error, c.at);
  p.ok = true;
  return p;
}

std::size_t format_candump_line(std::span<char> out, std::int64_t time_ns, std::string_view iface,
                                const CanFrame& f) noexcept {
  if (time_ns < 0 || !is_valid_candump_iface(iface) || f.dlc > 8) return 0;
  if (f.is_error ? (f.rtr || f.id > kMaxExtendedId) : (f.id > (f.is_extended ? kMaxExtendedId : kMaxStandardId)))
    return 0;
  Out o{out};
  o.put('(');
  o.dec(static_cast<std::uint64_t>(time_ns / kNsPerS), 10);
  o.put('.');
  o.dec(static_cast<std::uint64_t>(time_ns % kNsPerS / 1000), 6);
  o.put(") ");
  o.put(iface);
  o.put(' ');
  if (f.is_error)
    o.hex(kCandumpErrorFlag | f.id, 8);
  else
    o.hex(f.id, f.is_extended ? 8 : 3);
  o.put('#');
  if (f.rtr) {
    o.put('R');
    if (f.dlc != 0) o.put(static_cast<char>('0' + f.dlc));
  } else {
    for (std::size_t b = 0; b < f.dlc; ++b) o.hex(f.data[b], 2);
  }
  return o.ok ? o.n : 0;
}

std::string format_candump_line(std::int64_t time_ns, std::string_view iface, const CanFrame& frame) {
  std::array<char, kCandumpLineMaxChars> buf{};
  const std::size_t n = format_candump_line(buf, time_ns, iface, frame);
  return std::string(buf.data(), n);
}

}  // namespace cdpr
