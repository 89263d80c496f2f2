// candump log lines (hal/candump.hpp), string by string against the examples
// of can-utils' lib.h (parse_canframe / snprintf_canframe) and the log line
// of candump.c: "(%010ld.%06ld) %*s %s".
#include "hal/candump.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <tuple>

#include "hal/odrive_can.hpp"

namespace cdpr {
namespace {

constexpr std::int64_t kT = 1'700'000'000'123'456'000;  // (1700000000.123456)

CanFrame data_frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes, bool extended = false) {
  CanFrame f;
  f.id = id;
  f.is_extended = extended;
  for (std::uint8_t b : bytes) f.data[f.dlc++] = b;
  return f;
}

// A string_view: the parse result views into the text, so it must outlive p (literals do).
CandumpParse parse_ok(std::string_view line) {
  const CandumpParse p = parse_candump_line(line);
  EXPECT_TRUE(p.ok) << line << ": " << p.error << " at column " << p.column;
  return p;
}

TEST(Candump, FormatsTheDocumentedExampleLine) {
  EXPECT_EQ(format_candump_line(kT, "can0", data_frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF})),
            "(1700000000.123456) can0 123#DEADBEEF");
}

TEST(Candump, ParsesTheDocumentedExampleLine) {
  const CandumpParse p = parse_ok("(1700000000.123456) can0 123#DEADBEEF");
  EXPECT_EQ(p.entry.time_ns, kT);
  EXPECT_EQ(p.entry.iface, "can0");
  EXPECT_EQ(p.entry.frame, data_frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF}));
}

TEST(Candump, SecondsArePaddedToTenDigitsAndTimeIsTruncatedToMicroseconds) {
  // CLOCK_MONOTONIC seconds since boot are small; candump pads to 10 digits.
  EXPECT_EQ(format_candump_line(12'345'000'100'999, "A", data_frame(0x7FF, {})), "(0000012345.000100) A 7FF#");
  EXPECT_EQ(format_candump_line(0, "vcan0", data_frame(0x001, {0x00})), "(0000000000.000000) vcan0 001#00");
}

TEST(Candump, StandardIdsHaveThreeDigitsAndExtendedIdsEight) {
  EXPECT_EQ(format_candump_line(kT, "can0", data_frame(0x00E, {0x00, 0x00, 0xC0, 0x3F})),
            "(1700000000.123456) can0 00E#0000C03F");  // 1.5 Nm to node 0 (docs/can_protocol.md)
  EXPECT_EQ(format_candump_line(kT, "can0", data_frame(0x12345678, {0x11, 0x22, 0x33}, true)),
            "(1700000000.123456) can0 12345678#112233");
  EXPECT_EQ(format_candump_line(kT, "can0", data_frame(0x5, {}, true)), "(1700000000.123456) can0 00000005#");
  const CandumpParse p = parse_ok("(1700000000.123456) can0 12345678#");  // lib.h: extended, len 0
  EXPECT_TRUE(p.entry.frame.is_extended);
  EXPECT_EQ(p.entry.frame.id, 0x12345678u);
  EXPECT_EQ(p.entry.frame.dlc, 0);
  const CandumpParse q = parse_ok("(1700000000.123456) can0 00000005#01");  // a small id written with 8 digits
  EXPECT_TRUE(q.entry.frame.is_extended);
  EXPECT_EQ(q.entry.frame.id, 5u);
}

TEST(Candump, ZeroLengthDataFrameIsIdAndHashOnly) {
  EXPECT_EQ(format_candump_line(kT, "can0", data_frame(0x123, {})), "(1700000000.123456) can0 123#");
  const CandumpParse p = parse_ok("(1700000000.123456) can0 123#");  // lib.h: "123# -> len = 0"
  EXPECT_FALSE(p.entry.frame.rtr);
  EXPECT_EQ(p.entry.frame.dlc, 0);
}

TEST(Candump, EightDataBytesAreTheMaximum) {
  const CanFrame f = data_frame(0x123, {0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88});
  EXPECT_EQ(format_candump_line(kT, "can0", f), "(1700000000.123456) can0 123#1122334455667788");
  EXPECT_EQ(parse_ok("(1700000000.123456) can0 123#1122334455667788").entry.frame, f);
  // lib.h: "123#11.22.33.44.55.66.77.88" and "123#11.2233.44556677.88" are the same frame.
  EXPECT_EQ(parse_ok("(1700000000.123456) can0 123#11.22.33.44.55.66.77.88").entry.frame, f);
  EXPECT_EQ(parse_ok("(1700000000.123456) can0 123#11.2233.44556677.88").entry.frame, f);
  EXPECT_FALSE(parse_candump_line("(1700000000.123456) can0 123#112233445566778899").ok);
}

