#include "app/sim_run.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include "app/emulated_drives.hpp"
#include "control/kinematics.hpp"
#include "control/tension_distribution.hpp"
#include "firmware/periodic_loop.hpp"
#include "hal/clock.hpp"
#include "hal/virtual_bus.hpp"

namespace cdpr {

namespace {

// One `winchctl --sim` run: the wires, the simulated rig and the firmware,
// built at start-up; then one period at a time on the shared periodic loop
// (firmware/periodic_loop.hpp), the rig half a period ahead of the firmware.
class FirmwareSimRun {
 public:
  FirmwareSimRun(const RigConfig& config, const Scenario& sc, const FirmwareSimOptions& opt);
  FirmwareSimResult run();

 private:
  // What the firmware's period saw, beside what the rig truly did.
  struct Period {
    long k = 0;
    std::int64_t fw_now_ns = 0;
    double wake_latency_us = 0.0;
    FirmwareState prev = FirmwareState::kBoot;
    PlantTruth before{}, after{};
  };

  [[nodiscard]] bool stall_due(std::int64_t deadline_ns) const noexcept;
  void answer_requests(std::int64_t next_deadline_ns);
  void step_rig_through_stall(std::int64_t deadline_ns);
  void apply_firmware_side_faults(double since_start_s, bool& overran);
  // Records the period (metrics, log, bus marks); false: the run diverged.
  bool record(const Period& p);
  void finish();

