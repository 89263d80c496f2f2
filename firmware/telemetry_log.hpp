// A CSV telemetry log for the control loop: the loop copies one row per
// period into an SpscRing (push(): never blocks, allocates, locks, throws or
// notifies); a writer thread empties the ring into the file with buffered
// stdio, sleeping one poll period whenever the ring is empty.
//
//   TelemetryLog<FirmwareLogRow> log(path, firmware_log_header(), &write_firmware_log_row, 8192);
//   ... in the loop:  log.push(row);           // false: ring full, row dropped (counted)
//   ... at the end:   const TelemetryLogStats s = log.close();   // metrics JSON: s.rows_dropped
//
// Headroom: s.ring_max_fill is the largest backlog the writer found (between
// half the true high-water mark and all of it, firmware/telemetry_ring.hpp);
// s.ring_rows - s.ring_max_fill is how far the writer was from a drop.
//
// Dropped rows: a push on a full ring (the writer fell behind by a whole ring,
// e.g. a stalled disk) is refused and counted, never overwrites an unread row.
// Rows must carry their own period index (a `k` column) so that every dropped
// row shows as a gap in the file; rows_dropped is the count for the metrics.
//
// Contract:
// * One producer: push() from one thread at a time (the loop). close() from
//   that thread too, or after it has stopped pushing; push() after close()
//   returns false and counts the row as dropped.
// * The format function writes the fields of one row, without the line end;
//   the log ends the line. It runs on the writer thread only. If it throws,
//   the row is not counted as written and write_failed is set.
// * The file lags the loop by at most the rows in the ring plus one poll
//   period: the writer flushes stdio whenever it finds the ring empty.
// * The writer thread puts itself on SCHED_OTHER (a process that took
//   SCHED_FIFO before constructing the log would otherwise hand the writer the
//   loop's real-time priority); it keeps the CPU affinity it inherits.
// * Start-up (constructor) errors throw, naming the file; nothing throws after.
#pragma once

#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>

#include "firmware/telemetry_ring.hpp"

namespace cdpr {

struct TelemetryLogStats {
  std::uint64_t rows_written = 0;   // rows formatted into the file, in push order
  std::uint64_t rows_dropped = 0;   // rows refused by push() (ring full, or after close())
  bool write_failed = false;        // a write, flush or close failed (disk full, I/O error) or the formatter threw
  std::uint64_t ring_rows = 0;      // the ring's capacity
  std::uint64_t ring_max_fill = 0;  // headroom: the largest backlog the writer found (SpscRing::max_fill)
};

template <typename Row>
class TelemetryLog {
 public:
  using FormatFn = void (*)(std::FILE*, const Row&);
  static constexpr std::chrono::nanoseconds kDefaultPollPeriod = std::chrono::milliseconds(2);
  static constexpr std::size_t kStdioBufferBytes = std::size_t{1} << 16;

  // Opens (truncates) `path`, writes `header` (a line end is added unless it
  // has one; an empty header writes nothing, for formats without a header
  // line such as candump logs) and starts the writer thread. ring_capacity
  // is rounded up to a power of two. Throws std::runtime_error /
  // std::invalid_argument naming the path.
  TelemetryLog(const std::filesystem::path& path, std::string_view header, FormatFn format, std::size_t ring_capacity,
               std::chrono::nanoseconds poll_period = kDefaultPollPeriod)
      : path_(path), format_(format), poll_period_(poll_period), ring_(checked_capacity(path, ring_capacity)) {
    if (format_ == nullptr) throw std::invalid_argument(path_.string() + ": telemetry log needs a format function");
    if (poll_period_ <= std::chrono::nanoseconds::zero()) {
      throw std::invalid_argument(path_.string() + ": telemetry log poll period must be positive");
    }
    file_.reset(std::fopen(path_.c_str(), "w"));
    if (!file_) throw std::runtime_error(path_.string() + ": cannot open for writing: " + std::strerror(errno));
    buffer_ = std::make_unique<char[]>(kStdioBufferBytes);
    std::setvbuf(file_.get(), buffer_.get(), _IOFBF, kStdioBufferBytes);
    const bool ends_line = header.empty() || header.back() == '\n';
    if (std::fwrite(header.data(), 1, header.size(), file_.get()) != header.size() ||
        (!ends_line && std::fputc('\n', file_.get()) == EOF) || std::fflush(file_.get()) != 0) {
      throw std::runtime_error(path_.string() + ": cannot write the CSV header: " + std::strerror(errno));
    }
    writer_ = std::thread([this] { run(); });
  }

