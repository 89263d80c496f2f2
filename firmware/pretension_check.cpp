#include "firmware/pretension_check.hpp"

#include <algorithm>

namespace cdpr {

void PretensionCheck::start(std::int64_t now_ns) noexcept {
  start_ns_ = now_ns;
  cable_ = 0;
  stepping_ = false;
}

double PretensionCheck::ramp(std::int64_t now_ns) const noexcept {
  const double in_state_s = 1e-9 * static_cast<double>(now_ns - start_ns_);
  return std::clamp(in_state_s / settings_.pretension_s, 0.0, 1.0);
}

Vec4 PretensionCheck::ramp_tension_N(std::int64_t now_ns) const noexcept { return ramp(now_ns) * holding_tension_N_; }

PretensionStep PretensionCheck::step(const CycleTelemetry& est, std::int64_t now_ns) noexcept {
  PretensionStep out;
  out.tension_N = ramp_tension_N(now_ns);
  if (!(ramp(now_ns) >= 1.0)) return out;  // still ramping
  if (!stepping_ && cable_ == 0 && !(est.fk_residual_m <= settings_.home_residual_tolerance_m)) {
    out.verdict = {FirmwareFault::kHomeInconsistent, -1, 0};
    return out;
  }
  // Direction check: one cable at a time, a tension step must shorten it.
  if (!stepping_) {
    stepping_ = true;
    step_since_ns_ = now_ns;
    length_before_m_ = est.length_m(cable_);
  }
  const double in_step_s = 1e-9 * static_cast<double>(now_ns - step_since_ns_);
  if (in_step_s < settings_.direction_step_s) {
    out.tension_N(cable_) += settings_.direction_step_N;
    return out;
  }
  const double change_m = est.length_m(cable_) - length_before_m_;
  if (!(change_m <= -settings_.direction_min_shortening_m)) {
    out.verdict = {FirmwareFault::kDirectionCheck, cable_, 0};
    return out;
  }
  stepping_ = false;
  out.passed = ++cable_ == kNumCables;
  return out;
}

}  // namespace cdpr
