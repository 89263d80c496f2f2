#include "firmware/periodic_loop.hpp"

#include <gtest/gtest.h>

namespace cdpr {
namespace {

constexpr std::int64_t kPeriod_ns = 1'000'000;  // 1 kHz

TEST(PeriodicLoop, OnTimeWakeUpsRunEveryDeadlineOnTheGrid) {
  VirtualClock clock(0);
  PeriodicLoop loop(clock, kPeriod_ns, 5 * kPeriod_ns, true);
  for (int k = 0; k < 4; ++k) {
    const PeriodicLoop::Wake w = loop.wait();
    EXPECT_EQ(w.deadline_ns, (5 + k) * kPeriod_ns);
    EXPECT_EQ(w.now_ns, w.deadline_ns);
    EXPECT_EQ(w.missed, 0);
    EXPECT_FALSE(w.overran());
    EXPECT_DOUBLE_EQ(w.latency_us, 0.0);
    clock.advance_ns(kPeriod_ns / 2);  // the period's work, well inside the period
  }
  EXPECT_EQ(loop.overruns(), 0);
  EXPECT_EQ(loop.periods(), 4);
  EXPECT_EQ(loop.next_deadline_ns(), 9 * kPeriod_ns);
}

TEST(PeriodicLoop, AWakeUpPeriodsLateSkipsTheMissedDeadlinesAndCountsThemWithoutDrift) {
  VirtualClock clock(0);
  PeriodicLoop loop(clock, kPeriod_ns, kPeriod_ns, true);
  (void)loop.wait();                           // deadline 1 ms
  clock.advance_ns(3 * kPeriod_ns + 400'000);  // due at 2 ms, the loop wakes at 4.4 ms
  const PeriodicLoop::Wake late = loop.wait();
  EXPECT_EQ(late.missed, 2);  // 2 ms and 3 ms are skipped; 4 ms is run, late
  EXPECT_TRUE(late.overran());
  EXPECT_EQ(late.deadline_ns, 4 * kPeriod_ns);
  EXPECT_NEAR(late.latency_us, 2400.0, 1e-9);  // behind the 2 ms deadline it slept to
  EXPECT_EQ(loop.overruns(), 2);
  // The schedule stays on the original grid: the next period is at 5 ms.
  const PeriodicLoop::Wake next = loop.wait();
  EXPECT_EQ(next.deadline_ns, 5 * kPeriod_ns);
  EXPECT_EQ(next.missed, 0);
  EXPECT_EQ(loop.overruns(), 2);
}

TEST(PeriodicLoop, ALateWakeUpWithinOnePeriodIsNotAnOverrun) {
  VirtualClock clock(0);
  PeriodicLoop loop(clock, kPeriod_ns, kPeriod_ns, true);
  (void)loop.wait();
  clock.advance_ns(kPeriod_ns + 900'000);  // 0.9 ms late for the 2 ms deadline
  const PeriodicLoop::Wake w = loop.wait();
  EXPECT_EQ(w.missed, 0);
  EXPECT_EQ(w.deadline_ns, 2 * kPeriod_ns);
  EXPECT_NEAR(w.latency_us, 900.0, 1e-9);
}

TEST(PeriodicLoop, RecordsLatencyAndPeriodHistogramsOnlyWhenAsked) {
  VirtualClock clock(0);
  PeriodicLoop timed(clock, kPeriod_ns, kPeriod_ns, true);
  for (int k = 0; k < 10; ++k) (void)timed.wait();
  EXPECT_EQ(timed.wakeup_latency_us().count(), 10u);
  EXPECT_EQ(timed.period_us().count(), 9u);  // between consecutive wake-ups
  EXPECT_NEAR(latency_stats(timed.period_us()).p50, 1000.0, 1000.0 * 0.008);

  VirtualClock clock2(0);
  PeriodicLoop untimed(clock2, kPeriod_ns, kPeriod_ns, false);
  for (int k = 0; k < 10; ++k) (void)untimed.wait();
  EXPECT_EQ(untimed.wakeup_latency_us().count(), 0u);
  EXPECT_EQ(untimed.period_us().count(), 0u);
  EXPECT_EQ(untimed.periods(), 10);
}

}  // namespace
}  // namespace cdpr
