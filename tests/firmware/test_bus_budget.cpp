#include "firmware/bus_budget.hpp"

#include <gtest/gtest.h>

#include <array>

namespace cdpr {
namespace {

TEST(BusBudget, TwoDrivesPerMegabitBusAt1kHzLoadEachBusTo46Percent) {
  const CanConfig can;  // defaults: two 1 Mbit/s buses, nodes 0,1 on A and 2,3 on B
  const auto b = bus_budget(can, 1000.0);
  ASSERT_EQ(b.size(), 2u);
  // Per drive: (95 + 135) bits per ms + 135 bits per 100 ms heartbeat, and
  // per 100 ms diagnostics period three RTRs (55 bits) and their answers (135).
  const double per_drive = 95.0 * 1000 + 135.0 * 1000 + 135.0 * 10 + (3 * 55.0 + 3 * 135.0) * 10;
  for (const BusBudget& x : b) {
    EXPECT_EQ(x.drives, 2);
    EXPECT_DOUBLE_EQ(x.bits_per_s, 2 * per_drive);
    EXPECT_NEAR(x.load, 0.4741, 1e-4);
  }
  CanConfig quiet = can;
  quiet.diagnostics_period_s = 0.0;  // no diagnostics: their bits go
  EXPECT_NEAR(bus_budget(quiet, 1000.0)[0].load, 0.4627, 1e-4);
}

TEST(BusBudget, FourDrivesOnOneInterfaceAt1kHzExceedTheLimitAndFitAt500Hz) {
  const CanConfig can;
  const std::array<std::size_t, 2> one_iface{0, 0};
  const std::array<std::string, 1> names{"can0"};
  const auto at_1k = bus_budget(can, 1000.0, one_iface, names);
  ASSERT_EQ(at_1k.size(), 1u);
  EXPECT_EQ(at_1k[0].name, "can0");
  EXPECT_EQ(at_1k[0].drives, 4);
  EXPECT_GT(at_1k[0].load, kMaxBusLoad);
  EXPECT_NEAR(at_1k[0].load, 0.9482, 1e-4);
  const auto at_500 = bus_budget(can, 500.0, one_iface, names);
  EXPECT_LT(at_500[0].load, kMaxBusLoad);
}

TEST(BusBudget, DriveLoopSetpointsCountTheirEightBytes) {
  const CanConfig can;
  for (const DriveCommandMode mode : {DriveCommandMode::kVelocity, DriveCommandMode::kPosition}) {
    const auto b = bus_budget(can, 1000.0, {}, {}, mode);
    // Per drive: (135 + 135) bits per ms + 135 bits per 100 ms heartbeat + diagnostics.
    const double per_drive = 135.0 * 1000 + 135.0 * 1000 + 135.0 * 10 + (3 * 55.0 + 3 * 135.0) * 10;
    EXPECT_DOUBLE_EQ(b[0].bits_per_s, 2 * per_drive);
    EXPECT_NEAR(b[0].load, 0.5541, 1e-4);
  }
  // Four drives on one bus: velocity mode fits at 500 Hz and 250 Hz, not at 1 kHz.
  const std::array<std::size_t, 2> one_iface{0, 0};
  const std::array<std::string, 1> names{"can0"};
  EXPECT_GT(bus_budget(can, 1000.0, one_iface, names, DriveCommandMode::kVelocity)[0].load, kMaxBusLoad);
  EXPECT_LT(bus_budget(can, 500.0, one_iface, names, DriveCommandMode::kVelocity)[0].load, kMaxBusLoad);
}

TEST(BusBudget, SlowerBitrateRaisesTheLoad) {
  CanConfig can;
  can.buses[0].bitrate_bps = 500'000;
  const auto b = bus_budget(can, 1000.0);
  EXPECT_NEAR(b[0].load, 2 * b[1].load, 1e-12);
}

}  // namespace
}  // namespace cdpr
