// Run metrics: a figure is measured in the run or it is null in the JSON,
// never a 0 that was not measured.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <optional>
#include <string>

#include "sim/metrics.hpp"

namespace cdpr {
namespace {

constexpr double kDt = 1e-3;

// Periods at t = 0, dt, .. until_s (exclusive) with a constant error e_m on x
// and tensions of 10 N; step_ns: the control step's time, none: not timed.
Metrics run_periods(double settle_s, double until_s, double e_m, std::optional<double> step_ns) {
  MetricsAccumulator acc(settle_s, kDt);
  const long n = std::lround(until_s / kDt);
  for (long k = 0; k < n; ++k)
    acc.add(static_cast<double>(k) * kDt, Vec3(e_m, 0, 0), Vec3::Zero(), Vec3(1, 1, 1), Vec4::Constant(10.0), true,
            false, 1e-6, step_ns);
  Metrics m;
  m.settle_s = settle_s;
  m.duration_s = until_s;
  acc.finish(m);
  return m;
}

TEST(Metrics, AnEmptySteadyStateWindowIsNullInTheJsonAndWarnedAboutNotZero) {
  // winchctl --sim --duration 2 on the paper scenario (settle 5 s).
  const Metrics m = run_periods(5.0, 2.0, 1e-4, 400.0);
  EXPECT_EQ(m.samples, 2000);
  EXPECT_EQ(m.steady_state_samples, 0);
  const nlohmann::json j = metrics_to_json(m);
  EXPECT_EQ(j["steady_state_samples"], 0);
  for (const char* key : {"rms_position_error_m", "max_position_error_m", "max_velocity_error_pct"})
    for (int a = 0; a < 3; ++a) EXPECT_TRUE(j[key][a].is_null()) << key << " axis " << a << ": " << j[key][a];
  EXPECT_TRUE(j["tension_infeasible_cycles_after_settle"].is_null());
  // Figures over the whole run are measured.
  EXPECT_EQ(j["tension_min_N"], 10.0);
  EXPECT_NEAR(j["transient_max_error_m"].get<double>(), 1e-4, 1e-12);
  const std::string w = steady_state_warning(m);
  EXPECT_NE(w.find("t >= 5 s"), std::string::npos) << w;
  EXPECT_NE(w.find("t = 1.999 s"), std::string::npos) << w;
  EXPECT_NE(w.find("duration_s 2 s"), std::string::npos) << w;
  EXPECT_NE(w.find("longer than the settle time"), std::string::npos) << w;
}

TEST(Metrics, ASteadyStateWindowWithPeriodsIsMeasuredAndNotWarnedAbout) {
  const Metrics m = run_periods(1.0, 2.0, 2e-4, 400.0);
  EXPECT_EQ(m.steady_state_samples, 1000);
  const nlohmann::json j = metrics_to_json(m);
  EXPECT_NEAR(j["rms_position_error_m"][0].get<double>(), 2e-4, 1e-12);
  EXPECT_EQ(j["rms_position_error_m"][1], 0.0);  // a measured zero stays one
  EXPECT_EQ(j["tension_infeasible_cycles_after_settle"], 0);
  EXPECT_EQ(steady_state_warning(m), "");
}

TEST(Metrics, AControlStepThatWasNotTimedIsNullNotZero) {
  // winchctl --sim does not time the law's step, nor the realtime factor.
  const nlohmann::json untimed = metrics_to_json(run_periods(1.0, 2.0, 1e-4, std::nullopt));
  EXPECT_TRUE(untimed["control_step_ns_median"].is_null());
  EXPECT_TRUE(untimed["control_step_ns_p99"].is_null());
  EXPECT_TRUE(untimed["realtime_factor"].is_null());
  const nlohmann::json timed = metrics_to_json(run_periods(1.0, 2.0, 1e-4, 400.0));
  EXPECT_NEAR(timed["control_step_ns_median"].get<double>(), 400.0, 0.01 * 400.0);  // the histogram's 0.8 %
}

TEST(Metrics, ARunThatMeasuredNoPeriodHasNoFigures) {
  const Metrics m = run_periods(5.0, 0.0, 0.0, std::nullopt);
  const nlohmann::json j = metrics_to_json(m);
  EXPECT_EQ(j["samples"], 0);
  EXPECT_TRUE(j["time_to_1mm_s"].is_null());  // it did not reach 1 mm at t = 0
  for (const char* key : {"transient_max_error_m", "tension_min_N", "tension_max_N", "fk_residual_max_m"})
    EXPECT_TRUE(j[key].is_null()) << key << ": " << j[key];
  EXPECT_NE(steady_state_warning(m).find("no period was measured"), std::string::npos);
}

TEST(Metrics, ARunThatEndedAboveOneMillimetreNeverReachedIt) {
  // FTSMC under the firmware: tension_infeasible at 0.25 s, the error still
  // above 1 m; the run did not settle within 1 mm by its planned end.
  EXPECT_FALSE(run_periods(5.0, 0.25, 1.0, std::nullopt).time_to_1mm_s.has_value());
  // Within 1 mm from the start to the last period: 0 s.
  const std::optional<double> t = run_periods(5.0, 0.25, 1e-4, std::nullopt).time_to_1mm_s;
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(*t, 0.0);
}

TEST(Metrics, AnAxisWhoseDesiredSpeedStayedZeroHasNoVelocityErrorPercentage) {
  MetricsAccumulator acc(0.0, kDt);
  for (int k = 0; k < 10; ++k)
    acc.add(k * kDt, Vec3::Zero(), Vec3(1e-3, 1e-3, 0), Vec3(0.5, 0, 0), Vec4::Constant(1.0), true, false, 0.0,
            std::nullopt);
  Metrics m;
  acc.finish(m);
  const nlohmann::json j = metrics_to_json(m);
  EXPECT_NEAR(j["max_velocity_error_pct"][0].get<double>(), 0.2, 1e-12);
  EXPECT_TRUE(j["max_velocity_error_pct"][1].is_null());
  EXPECT_TRUE(j["max_velocity_error_pct"][2].is_null());
}

TEST(Metrics, TensionSmoothnessIsNullInTheJsonWithAnEmptyWindowAndMeasuredWithOne) {
  for (const double settle_s : {5.0, 1.0}) {
    // 2 s of periods; a window from 5 s holds none, from 1 s 1000 periods of
    // 2 samples each (a 500 Hz control period sampled every millisecond).
    MetricsAccumulator acc(settle_s, 2e-3, 2, tension_store_capacity(2.0 - settle_s, 2e-3, 2));
    const std::array<Vec4, 2> tt{Vec4::Constant(9.0), Vec4::Constant(11.0)};
    for (long k = 0; k < 1000; ++k) {
      const double t = static_cast<double>(k) * 2e-3;
      acc.add(t, Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec4::Constant(10.0), true, false, 0.0, std::nullopt);
      acc.add_tension_samples(t, Vec4::Constant(10.0), tt, Vec4::Constant(0.5));
    }
    Metrics m;
    acc.finish(m);
    const nlohmann::json j = metrics_to_json(m)["tension_smoothness"];
    if (settle_s == 5.0) {
      EXPECT_EQ(j["samples"], 0);
      EXPECT_TRUE(j["sample_rate_hz"].is_null());  // nothing to store: not measured
      for (const char* kind : {"commanded", "true"})
        for (const char* fig : {"tension_ripple_N", "tension_hf_share"}) {
          EXPECT_TRUE(j[kind][fig]["worst"].is_null()) << kind << " " << fig;
          for (int i = 0; i < 4; ++i) EXPECT_TRUE(j[kind][fig]["cables"][i].is_null()) << kind << " " << fig;
        }
    } else {
      EXPECT_EQ(j["samples"], 1000);  // t = 1.0 .. 1.998 s: 500 periods
      EXPECT_EQ(j["sample_rate_hz"], 1000.0);
      EXPECT_EQ(j["commanded"]["tension_ripple_N"]["worst"], 0.0);  // held constant
      EXPECT_EQ(j["commanded"]["tension_hf_share"]["cables"][3], 0.0);
      // 9, 11, 9, 11 ...: the alternating square wave, +-1 N about 10 N.
      EXPECT_NEAR(j["true"]["tension_ripple_N"]["worst"].get<double>(), 52.0 / 51.0, 1e-12);
      EXPECT_NEAR(j["true"]["tension_hf_share"]["cables"][0].get<double>(), 1.0, 1e-12);
      EXPECT_EQ(j["samples_over_capacity"], 0);
    }
  }
}

TEST(Metrics, NullSpaceFiguresProjectTheTensionsOnTheNullDirectionAndTheFightIsTrueMinusCommanded) {
  // n = (1, 1, 1, 1) / 2: n . T is the mean tension times 2. Command 10 N on
  // every cable; the plant's true tensions alternate 12 / 10 N (n . T = 24 /
  // 20 N against the command's 20 N: the fight is 4 / 0 N).
  MetricsAccumulator acc(1.0, 1e-3, 1, tension_store_capacity(1.0, 1e-3, 1));
  for (long k = 0; k < 2000; ++k) {
    const double t = static_cast<double>(k) * 1e-3;
    const std::array<Vec4, 1> tt{Vec4::Constant(k % 2 == 0 ? 12.0 : 10.0)};
    acc.add(t, Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec4::Constant(10.0), true, false, 0.0, std::nullopt);
    acc.add_tension_samples(t, Vec4::Constant(10.0), tt, Vec4::Constant(0.5));
    acc.add_estimated_error(t, Vec3(1e-3, -2e-3, t >= 1.0 ? 0.0 : 5.0));
  }
  Metrics m;
  acc.finish(m);
  EXPECT_NEAR(m.null_space_cmd_mean_N, 20.0, 1e-12);
  EXPECT_NEAR(m.null_space_true_mean_N, 22.0, 1e-12);
  EXPECT_NEAR(m.null_space_fight_rms_N, std::sqrt(8.0), 1e-12);  // sqrt((16 + 0) / 2)
  EXPECT_NEAR(m.null_space_fight_max_N, 4.0, 1e-12);
  // Only the steady state (t >= 1 s) counts: the 5 m before it is not in it.
  EXPECT_NEAR(m.rms_estimated_position_error_m.x(), 1e-3, 1e-15);
  EXPECT_NEAR(m.rms_estimated_position_error_m.y(), 2e-3, 1e-15);
  EXPECT_EQ(m.rms_estimated_position_error_m.z(), 0.0);
  const nlohmann::json j = metrics_to_json(m);
  EXPECT_NEAR(j["null_space_tension"]["fight_max_N"].get<double>(), 4.0, 1e-12);
  EXPECT_NEAR(j["rms_estimated_position_error_m"][1].get<double>(), 2e-3, 1e-15);
}

TEST(Metrics, NullSpaceFiguresAreNullWithAnEmptyWindow) {
  MetricsAccumulator acc(5.0, 1e-3, 1, 0);
  const std::array<Vec4, 1> tt{Vec4::Constant(10.0)};
  acc.add(0.0, Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec4::Constant(10.0), true, false, 0.0, std::nullopt);
  acc.add_tension_samples(0.0, Vec4::Constant(10.0), tt, Vec4::Constant(0.5));
  acc.add_estimated_error(0.0, Vec3::Zero());
  Metrics m;
  acc.finish(m);
  const nlohmann::json j = metrics_to_json(m);
  for (const char* k : {"commanded_mean_N", "true_mean_N", "fight_rms_N", "fight_max_N"})
    EXPECT_TRUE(j["null_space_tension"][k].is_null()) << k;
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(j["rms_estimated_position_error_m"][i].is_null());
}

}  // namespace
}  // namespace cdpr
