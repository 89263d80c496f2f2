// The telemetry ring (lock-free SPSC) and the CSV log behind it: FIFO order,
// refusal (never overwrite) when full, drops counted and visible as gaps in
// the period index, draining on close and destruction, start-up errors naming
// the file, and a push that allocates nothing.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "firmware/telemetry_log.hpp"
#include "firmware/telemetry_ring.hpp"

// Last: it replaces malloc, whose declarations the headers above bring in
// (under TSan, as under ASan, it replaces operator new/delete instead).
#include "alloc_counter.hpp"

namespace cdpr {
namespace {

using namespace std::chrono_literals;

// ---------------------------------------------------------------- helpers

struct Sample {
  std::uint64_t k = 0;  // period index: a dropped row is a gap in k
  double value = 0.0;
};

Sample sample(std::uint64_t k) { return {k, 0.5 * static_cast<double>(k)}; }

void write_sample(std::FILE* f, const Sample& s) {
  std::fprintf(f, "%llu,%.1f", static_cast<unsigned long long>(s.k), s.value);
}

// A writer that can be held inside the formatter: the test knows exactly
// which row the writer holds and that the ring is otherwise untouched.
std::atomic<bool> g_gate_open{true};
std::atomic<int> g_rows_at_gate{0};

void write_sample_gated(std::FILE* f, const Sample& s) {
  g_rows_at_gate.fetch_add(1);
  while (!g_gate_open.load(std::memory_order_acquire)) std::this_thread::sleep_for(100us);
  write_sample(f, s);
}

void close_gate() {
  g_rows_at_gate = 0;
  g_gate_open = false;
}

template <typename Pred>
bool wait_until(Pred pred, std::chrono::seconds timeout = 20s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(200us);
  }
  return true;
}

class TempCsv {
 public:
  TempCsv() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("cdpr_telemetry_" + std::string(info->name()) + "_" + std::to_string(::getpid()) + ".csv");
    std::filesystem::remove(path_);
  }
  ~TempCsv() {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

std::vector<std::string> read_lines(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string sample_line(std::uint64_t k) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%llu,%.1f", static_cast<unsigned long long>(k), 0.5 * static_cast<double>(k));
  return buf;
}

// The rows of a log written with write_sample: header first, then exactly
// `ks` in this order.
void expect_log(const std::filesystem::path& p, const std::string& header, const std::vector<std::uint64_t>& ks) {
  const std::vector<std::string> lines = read_lines(p);
  ASSERT_EQ(lines.size(), ks.size() + 1) << p;
  EXPECT_EQ(lines[0], header);
  for (std::size_t i = 0; i < ks.size(); ++i) {
    if (lines[i + 1] != sample_line(ks[i])) {
      ADD_FAILURE() << p << " line " << i + 2 << ": '" << lines[i + 1] << "', expected '" << sample_line(ks[i]) << "'";
      return;
    }
  }
}

std::vector<std::uint64_t> range(std::uint64_t from, std::uint64_t to) {  // [from, to)
  std::vector<std::uint64_t> v;
  for (std::uint64_t k = from; k < to; ++k) v.push_back(k);
  return v;
}

// ---------------------------------------------------------------- SpscRing

TEST(TelemetryRing, PopsRowsInTheOrderTheyWerePushed) {
  SpscRing<Sample> ring(8);
  for (std::uint64_t k = 0; k < 5; ++k) ASSERT_TRUE(ring.try_push(sample(k)));
  Sample s;
  for (std::uint64_t k = 0; k < 5; ++k) {
    ASSERT_TRUE(ring.try_pop(s));
    EXPECT_EQ(s.k, k);
    EXPECT_EQ(s.value, sample(k).value);
  }
  EXPECT_FALSE(ring.try_pop(s));
  EXPECT_EQ(ring.pushed(), 5u);
  EXPECT_EQ(ring.popped(), 5u);
  EXPECT_EQ(ring.dropped(), 0u);
}

TEST(TelemetryRing, PopOnAnEmptyRingReturnsFalseAndLeavesTheOutputUntouched) {
  SpscRing<Sample> ring(4);
  Sample s = sample(42);
  EXPECT_FALSE(ring.try_pop(s));
  EXPECT_EQ(s.k, 42u);
}

TEST(TelemetryRing, KeepsFifoOrderAcrossManyWraparounds) {
  SpscRing<Sample> ring(4);
  std::uint64_t next_push = 0, next_pop = 0;
  // Batches of 1..4 rows: the indices cross the end of the storage at every
  // offset, many times over.
  for (int round = 0; round < 1000; ++round) {
    const int batch = 1 + round % 4;
    for (int i = 0; i < batch; ++i) ASSERT_TRUE(ring.try_push(sample(next_push++)));
    for (int i = 0; i < batch; ++i) {
      Sample s;
      ASSERT_TRUE(ring.try_pop(s));
      ASSERT_EQ(s.k, next_pop++);
    }
  }
  EXPECT_EQ(ring.pushed(), next_push);
  EXPECT_EQ(ring.dropped(), 0u);
}

TEST(TelemetryRing, PushOnAFullRingReturnsFalseCountsTheDropAndNeverOverwrites) {
  SpscRing<Sample> ring(4);
  for (std::uint64_t k = 0; k < 4; ++k) ASSERT_TRUE(ring.try_push(sample(k)));
  EXPECT_FALSE(ring.try_push(sample(100)));
  EXPECT_FALSE(ring.try_push(sample(101)));
  EXPECT_EQ(ring.dropped(), 2u);
  EXPECT_EQ(ring.pushed(), 4u);
  Sample s;
  for (std::uint64_t k = 0; k < 4; ++k) {
    ASSERT_TRUE(ring.try_pop(s));
    EXPECT_EQ(s.k, k);  // the oldest rows survive; the refused ones are gone
  }
  EXPECT_FALSE(ring.try_pop(s));
  // Space again after the pops.
  EXPECT_TRUE(ring.try_push(sample(5)));
  ASSERT_TRUE(ring.try_pop(s));
  EXPECT_EQ(s.k, 5u);
  EXPECT_EQ(ring.dropped(), 2u);
}

TEST(TelemetryRing, MaxFillIsTheLargestBacklogTheConsumerFoundAndIsNeverLowered) {
  SpscRing<Sample> ring(16);
  Sample s;
  EXPECT_EQ(ring.max_fill(), 0u);
  for (std::uint64_t k = 0; k < 5; ++k) ASSERT_TRUE(ring.try_push(sample(k)));
  ASSERT_TRUE(ring.try_pop(s));  // finds 5 rows waiting
  EXPECT_EQ(ring.max_fill(), 5u);
  for (std::uint64_t k = 5; k < 8; ++k) ASSERT_TRUE(ring.try_push(sample(k)));
  while (ring.try_pop(s)) {
  }
  EXPECT_EQ(ring.max_fill(), 5u);  // the next backlog it found was 3 rows
  for (std::uint64_t k = 8; k < 24; ++k) ASSERT_TRUE(ring.try_push(sample(k)));
  EXPECT_FALSE(ring.try_push(sample(24)));  // full: 16 rows
  ASSERT_TRUE(ring.try_pop(s));
  EXPECT_EQ(ring.max_fill(), 16u);
  EXPECT_EQ(ring.max_fill(), ring.capacity());  // no headroom left: the drop above
}

TEST(TelemetryRing, ARingOfOneRowHoldsOneRow) {
  SpscRing<Sample> ring(1);
  EXPECT_EQ(ring.capacity(), 1u);
  EXPECT_TRUE(ring.try_push(sample(1)));
  EXPECT_FALSE(ring.try_push(sample(2)));
  Sample s;
  ASSERT_TRUE(ring.try_pop(s));
  EXPECT_EQ(s.k, 1u);
  EXPECT_TRUE(ring.try_push(sample(3)));
  EXPECT_EQ(ring.dropped(), 1u);
}

TEST(TelemetryRing, RoundsTheCapacityUpToAPowerOfTwo) {
  const std::pair<std::size_t, std::size_t> cases[] = {{1, 1},       {2, 2},       {3, 4},       {5, 8},      {8, 8},
                                                       {1000, 1024}, {1024, 1024}, {1025, 2048}, {3000, 4096}};
  for (const auto& [asked, expected] : cases) {
    SpscRing<Sample> ring(asked);
    EXPECT_EQ(ring.capacity(), expected) << "asked " << asked;
    // Exactly `expected` rows fit.
    for (std::size_t i = 0; i < expected; ++i) ASSERT_TRUE(ring.try_push(sample(i))) << "asked " << asked;
    EXPECT_FALSE(ring.try_push(sample(expected))) << "asked " << asked;
  }
}

TEST(TelemetryRing, RefusesAZeroCapacityAtStartUp) { EXPECT_THROW(SpscRing<Sample>(0), std::invalid_argument); }

TEST(TelemetryRing, KeepsTheProducerAndConsumerIndicesOnSeparateCacheLines) {
  EXPECT_GE(alignof(SpscRing<Sample>), 64u);
  EXPECT_GE(sizeof(SpscRing<Sample>), 3 * 64u);
}

TEST(TelemetryRing, PushAndPopAllocateNothing) {
  SpscRing<Sample> ring(16);
  Sample s;
  cdpr::testing::AllocationWindow window;
  for (std::uint64_t k = 0; k < 40; ++k) {
    (void)ring.try_push(sample(k));  // 16 accepted, then refused
    if (k % 3 == 0) (void)ring.try_pop(s);
  }
  while (ring.try_pop(s)) {
  }
  EXPECT_EQ(window.stop(), 0);
}

struct Checked {
  std::uint64_t seq;
  std::uint64_t check;  // a function of seq: a torn or stale slot shows
};
constexpr std::uint64_t mix(std::uint64_t x) { return x * 0x9E3779B97F4A7C15ull ^ (x >> 7); }

TEST(TelemetryRing, DeliversEveryRowExactlyOnceInOrderBetweenTwoThreads) {
  constexpr std::uint64_t kRows = 200'000;
  SpscRing<Checked> ring(1024);
  std::uint64_t received = 0, out_of_order = 0, corrupt = 0, first_bad = ~0ull;
  std::thread consumer([&] {
    std::mt19937 rng(2);  // seeded pauses vary the interleaving reproducibly
    std::uint64_t expected = 0;
    Checked c{};
    while (expected < kRows) {
      if (!ring.try_pop(c)) {
        std::this_thread::yield();
        continue;
      }
      ++received;
      if (c.check != mix(c.seq)) ++corrupt;
      if (c.seq != expected) {
        ++out_of_order;
        if (first_bad == ~0ull) first_bad = expected;
        if (c.seq >= kRows) break;
      }
      expected = c.seq + 1;
      if (rng() % 4096 == 0) std::this_thread::sleep_for(50us);  // let the ring fill
    }
  });
  std::mt19937 rng(1);
  std::uint64_t refused = 0;
  for (std::uint64_t seq = 0; seq < kRows; ++seq) {
    while (!ring.try_push({seq, mix(seq)})) {
      ++refused;
      std::this_thread::yield();
    }
    if (rng() % 8192 == 0) std::this_thread::sleep_for(50us);  // let the ring drain
  }
  consumer.join();
  EXPECT_EQ(received, kRows);
  EXPECT_EQ(out_of_order, 0u) << "first out of order at row " << first_bad;
  EXPECT_EQ(corrupt, 0u);
  Checked c{};
  EXPECT_FALSE(ring.try_pop(c));
  EXPECT_EQ(ring.pushed(), kRows);
  EXPECT_EQ(ring.popped(), kRows);
  EXPECT_EQ(ring.dropped(), refused);  // every refused attempt counted, and only those
}

// ------------------------------------------------------------ TelemetryLog

TEST(TelemetryLog, WritesTheHeaderAndEveryRowInOrderAndDropsNothingWhenTheRingIsLargeEnough) {
  TempCsv csv;
  constexpr std::uint64_t kRows = 20'000;
  TelemetryLog<Sample> log(csv.path(), "k,value", &write_sample, 32768);
  for (std::uint64_t k = 0; k < kRows; ++k) EXPECT_TRUE(log.push(sample(k)));  // as fast as the producer can
  const TelemetryLogStats s = log.close();
  EXPECT_EQ(s.rows_written, kRows);
  EXPECT_EQ(s.rows_dropped, 0u);
  EXPECT_FALSE(s.write_failed);
  expect_log(csv.path(), "k,value", range(0, kRows));
}

TEST(TelemetryLog, KeepsUpWithAPacedProducerThroughARingSmallerThanTheRun) {
  // 10 kHz (ten times the firmware's rate) for 0.5 s through a ring of 2048
  // rows: the writer polls every 2 ms, so it is never more than a few dozen
  // rows behind; the ring holds 200 ms.
  TempCsv csv;
  constexpr std::uint64_t kRows = 5000;
  TelemetryLog<Sample> log(csv.path(), "k,value", &write_sample, 2048, 2ms);
  ASSERT_LT(log.capacity(), kRows);
  const auto start = std::chrono::steady_clock::now();
  for (std::uint64_t k = 0; k < kRows; ++k) {
    std::this_thread::sleep_until(start + k * 100us);
    EXPECT_TRUE(log.push(sample(k)));
  }
  const TelemetryLogStats s = log.close();
  EXPECT_EQ(s.rows_written, kRows);
  EXPECT_EQ(s.rows_dropped, 0u);
  expect_log(csv.path(), "k,value", range(0, kRows));
}

TEST(TelemetryLog, CountsDropsWhileTheWriterIsBlockedAndWritesTheAcceptedRowsInOrderWithGaps) {
  TempCsv csv;
  close_gate();
  TelemetryLog<Sample> log(csv.path(), "k,value", &write_sample_gated, 8);
  ASSERT_TRUE(log.push(sample(0)));
  ASSERT_TRUE(wait_until([] { return g_rows_at_gate.load() == 1; }));  // the writer holds row 0; the ring is empty
  // The writer is stuck (a stalled disk): 8 rows fit, the rest are refused.
  for (std::uint64_t k = 1; k < 100; ++k) EXPECT_EQ(log.push(sample(k)), k <= 8) << "row " << k;
  EXPECT_EQ(log.stats().rows_dropped, 91u);
  g_gate_open = true;
  ASSERT_TRUE(wait_until([&] { return log.stats().rows_written == 9; }));
  // The writer caught up: later rows go through again.
  for (std::uint64_t k = 200; k < 205; ++k) EXPECT_TRUE(log.push(sample(k)));
  const TelemetryLogStats s = log.close();
  EXPECT_EQ(s.rows_written, 14u);
  EXPECT_EQ(s.rows_dropped, 91u);
  EXPECT_FALSE(s.write_failed);
  std::vector<std::uint64_t> expected = range(0, 9);  // 0..8, then the gap 9..199, then 200..204
  for (std::uint64_t k = 200; k < 205; ++k) expected.push_back(k);
  expect_log(csv.path(), "k,value", expected);
}

TEST(TelemetryLog, ReportsTheBacklogOfAStalledWriterAsTheRingsMaxFill) {
  // The writer is held on row 0 while 300 rows arrive: when it comes back it
  // finds exactly those 300 waiting, the headroom the stats report.
  TempCsv csv;
  close_gate();
  TelemetryLog<Sample> log(csv.path(), "k,value", &write_sample_gated, 512);
  ASSERT_TRUE(log.push(sample(0)));
  ASSERT_TRUE(wait_until([] { return g_rows_at_gate.load() == 1; }));
  for (std::uint64_t k = 1; k <= 300; ++k) ASSERT_TRUE(log.push(sample(k)));
  g_gate_open = true;
  const TelemetryLogStats s = log.close();
  EXPECT_EQ(s.ring_rows, 512u);
  EXPECT_EQ(s.ring_max_fill, 300u);
  EXPECT_EQ(s.rows_written, 301u);
  EXPECT_EQ(s.rows_dropped, 0u);
  expect_log(csv.path(), "k,value", range(0, 301));
}

TEST(TelemetryLog, ALongPollPeriodLetsATinyRingOverflowAndTheGapsShowInK) {
  // The other way to be slow: a writer that sleeps 300 ms when it finds the
  // ring empty. The producer bursts 1000 rows into 16 slots; whatever the
  // interleaving, every row is either written (in order) or counted.
  TempCsv csv;
  TelemetryLog<Sample> log(csv.path(), "k,value", &write_sample, 16, 300ms);
  std::this_thread::sleep_for(20ms);  // the writer has found the ring empty and sleeps
  std::uint64_t accepted = 0;
  for (std::uint64_t k = 0; k < 1000; ++k) accepted += log.push(sample(k)) ? 1 : 0;
  const TelemetryLogStats s = log.close();
  EXPECT_EQ(s.rows_written, accepted);
  EXPECT_EQ(s.rows_written + s.rows_dropped, 1000u);
  EXPECT_GT(s.rows_dropped, 0u);
  EXPECT_GE(s.rows_written, 16u);
  const std::vector<std::string> lines = read_lines(csv.path());
  ASSERT_EQ(lines.size(), accepted + 1);
  std::uint64_t gaps = 0;
  long long previous = -1;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const long long k = std::stoll(lines[i]);
    ASSERT_GT(k, previous) << "line " << i + 1;
    ASSERT_EQ(lines[i], sample_line(static_cast<std::uint64_t>(k)));
    gaps += static_cast<std::uint64_t>(k - previous - 1);
    previous = k;
  }
  gaps += static_cast<std::uint64_t>(999 - previous);
  EXPECT_EQ(gaps, s.rows_dropped);  // every dropped row is a missing k
}

TEST(TelemetryLog, DestructorWithoutCloseDrainsTheRingAndFlushesEveryRow) {
  TempCsv csv;
  close_gate();
  {
    TelemetryLog<Sample> log(csv.path(), "k,value", &write_sample_gated, 4096);
    for (std::uint64_t k = 0; k < 3000; ++k) ASSERT_TRUE(log.push(sample(k)));
    ASSERT_TRUE(wait_until([] { return g_rows_at_gate.load() >= 1; }));
    EXPECT_LT(log.stats().rows_written, 3000u);  // rows still in the ring when the destructor runs
    g_gate_open = true;
  }
  expect_log(csv.path(), "k,value", range(0, 3000));
}

TEST(TelemetryLog, CloseIsIdempotentAndAPushAfterCloseIsRefusedAndCounted) {
  TempCsv csv;
  TelemetryLog<Sample> log(csv.path(), "k,value", &write_sample, 64);
  for (std::uint64_t k = 0; k < 10; ++k) ASSERT_TRUE(log.push(sample(k)));
  const TelemetryLogStats first = log.close();
  const TelemetryLogStats second = log.close();
  EXPECT_EQ(first.rows_written, 10u);
  EXPECT_EQ(second.rows_written, 10u);
  EXPECT_EQ(second.rows_dropped, 0u);
  EXPECT_FALSE(log.push(sample(10)));
  EXPECT_EQ(log.close().rows_dropped, 1u);
  expect_log(csv.path(), "k,value", range(0, 10));
}

TEST(TelemetryLog, WritesOneLineEndAfterAHeaderThatAlreadyHasOne) {
  TempCsv csv;
  {
    TelemetryLog<Sample> log(csv.path(), "k,value\n", &write_sample, 8);
    ASSERT_TRUE(log.push(sample(7)));
  }
  expect_log(csv.path(), "k,value", {7});
}

TEST(TelemetryLog, AnEmptyLogStillHasItsHeader) {
  TempCsv csv;
  TelemetryLog<Sample> log(csv.path(), "k,value", &write_sample, 8);
  expect_log(csv.path(), "k,value", {});  // on disk before any row and before close
  EXPECT_EQ(log.close().rows_written, 0u);
  expect_log(csv.path(), "k,value", {});
}

TEST(TelemetryLog, ThrowsNamingThePathWhenTheFileCannotBeOpened) {
  const std::string bad = "/nonexistent-cdpr-telemetry-dir/log.csv";
  try {
    TelemetryLog<Sample> log(bad, "k,value", &write_sample, 16);
    FAIL() << "no exception for " << bad;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(bad + ": cannot open for writing"), std::string::npos) << e.what();
  }
}

