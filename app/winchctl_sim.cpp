#include "app/winchctl_sim.hpp"

#include <cstdio>
#include <filesystem>
#include <memory>

#include "app/signals.hpp"
#include "app/sim_run.hpp"
#include "firmware/bus_recorder.hpp"
#include "firmware/firmware_log.hpp"
#include "sim/plots.hpp"

namespace cdpr::winchctl {

namespace {

namespace fs = std::filesystem;

// --candump in --sim: the firmware's end of each bus, recorded under the
// config's bus name.
struct SimRecording {
  CandumpRecorder* recorder;
  const RigConfig* config;
};
CanBus* wrap_sim_bus(void* ctx, std::size_t bus, CanBus& endpoint, const Clock& clock) {
  const auto* r = static_cast<const SimRecording*>(ctx);
  return &r->recorder->wrap(endpoint, clock, r->config->can.buses[bus].name);
}

nlohmann::json sim_json(const FirmwareSimResult& r, bool realtime) {
  nlohmann::json j = metrics_to_json(r.metrics);
  j["final_state"] = std::string(firmware_state_name(r.final_state));
  j["fault"] = std::string(firmware_fault_name(r.fault));
  if (const std::string_view hint = firmware_fault_hint(r.fault); !hint.empty()) j["fault_hint"] = std::string(hint);
  j["fault_drive"] = r.fault_drive;
  j["fault_detail"] = r.fault_detail;
  j["reaction"] = std::string(fault_reaction_name(r.reaction));
  j["fault_reaction_s"] = r.fault_reaction_s;
  const bool tracked = r.boot_to_tracking_s > 0.0;  // else TRACKING was never reached: not measured
  j["boot_to_tracking_s"] = tracked ? nlohmann::json(r.boot_to_tracking_s) : nlohmann::json(nullptr);
  j["frames_rx"] = r.counters.frames_rx;
  j["frames_unclaimed"] = r.counters.frames_unclaimed;
  j["frames_rejected"] = r.counters.frames_rejected;
  j["send_failures"] = r.counters.send_failures;
  j["periods"] = r.counters.steps;
  j["overruns"] = r.timing.overruns;
  if (realtime) {
    j["wakeup_latency_us"] = stats_json(r.timing.wakeup_latency_us);
    j["period_us"] = stats_json(r.timing.period_us);
  }
  j["rx_to_tx_us"] = stats_json(r.timing.rx_to_tx_us);
  nlohmann::json buses = nlohmann::json::array();
  for (const BusReport& b : r.buses) {
    buses.push_back({{"name", b.name},
                     {"bitrate_bps", b.bitrate_bps},
                     {"load_measured", tracked ? nlohmann::json(b.load_measured) : nlohmann::json(nullptr)},
                     {"tx_frames", b.firmware_side.tx_frames},
                     {"tx_dropped", b.firmware_side.tx_dropped},
                     {"rx_frames", b.firmware_side.rx_frames},
                     {"rx_overflow", b.firmware_side.rx_overflow}});
  }
  j["buses"] = buses;
  return j;
}

void print_summary(const FirmwareSimResult& r, const Scenario& sc, bool realtime) {
  const Metrics& m = r.metrics;
  std::printf("winchctl --sim: scenario %s, controller %s, plant %s, %.0f Hz\n", sc.name.c_str(), m.controller.c_str(),
              m.plant.c_str(), m.rate_hz);
  std::printf("  final state %s (fault %s, drive %d), tracking after %.3f s\n",
              std::string(firmware_state_name(r.final_state)).c_str(),
              std::string(firmware_fault_name(r.fault)).c_str(), r.fault_drive, r.boot_to_tracking_s);
  if (const std::string_view hint = firmware_fault_hint(r.fault); !hint.empty())
    std::printf("  %s\n", std::string(hint).c_str());
  if (g_signals.load() > 0)
    std::printf("  %s: %s\n", signal_name(g_first_signal.load()),
                r.aborted ? "stop requested, then a second signal ended the run before the stop path did"
                          : "stopped by the normal stop path");
  if (const std::string w = steady_state_warning(m); !w.empty())  // its figures are null in the JSON
    std::fprintf(stderr, "winchctl: warning: %s\n", w.c_str());
  else
    std::printf("  rms position error [mm] x %.4f y %.4f z %.4f   max [mm] x %.4f y %.4f z %.4f\n",
                1e3 * m.rms_position_error_m.x(), 1e3 * m.rms_position_error_m.y(), 1e3 * m.rms_position_error_m.z(),
                1e3 * m.max_position_error_m.x(), 1e3 * m.max_position_error_m.y(), 1e3 * m.max_position_error_m.z());
  if (m.samples > 0)
    std::printf("  tensions %.3f .. %.3f N, infeasible cycles %ld (after settle %s)\n", m.tension_min_N,
                m.tension_max_N, m.tension_infeasible_cycles,
                m.steady_state_samples > 0 ? std::to_string(m.tension_infeasible_cycles_after_settle).c_str() : "n/a");
  if (m.steady_state_samples > 0) std::printf("  tension smoothness: %s\n", smoothness_summary(m).c_str());
  for (const BusReport& b : r.buses)
    std::printf("  bus %s: %.1f %% load while tracking, %llu frames sent, %llu dropped\n", b.name.c_str(),
                100.0 * b.load_measured, static_cast<unsigned long long>(b.firmware_side.tx_frames),
                static_cast<unsigned long long>(b.firmware_side.tx_dropped));
  if (realtime)
    std::printf("  wake-up latency us: p50 %.1f p99 %.1f max %.1f, overruns %ld\n", r.timing.wakeup_latency_us.p50,
                r.timing.wakeup_latency_us.p99, r.timing.wakeup_latency_us.max, r.timing.overruns);
  std::printf("  receive-to-send us: p50 %.1f p99 %.1f max %.1f\n", r.timing.rx_to_tx_us.p50, r.timing.rx_to_tx_us.p99,
              r.timing.rx_to_tx_us.max);
}

// The paper's Fig. 4 compares against FTSMC: the same run with it, then the
// plots. After a signal the comparison would be a run of another length:
// none. False: the plot script failed.
bool plot(const RigConfig& cfg, const Scenario& sc, const FirmwareSimOptions& opt, const FirmwareSimResult& r,
          const std::string& main_log, const Outputs& out, const std::string& metrics_file) {
  std::string compare_args;
  if (opt.firmware.controller != ControllerKind::kFtsmc && !g_stop.load()) {
    const std::string ftsmc_log = (fs::path(out.plots_dir) / "ftsmc_log.csv").string();
    FirmwareSimOptions o2 = opt;
    o2.firmware.controller = ControllerKind::kFtsmc;
    o2.wrap_bus = nullptr;  // --candump records the main run only
    TelemetryLog<SimLogRow> flog(ftsmc_log, identified_header(cfg, sim_log_header()), &write_sim_log_row, kLogRingRows);
    o2.log_sink = &push_row_waiting<SimLogRow>;
    o2.log_context = &flog;
    o2.realtime = false;
    o2.stop_flag = nullptr;
    o2.abort_flag = &g_stop;  // a signal now: the comparison (no rig, virtual clock) is abandoned
    const bool compared = !run_firmware_sim(cfg, sc, o2).aborted;
    (void)flog.close();
    if (compared) compare_args = " --compare " + shell_quote(ftsmc_log) + " --compare-label ftsmc";
  }
  return run_plot_script(main_log, out.plots_dir, metrics_file, r.metrics.controller, compare_args);
}

FirmwareSimOptions sim_options(const Scenario& sc, const SimRequest& req) {
  FirmwareSimOptions opt;
  opt.plant = req.plant;
  opt.firmware.controller = req.controller;
  opt.firmware.rate_hz = req.rate_hz;
  opt.firmware.tracking_duration_s = req.duration_s;
  opt.realtime = req.realtime;
  opt.settle_s = req.settle_s.value_or(sc.settle_s);
  opt.keep_log = false;
  opt.stop_flag = &g_stop;
  opt.abort_flag = &g_abort;
  return opt;
}

}  // namespace

int run_sim(const RigConfig& cfg, const Scenario& sc, const SimRequest& req, const Outputs& out) {
  FirmwareSimOptions opt = sim_options(sc, req);
  const std::string main_log = out.main_log();
  std::unique_ptr<TelemetryLog<SimLogRow>> tlog;
  if (!main_log.empty()) {
    make_parent_dirs(main_log);
    tlog = std::make_unique<TelemetryLog<SimLogRow>>(main_log, identified_header(cfg, sim_log_header()),
                                                     &write_sim_log_row, kLogRingRows);
    opt.log_sink = req.realtime ? &push_row<SimLogRow> : &push_row_waiting<SimLogRow>;
    opt.log_context = tlog.get();
  }
  std::unique_ptr<CandumpRecorder> recorder;
  SimRecording recording{nullptr, &cfg};
  if (!req.candump_path.empty()) {
    make_parent_dirs(req.candump_path);
    recorder = std::make_unique<CandumpRecorder>(req.candump_path, /*wait_when_full=*/!req.realtime);
    recording.recorder = recorder.get();
    opt.wrap_bus = &wrap_sim_bus;
    opt.wrap_context = &recording;
  }
  if (req.realtime)  // the loop-timing benchmark: the same start-up as on a real rig
    for (const std::string& w : apply_realtime(req.rt)) std::fprintf(stderr, "winchctl: warning: %s\n", w.c_str());
  const FirmwareSimResult r = run_firmware_sim(cfg, sc, opt);
  const TelemetryLogStats log_stats = tlog ? tlog->close() : TelemetryLogStats{};
  const TelemetryLogStats candump_stats = recorder ? recorder->close() : TelemetryLogStats{};
  print_summary(r, sc, req.realtime);
  nlohmann::json j = sim_json(r, req.realtime);
  add_identity_json(j, cfg);
  add_diagnostics_json(j, r.diagnostics, r.fault_errors);
  report_drive_check(r.drive_check_findings, j);
  add_signal_json(j, r.aborted);
  if (tlog) {
    warn_incomplete("log", main_log, log_stats);
    j["log"] = log_json(main_log, log_stats);
    std::printf("  log: %s (%llu rows, %llu dropped)\n", main_log.c_str(),
                static_cast<unsigned long long>(log_stats.rows_written),
                static_cast<unsigned long long>(log_stats.rows_dropped));
  }
  if (recorder) {
    warn_incomplete("candump", req.candump_path, candump_stats);
    j["candump"] = candump_json(req.candump_path, candump_stats);
    std::printf("  candump: %s (%llu frames, %llu dropped)\n", req.candump_path.c_str(),
                static_cast<unsigned long long>(candump_stats.rows_written),
                static_cast<unsigned long long>(candump_stats.rows_dropped));
  }
  if (!out.metrics_path.empty()) write_text_file(out.metrics_path, j.dump(2) + "\n");
  const int status = r.aborted ? interrupted_exit_code() : run_exit_code(r.final_state, r.fault);
  if (!out.plots_dir.empty()) {
    const std::string metrics_file = (fs::path(out.plots_dir) / "metrics.json").string();
    write_text_file(metrics_file, j.dump(2) + "\n");
    if (r.aborted) return status;  // a second signal: no plots
    if (!plot(cfg, sc, opt, r, main_log, out, metrics_file)) return 1;
  }
  return status;
}

}  // namespace cdpr::winchctl
