#include "app/winchctl_replay.hpp"

#include <cstdio>
#include <memory>
#include <stdexcept>

#include "app/signals.hpp"
#include "firmware/replay.hpp"

namespace cdpr::winchctl {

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
    std::fprintf(csv.get(), "%s\n", identified_header(cfg, replay_csv_header()).c_str());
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

}  // namespace cdpr::winchctl
