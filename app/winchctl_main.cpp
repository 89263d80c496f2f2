// winchctl: the cable-robot firmware.
//   winchctl --config config/paper.yaml --sim --scenario paper --metrics out.json --plots out/
//   winchctl --config config/paper.yaml --can can0,can1 --scenario hold --log fw.csv   (real drives)
//   winchctl --config config/paper.yaml --replay run.log --log replay.csv   (a --candump recording, no bus)
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>

#include <signal.h>  // sigaction

#include "app/scenario_choice.hpp"
#include "app/sim_run.hpp"
#include "control/trajectory_verify.hpp"
#include "firmware/bus_budget.hpp"
#include "firmware/bus_recorder.hpp"
#include "firmware/firmware_log.hpp"
#include "firmware/realtime.hpp"
#include "firmware/replay.hpp"
#include "firmware/telemetry_log.hpp"
#include "hal/clock.hpp"
#include "hal/socketcan_bus.hpp"
#include "loader/config.hpp"
#include "sim/plots.hpp"
#include "sim/scenario.hpp"

namespace fs = std::filesystem;
using namespace cdpr;

namespace {

// Before any motion: the whole path against the workspace, the pulleys'
// hull, the speed and acceleration limits and tension feasibility, at the
// control period. Prints the first offending time and reason; false: refuse.
// Then the stops and landings it would need (verify_stop_paths): refused
// too if one of them cannot be flown.
bool trajectory_accepted(const RigConfig& cfg, const Trajectory& trajectory, double duration_s, double rate_hz,
                         const std::string& what) {
  const TrajectoryVerdict v = verify_trajectory(cfg.model, trajectory, duration_s, 1.0 / rate_hz);
  if (!v.ok) {
    std::fprintf(stderr, "winchctl: %s: trajectory refused before any motion: %s\n", what.c_str(), v.message.c_str());
    return false;
  }
  const FirmwareSettings fw_defaults;
  StopPathSettings st;
  st.stop_decel_mps2 = fw_defaults.stop_decel_mps2;
  st.fault_stop_decel_mps2 = cfg.safety.fault_stop_decel_mps2;
  st.stop_min_s = fw_defaults.stop_min_s;
  st.landing_m = landing_pose_m(cfg);
  st.landing_speed_mps = cfg.safety.landing_speed_mps;
  st.workspace_margin_m = cfg.safety.workspace_margin_m;
  st.vertical_weight = fw_defaults.cycle.vertical_weight;
  st.force_shortfall_max_N = cfg.safety.stop_force_tolerance * cfg.model.mass_kg * cfg.model.gravity_mps2;
  const TrajectoryVerdict sv = verify_stop_paths(cfg.model, st, trajectory, duration_s, 0.01);
  if (!sv.ok) {
    std::fprintf(stderr,
                 "winchctl: %s: trajectory refused before any motion: not every stop from it can be flown: %s\n",
                 what.c_str(), sv.message.c_str());
    return false;
  }
  if (sv.max_force_shortfall_N > 0.0)
    std::printf(
        "stop paths: every stop can be flown; the hardest misses m (a + g) by %.3f N (%.1f %% of the weight; "
        "at most %.0f %%), on a stop (or the landing after it) from t = %.3f s\n",
        sv.max_force_shortfall_N, 100.0 * sv.max_force_shortfall_N / (cfg.model.mass_kg * cfg.model.gravity_mps2),
        100.0 * cfg.safety.stop_force_tolerance, sv.max_force_shortfall_time_s);
  return true;
}

// SIGINT, SIGTERM, SIGHUP (docs/firmware.md, "Signals and exit paths"). The
// first asks for the firmware's normal stop (request_stop(): TRACKING ->
// HOLDING -> LANDING -> STOPPED); a second sets g_abort, which ends a --sim
// run after its current period (no load to drop there) and is only reported
// on a rig. The handler touches lock-free atomics only (async-signal-safe).
std::atomic<bool> g_stop{false};
std::atomic<bool> g_abort{false};
std::atomic<int> g_signals{0};       // signals received
std::atomic<int> g_first_signal{0};  // its number, 0: none
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free);

extern "C" void on_signal(int sig) {
  int none = 0;
  (void)g_first_signal.compare_exchange_strong(none, sig);
  if (g_signals.fetch_add(1) > 0) g_abort.store(true);
  g_stop.store(true);
}

// From the start of main, for every mode. SIGHUP (the terminal or the ssh
// session went away) stops like SIGINT unless it was ignored at start (nohup).
// SIGPIPE is ignored: a closed stdout (`winchctl | tee` after Ctrl-C) makes
// writes fail instead of killing the process in the middle of its stop.
void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  (void)sigaction(SIGINT, &sa, nullptr);
  (void)sigaction(SIGTERM, &sa, nullptr);
  struct sigaction hup {};
  if (sigaction(SIGHUP, nullptr, &hup) == 0 && hup.sa_handler != SIG_IGN) (void)sigaction(SIGHUP, &sa, nullptr);
  struct sigaction ign {};
  ign.sa_handler = SIG_IGN;
  sigemptyset(&ign.sa_mask);
  (void)sigaction(SIGPIPE, &ign, nullptr);
}

