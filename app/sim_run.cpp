#include "app/sim_run.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include "hal/clock.hpp"
#include "hal/virtual_bus.hpp"

namespace cdpr {

FirmwareSimResult run_firmware_sim(const RigConfig& config_in, const Scenario& sc, const FirmwareSimOptions& opt) {
  // The firmware assumes the grab at the configured home at power-up; in
  // simulation that is where the scenario starts it.
  RigConfig cfg = config_in;
  cfg.model.p_WHome = sc.p_WG_start_m;

  VirtualClock virtual_clock(0);
  MonotonicClock real_clock;
  Clock& clock = opt.realtime ? static_cast<Clock&>(real_clock) : static_cast<Clock&>(virtual_clock);

  std::vector<std::unique_ptr<VirtualBus>> wires;
  std::vector<CanBus*> fw_buses, rig_buses;
  for (const CanBusConfig& b : cfg.can.buses) {
    VirtualBusConfig vc;
    vc.name = b.name;
    vc.bitrate_bps = b.bitrate_bps;
    vc.endpoints = 2;
    wires.push_back(std::make_unique<VirtualBus>(clock, vc));
    fw_buses.push_back(&wires.back()->endpoint(0));
    rig_buses.push_back(&wires.back()->endpoint(1));
  }
  RigConfig rig_cfg = opt.rig_config ? *opt.rig_config : cfg;
  rig_cfg.model.p_WHome = sc.p_WG_start_m;
  SimulatedRig rig(rig_cfg.model, rig_cfg.can, rig_cfg.sim, opt.plant, rig_buses, opt.faults, sc.disturbance,
                   sc.p_WG_start_m);
  FirmwareSettings fs = opt.firmware;
  std::vector<CanBus*> fw_view = fw_buses;  // what the firmware is given
  if (opt.wrap_bus != nullptr)
    for (std::size_t b = 0; b < fw_view.size(); ++b)
      fw_view[b] = opt.wrap_bus(opt.wrap_context, b, *fw_buses[b], clock);
  Firmware fw(cfg.firmware(), fw_view, *sc.trajectory, fs);

  const double dt_s = 1.0 / fs.rate_hz;
  const std::int64_t dt_ns = static_cast<std::int64_t>(std::llround(dt_s * 1e9));
  const std::int64_t t0_ns = clock.now_ns() + dt_ns;
  const long max_steps = static_cast<long>(opt.max_run_s * fs.rate_hz);
  const std::size_t tracking_steps = static_cast<std::size_t>((fs.tracking_duration_s + fs.hold_s) * fs.rate_hz) + 8;

  FirmwareSimResult res;
  if (opt.keep_log) res.log.reserve(tracking_steps);
  MetricsAccumulator acc(opt.settle_s, dt_s);
  // Fixed memory whatever the run's length (a one-hour soak included).
  LogHistogram wake_us(kLatencyUnit_us), period_us(kLatencyUnit_us), rx_to_tx_us(kLatencyUnit_us);
  std::vector<BusLoadMark> marks(wires.size());
  bool tracking_seen = false;
  bool landing_seen = false;  // from LANDING on, touching the floor is the plan
  std::int64_t last_wake_ns = 0;
  bool overran = false;
  bool stalled = false;  // FirmwareSideFaults::stall_at_s has happened

  if (opt.on_loop_begin) opt.on_loop_begin(opt.hook_context);
  std::int64_t slot = 0;  // the schedule: period `slot` starts at t0 + slot * dt
  long end_steps = static_cast<long>(std::llround(std::max(0.0, opt.after_end_s) * fs.rate_hz));
  for (long k = 0; k < max_steps && (!fw.finished() || end_steps-- > 0); ++k) {
    std::int64_t deadline_ns = t0_ns + slot * dt_ns;
    clock.sleep_until(deadline_ns);
    const std::int64_t woke_ns = clock.now_ns();
    const double wake_latency_us = 1e-3 * static_cast<double>(woke_ns - deadline_ns);
    std::int64_t missed = 0;
    if (!opt.realtime) overran = false;
    // Deadlines that passed while the loop slept are skipped and counted as
    // overruns (as cyclictest does), not run back to back.
    auto skip_deadlines = [&](std::int64_t n) {
      overran = n > 0;
      res.timing.overruns += static_cast<long>(n);
      slot += n;
      deadline_ns += n * dt_ns;
    };
    const FirmwareSideFaults& ff = opt.firmware_faults;
    if (!opt.realtime && !stalled && ff.stall_at_s >= 0.0 && std::isfinite(ff.stall_s) && ff.stall_s > 0.0 &&
        deadline_ns - t0_ns >= std::llround(ff.stall_at_s * 1e9)) {
      // The drives are hardware of their own: they run on, period by
      // period, while the firmware sleeps (their watchdogs expire on time,
      // and their frames queue up for the firmware).
      stalled = true;
      const std::int64_t skipped = std::llround(ff.stall_s * 1e9) / dt_ns;
      for (std::int64_t m = 0; m < skipped; ++m) {
        clock.sleep_until(deadline_ns + m * dt_ns);  // the bus stamps their frames at their own periods
        rig.step(deadline_ns + m * dt_ns, dt_s);
      }
      skip_deadlines(skipped);
      clock.sleep_until(deadline_ns);
    }
    if (opt.realtime) {
      wake_us.record(wake_latency_us);
      if (k > 0) period_us.record(1e-3 * static_cast<double>(woke_ns - last_wake_ns));
      // Woke more than a period late: the rig (in this process, stalled
      // with the loop) advances over the skipped time in one step.
      missed = (woke_ns - deadline_ns) / dt_ns;
      skip_deadlines(missed);
    }
    ++slot;
    last_wake_ns = woke_ns;

    const PlantTruth before = rig.truth();
    rig.step(deadline_ns, dt_s * static_cast<double>(1 + missed));
    // The firmware runs half a period after the rig: the drives' cyclic
    // encoder frames of this period are on the wire by then.
    clock.sleep_until(deadline_ns + dt_ns / 2);
    const FirmwareState prev = fw.state();
    const std::int64_t fw_now_ns = clock.now_ns();
    const double since_start_s = 1e-9 * static_cast<double>(fw_now_ns - t0_ns);
    if (ff.bus >= 0 && static_cast<std::size_t>(ff.bus) < wires.size()) {
      const bool on = since_start_s >= ff.bus_from_s && since_start_s < ff.bus_until_s;
      const BusState want = on ? ff.bus_state : BusState::kErrorActive;
      if (fw_buses[static_cast<std::size_t>(ff.bus)]->state() != want)
        wires[static_cast<std::size_t>(ff.bus)]->force_state(0, want);
    }
    if (ff.overrun_from_s >= 0.0 && since_start_s >= ff.overrun_from_s && since_start_s < ff.overrun_until_s)
      overran = true;
    if (opt.stop_request_s >= 0.0 && fw_now_ns - t0_ns >= static_cast<std::int64_t>(opt.stop_request_s * 1e9))
      fw.request_stop();
    if (opt.stop_flag != nullptr && opt.stop_flag->load(std::memory_order_relaxed)) fw.request_stop();
    fw.step(fw_now_ns, overran);
    const FirmwareTelemetry& tm = fw.telemetry();
    if (tm.rx_to_tx_us >= 0.0) rx_to_tx_us.record(tm.rx_to_tx_us);
    const PlantTruth after = rig.truth();
    // The firmware stepped half-way through the rig's step: compare what it
    // used with the true state at that instant.
    const Vec3 p_mid = 0.5 * (before.p_WG_m + after.p_WG_m), v_mid = 0.5 * (before.v_WG_mps + after.v_WG_mps);
    const Vec3 d_true_N =
        lumped_disturbance_N(cfg.model, before.p_WG_m, before.v_WG_mps, after.v_WG_mps, tm.cycle.tension_cmd_N, dt_s);
    if (tm.fault != FirmwareFault::kNone && res.fault_at_s < 0.0) res.fault_at_s = tm.t_s;
    {
      landing_seen = landing_seen || tm.state == FirmwareState::kLanding;
      if (!rig.on_support() && !landing_seen) {
        res.min_z_m = std::min(res.min_z_m, after.p_WG_m.z());
        if (after.floor_force_N.z() > 0.0) res.floor_hit = true;
      }
    }
    if (opt.log_sink != nullptr) {
      SimLogRow row;
      row.fw = make_firmware_log_row(tm, static_cast<std::uint64_t>(k), fw_now_ns, wake_latency_us);
      row.truth.p_WG_m = {p_mid.x(), p_mid.y(), p_mid.z()};
      row.truth.v_WG_mps = {v_mid.x(), v_mid.y(), v_mid.z()};
      row.truth.d_true_N = {d_true_N.x(), d_true_N.y(), d_true_N.z()};
      row.truth.held = rig.held();
      if (!opt.log_sink(opt.log_context, row)) ++res.log_rows_dropped;
    }

    if (fw.state() == FirmwareState::kTracking && prev != FirmwareState::kTracking) {
      res.boot_to_tracking_s = tm.t_s;
      tracking_seen = true;
      for (std::size_t b = 0; b < wires.size(); ++b) marks[b] = wires[b]->load_mark();
    }
    if (tracking_seen && (prev == FirmwareState::kTracking || prev == FirmwareState::kHolding) &&
        tm.tracking_t_s >= 0.0) {
      const TrajectorySample& ref = tm.cycle.reference;
      if (prev == FirmwareState::kTracking) {
        acc.add(tm.tracking_t_s, p_mid - ref.p_WD_m, v_mid - ref.v_WD_mps, ref.v_WD_mps, tm.cycle.tension_cmd_N,
                tm.cycle.tension_feasible,
                tm.cycle.fault != Fault::kNone && tm.cycle.fault != Fault::kTensionInfeasible, tm.cycle.fk_residual_m,
                std::nullopt);  // the firmware's step is not timed here
      }
      if (opt.keep_log && res.log.size() < res.log.capacity()) {
        res.log.push_back(LogRow{tm.tracking_t_s, p_mid, ref.p_WD_m, v_mid, ref.v_WD_mps, tm.cycle.tension_cmd_N,
                                 tm.cycle.law.d_hat_N, d_true_N, tm.cycle.length_m, tm.cycle.p_WG_est_m});
      }
      if (!after.p_WG_m.allFinite() || after.p_WG_m.norm() > 100.0) {
        res.metrics.diverged = true;
        break;
      }
    }
    if (opt.abort_flag != nullptr && opt.abort_flag->load(std::memory_order_relaxed) && !fw.finished()) {
      res.aborted = true;
      break;
    }
  }

  if (opt.on_loop_end) opt.on_loop_end(opt.hook_context);
  Metrics& m = res.metrics;
  acc.finish(m);
  m.scenario = sc.name;
  m.controller = std::string(controller_name(fs.controller));
  m.plant = plant_name(opt.plant);
  m.rate_hz = fs.rate_hz;
  m.duration_s = fs.tracking_duration_s;
  m.settle_s = opt.settle_s;
  m.tension_min_limit_N = cfg.model.tension_min_N;
  m.tension_max_limit_N = cfg.model.tension_max_N;
  res.final_state = fw.state();
  res.fault = fw.fault();
  res.fault_drive = fw.fault_drive();
  res.fault_detail = fw.fault_detail();
  res.reaction = fw.reaction();
  res.fault_reaction_s = fw.fault_time_s();
  res.counters = fw.counters();
  res.timing.wakeup_latency_us = latency_stats(wake_us);
  res.timing.period_us = latency_stats(period_us);
  res.timing.rx_to_tx_us = latency_stats(rx_to_tx_us);
  for (std::size_t b = 0; b < wires.size(); ++b) {
    BusReport r;
    r.name = cfg.can.buses[b].name;
    r.bitrate_bps = wires[b]->bitrate_bps();
    r.load_measured = tracking_seen ? wires[b]->utilisation_since(marks[b]) : 0.0;
    r.firmware_side = fw_buses[b]->counters();
    res.buses.push_back(r);
  }
  return res;
}

}  // namespace cdpr
