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

}  // namespace

bool is_valid_candump_iface(std::string_view name) noexcept {
  if (name.empty() || name.size() > kCandumpIfaceMaxChars) return false;
  for (char c : name) {
    if (c <= ' ' || c > '~' || c == '#' || c == '(' || c == ')') return false;
  }
  return true;
}

CandumpParse parse_candump_line(std::string_view s) noexcept {
  std::size_t i = 0;
  const std::size_t n = s.size();

  // (seconds.microseconds)
  if (i >= n || s[i] != '(') return fail("timestamp: a candump line begins with '('", i);
  ++i;
  const std::size_t sec_begin = i;
  std::uint64_t sec = 0;
  while (i < n && is_digit(s[i])) {
    if (i - sec_begin >= 19) return fail("timestamp: too many digits of seconds", i);
    sec = sec * 10 + static_cast<std::uint64_t>(s[i] - '0');
    ++i;
  }
  if (i == sec_begin) return fail("timestamp: expected the seconds (digits) after '('", i);
  if (sec > kMaxSeconds) return fail("timestamp: seconds out of range", sec_begin);
  if (i >= n || s[i] != '.') return fail("timestamp: expected '.' between seconds and microseconds", i);
  ++i;
  const std::size_t usec_begin = i;
  std::uint64_t usec = 0;
  while (i < n && is_digit(s[i])) {
    if (i - usec_begin >= 6) return fail("timestamp: expected exactly 6 digits of microseconds", i);
    usec = usec * 10 + static_cast<std::uint64_t>(s[i] - '0');
    ++i;
  }
  if (i - usec_begin != 6) return fail("timestamp: expected exactly 6 digits of microseconds", i);
  if (i >= n || s[i] != ')') return fail("timestamp: expected ')' after the microseconds", i);
  ++i;

  // interface
  if (i >= n || !is_blank(s[i])) return fail("expected a space and the interface name after the timestamp", i);
  while (i < n && is_blank(s[i])) ++i;
  const std::size_t if_begin = i;
  while (i < n && !is_blank(s[i]) && !is_line_end(s[i])) ++i;
  const std::string_view iface = s.substr(if_begin, i - if_begin);
  if (iface.empty()) return fail("expected the interface name after the timestamp", if_begin);
  if (i >= n || is_line_end(s[i])) {
    if (iface.find('#') != std::string_view::npos)
      return fail("expected the interface name between the timestamp and the frame", if_begin);
    return fail("expected the frame after the interface name", i);
  }
  if (iface.size() > kCandumpIfaceMaxChars)
    return fail("interface name longer than 15 characters (canplayer refuses it)", if_begin);
  if (!is_valid_candump_iface(iface)) return fail("interface name with a character canplayer cannot use", if_begin);

  // frame: <id>#...
  if (i >= n || !is_blank(s[i])) return fail("expected a space and the frame after the interface name", i);
  while (i < n && is_blank(s[i])) ++i;
  const std::size_t id_begin = i;
  std::uint64_t id = 0;
  while (i < n && hex_value(s[i]) >= 0) {
    if (i - id_begin >= 8) return fail("frame: the id has more than 8 hex digits", i);
    id = (id << 4) | static_cast<std::uint64_t>(hex_value(s[i]));
    ++i;
  }
  const std::size_t id_digits = i - id_begin;
  if (id_digits == 0) return fail("frame: expected the id in hex", id_begin);
  if (i >= n || s[i] != '#') {
    if (i < n && !is_blank(s[i]) && !is_line_end(s[i])) return fail("frame: not a hex digit in the id", i);
    return fail("frame: expected '#' after the id", i);
  }
  if (id_digits != 3 && id_digits != 8)
    return fail("frame: the id must have 3 hex digits (11-bit) or 8 (29-bit)", id_begin);
  CandumpParse p;
  CanFrame& f = p.entry.frame;
  if (id_digits == 3) {
    if (id > kMaxStandardId) return fail("frame: 3-digit (11-bit) id above 7FF", id_begin);
    f.id = static_cast<std::uint32_t>(id);
  } else if ((id & kCandumpErrorFlag) != 0) {
    if (id > (kCandumpErrorFlag | kMaxExtendedId))
      return fail("frame: error-frame id with flag bits above 29", id_begin);
    f.is_error = true;
    f.id = static_cast<std::uint32_t>(id & kMaxExtendedId);
  } else {
    if (id > kMaxExtendedId) return fail("frame: 8-digit (29-bit) id above 1FFFFFFF", id_begin);
    f.is_extended = true;
    f.id = static_cast<std::uint32_t>(id);
  }
  ++i;  // '#'

  if (i < n && s[i] == '#') return fail("frame: CAN FD frames ('##') are not supported (Classical CAN only)", i);
  if (i < n && (s[i] == 'R' || s[i] == 'r')) {
    if (f.is_error) return fail("frame: an error frame is never an RTR frame", i);
    f.rtr = true;
    ++i;
    if (i < n && is_digit(s[i])) {
      if (s[i] > '8') return fail("frame: RTR length above 8", i);
      f.dlc = static_cast<std::uint8_t>(s[i] - '0');
      ++i;
    }
    if (i < n && s[i] == '_') return fail("frame: a raw DLC suffix ('_9'..'_F') is not supported", i);
  } else {
    std::size_t bytes = 0;
    while (i < n && !is_blank(s[i]) && !is_line_end(s[i])) {
      if (s[i] == '.') {  // optional separator between bytes
        ++i;
        continue;
      }
      if (s[i] == '_') return fail("frame: a raw DLC suffix ('_9'..'_F') is not supported", i);
      const int hi = hex_value(s[i]);
      if (hi < 0) return fail("frame: not a hex digit in the data", i);
      if (i + 1 >= n || is_blank(s[i + 1]) || is_line_end(s[i + 1]) || s[i + 1] == '.')
        return fail("frame: odd number of hex digits in the data", i);
      const int lo = hex_value(s[i + 1]);
      if (lo < 0) return fail("frame: not a hex digit in the data", i + 1);
      if (bytes == f.data.size()) return fail("frame: more than 8 data bytes", i);
      f.data[bytes++] = static_cast<std::uint8_t>(hi << 4 | lo);
      i += 2;
    }
    f.dlc = static_cast<std::uint8_t>(bytes);
  }

  // Only whitespace (and the line end) may follow.
  while (i < n && (is_blank(s[i]) || is_line_end(s[i]))) ++i;
  if (i < n) return fail("unexpected text after the frame", i);

  p.ok = true;
  p.entry.time_ns = static_cast<std::int64_t>(sec) * kNsPerS + static_cast<std::int64_t>(usec) * 1000;
  p.entry.iface = iface;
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