const char* signal_name(int sig) {
  switch (sig) {
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
    case SIGHUP: return "SIGHUP";
    default: return "none";
  }
}

// The exit status of a run that a signal cut short: as a shell reports a
// process killed by that signal (130 for SIGINT, 143 for SIGTERM).
int interrupted_exit_code() { return 128 + g_first_signal.load(); }

// Metrics: which signal stopped the run, how many arrived, and whether the
// run ended before its stop path did.
void add_signal_json(nlohmann::json& j, bool interrupted) {
  const int sig = g_first_signal.load();
  j["stop_signal"] = sig == 0 ? nlohmann::json(nullptr) : nlohmann::json(signal_name(sig));
  j["signals"] = g_signals.load();
  j["interrupted"] = interrupted;
}

// Written rows are not the whole story: say so on stderr as well.
void warn_incomplete(const char* what, const std::string& path, const TelemetryLogStats& s) {
  if (s.rows_dropped > 0)
    std::fprintf(stderr, "winchctl: warning: %s %s: %llu dropped (the writer fell behind; gaps in the file)\n", what,
                 path.c_str(), static_cast<unsigned long long>(s.rows_dropped));
  if (s.write_failed) std::fprintf(stderr, "winchctl: warning: %s %s: a write failed\n", what, path.c_str());
}

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

// Rows the telemetry ring holds: 32 s at 1 kHz before a stalled writer
// drops any (allocated and locked at start-up).
constexpr std::size_t kLogRingRows = std::size_t{1} << 15;

template <typename Row>
bool push_row(void* log, const Row& row) {
  return static_cast<TelemetryLog<Row>*>(log)->push(row);
}
// On a virtual clock the loop may wait for the writer: nothing is real time.
template <typename Row>
bool push_row_waiting(void* log, const Row& row) {
  return static_cast<TelemetryLog<Row>*>(log)->push_wait(row);
}

nlohmann::json stats_json(const LatencyStats& s) {
  return {{"p50", s.p50}, {"p99", s.p99}, {"max", s.max}, {"samples", s.samples}};
}

nlohmann::json log_json(const std::string& path, const TelemetryLogStats& s) {
  return {{"path", path},
          {"rows_written", s.rows_written},
          {"rows_dropped", s.rows_dropped},
          {"write_failed", s.write_failed},
          {"ring_rows", s.ring_rows},
          {"ring_max_fill_rows", s.ring_max_fill}};
}

struct Outputs {
  std::string metrics_path, log_path, plots_dir;
  // The log to write: --log, else <plots>/log.csv when plotting.
  [[nodiscard]] std::string main_log() const {
    if (!log_path.empty() || plots_dir.empty()) return log_path;
    return (fs::path(plots_dir) / "log.csv").string();
  }
};

void make_parent_dirs(const std::string& path) {
  if (!path.empty() && fs::path(path).has_parent_path()) fs::create_directories(fs::path(path).parent_path());
}

// The firmware on real drives: SocketCAN, the monotonic clock, absolute
// deadlines. Returns the process exit code.
int run_on_can(const RigConfig& cfg, const Scenario& sc, const FirmwareSettings& fs, const std::string& ifaces_arg,
               const RealtimeRequest& rt, const Outputs& out, const std::string& candump_path);

// --replay: the estimator on a recorded candump log, no bus. `home`: where
// the grab was at power-up (the scenario's start, as --sim homes there) or
// nullptr for the configured home.
int run_replay(const RigConfig& cfg, const std::string& log_path, const std::string& ifaces_arg, double rate_hz,
               const std::string& controller, const Vec3* home, const Outputs& out);

