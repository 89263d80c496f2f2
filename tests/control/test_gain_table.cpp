// The gain tables: each covers its struct's fields once, its defaults and
// tuning ranges are values its bounds admit, and every law has one section.
#include "control/gain_table.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

namespace cdpr {
namespace {

TEST(GainTable, EveryTableSetsEachFieldOfItsStructExactlyOnce) {
  for_each_gain_section([](const auto& section) {
    using Gains = std::remove_cvref_t<decltype(ControllerGains{}.*section.member)>;
    // The structs are plain doubles: as many entries as doubles ...
    EXPECT_EQ(section.gains.size() * sizeof(double), sizeof(Gains)) << controller_name(section.kind);
    // ... and each entry a different field: writing 1, 2, 3, ... through the
    // table leaves every field holding its own number.
    Gains g{};
    double n = 0.0;
    for (const auto& spec : section.gains) g.*spec.member = ++n;
    std::set<double> seen;
    for (const auto& spec : section.gains) seen.insert(g.*spec.member);
    EXPECT_EQ(seen.size(), section.gains.size()) << controller_name(section.kind);
  });
}

TEST(GainTable, DefaultGainsAreAdmittedByTheirBounds) {
  const ControllerGains defaults{};
  for_each_gain_section([&](const auto& section) {
    for (const auto& spec : section.gains) {
      EXPECT_TRUE(admits(spec.bound, defaults.*section.member.*spec.member))
          << controller_name(section.kind) << "." << spec.key;
    }
  });
}

TEST(GainTable, TuningRangesArePositiveIncreasingAndInsideTheBounds) {
  for_each_gain_section([](const auto& section) {
    for (const auto& spec : section.gains) {
      if (spec.tuning.scale == TuneScale::kFixed) continue;
      const std::string what = std::string(controller_name(section.kind)) + "." + std::string(spec.key);
      EXPECT_GT(spec.tuning.lo, 0.0) << what;  // log-uniform
      EXPECT_LT(spec.tuning.lo, spec.tuning.hi) << what;
      EXPECT_TRUE(admits(spec.bound, spec.tuning.lo) && admits(spec.bound, spec.tuning.hi)) << what;
      EXPECT_FALSE(spec.bound.odd_integer) << what;  // sampled values are not integers
    }
  });
}

TEST(GainTable, KeysAreUniqueWithinASection) {
  for_each_gain_section([](const auto& section) {
    std::set<std::string_view> keys;
    for (const auto& spec : section.gains) {
      EXPECT_TRUE(keys.insert(spec.key).second) << controller_name(section.kind) << "." << spec.key;
    }
  });
}

// The unit a key's suffix names (longest suffix first), or "" for none.
std::string_view unit_of_suffix(std::string_view key) {
  constexpr std::pair<std::string_view, std::string_view> kSuffixes[] = {
      {"_kg_per_s", "kg/s"}, {"_per_s2", "1/s^2"}, {"_per_s", "1/s"}, {"_mps2", "m/s^2"}, {"_mps", "m/s"}, {"_m", "m"}};
  for (const auto& [suffix, unit] : kSuffixes) {
    if (key.ends_with(suffix)) return unit;
  }
  return "";
}

TEST(GainTable, AKeyThatNamesAUnitHasThatUnitInTheTable) {
  int with_suffix = 0;
  for_each_gain_section([&](const auto& section) {
    for (const auto& spec : section.gains) {
      const std::string_view unit = unit_of_suffix(spec.key);
      if (unit.empty()) continue;
      ++with_suffix;
      EXPECT_EQ(spec.unit, unit) << controller_name(section.kind) << "." << spec.key;
    }
  });
  EXPECT_GE(with_suffix, 15);
}

TEST(GainTable, EveryLawHasExactlyOneSectionInFileOrder) {
  std::string order;
  std::set<ControllerKind> kinds;
  for_each_gain_section([&](const auto& section) {
    order += std::string(order.empty() ? "" : ", ") + std::string(controller_name(section.kind));
    EXPECT_TRUE(kinds.insert(section.kind).second);
  });
  EXPECT_EQ(order, "do-nftsmc, nftsmc, paper, ftsmc, pd");
  int visited = 0;
  visit_gain_section(ControllerKind::kFtsmc, [&](const auto& section) {
    EXPECT_EQ(section.kind, ControllerKind::kFtsmc);
    ++visited;
  });
  EXPECT_EQ(visited, 1);
}

TEST(GainTable, TheObserverGainIsUsedOnlyByTheLawsWithAnObserver) {
  auto uses_rho = [](ControllerKind kind) {
    bool used = false;
    visit_gain_section(kind, [&](const auto& section) {
      for (const auto& spec : section.gains) used = used || (spec.key == "rho_kg_per_s" && section.uses(spec));
    });
    return used;
  };
  EXPECT_TRUE(uses_rho(ControllerKind::kDoNftsmc));
  EXPECT_TRUE(uses_rho(ControllerKind::kPaper));
  EXPECT_FALSE(uses_rho(ControllerKind::kNftsmc));
  EXPECT_FALSE(uses_rho(ControllerKind::kFtsmc));
}

TEST(GainBound, OddIntegerBoundAdmitsOnlyPositiveOddIntegers) {
  EXPECT_TRUE(admits(kPositiveOddInteger, 1.0));
  EXPECT_TRUE(admits(kPositiveOddInteger, 7.0));
  EXPECT_FALSE(admits(kPositiveOddInteger, 6.0));
  EXPECT_FALSE(admits(kPositiveOddInteger, 7.5));
  EXPECT_FALSE(admits(kPositiveOddInteger, -1.0));
  EXPECT_FALSE(admits(kPositiveOddInteger, 1e6 + 1.0));
  EXPECT_FALSE(admits(kPositiveOddInteger, std::nan("")));
}

TEST(GainBound, PositiveRefusesZeroAndNonNegativeAdmitsIt) {
  EXPECT_FALSE(admits(kPositive, 0.0));
  EXPECT_TRUE(admits(kPositive, 1e-300));
  EXPECT_TRUE(admits(kNonNegative, 0.0));
  EXPECT_FALSE(admits(kNonNegative, -1e-300));
}

}  // namespace
}  // namespace cdpr
