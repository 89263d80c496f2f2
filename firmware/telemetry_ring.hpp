// A lock-free single-producer / single-consumer ring of trivially copyable
// rows: the control loop (the one producer) copies a row in, a writer thread
// (the one consumer) copies it out. Storage is allocated and zeroed in the
// constructor (so its pages are touched, and locked by mlockall, before the
// loop starts); try_push() and try_pop() never allocate, block, lock or throw.
//
// A push on a full ring is refused, never overwrites an unread row, and is
// counted in dropped(). Rows should carry their own period index, so that a
// dropped row shows as a gap in the consumer's output.
//
// Indices are 64-bit counters that only grow (they do not wrap in the life of
// any process: 2^64 rows at 1 MHz is 584 000 years); a slot is index & mask.
// The producer owns head_, the consumer tail_; each publishes its index with a
// release store and reads the other's with an acquire load, and keeps a cached
// copy of the other's index on its own cache line so that the shared lines are
// only read when the cached copy says full (producer) or empty (consumer).
//
// Headroom: max_fill() is the largest backlog the consumer found, read
// where it already reads the producer's index (when its cached copy says
// empty: the rows pushed and not yet popped at that instant). It costs the
// producer nothing. It is at most the true high-water mark and at least half
// of it: between two such reads the fill never exceeds the sum of the two
// backlogs found.
#pragma once

#include <atomic>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace cdpr {

template <typename Row>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<Row>, "SpscRing<Row>: Row must be trivially copyable");
  static_assert(std::is_default_constructible_v<Row>, "SpscRing<Row>: Row must be default constructible");

 public:
  // Rounds min_capacity up to a power of two. Start-up only: throws
  // std::invalid_argument for 0 or a capacity above 2^(bits - 2) rows.
  explicit SpscRing(std::size_t min_capacity) : mask_(round_up(min_capacity) - 1), slots_(make_slots(mask_ + 1)) {}

  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  // Producer only. False (and dropped() + 1) when the ring is full.
  [[nodiscard]] bool try_push(const Row& row) noexcept {
    const std::uint64_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ > mask_) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ > mask_) {
        // Single writer: a load and a store, no read-modify-write needed.
        dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        return false;
      }
    }
    slots_[head & mask_] = row;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Consumer only. False (out untouched) when the ring is empty.
  [[nodiscard]] bool try_pop(Row& out) noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return false;
      if (head_cache_ - tail > max_fill_seen_) {
        max_fill_seen_ = head_cache_ - tail;
        max_fill_.store(max_fill_seen_, std::memory_order_relaxed);
      }
    }
    out = slots_[tail & mask_];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  // Any thread. Rows refused because the ring was full.
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  // Any thread. Rows accepted by try_push() since construction.
  [[nodiscard]] std::uint64_t pushed() const noexcept { return head_.load(std::memory_order_acquire); }
  // Any thread. Rows taken by try_pop() since construction.
  [[nodiscard]] std::uint64_t popped() const noexcept { return tail_.load(std::memory_order_acquire); }
  // Any thread. The largest backlog (rows) the consumer found (see the top).
  [[nodiscard]] std::uint64_t max_fill() const noexcept { return max_fill_.load(std::memory_order_relaxed); }
  // Rows the ring holds when full (a power of two).
  [[nodiscard]] std::size_t capacity() const noexcept { return static_cast<std::size_t>(mask_ + 1); }

 private:
  static constexpr std::size_t kCacheLine = 64;
  static constexpr std::size_t kMaxCapacity = std::size_t{1} << (std::numeric_limits<std::size_t>::digits - 2);

  static std::size_t round_up(std::size_t n) {
    if (n == 0) throw std::invalid_argument("SpscRing: capacity must be at least 1 row");
    if (n > kMaxCapacity) {
      throw std::invalid_argument("SpscRing: capacity " + std::to_string(n) + " rows is above the maximum " +
                                  std::to_string(kMaxCapacity));
    }
    return std::bit_ceil(n);
  }
  static std::unique_ptr<Row[]> make_slots(std::uint64_t n) {
    return std::make_unique<Row[]>(static_cast<std::size_t>(n));  // value-initialised: pages touched now
  }

  // Producer's line: its index, its view of the consumer's, its drop count.
  alignas(kCacheLine) std::atomic<std::uint64_t> head_{0};
  std::uint64_t tail_cache_ = 0;
  std::atomic<std::uint64_t> dropped_{0};
  // Consumer's line.
  alignas(kCacheLine) std::atomic<std::uint64_t> tail_{0};
  std::uint64_t head_cache_ = 0;
  std::uint64_t max_fill_seen_ = 0;
  std::atomic<std::uint64_t> max_fill_{0};  // max_fill_seen_, for other threads
  // Read-only after construction.
  alignas(kCacheLine) const std::uint64_t mask_;
  const std::unique_ptr<Row[]> slots_;
};

}  // namespace cdpr