nlohmann::json candump_json(const std::string& path, const TelemetryLogStats& s) {
  return {{"path", path},
          {"frames_written", s.rows_written},
          {"frames_dropped", s.rows_dropped},
          {"write_failed", s.write_failed},
          {"ring_frames", s.ring_rows},
          {"ring_max_fill_frames", s.ring_max_fill}};
}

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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"winchctl: cable-robot firmware (ODrive winches over CAN)"};
  std::string config_path = "config/paper.yaml", gains_path, scenario_name = "paper-smooth",
              controller_str = "do-nftsmc", plant_str = "ideal", can_ifaces, trajectory_csv, candump_path, replay_path;
  Outputs out;
  double rate_hz = 0.0, duration_s = 20.0;
  bool sim = false, realtime = false;
  RealtimeRequest rt;
  app.add_option("--config", config_path, "rig file (YAML)")->check(CLI::ExistingFile);
  app.add_option("--gains", gains_path, "gains file (controllers: section)")->check(CLI::ExistingFile);
  app.add_flag("--sim", sim, "run against the simulated rig in this process (VirtualBus, virtual clock)");
  app.add_option("--can", can_ifaces, "CAN interfaces for the config's buses, in order: IFACE[,IFACE]");
  app.add_flag("--realtime", realtime, "with --sim: pace the run by the real monotonic clock");
  CLI::Option* scenario_opt = app.add_option("--scenario", scenario_name, "paper-smooth | hold | paper (--sim only)");
  CLI::Option* traj_opt =
      app.add_option("--trajectory", trajectory_csv,
                     "CSV waypoints t_s,x_m,y_m,z_m instead of a scenario (validated; on a rig it must start at home)")
          ->check(CLI::ExistingFile);
  app.add_option("--controller", controller_str, "do-nftsmc | paper | ftsmc | nftsmc | pd")
      ->check(CLI::IsMember({"do-nftsmc", "paper", "ftsmc", "nftsmc", "pd"}));
  app.add_option("--plant", plant_str, "with --sim: ideal | winch")->check(CLI::IsMember({"ideal", "winch"}));
  app.add_option("--rate", rate_hz, "control rate, Hz (default: 1000 with two buses, 500 with one)")
      ->check(CLI::PositiveNumber);
  CLI::Option* duration_opt = app.add_option("--duration", duration_s, "tracking time, s (--trajectory: its length)")
                                  ->check(CLI::PositiveNumber);
  app.add_option("--rt-priority", rt.fifo_priority, "SCHED_FIFO priority 1..99 (0: default scheduler)")
      ->check(CLI::Range(0, 99));
  app.add_option("--cpu", rt.cpu, "pin the loop to this CPU");
  app.add_option("--metrics", out.metrics_path, "write metrics JSON here");
  app.add_option("--log", out.log_path,
                 "per-period CSV log (every period; --sim: with the true state; --can: what the firmware knows)");
  app.add_option("--plots", out.plots_dir,
                 "write PNG plots, the log and metrics.json into this folder (--sim: runs ftsmc too, for Fig. 4)");
  app.add_option("--candump", candump_path,
                 "record all bus traffic (--sim, --can) to this candump log (can-utils: canplayer, log2asc)");
  app.add_option("--replay", replay_path,
                 "no bus: run the estimator on a candump log (--log: CSV; --can: the log's interfaces for the "
                 "config's buses; --rate: fixed evaluation rate)")
      ->check(CLI::ExistingFile);
  CLI11_PARSE(app, argc, argv);
  install_signal_handlers();

  try {
    RigConfig cfg = load_rig_config(config_path);
    if (!gains_path.empty()) load_gains_file(gains_path, cfg.gains);
    if (!replay_path.empty()) {
      if (sim || !candump_path.empty()) {
        std::fprintf(stderr, "winchctl: --replay runs without a bus: not with --sim or --candump\n");
        return 2;
      }
      std::unique_ptr<Vec3> home;  // --scenario / --trajectory: the run started at its start (as --sim)
      if (scenario_opt->count() > 0 || traj_opt->count() > 0)
        home = std::make_unique<Vec3>(choose_scenario(scenario_name, cfg.model, trajectory_csv).p_WG_start_m);
      return run_replay(cfg, replay_path, can_ifaces, rate_hz, controller_str, home.get(), out);
    }
    const double rate = rate_hz > 0 ? rate_hz : (cfg.can.buses.size() >= 2 ? 1000.0 : 500.0);
    // Bus budget before anything is sent: refuse a configuration above 90 %
    // (for --can, per interface in run_on_can).
    bool over = false;
    for (const BusBudget& b : sim ? bus_budget(cfg.can, rate) : std::vector<BusBudget>{}) {
      std::printf("bus %s: %d drive(s), worst-case load %.1f %% of %u bit/s at %.0f Hz\n", b.name.c_str(), b.drives,
                  100.0 * b.load, b.bitrate_bps, rate);
      over = over || b.load > kMaxBusLoad;
    }
    if (over) {
      std::fprintf(stderr,
                   "winchctl: worst-case bus load above %.0f %%: lower --rate or split the drives over two buses\n",
                   100.0 * kMaxBusLoad);
      return 2;
    }
    if (sim == !can_ifaces.empty()) {
      std::fprintf(stderr, "winchctl: give exactly one of --sim and --can IFACE[,IFACE]\n");
      return 2;
    }
    const bool from_csv = traj_opt->count() > 0;
    if (from_csv && !duration_opt->count()) duration_s = -1.0;  // set from the trajectory below
    if (!sim) {
      if (!from_csv && scenario_name != "paper-smooth" && scenario_name != "hold") {
        std::fprintf(stderr, "winchctl: scenario '%s' is not allowed on a real rig (paper-smooth, hold)\n",
                     scenario_name.c_str());
        return 2;
      }
      const Scenario sc = choose_scenario(scenario_name, cfg.model, trajectory_csv);
      // The firmware takes the grab to be at home at power-up: a path that
      // starts elsewhere would begin with a jump.
      const Vec3 start_m = sc.trajectory->sample(0.0).p_WD_m;
      if ((start_m - cfg.model.p_WHome).norm() > 1e-3) {
        std::fprintf(stderr,
                     "winchctl: %s: the trajectory starts at (%.4f, %.4f, %.4f) m, not at the configured home "
                     "rig.home_m (%.4f, %.4f, %.4f) m\n",
                     from_csv ? trajectory_csv.c_str() : scenario_name.c_str(), start_m.x(), start_m.y(), start_m.z(),
                     cfg.model.p_WHome.x(), cfg.model.p_WHome.y(), cfg.model.p_WHome.z());
        return 2;
      }
      if (duration_s < 0) duration_s = sc.trajectory->end_time_s();
      if (!trajectory_accepted(cfg, *sc.trajectory, duration_s, rate, from_csv ? trajectory_csv : scenario_name))
        return 2;
      FirmwareSettings fs;
      if (!parse_controller_name(controller_str, fs.controller)) return 2;
      fs.rate_hz = rate;
      fs.tracking_duration_s = duration_s;
      return run_on_can(cfg, sc, fs, can_ifaces, rt, out, candump_path);
    }
    if (!from_csv && scenario_name != "paper-smooth" && scenario_name != "hold" && scenario_name != "paper") {
      std::fprintf(stderr, "winchctl: unknown scenario '%s'\n", scenario_name.c_str());
      return 2;
    }
    const Scenario sc = choose_scenario(scenario_name, cfg.model, trajectory_csv);
    if (duration_s < 0) duration_s = sc.trajectory->end_time_s();
    if (!trajectory_accepted(cfg, *sc.trajectory, duration_s, rate, from_csv ? trajectory_csv : scenario_name))
      return 2;
    FirmwareSimOptions opt;
    if (!parse_plant_name(plant_str, opt.plant) || !parse_controller_name(controller_str, opt.firmware.controller))
      return 2;
    opt.firmware.rate_hz = rate;
    opt.firmware.tracking_duration_s = duration_s;
    opt.realtime = realtime;
    opt.settle_s = sc.settle_s;
    opt.keep_log = false;
    opt.stop_flag = &g_stop;
    opt.abort_flag = &g_abort;
    const std::string main_log = out.main_log();
    std::unique_ptr<TelemetryLog<SimLogRow>> tlog;
    if (!main_log.empty()) {
      make_parent_dirs(main_log);
      tlog = std::make_unique<TelemetryLog<SimLogRow>>(main_log, sim_log_header(), &write_sim_log_row, kLogRingRows);
      opt.log_sink = realtime ? &push_row<SimLogRow> : &push_row_waiting<SimLogRow>;
      opt.log_context = tlog.get();
    }
    std::unique_ptr<CandumpRecorder> recorder;
    SimRecording recording{nullptr, &cfg};
    if (!candump_path.empty()) {
      make_parent_dirs(candump_path);
      recorder = std::make_unique<CandumpRecorder>(candump_path, /*wait_when_full=*/!realtime);
      recording.recorder = recorder.get();
      opt.wrap_bus = &wrap_sim_bus;
      opt.wrap_context = &recording;
    }
    if (realtime)  // the loop-timing benchmark: the same start-up as on a real rig
      for (const std::string& w : apply_realtime(rt)) std::fprintf(stderr, "winchctl: warning: %s\n", w.c_str());
    const FirmwareSimResult r = run_firmware_sim(cfg, sc, opt);
    const TelemetryLogStats log_stats = tlog ? tlog->close() : TelemetryLogStats{};
    const TelemetryLogStats candump_stats = recorder ? recorder->close() : TelemetryLogStats{};
    const Metrics& m = r.metrics;
    std::printf("winchctl --sim: scenario %s, controller %s, plant %s, %.0f Hz\n", sc.name.c_str(),
                m.controller.c_str(), m.plant.c_str(), m.rate_hz);
    std::printf("  final state %s (fault %s, drive %d), tracking after %.3f s\n",
                std::string(firmware_state_name(r.final_state)).c_str(),
                std::string(firmware_fault_name(r.fault)).c_str(), r.fault_drive, r.boot_to_tracking_s);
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
      std::printf(
          "  tensions %.3f .. %.3f N, infeasible cycles %ld (after settle %s)\n", m.tension_min_N, m.tension_max_N,
          m.tension_infeasible_cycles,
          m.steady_state_samples > 0 ? std::to_string(m.tension_infeasible_cycles_after_settle).c_str() : "n/a");
    for (const BusReport& b : r.buses)
      std::printf("  bus %s: %.1f %% load while tracking, %llu frames sent, %llu dropped\n", b.name.c_str(),
                  100.0 * b.load_measured, static_cast<unsigned long long>(b.firmware_side.tx_frames),
                  static_cast<unsigned long long>(b.firmware_side.tx_dropped));
    if (realtime)
      std::printf("  wake-up latency us: p50 %.1f p99 %.1f max %.1f, overruns %ld\n", r.timing.wakeup_latency_us.p50,
                  r.timing.wakeup_latency_us.p99, r.timing.wakeup_latency_us.max, r.timing.overruns);
    std::printf("  receive-to-send us: p50 %.1f p99 %.1f max %.1f\n", r.timing.rx_to_tx_us.p50,
                r.timing.rx_to_tx_us.p99, r.timing.rx_to_tx_us.max);
    nlohmann::json j = sim_json(r, realtime);
    add_signal_json(j, r.aborted);
    if (tlog) {
      warn_incomplete("log", main_log, log_stats);
      j["log"] = log_json(main_log, log_stats);
      std::printf("  log: %s (%llu rows, %llu dropped)\n", main_log.c_str(),
                  static_cast<unsigned long long>(log_stats.rows_written),
                  static_cast<unsigned long long>(log_stats.rows_dropped));
    }
    if (recorder) {
      warn_incomplete("candump", candump_path, candump_stats);
      j["candump"] = candump_json(candump_path, candump_stats);
      std::printf("  candump: %s (%llu frames, %llu dropped)\n", candump_path.c_str(),
                  static_cast<unsigned long long>(candump_stats.rows_written),
                  static_cast<unsigned long long>(candump_stats.rows_dropped));
    }
    if (!out.metrics_path.empty()) write_text_file(out.metrics_path, j.dump(2) + "\n");
    const int status = r.aborted ? interrupted_exit_code() : r.final_state == FirmwareState::kStopped ? 0 : 1;
    if (!out.plots_dir.empty()) {
      const std::string metrics_file = (fs::path(out.plots_dir) / "metrics.json").string();
      write_text_file(metrics_file, j.dump(2) + "\n");
      if (r.aborted) return status;  // a second signal: no plots
      std::string compare_args;
      // After a signal the comparison would be a run of another length: none.
      if (opt.firmware.controller != ControllerKind::kFtsmc && !g_stop.load()) {
        // The paper's Fig. 4 compares against FTSMC: the same run with it.
        const std::string ftsmc_log = (fs::path(out.plots_dir) / "ftsmc_log.csv").string();
        FirmwareSimOptions o2 = opt;
        o2.firmware.controller = ControllerKind::kFtsmc;
        o2.wrap_bus = nullptr;  // --candump records the main run only
        TelemetryLog<SimLogRow> flog(ftsmc_log, sim_log_header(), &write_sim_log_row, kLogRingRows);
        o2.log_sink = &push_row_waiting<SimLogRow>;
        o2.log_context = &flog;
        o2.realtime = false;
        o2.stop_flag = nullptr;
        o2.abort_flag = &g_stop;  // a signal now: the comparison (no rig, virtual clock) is abandoned
        const bool compared = !run_firmware_sim(cfg, sc, o2).aborted;
        (void)flog.close();
        if (compared) compare_args = " --compare " + shell_quote(ftsmc_log) + " --compare-label ftsmc";
      }
      if (!run_plot_script(main_log, out.plots_dir, metrics_file, m.controller, compare_args)) return 1;
    }
    return status;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "winchctl: %s\n", e.what());
    return 2;
  }
}