  ~TelemetryLog() { (void)close(); }

  TelemetryLog(const TelemetryLog&) = delete;
  TelemetryLog& operator=(const TelemetryLog&) = delete;

  // The loop's call: copies the row into the ring. False when the row was
  // dropped (ring full, or the log is closed); the drop is counted.
  bool push(const Row& row) noexcept {
    if (closed_.load(std::memory_order_relaxed)) {
      rejected_after_close_.store(rejected_after_close_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      return false;
    }
    return ring_.try_push(row);
  }

  // For runs on a virtual clock only (nothing there is real time): waits
  // for the writer while the ring is full instead of dropping the row.
  bool push_wait(const Row& row) noexcept {
    if (closed_.load(std::memory_order_relaxed)) return push(row);
    while (ring_.pushed() - ring_.popped() >= ring_.capacity()) std::this_thread::yield();
    return ring_.try_push(row);
  }

  // Idempotent. The first call stops the writer after it has written every
  // row still in the ring, then flushes and closes the file; it returns
  // within about one poll period plus the time to write what was left.
  // Returns stats().
  TelemetryLogStats close() noexcept {
    if (!closed_.exchange(true, std::memory_order_relaxed)) {
      stop_.store(true, std::memory_order_release);
      if (writer_.joinable()) writer_.join();
      if (file_) {
        if (std::ferror(file_.get()) != 0) write_failed_.store(true, std::memory_order_relaxed);
        if (std::fclose(file_.release()) != 0) write_failed_.store(true, std::memory_order_relaxed);
      }
    }
    return stats();
  }

  // Any thread, any time (live while the writer runs; final after close()).
  [[nodiscard]] TelemetryLogStats stats() const noexcept {
    TelemetryLogStats s;
    s.rows_written = rows_written_.load(std::memory_order_acquire);
    s.rows_dropped = ring_.dropped() + rejected_after_close_.load(std::memory_order_relaxed);
    s.write_failed = write_failed_.load(std::memory_order_relaxed);
    s.ring_rows = ring_.capacity();
    s.ring_max_fill = ring_.max_fill();
    return s;
  }

  [[nodiscard]] std::size_t capacity() const noexcept { return ring_.capacity(); }
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }

 private:
  struct FileCloser {
    void operator()(std::FILE* f) const noexcept { (void)std::fclose(f); }
  };

  static std::size_t checked_capacity(const std::filesystem::path& path, std::size_t n) {
    if (n == 0) throw std::invalid_argument(path.string() + ": telemetry ring capacity must be at least 1 row");
    return n;
  }

  // The writer thread.
  void run() noexcept {
    sched_param normal{};
    (void)pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);  // never compete with the loop
    std::FILE* const f = file_.get();
    Row row{};
    bool unflushed = false;
    for (;;) {
      // Read stop before draining: every push that happened before close()
      // is then visible to this drain, so the last drain empties the ring.
      const bool stopping = stop_.load(std::memory_order_acquire);
      bool got_any = false;
      while (ring_.try_pop(row)) {
        got_any = true;
        write_row(f, row);
      }
      if (stopping) break;
      if (!got_any) {
        if (unflushed && std::fflush(f) != 0) write_failed_.store(true, std::memory_order_relaxed);
        unflushed = false;
        std::this_thread::sleep_for(poll_period_);
      } else {
        unflushed = true;
      }
    }
  }

  void write_row(std::FILE* f, const Row& row) noexcept {
    try {
      format_(f, row);
    } catch (...) {
      write_failed_.store(true, std::memory_order_relaxed);
      return;
    }
    if (std::fputc('\n', f) == EOF) write_failed_.store(true, std::memory_order_relaxed);
    // Release: a thread that sees this count also sees the ring slots freed before it.
    rows_written_.store(rows_written_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  const std::filesystem::path path_;
  const FormatFn format_;
  const std::chrono::nanoseconds poll_period_;
  SpscRing<Row> ring_;
  std::unique_ptr<char[]> buffer_;  // stdio's buffer: declared before file_, so it outlives it
  std::unique_ptr<std::FILE, FileCloser> file_;
  std::atomic<bool> closed_{false};                     // push() refuses rows once set
  std::atomic<bool> stop_{false};                       // tells the writer to drain and end
  std::atomic<std::uint64_t> rows_written_{0};          // written by the writer only
  std::atomic<std::uint64_t> rejected_after_close_{0};  // written by the producer only
  std::atomic<bool> write_failed_{false};
  std::thread writer_;  // last: started once every other member exists
};

}  // namespace cdpr