  RigConfig cfg_;  // the firmware's view: home is where the scenario starts
  const Scenario& sc_;
  const FirmwareSimOptions& opt_;
  FirmwareSettings fs_;
  VirtualClock virtual_clock_{0};
  MonotonicClock real_clock_;
  Clock& clock_;
  SimWires wires_;  // host: the firmware's ends
  std::unique_ptr<SimulatedRig> rig_;
  std::unique_ptr<Firmware> fw_;
  double dt_s_;
  std::int64_t dt_ns_;
  std::int64_t t0_ns_;
  FirmwareSimResult res_;
  MetricsAccumulator acc_;
  // Fixed memory whatever the run's length (a one-hour soak included).
  LogHistogram rx_to_tx_us_{kLatencyUnit_us};
  std::vector<BusLoadMark> marks_;
  bool tracking_seen_ = false;
  bool landing_seen_ = false;  // from LANDING on, touching the floor is the plan
  bool stalled_ = false;       // FirmwareSideFaults::stall_at_s has happened
};

FirmwareSimRun::FirmwareSimRun(const RigConfig& config, const Scenario& sc, const FirmwareSimOptions& opt)
    : cfg_(config),
      sc_(sc),
      opt_(opt),
      fs_(opt.firmware),
      clock_(opt.realtime ? static_cast<Clock&>(real_clock_) : static_cast<Clock&>(virtual_clock_)),
      dt_s_(1.0 / fs_.rate_hz),
      dt_ns_(static_cast<std::int64_t>(std::llround(dt_s_ * 1e9))),
      t0_ns_(0),
      acc_(opt.settle_s, dt_s_, tension_samples_per_period(dt_s_),
           tension_store_capacity(opt.firmware.tracking_duration_s - opt.settle_s, dt_s_,
                                  tension_samples_per_period(dt_s_))) {
  // The firmware assumes the grab at the configured home at power-up; in
  // simulation that is where the scenario starts it.
  cfg_.model.p_WHome = sc.p_WG_start_m;
  wires_ = make_sim_wires(cfg_.can, clock_);
  RigConfig rig_cfg = opt.rig_config ? *opt.rig_config : cfg_;
  rig_cfg.model.p_WHome = sc.p_WG_start_m;
  rig_ = std::make_unique<SimulatedRig>(rig_cfg.model, rig_cfg.can, rig_cfg.sim, opt.plant, wires_.rig, opt.faults,
                                        sc.disturbance, sc.p_WG_start_m);
  if (const auto ids = emulated_drive_identities(rig_cfg)) rig_->set_drive_identities(*ids);
  rig_->set_tension_samples_per_step(tension_samples_per_period(dt_s_));
  std::vector<CanBus*> fw_view = wires_.host;  // what the firmware is given
  if (opt.wrap_bus != nullptr)
    for (std::size_t b = 0; b < fw_view.size(); ++b)
      fw_view[b] = opt.wrap_bus(opt.wrap_context, b, *wires_.host[b], clock_);
  fw_ = std::make_unique<Firmware>(cfg_.firmware(), fw_view, *sc.trajectory, fs_);
  t0_ns_ = clock_.now_ns() + dt_ns_;
  if (opt.keep_log)
    res_.log.reserve(static_cast<std::size_t>((fs_.tracking_duration_s + fs_.hold_s) * fs_.rate_hz) + 8);
  marks_.resize(wires_.wires.size());
}

// The drives answer a request within their CAN handler, microseconds after
// it arrives, not with the next period's cyclic messages: until the next
// deadline the rig takes in what arrived every 100 us and answers (on the
// virtual clock; paced by the real one, once, a quarter period on).
void FirmwareSimRun::answer_requests(std::int64_t next_deadline_ns) {
  constexpr std::int64_t kPoll_ns = 100'000;
  if (opt_.realtime) {
    clock_.sleep_until(clock_.now_ns() + dt_ns_ / 4);
    rig_->respond(clock_.now_ns());
    return;
  }
  for (std::int64_t t = clock_.now_ns() + kPoll_ns; t < next_deadline_ns; t += kPoll_ns) {
    clock_.sleep_until(t);
    rig_->respond(t);
  }
}

bool FirmwareSimRun::stall_due(std::int64_t deadline_ns) const noexcept {
  const FirmwareSideFaults& ff = opt_.firmware_faults;
  return !opt_.realtime && !stalled_ && ff.stall_at_s >= 0.0 && std::isfinite(ff.stall_s) && ff.stall_s > 0.0 &&
         deadline_ns - t0_ns_ >= std::llround(ff.stall_at_s * 1e9);
}

// The loop sleeps through the stall and wakes that late (the periodic loop
// then skips and counts the periods it spans). The drives are hardware of
// their own: they run on, period by period, meanwhile (their watchdogs
// expire on time, and their frames queue up for the firmware).
void FirmwareSimRun::step_rig_through_stall(std::int64_t deadline_ns) {
  stalled_ = true;
  const std::int64_t skipped = std::llround(opt_.firmware_faults.stall_s * 1e9) / dt_ns_;
  for (std::int64_t m = 0; m < skipped; ++m) {
    clock_.sleep_until(deadline_ns + m * dt_ns_);  // the bus stamps their frames at their own periods
    rig_->step(deadline_ns + m * dt_ns_, dt_s_);
  }
  clock_.sleep_until(deadline_ns + skipped * dt_ns_);
}

void FirmwareSimRun::apply_firmware_side_faults(double since_start_s, bool& overran) {
  const FirmwareSideFaults& ff = opt_.firmware_faults;
  if (ff.bus >= 0 && static_cast<std::size_t>(ff.bus) < wires_.wires.size()) {
    const bool on = since_start_s >= ff.bus_from_s && since_start_s < ff.bus_until_s;
    const BusState want = on ? ff.bus_state : BusState::kErrorActive;
    if (wires_.host[static_cast<std::size_t>(ff.bus)]->state() != want)
      wires_.wires[static_cast<std::size_t>(ff.bus)]->force_state(0, want);
  }
  if (ff.overrun_from_s >= 0.0 && since_start_s >= ff.overrun_from_s && since_start_s < ff.overrun_until_s)
    overran = true;
}

FirmwareSimResult FirmwareSimRun::run() {
  PeriodicLoop loop(clock_, dt_ns_, t0_ns_, opt_.realtime);
  const long max_steps = static_cast<long>(opt_.max_run_s * fs_.rate_hz);
  long end_steps = static_cast<long>(std::llround(std::max(0.0, opt_.after_end_s) * fs_.rate_hz));
  if (opt_.on_loop_begin) opt_.on_loop_begin(opt_.hook_context);
  for (long k = 0; k < max_steps && (!fw_->finished() || fw_->observing() || end_steps-- > 0); ++k) {
    const bool stall = stall_due(loop.next_deadline_ns());
    if (stall) step_rig_through_stall(loop.next_deadline_ns());
    const PeriodicLoop::Wake w = loop.wait();
    Period p;
    p.k = k;
    p.wake_latency_us = w.latency_us;
    p.before = rig_->truth();
    // Skipped periods: the rig stepped through a stall period by period; a
    // real late wake-up (--realtime) stalled the in-process rig with the
    // loop, so it advances over the skipped time in one step.
    rig_->step(w.deadline_ns, dt_s_ * static_cast<double>(1 + (stall ? 0 : w.missed)));
    // The firmware runs half a period after the rig: the drives' cyclic
    // encoder frames of this period are on the wire by then.
    clock_.sleep_until(w.deadline_ns + dt_ns_ / 2);
    p.prev = fw_->state();
    p.fw_now_ns = clock_.now_ns();
    bool overran = w.overran();
    apply_firmware_side_faults(1e-9 * static_cast<double>(p.fw_now_ns - t0_ns_), overran);
    if (opt_.stop_request_s >= 0.0 && p.fw_now_ns - t0_ns_ >= static_cast<std::int64_t>(opt_.stop_request_s * 1e9))
      fw_->request_stop();
    if (opt_.stop_flag != nullptr && opt_.stop_flag->load(std::memory_order_relaxed)) fw_->request_stop();
    fw_->step(p.fw_now_ns, overran);
    answer_requests(w.deadline_ns + dt_ns_);
    p.after = rig_->truth();
    if (!record(p)) break;
    if (opt_.abort_flag != nullptr && opt_.abort_flag->load(std::memory_order_relaxed) && !fw_->finished()) {
      res_.aborted = true;
      break;
    }
  }
  if (opt_.on_loop_end) opt_.on_loop_end(opt_.hook_context);
  res_.timing.overruns = loop.overruns();
  res_.timing.wakeup_latency_us = latency_stats(loop.wakeup_latency_us());
  res_.timing.period_us = latency_stats(loop.period_us());
  finish();
  return std::move(res_);
}

bool FirmwareSimRun::record(const Period& p) {
  const FirmwareTelemetry& tm = fw_->telemetry();
  if (tm.rx_to_tx_us >= 0.0) rx_to_tx_us_.record(tm.rx_to_tx_us);
  res_.diagnostics.add(tm.drives);
  // The firmware stepped half-way through the rig's step: compare what it
  // used with the true state at that instant.
  const Vec3 p_mid = 0.5 * (p.before.p_WG_m + p.after.p_WG_m);
  const Vec3 v_mid = 0.5 * (p.before.v_WG_mps + p.after.v_WG_mps);
  const Vec3 d_true_N = lumped_disturbance_N(cfg_.model, p.before.p_WG_m, p.before.v_WG_mps, p.after.v_WG_mps,
                                             tm.cycle.tension_cmd_N, dt_s_);
  if (tm.fault != FirmwareFault::kNone && res_.fault_at_s < 0.0) res_.fault_at_s = tm.t_s;
  landing_seen_ = landing_seen_ || tm.state == FirmwareState::kLanding;
  if (!rig_->on_support() && !landing_seen_) {
    res_.min_z_m = std::min(res_.min_z_m, p.after.p_WG_m.z());
    if (p.after.floor_force_N.z() > 0.0) res_.floor_hit = true;
  }
  if (opt_.log_sink != nullptr) {
    SimLogRow row;
    row.fw = make_firmware_log_row(tm, static_cast<std::uint64_t>(p.k), p.fw_now_ns, p.wake_latency_us);
    row.truth.p_WG_m = {p_mid.x(), p_mid.y(), p_mid.z()};
    row.truth.v_WG_mps = {v_mid.x(), v_mid.y(), v_mid.z()};
    row.truth.d_true_N = {d_true_N.x(), d_true_N.y(), d_true_N.z()};
    row.truth.held = rig_->held();
    const Vec4& tt = rig_->tension_samples_N().front();
    row.truth.tension_N = {tt(0), tt(1), tt(2), tt(3)};
    if (!opt_.log_sink(opt_.log_context, row)) ++res_.log_rows_dropped;
  }
  if (fw_->state() == FirmwareState::kTracking && p.prev != FirmwareState::kTracking) {
    res_.boot_to_tracking_s = tm.t_s;
    tracking_seen_ = true;
    for (std::size_t b = 0; b < wires_.wires.size(); ++b) marks_[b] = wires_.wires[b]->load_mark();
  }
  if (!tracking_seen_ || (p.prev != FirmwareState::kTracking && p.prev != FirmwareState::kHolding) ||
      tm.tracking_t_s < 0.0)
    return true;
  const TrajectorySample& ref = tm.cycle.reference;
  if (p.prev == FirmwareState::kTracking) {
    acc_.add(tm.tracking_t_s, p_mid - ref.p_WD_m, v_mid - ref.v_WD_mps, ref.v_WD_mps, tm.cycle.tension_cmd_N,
             tm.cycle.tension_feasible, tm.cycle.fault != Fault::kNone && tm.cycle.fault != Fault::kTensionInfeasible,
             tm.cycle.fk_residual_m,
             std::nullopt);  // the firmware's step is not timed here
    acc_.add_tension_samples(tm.tracking_t_s, tm.cycle.tension_cmd_N, rig_->tension_samples_N(),
                             null_space_direction(structure_matrix(cable_jacobian(cfg_.model, p_mid))));
    acc_.add_estimated_error(tm.tracking_t_s, tm.cycle.p_WG_law_m - ref.p_WD_m);
  }
  if (opt_.keep_log && res_.log.size() < res_.log.capacity()) {
    res_.log.push_back(LogRow{tm.tracking_t_s, p_mid, ref.p_WD_m, v_mid, ref.v_WD_mps, tm.cycle.tension_cmd_N,
                              rig_->tension_samples_N().front(), tm.cycle.law.d_hat_N, d_true_N, tm.cycle.length_m,
                              tm.cycle.p_WG_est_m});
  }
  if (!p.after.p_WG_m.allFinite() || p.after.p_WG_m.norm() > 100.0) {
    res_.metrics.diverged = true;
    return false;
  }
  return true;
}

void FirmwareSimRun::finish() {
  Metrics& m = res_.metrics;
  acc_.finish(m);
  m.scenario = sc_.name;
  m.controller = std::string(controller_name(fs_.controller));
  m.plant = plant_name(opt_.plant);
  m.rate_hz = fs_.rate_hz;
  m.duration_s = fs_.tracking_duration_s;
  m.settle_s = opt_.settle_s;
  m.tension_min_limit_N = cfg_.model.tension_min_N;
  m.tension_max_limit_N = cfg_.model.tension_max_N;
  res_.final_state = fw_->state();
  res_.fault = fw_->fault();
  res_.fault_drive = fw_->fault_drive();
  res_.fault_detail = fw_->fault_detail();
  res_.reaction = fw_->reaction();
  res_.fault_reaction_s = fw_->fault_time_s();
  res_.counters = fw_->counters();
  res_.drives_checked = fw_->drive_check().enabled();
  res_.fault_errors = fw_->fault_errors();
  res_.drive_check_findings = describe_drive_check(fw_->drive_check(), cfg_.can);
  res_.timing.rx_to_tx_us = latency_stats(rx_to_tx_us_);
  for (std::size_t b = 0; b < wires_.wires.size(); ++b) {
    BusReport r;
    r.name = cfg_.can.buses[b].name;
    r.bitrate_bps = wires_.wires[b]->bitrate_bps();
    r.load_measured = tracking_seen_ ? wires_.wires[b]->utilisation_since(marks_[b]) : 0.0;
    r.firmware_side = wires_.host[b]->counters();
    res_.buses.push_back(r);
  }
}

}  // namespace

SimWires make_sim_wires(const CanConfig& can, Clock& clock) {
  SimWires w;
  for (const CanBusConfig& b : can.buses) {
    VirtualBusConfig vc;
    vc.name = b.name;
    vc.bitrate_bps = b.bitrate_bps;
    vc.endpoints = 2;
    w.wires.push_back(std::make_unique<VirtualBus>(clock, vc));
    w.host.push_back(&w.wires.back()->endpoint(0));
    w.rig.push_back(&w.wires.back()->endpoint(1));
  }
  return w;
}

FirmwareSimResult run_firmware_sim(const RigConfig& config, const Scenario& scenario,
                                   const FirmwareSimOptions& options) {
  FirmwareSimRun run(config, scenario, options);
  return run.run();
}

}  // namespace cdpr
