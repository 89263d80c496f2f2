// Smoothness of the cable tensions (issue 10): how much a cable's tension
// shakes, beside how well the grab tracks. Pure functions of equally spaced
// samples, and the store that keeps a run's steady-state samples for them.
//
// Definitions, for one cable's samples x_0 .. x_{N-1} at fs (>= 1 kHz in
// both runners, whatever the control rate; docs/metrics.md):
//
//   ripple, tension_ripple_N: the RMS of x_n minus its centred moving
//     average over W = 2h + 1 samples spanning kRippleWindow_s (50 ms):
//     h = round(fs * 25 ms), so W = 51 at 1 kHz. Evaluated only where the
//     whole average fits in the window (n = h .. N-1-h: N - 2h values); NaN
//     when N < W.
//   HF share, tension_hf_share: the share of the power of x - mean(x) (mean
//     over the N samples) in the DFT bins strictly above kHfCutoff_Hz
//     (10 Hz): bin k of the N-point DFT is at f_k = min(k, N-k) fs / N, and
//     it is high-frequency when f_k > 10 Hz, i.e. min(k, N-k) fs > 10 N
//     (exact in doubles for integer rates: a bin at exactly 10 Hz is low).
//     A fraction in [0, 1]. The DFT is of the whole window, of any length
//     (Bluestein's chirp-z through a power-of-two FFT: no sample dropped,
//     no length rule). Zero variance (every sample equal): 0, there is no
//     power to be high-frequency. NaN when N < 2.
//   A cable with a non-finite sample has both figures NaN; the worst of a
//   figure is its maximum over the four cables, NaN if any cable is.
#pragma once

#include <array>
#include <cstddef>
#include <limits>
#include <span>
#include <vector>

#include "control/types.hpp"

namespace cdpr {

inline constexpr double kRippleWindow_s = 0.050;  // span of the centred moving average
inline constexpr double kHfCutoff_Hz = 10.0;      // a bin strictly above this is high-frequency
// Both runners take the tensions at least this often: a control period of
// dt is sampled tension_samples_per_period(dt) times.
inline constexpr double kTensionSampleInterval_s = 1e-3;
// A run stores at most this much of its steady state for the figures (the
// first kSmoothnessMaxWindow_s of it): 32 bytes per sample instant, so
// 32 kB per second at 1 kHz, at most 9.6 MB (touched at start-up).
inline constexpr double kSmoothnessMaxWindow_s = 300.0;

struct TensionSmoothness {
  Vec4 ripple_N = Vec4::Constant(std::numeric_limits<double>::quiet_NaN());
  Vec4 hf_share = Vec4::Constant(std::numeric_limits<double>::quiet_NaN());
  double worst_ripple_N = std::numeric_limits<double>::quiet_NaN();
  double worst_hf_share = std::numeric_limits<double>::quiet_NaN();
};

// n >= 1 equal sub-intervals of a control period dt_s, none longer than
// kTensionSampleInterval_s (1 at 1 kHz, 2 at 500 Hz, 4 at 250 Hz).
[[nodiscard]] int tension_samples_per_period(double dt_s) noexcept;
// h of the ripple's moving average (W = 2h + 1 samples) at fs.
[[nodiscard]] int ripple_half_window(double fs_hz) noexcept;

[[nodiscard]] double tension_ripple_N(std::span<const double> x, double fs_hz);
[[nodiscard]] double tension_hf_share(std::span<const double> x, double fs_hz);
// Per cable and the worst, from samples_N[n] = the four tensions at n / fs.
[[nodiscard]] TensionSmoothness tension_smoothness(std::span<const Vec4> samples_N, double fs_hz);

// The steady-state samples of a run: the commanded and the true tensions of
// each sample instant, as float (resolution 6e-8 of the tension: 1 uN at
// 16 N). All memory is allocated and touched in the constructor; add()
// never allocates: past the capacity a sample is counted, not stored.
class TensionSampleStore {
 public:
  TensionSampleStore() = default;
  TensionSampleStore(double fs_hz, std::size_t capacity);
  void add(const Vec4& commanded_N, const Vec4& true_N) noexcept {
    if (n_ == cmd_.size()) {
      ++over_capacity_;
      return;
    }
    for (int i = 0; i < 4; ++i) {
      cmd_[n_][static_cast<std::size_t>(i)] = static_cast<float>(commanded_N(i));
      true_[n_][static_cast<std::size_t>(i)] = static_cast<float>(true_N(i));
    }
    ++n_;
  }
  [[nodiscard]] double sample_rate_hz() const noexcept { return fs_hz_; }
  [[nodiscard]] std::size_t size() const noexcept { return n_; }
  [[nodiscard]] std::size_t capacity() const noexcept { return cmd_.size(); }
  [[nodiscard]] long over_capacity() const noexcept { return over_capacity_; }
  // The figures of the stored samples (allocates: after the loop).
  [[nodiscard]] TensionSmoothness commanded() const { return figures(cmd_); }
  [[nodiscard]] TensionSmoothness true_tensions() const { return figures(true_); }

 private:
  using Sample = std::array<float, 4>;
  [[nodiscard]] TensionSmoothness figures(const std::vector<Sample>& s) const;

  double fs_hz_ = 0.0;
  std::vector<Sample> cmd_, true_;
  std::size_t n_ = 0;
  long over_capacity_ = 0;
};

}  // namespace cdpr
