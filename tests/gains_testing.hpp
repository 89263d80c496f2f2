// Gain set comparison for tests, through the gain tables
// (control/gain_table.hpp; tests/control/test_gain_table.cpp checks that
// they cover every field): one EXPECT per gain, named by its section and key.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "control/gain_table.hpp"

namespace cdpr::testing {

inline void expect_gains_equal(const ControllerGains& a, const ControllerGains& b) {
  for_each_gain_section([&](const auto& section) {
    for (const auto& spec : section.gains) {
      EXPECT_EQ(a.*section.member.*spec.member, b.*section.member.*spec.member)
          << "controllers." << controller_name(section.kind) << "." << spec.key;
    }
  });
}

}  // namespace cdpr::testing