TEST(Candump, RtrFramesCarryTheirLengthAfterTheR) {
  // lib.c: an RTR frame is "R", followed by its length when it is 1..8.
  CanFrame rtr;
  rtr.id = 0x123;
  rtr.rtr = true;
  EXPECT_EQ(format_candump_line(kT, "can0", rtr), "(1700000000.123456) can0 123#R");
  rtr.dlc = 7;
  EXPECT_EQ(format_candump_line(kT, "can0", rtr), "(1700000000.123456) can0 123#R7");
  // Our encoder-estimate request (docs/can_protocol.md: RTR with DLC 8) to node 2.
  const CanFrame req = odrive::encode(2, odrive::Request{odrive::Cmd::kGetEncoderEstimates});
  EXPECT_EQ(format_candump_line(kT, "can0", req), "(1700000000.123456) can0 049#R8");
  EXPECT_EQ(parse_ok("(1700000000.123456) can0 049#R8").entry.frame, req);
  // lib.h examples: 123#R and 123#R0 -> len 0, 123#R7 -> len 7, 7A1#r -> len 0.
  for (const auto& [line, id, dlc] :
       {std::tuple{"(1.000000) can0 123#R", 0x123u, 0}, std::tuple{"(1.000000) can0 123#R0", 0x123u, 0},
        std::tuple{"(1.000000) can0 123#R7", 0x123u, 7}, std::tuple{"(1.000000) can0 7A1#r", 0x7A1u, 0}}) {
    const CandumpParse p = parse_ok(line);
    EXPECT_TRUE(p.entry.frame.rtr) << line;
    EXPECT_EQ(p.entry.frame.id, id) << line;
    EXPECT_EQ(p.entry.frame.dlc, dlc) << line;
  }
  const CandumpParse ext = parse_ok("(1.000000) can0 12345678#R5");  // lib.h: extended RTR, len 5
  EXPECT_TRUE(ext.entry.frame.rtr && ext.entry.frame.is_extended);
  EXPECT_EQ(ext.entry.frame.dlc, 5);
}

