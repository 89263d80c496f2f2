// One line of a can-utils candump log file: the format that `candump -l`
// writes, `candump -L` prints and `canplayer -I` / `log2asc -I` read.
// Pure: no I/O; parse_candump_line() and the span format_candump_line()
// never allocate or throw (the std::string overload is for tests and
// start-up).
//
//   (1700000000.123456) can0 123#DEADBEEF
//   (seconds.microseconds) interface frame
//
// The frame field, as can-utils' lib.c writes it (sprint_canframe /
// snprintf_canframe) and reads it (parse_canframe), for Classical CAN:
//   123#DEADBEEF        standard 11-bit id: 3 hex digits; 0..8 data bytes, 2 upper-case hex digits each
//   123#                a data frame with no data (DLC 0)
//   12345678#00         extended 29-bit id: 8 hex digits
//   123#R   049#R8      RTR frame; the DLC follows the R as one digit when it is not 0
//   20000004#0000...    error frame: 8 digits with CAN_ERR_FLAG (0x20000000) set
// The timestamp: seconds zero-padded to 10 digits, 6 digits of microseconds
// (candump.c prints "(%010ld.%06ld) %*s %s").
//
// Sources (linux-can/can-utils): lib.h, the parse_canframe() comment
// ("<can_id>#{R{len}|data}{_len8_dlc}", "{len} can take values from 0 to 8
// and can be omitted if zero", "123#R7 -> standard CAN-Id = 0x123, len = 7,
// RTR-frame"); lib.c sprint_canframe() (`R` plus the DLC if it is 1..8);
// candump.c (the log line); canplayer.c (reads "(%ld.%ld) %s %s", refuses an
// interface name of IFNAMSIZ = 16 characters or more, ignores lines that do
// not begin with '('). can-utils before the RTR length was added wrote `R`
// only; `log2asc -r` still offers to "suppress dlc for RTR frames - pre v8.5
// tools". Checked against Debian 12's can-utils 2020.11: log2asc reads
// `049#R8` as a remote frame of DLC 8.
//
// Parsing accepts what parse_canframe accepts for Classical CAN (lower-case
// hex digits and `r`, '.' between data bytes, any run of spaces or tabs
// between the fields, trailing whitespace and a "\r") and rejects, with a
// message and a column, everything else: CAN FD (`##`) and CAN XL frames,
// the raw-DLC suffix `_9`..`_F` (CanFrame has no len8_dlc), a standard id
// above 0x7FF, an id that is neither 3 nor 8 digits, an odd number of data
// digits, more than 8 data bytes, an RTR length above 8, a fraction that is
// not 6 digits, an interface name that canplayer would refuse, and anything
// after the frame. (parse_canframe itself is laxer: it ignores text after an
// RTR and masks nothing; a strict reader catches corrupt logs.)
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "hal/can_frame.hpp"

namespace cdpr {

// canplayer copies the name into an IFNAMSIZ (16) buffer and refuses longer.
inline constexpr std::size_t kCandumpIfaceMaxChars = 15;
// "(" 19 digits "." 6 digits ") " 15 " " 8 "#" 16 characters: 70; room to spare.
inline constexpr std::size_t kCandumpLineMaxChars = 96;
inline constexpr std::uint32_t kCandumpErrorFlag = 0x20000000;  // CAN_ERR_FLAG in an 8-digit id

// 1..15 printable ASCII characters, none of them a space, '#', '(' or ')'.
[[nodiscard]] bool is_valid_candump_iface(std::string_view name) noexcept;

struct CandumpEntry {
  std::int64_t time_ns = 0;  // seconds * 1e9 + microseconds * 1e3 (the log's clock)
  std::string_view iface;    // a view into the parsed text
  CanFrame frame{};          // bytes past the DLC are zero
};

struct CandumpParse {
  bool ok = false;
  CandumpEntry entry{};    // valid when ok
  const char* error = "";  // static text, what is wrong; "" when ok
  std::size_t column = 0;  // 1-based column where the problem is; 0 when ok
};

// Parses one line (without or with its line end). Never throws, never allocates.
[[nodiscard]] CandumpParse parse_candump_line(std::string_view line) noexcept;

// Writes one line, without a line end, into `out`. Returns its length, or 0
// when nothing was written: time_ns < 0, an invalid interface name, a DLC
// above 8, an id out of range for its format (11 / 29 bits), an RTR error
// frame, or `out` too small (kCandumpLineMaxChars always suffices). The time
// is truncated to whole microseconds. An error frame (is_error) is written
// with CAN_ERR_FLAG and its 29-bit class in the id.
[[nodiscard]] std::size_t format_candump_line(std::span<char> out, std::int64_t time_ns, std::string_view iface,
                                              const CanFrame& frame) noexcept;

// The same into a string ("" when the line cannot be written): tests, start-up.
[[nodiscard]] std::string format_candump_line(std::int64_t time_ns, std::string_view iface, const CanFrame& frame);

}  // namespace cdpr