TEST(TelemetryLog, ThrowsNamingThePathWhenTheHeaderCannotBeWritten) {
  ASSERT_TRUE(std::filesystem::exists("/dev/full"));
  try {
    TelemetryLog<Sample> log("/dev/full", "k,value", &write_sample, 16);
    FAIL() << "no exception for /dev/full";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/full: cannot write the CSV header"), std::string::npos) << e.what();
  }
}

TEST(TelemetryLog, RefusesAMissingFormatterOrAnEmptyRingAtStartUpNamingThePath) {
  TempCsv csv;
  const std::string p = csv.path().string();
  try {
    TelemetryLog<Sample> log(csv.path(), "k,value", nullptr, 16);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(p + ": "), std::string::npos) << e.what();
  }
  try {
    TelemetryLog<Sample> log(csv.path(), "k,value", &write_sample, 0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(p + ": "), std::string::npos) << e.what();
  }
}

TEST(TelemetryLog, PushAllocatesNothingWhetherTheRowIsAcceptedOrDropped) {
  // The writer is held inside the formatter, so the window sees the
  // producer's pushes only (the counter is process-wide): 64 accepted, the
  // rest refused.
  TempCsv csv;
  close_gate();
  TelemetryLog<Sample> log(csv.path(), "k,value", &write_sample_gated, 64);
  ASSERT_TRUE(log.push(sample(0)));
  ASSERT_TRUE(wait_until([] { return g_rows_at_gate.load() == 1; }));
  cdpr::testing::AllocationWindow window;
  std::uint64_t accepted = 0;
  for (std::uint64_t k = 1; k <= 200; ++k) accepted += log.push(sample(k)) ? 1 : 0;
  const long allocations = window.stop();
  g_gate_open = true;
  const TelemetryLogStats s = log.close();
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(accepted, 64u);
  EXPECT_EQ(s.rows_written, 65u);
  EXPECT_EQ(s.rows_dropped, 136u);
}

}  // namespace
}  // namespace cdpr