TEST(Candump, ErrorFramesUseTheErrorFlagInAnEightDigitId) {
  // lib.h: "32345678#112233 -> error frame with CAN_ERR_FLAG (0x2000000) set".
  const CandumpParse p = parse_ok("(1.000000) can0 32345678#112233");
  EXPECT_TRUE(p.entry.frame.is_error);
  EXPECT_FALSE(p.entry.frame.is_extended);
  EXPECT_EQ(p.entry.frame.id, 0x12345678u);
  EXPECT_EQ(format_candump_line(1'000'000'000, "can0", p.entry.frame), "(0000000001.000000) can0 32345678#112233");
}

TEST(Candump, LowerCaseHexAndSeveralSpacesAreAccepted) {
  // candump pads interface names to a common width ("%*s"); tabs, a CR and
  // a line end may follow.
  const CandumpParse p = parse_ok("(1436509052.249713)  vcan0  7e9#0a0b\r\n");
  EXPECT_EQ(p.entry.iface, "vcan0");
  EXPECT_EQ(p.entry.frame, data_frame(0x7E9, {0x0A, 0x0B}));
  EXPECT_EQ(p.entry.time_ns, 1'436'509'052'249'713'000);
}

TEST(Candump, RandomFramesRoundTrip) {
  std::mt19937_64 rng(20240611);
  for (int k = 0; k < 2000; ++k) {
    CanFrame f;
    f.is_extended = rng() % 2 == 0;
    f.rtr = rng() % 5 == 0;
    f.id = static_cast<std::uint32_t>(rng() & (f.is_extended ? 0x1FFFFFFFu : 0x7FFu));
    f.dlc = static_cast<std::uint8_t>(rng() % 9);
    if (!f.rtr)
      for (int b = 0; b < f.dlc; ++b) f.data[static_cast<std::size_t>(b)] = static_cast<std::uint8_t>(rng());
    const std::int64_t t = static_cast<std::int64_t>(rng() % 4'000'000'000'000'000'000ULL) / 1000 * 1000;
    const std::string line = format_candump_line(t, "can1", f);
    ASSERT_FALSE(line.empty());
    const CandumpParse p = parse_candump_line(line);
    ASSERT_TRUE(p.ok) << line << ": " << p.error;
    EXPECT_EQ(p.entry.frame, f) << line;
    EXPECT_EQ(p.entry.time_ns, t) << line;
    EXPECT_EQ(p.entry.iface, "can1");
  }
}

TEST(Candump, FramesThatHaveNoLineAreRefused) {
  std::array<char, kCandumpLineMaxChars> buf{};
  CanFrame long_dlc;
  long_dlc.id = 0x123;
  long_dlc.dlc = 9;
  EXPECT_EQ(format_candump_line(buf, kT, "can0", long_dlc), 0u);
  EXPECT_EQ(format_candump_line(buf, kT, "can0", data_frame(0x800, {})), 0u);              // 12 bits, standard
  EXPECT_EQ(format_candump_line(buf, kT, "can0", data_frame(0x20000000, {}, true)), 0u);   // 30 bits
  EXPECT_EQ(format_candump_line(buf, -1, "can0", data_frame(0x123, {})), 0u);              // before 0
  EXPECT_EQ(format_candump_line(buf, kT, "", data_frame(0x123, {})), 0u);                  // no interface
  EXPECT_EQ(format_candump_line(buf, kT, "my can", data_frame(0x123, {})), 0u);            // space
  EXPECT_EQ(format_candump_line(buf, kT, "sixteen_chars_xx", data_frame(0x123, {})), 0u);  // IFNAMSIZ
  std::array<char, 20> small{};
  EXPECT_EQ(format_candump_line(small, kT, "can0", data_frame(0x123, {1, 2, 3})), 0u);  // buffer too small
  EXPECT_TRUE(is_valid_candump_iface("fifteen_chars_x"));
}

TEST(Candump, MalformedLinesAreRejectedWithAMessageAndAColumn) {
  struct Case {
    const char* line;
    const char* says;
    std::size_t column;
  };
  const Case cases[] = {
      {"", "begins with '('", 1},
      {"1700000000.123456 can0 123#00", "begins with '('", 1},
      {"(x.123456) can0 123#00", "seconds", 2},
      {"(1700000000,123456) can0 123#00", "'.'", 12},
      {"(1700000000.12345) can0 123#00", "6 digits", 18},
      {"(1700000000.1234567) can0 123#00", "6 digits", 19},
      {"(1700000000.123456 can0 123#00", "')'", 19},
      {"(1700000000.123456)can0 123#00", "space", 20},
      {"(1700000000.123456) 123#00", "interface name between", 21},
      {"(1700000000.123456) can0", "expected the frame", 25},
      {"(1700000000.123456) a_very_long_iface 123#00", "longer than 15", 21},
      {"(1700000000.123456) can0 12#00", "3 hex digits", 26},
      {"(1700000000.123456) can0 1234#00", "3 hex digits", 26},
      {"(1700000000.123456) can0 123456789#00", "more than 8", 34},
      {"(1700000000.123456) can0 800#00", "above 7FF", 26},
      {"(1700000000.123456) can0 C0000000#00", "above 1FFFFFFF", 26},
      {"(1700000000.123456) can0 E0000001#00", "flag bits above 29", 26},
      {"(1700000000.123456) can0 12G#00", "not a hex digit in the id", 28},
      {"(1700000000.123456) can0 123", "'#'", 29},
      {"(1700000000.123456) can0 123#ABC", "odd number", 32},
      {"(1700000000.123456) can0 123#AG", "not a hex digit", 31},
      {"(1700000000.123456) can0 123##0112233", "CAN FD", 30},
      {"(1700000000.123456) can0 123#R9", "above 8", 31},
      {"(1700000000.123456) can0 123#1122334455667788_E", "raw DLC", 46},
      {"(1700000000.123456) can0 123#R8_9", "raw DLC", 32},
      {"(1700000000.123456) can0 123#00 extra", "after the frame", 33},
      {"(1700000000.123456) can0 123#R8x", "after the frame", 32},
      {"(1700000000.123456) can0 32345678#R", "never an RTR", 35},
  };
  for (const Case& c : cases) {
    const CandumpParse p = parse_candump_line(c.line);
    EXPECT_FALSE(p.ok) << c.line;
    EXPECT_NE(std::string(p.error).find(c.says), std::string::npos) << c.line << " -> " << p.error;
    EXPECT_EQ(p.column, c.column) << c.line << " -> " << p.error;
  }
}

}  // namespace
}  // namespace cdpr
