// Clocks: VirtualClock jumps forward and never back; MonotonicClock sleeps to
// absolute deadlines (returns at or after them; past deadlines at once) and
// never goes backwards. Only lower bounds on time are asserted, never upper:
// that a past deadline does not wait is seen in the thread's voluntary
// context switches, not in a duration.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cstdint>
#include <limits>

#include "hal/clock.hpp"

namespace cdpr {
namespace {

constexpr std::int64_t kMs = 1'000'000;

TEST(VirtualClock, StartsAtTheGivenTimeAndAdvancesByTheStep) {
  VirtualClock zero;
  EXPECT_EQ(zero.now_ns(), 0);
  VirtualClock clock(42);
  EXPECT_EQ(clock.now_ns(), 42);
  clock.advance_ns(8);
  EXPECT_EQ(clock.now_ns(), 50);
}

TEST(VirtualClock, SleepUntilJumpsForwardToTheDeadlineAndNeverBack) {
  VirtualClock clock(1'000);
  clock.sleep_until(5'000);
  EXPECT_EQ(clock.now_ns(), 5'000);
  clock.sleep_until(2'000);  // in the past: no change
  EXPECT_EQ(clock.now_ns(), 5'000);
  clock.sleep_until(5'000);  // now: no change
  EXPECT_EQ(clock.now_ns(), 5'000);
  clock.sleep_until(std::numeric_limits<std::int64_t>::min());
  EXPECT_EQ(clock.now_ns(), 5'000);
}

TEST(VirtualClock, WorksThroughTheClockInterface) {
  VirtualClock virtual_clock;
  Clock& clock = virtual_clock;
  clock.sleep_until(3 * kMs);
  EXPECT_EQ(clock.now_ns(), 3 * kMs);
  EXPECT_EQ(virtual_clock.now_ns(), 3 * kMs);
}

TEST(MonotonicClock, NowIsMonotonicNonDecreasing) {
  const MonotonicClock clock;
  std::int64_t last = clock.now_ns();
  EXPECT_GT(last, 0);
  for (int i = 0; i < 100'000; ++i) {
    const std::int64_t t = clock.now_ns();
    ASSERT_GE(t, last);
    last = t;
  }
}

TEST(MonotonicClock, SleepUntilReturnsAtOrAfterTheDeadline) {
  MonotonicClock clock;
  for (const std::int64_t step_ns : {std::int64_t{1}, std::int64_t{100'000}, 2 * kMs}) {
    const std::int64_t deadline = clock.now_ns() + step_ns;
    clock.sleep_until(deadline);
    EXPECT_GE(clock.now_ns(), deadline) << "step " << step_ns;
  }
}

// The calling thread's voluntary context switches: it gave up the CPU
// because it blocked (a sleep that waits), not because it was preempted
// (those are involuntary, and a busy host adds only those).
long voluntary_switches() {
  rusage ru{};
  EXPECT_EQ(getrusage(RUSAGE_THREAD, &ru), 0);
  return ru.ru_nvcsw;
}

TEST(MonotonicClock, SleepUntilAPastDeadlineReturnsWithoutBlocking) {
  MonotonicClock clock;
  // The counter sees a sleep that waits (the check below can fail): a
  // deadline 5 ms ahead blocks, unless the thread was preempted for those
  // 5 ms before it slept; one of a few tries blocks.
  bool blocked = false;
  for (int attempt = 0; attempt < 10 && !blocked; ++attempt) {
    const long before = voluntary_switches();
    clock.sleep_until(clock.now_ns() + 5 * kMs);
    blocked = voluntary_switches() > before;
  }
  ASSERT_TRUE(blocked) << "a future deadline never blocked: RUSAGE_THREAD does not count sleeps here";
  const std::int64_t now = clock.now_ns();
  const long before = voluntary_switches();
  for (int i = 0; i < 1000; ++i) {
    clock.sleep_until(now - 10 * kMs);
    clock.sleep_until(0);
    clock.sleep_until(-1);  // before the epoch of CLOCK_MONOTONIC
    clock.sleep_until(std::numeric_limits<std::int64_t>::min());
  }
  EXPECT_EQ(voluntary_switches(), before) << "a past deadline blocked";
}

TEST(MonotonicClock, WorksThroughTheClockInterface) {
  MonotonicClock monotonic;
  Clock& clock = monotonic;
  const std::int64_t deadline = clock.now_ns() + kMs;
  clock.sleep_until(deadline);
  EXPECT_GE(clock.now_ns(), deadline);
}

}  // namespace
}  // namespace cdpr