namespace {

int run_on_can(const RigConfig& cfg, const Scenario& sc, const FirmwareSettings& fs, const std::string& ifaces_arg,
               const RealtimeRequest& rt, const Outputs& out, const std::string& candump_path) {
  const std::vector<std::string> ifaces = split_commas(ifaces_arg);
  if (ifaces.empty() || ifaces.size() > cfg.can.buses.size()) {
    std::fprintf(stderr, "winchctl: --can needs 1..%zu interfaces for the config's buses\n", cfg.can.buses.size());
    return 2;
  }
  // Config buses map onto the interfaces in order; extra buses share the last one.
  std::vector<std::size_t> iface_of_bus(cfg.can.buses.size());
  for (std::size_t b = 0; b < iface_of_bus.size(); ++b) iface_of_bus[b] = std::min(b, ifaces.size() - 1);
  bool over = false;
  for (const BusBudget& b : bus_budget(cfg.can, fs.rate_hz, iface_of_bus, ifaces)) {
    std::printf("%s: %d drive(s), worst-case load %.1f %%\n", b.name.c_str(), b.drives, 100.0 * b.load);
    over = over || b.load > kMaxBusLoad;
  }
  if (over) {
    std::fprintf(stderr, "winchctl: worst-case bus load above 90 %%: lower --rate or use two interfaces\n");
    return 2;
  }
  // The recorder (its file and ring) before the sockets: a socket queues
  // frames from the moment it is open, and what arrives before the first
  // period only fills its receive queue.
  MonotonicClock recorder_clock;
  std::unique_ptr<CandumpRecorder> recorder;
  if (!candump_path.empty()) {
    make_parent_dirs(candump_path);
    recorder = std::make_unique<CandumpRecorder>(candump_path);
  }
  std::vector<std::unique_ptr<SocketCanBus>> sockets;
  std::vector<std::int64_t> iface_bitrate_bps(ifaces.size(), 0);
  for (std::size_t i = 0; i < ifaces.size(); ++i) {
    std::vector<std::uint8_t> nodes;
    for (const DriveConfig& d : cfg.can.drives)
      if (iface_of_bus[d.bus] == i) nodes.push_back(d.node_id);
    for (std::size_t b = 0; b < cfg.can.buses.size(); ++b)
      if (iface_of_bus[b] == i && iface_bitrate_bps[i] == 0) iface_bitrate_bps[i] = cfg.can.buses[b].bitrate_bps;
    SocketCanOptions o;
    o.filters = odrive_node_filters(nodes);
    sockets.push_back(std::make_unique<SocketCanBus>(ifaces[i], o));
  }
  // --candump: one recording decorator per interface (config buses that
  // share an interface share its decorator, as they share the socket).
  std::vector<CanBus*> per_iface;
  for (std::size_t i = 0; i < sockets.size(); ++i)
    per_iface.push_back(recorder ? &recorder->wrap(*sockets[i], recorder_clock, ifaces[i]) : sockets[i].get());
  std::vector<CanBus*> buses;
  for (std::size_t b = 0; b < cfg.can.buses.size(); ++b) buses.push_back(per_iface[iface_of_bus[b]]);
  Firmware fw(cfg.firmware(), buses, *sc.trajectory, fs);
  const std::string main_log = out.main_log();
  std::unique_ptr<TelemetryLog<FirmwareLogRow>> tlog;
  if (!main_log.empty()) {
    make_parent_dirs(main_log);
    tlog = std::make_unique<TelemetryLog<FirmwareLogRow>>(main_log, firmware_log_header(), &write_firmware_log_row,
                                                          kLogRingRows);
  }
  MonotonicClock clock;
  const std::int64_t dt_ns = static_cast<std::int64_t>(std::llround(1e9 / fs.rate_hz));
  // The loop below allocates nothing: its timings go into fixed-memory
  // histograms, whatever the run's length (control/histogram.hpp).
  LogHistogram wake_us(kLatencyUnit_us), period_us(kLatencyUnit_us), rx_to_tx_us(kLatencyUnit_us);
  // State changes are printed by a console thread, not by the loop (no
  // stdout in the loop): the loop publishes state and fault in one atomic.
  auto pack = [](FirmwareState st, FirmwareFault f) {
    return static_cast<std::uint32_t>(st) | static_cast<std::uint32_t>(f) << 8;
  };
  std::atomic<std::uint32_t> published{pack(fw.state(), fw.fault())};
  std::atomic<bool> loop_done{false};
  std::thread console([&published, &loop_done] {
    std::uint32_t shown = 0xFFFFFFFFu;
    int signals_shown = 0;
    for (bool last_round = false; !last_round;) {
      last_round = loop_done.load(std::memory_order_acquire);
      const int signals = g_signals.load();
      if (signals != signals_shown) {
        std::fprintf(stderr,
                     signals_shown == 0 ? "winchctl: %s: stop requested (the normal stop path)\n"
                                        : "winchctl: %s and another signal: the stop path continues, the grab is "
                                          "not dropped (SIGKILL would end the process at once and leave the drives "
                                          "to their watchdogs)\n",
                     signal_name(g_first_signal.load()));
        signals_shown = signals;
      }
      const std::uint32_t v = published.load(std::memory_order_acquire);
      if (v != shown) {
        shown = v;
        const auto st = static_cast<FirmwareState>(v & 0xFFu);
        const auto f = static_cast<FirmwareFault>(v >> 8);
        std::printf("state %s%s%s\n", std::string(firmware_state_name(st)).c_str(),
                    st == FirmwareState::kFault ? " fault " : "",
                    st == FirmwareState::kFault ? std::string(firmware_fault_name(f)).c_str() : "");
        std::fflush(stdout);
      }
      if (!last_round) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  // Whatever leaves this function from here on, the console thread is
  // joined (a joinable std::thread's destructor would std::terminate and
  // lose the log's last rows).
  struct JoinConsole {
    std::atomic<bool>& done;
    std::thread& thread;
    ~JoinConsole() {
      done.store(true, std::memory_order_release);
      if (thread.joinable()) thread.join();
    }
  } join_console{loop_done, console};

  // After the helper threads exist: SCHED_FIFO and the affinity apply to
  // this (the loop's) thread only; the writer and the console stay ordinary.
  for (const std::string& w : apply_realtime(rt)) std::fprintf(stderr, "winchctl: warning: %s\n", w.c_str());

  long overruns = 0;
  std::uint64_t k = 0;
  const std::int64_t start_ns = clock.now_ns();
  std::int64_t deadline = start_ns + dt_ns, last_wake = 0;
  while (!fw.finished()) {
    clock.sleep_until(deadline);
    const std::int64_t now = clock.now_ns();
    const double wake_latency_us = 1e-3 * static_cast<double>(now - deadline);
    // Woke more than a period late: skip the deadlines that already passed
    // (counted as overruns) instead of running them back to back, which
    // would only burst stale torque frames onto the bus.
    const std::int64_t missed = (now - deadline) / dt_ns;
    const bool overran = missed > 0;
    overruns += static_cast<long>(missed);
    deadline += missed * dt_ns;
    wake_us.record(wake_latency_us);
    if (last_wake != 0) period_us.record(1e-3 * static_cast<double>(now - last_wake));
    last_wake = now;
    if (g_stop) fw.request_stop();
    fw.step(now, overran);
    const FirmwareTelemetry& tm = fw.telemetry();
    if (tm.rx_to_tx_us >= 0.0) rx_to_tx_us.record(tm.rx_to_tx_us);
    if (tlog) (void)tlog->push(make_firmware_log_row(tm, k, now, wake_latency_us));  // a drop is counted
    ++k;
    published.store(pack(fw.state(), fw.fault()), std::memory_order_release);
    deadline += dt_ns;
  }
  loop_done.store(true, std::memory_order_release);
  console.join();
  const double elapsed_s = 1e-9 * static_cast<double>(clock.now_ns() - start_ns);
  const TelemetryLogStats log_stats = tlog ? tlog->close() : TelemetryLogStats{};
  const TelemetryLogStats candump_stats = recorder ? recorder->close() : TelemetryLogStats{};
  const FirmwareCounters& fc = fw.counters();
  nlohmann::json j;
  j["final_state"] = std::string(firmware_state_name(fw.state()));
  j["fault"] = std::string(firmware_fault_name(fw.fault()));
  j["fault_drive"] = fw.fault_drive();
  j["fault_detail"] = fw.fault_detail();
  j["reaction"] = std::string(fault_reaction_name(fw.reaction()));
  j["fault_reaction_s"] = fw.fault_time_s();
  j["scenario"] = sc.name;
  j["controller"] = std::string(controller_name(fs.controller));
  j["rate_hz"] = fs.rate_hz;
  j["duration_s"] = fs.tracking_duration_s;
  j["periods"] = k;
  j["wakeup_latency_us"] = stats_json(latency_stats(wake_us));
  j["period_us"] = stats_json(latency_stats(period_us));
  j["rx_to_tx_us"] = stats_json(latency_stats(rx_to_tx_us));
  j["overruns"] = overruns;
  j["frames_rx"] = fc.frames_rx;
  j["frames_unclaimed"] = fc.frames_unclaimed;
  j["frames_rejected"] = fc.frames_rejected;
  j["send_failures"] = fc.send_failures;
  add_signal_json(j, false);  // on a rig every signal takes the stop path to its end
  if (tlog) {
    warn_incomplete("log", main_log, log_stats);
    j["log"] = log_json(main_log, log_stats);
  }
  if (recorder) {
    warn_incomplete("candump", candump_path, candump_stats);
    j["candump"] = candump_json(candump_path, candump_stats);
  }
  nlohmann::json jb = nlohmann::json::array();
  for (std::size_t i = 0; i < sockets.size(); ++i) {
    const BusCounters& c = sockets[i]->counters();
    const double load =
        elapsed_s > 0 && iface_bitrate_bps[i] > 0
            ? static_cast<double>(c.tx_bits + c.rx_bits) / (static_cast<double>(iface_bitrate_bps[i]) * elapsed_s)
            : 0.0;
    jb.push_back({{"name", ifaces[i]},
                  {"bitrate_bps", iface_bitrate_bps[i]},
                  {"load_measured", load},
                  {"tx_frames", c.tx_frames},
                  {"tx_dropped", c.tx_dropped},
                  {"tx_errors", c.tx_errors},
                  {"rx_frames", c.rx_frames},
                  {"rx_overflow", c.rx_overflow},
                  {"rx_error_frames", c.rx_error_frames},
                  {"bus_off_events", c.bus_off_events},
                  {"error_passive_events", c.error_passive_events}});
  }
  j["buses"] = jb;
  std::printf("%s\n", j.dump(2).c_str());
  if (!out.metrics_path.empty()) write_text_file(out.metrics_path, j.dump(2) + "\n");
  if (!out.plots_dir.empty() && !main_log.empty()) {
    const std::string metrics_file = (fs::path(out.plots_dir) / "metrics.json").string();
    write_text_file(metrics_file, j.dump(2) + "\n");
    if (!run_plot_script(main_log, out.plots_dir, metrics_file, std::string(controller_name(fs.controller)))) return 1;
  }
  return fw.state() == FirmwareState::kStopped ? 0 : 1;
}

int run_replay(const RigConfig& cfg_in, const std::string& log_path, const std::string& ifaces_arg, double rate_hz,
               const std::string& controller, const Vec3* home, const Outputs& out) {
  RigConfig cfg = cfg_in;
  if (home != nullptr) cfg.model.p_WHome = *home;
  ReplayOptions ro;
  ro.interfaces = split_commas(ifaces_arg);
  ro.rate_hz = rate_hz;
  if (!parse_controller_name(controller, ro.controller)) return 2;
  struct FileCloser {
    void operator()(std::FILE* f) const noexcept { (void)std::fclose(f); }
  };
  std::unique_ptr<std::FILE, FileCloser> csv;
  if (!out.log_path.empty()) {
    make_parent_dirs(out.log_path);
    csv.reset(std::fopen(out.log_path.c_str(), "w"));
    if (!csv) throw std::runtime_error(out.log_path + ": cannot open for writing");
    std::fprintf(csv.get(), "%s\n", replay_csv_header());
  }
  std::FILE* const f = csv.get();
  // A signal ends the replay (no bus, no load) between two rows: the rows
  // written so far are whole lines, flushed and closed with the file.
  struct Interrupted {};
  std::uint64_t rows = 0;
  ReplaySummary s;
  try {
    s = replay_candump(cfg.firmware(), log_path, ro, [f, &rows](const ReplayRow& r) {
      if (g_stop.load()) throw Interrupted{};
      if (f != nullptr) write_replay_csv_row(f, r);
      ++rows;
    });
  } catch (const Interrupted&) {
    const bool ok = !csv || (std::ferror(csv.get()) == 0 && std::fclose(csv.release()) == 0);
    std::fprintf(stderr, "winchctl --replay: %s: interrupted after %llu evaluations%s%s%s\n",
                 signal_name(g_first_signal.load()), static_cast<unsigned long long>(rows),
                 out.log_path.empty() ? "" : "; log ", out.log_path.c_str(), ok ? "" : ": write failed");
    return interrupted_exit_code();
  }
  if (csv && (std::ferror(csv.get()) != 0 || std::fclose(csv.release()) != 0))
    throw std::runtime_error(out.log_path + ": write failed");
  std::string buses;
  for (std::size_t b = 0; b < s.bus_interfaces.size(); ++b)
    buses +=
        (b ? ", " : "") + cfg.can.buses[b].name + " = " + (s.bus_interfaces[b].empty() ? "-" : s.bus_interfaces[b]);
  std::printf("winchctl --replay: %s, %llu frames over %.3f s (%s; interfaces mapped %s)\n", log_path.c_str(),
              static_cast<unsigned long long>(s.frames), s.last_t_s - s.first_t_s, buses.c_str(), s.mapping.c_str());
  std::printf(
      "  frames: %llu used by the drives, %llu commands (%llu torques), %llu rejected, %llu for no drive, "
      "%llu on other interfaces\n",
      static_cast<unsigned long long>(s.frames_used), static_cast<unsigned long long>(s.frames_commands),
      static_cast<unsigned long long>(s.frames_torque), static_cast<unsigned long long>(s.frames_rejected),
      static_cast<unsigned long long>(s.frames_unclaimed), static_cast<unsigned long long>(s.frames_other_iface));
  if (!s.homed) {
    std::printf("  never homed: not every drive reported an encoder estimate (check --can for the interfaces)\n");
    return 1;
  }
  const ReplayRow& e = s.last;
  std::printf("  homed at t = %.6f s at (%.4f, %.4f, %.4f) m; %llu evaluations (%s)\n", s.home_t_s,
              cfg.model.p_WHome.x(), cfg.model.p_WHome.y(), cfg.model.p_WHome.z(),
              static_cast<unsigned long long>(s.evaluations),
              rate_hz > 0 ? "fixed rate" : "at every complete set of encoder estimates");
  std::printf("  last: t = %.6f s, FK (%.4f, %.4f, %.4f) m, d_hat (%.3f, %.3f, %.3f) N; max FK residual %.3g m\n",
              e.t_s, e.p_WG_est_m.x(), e.p_WG_est_m.y(), e.p_WG_est_m.z(), e.d_hat_N.x(), e.d_hat_N.y(), e.d_hat_N.z(),
              s.max_fk_residual_m);
  if (!out.log_path.empty())
    std::printf("  log: %s (%llu rows)\n", out.log_path.c_str(), static_cast<unsigned long long>(s.evaluations));
  return 0;
}

}  // namespace
