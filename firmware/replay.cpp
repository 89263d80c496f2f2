#include "firmware/replay.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <variant>

#include "control/winch_units.hpp"
#include "hal/odrive_can.hpp"
#include "hal/winch_drive.hpp"

namespace cdpr {

// ------------------------------------------------------------------ reader

CandumpFileReader::CandumpFileReader(const std::filesystem::path& path) : path_(path), in_(path) {
  if (!in_) throw std::runtime_error(path_.string() + ": cannot open the candump log");
}

bool CandumpFileReader::next(CandumpEntry& entry) {
  while (std::getline(in_, line_)) {
    ++line_no_;
    const std::size_t first = line_.find_first_not_of(" \t\r");
    if (first == std::string::npos || line_[first] == '#') continue;  // blank line or comment
    const CandumpParse p = parse_candump_line(line_);
    if (!p.ok) {
      throw std::runtime_error(path_.string() + ":" + std::to_string(line_no_) + ": " + p.error + " (column " +
                               std::to_string(p.column) + "): " + line_);
    }
    entry = p.entry;
    return true;
  }
  if (in_.bad()) throw std::runtime_error(path_.string() + ": read error after line " + std::to_string(line_no_));
  return false;
}

std::vector<CandumpFileFrame> read_candump_file(const std::filesystem::path& path) {
  CandumpFileReader reader(path);
  std::vector<CandumpFileFrame> out;
  CandumpEntry e;
  while (reader.next(e))
    out.push_back(CandumpFileFrame{e.time_ns, std::string(e.iface), e.frame, reader.line_number()});
  return out;
}

// ------------------------------------------------------------------ replay

namespace {

constexpr std::size_t kNoIface = static_cast<std::size_t>(-1);

bool is_command(const odrive::Message& m) noexcept {
  return std::holds_alternative<odrive::Estop>(m) || std::holds_alternative<odrive::SetAxisState>(m) ||
         std::holds_alternative<odrive::SetControllerMode>(m) || std::holds_alternative<odrive::SetInputTorque>(m) ||
         std::holds_alternative<odrive::SetLimits>(m) || std::holds_alternative<odrive::Reboot>(m) ||
         std::holds_alternative<odrive::ClearErrors>(m) || std::holds_alternative<odrive::Request>(m);
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

// The interfaces of the file, in order of first appearance (a first pass).
std::vector<std::string> file_interfaces(const std::filesystem::path& path) {
  CandumpFileReader reader(path);
  std::vector<std::string> names;
  CandumpEntry e;
  while (reader.next(e))
    if (std::find(names.begin(), names.end(), e.iface) == names.end()) names.emplace_back(e.iface);
  return names;
}

// Which interface (index into `names`) carries config bus b.
std::vector<std::size_t> map_buses(const CanConfig& can, const std::filesystem::path& path, const ReplayOptions& opt,
                                   std::vector<std::string>& names, ReplaySummary& sum) {
  const std::size_t nb = can.buses.size();
  std::vector<std::size_t> iface_of_bus(nb, kNoIface);
  auto index_of = [&names](const std::string& n) {
    const auto it = std::find(names.begin(), names.end(), n);
    return it == names.end() ? kNoIface : static_cast<std::size_t>(it - names.begin());
  };
  if (!opt.interfaces.empty()) {
    if (opt.interfaces.size() > nb) {
      throw std::runtime_error(path.string() + ": " + std::to_string(opt.interfaces.size()) + " interfaces (" +
                               join(opt.interfaces) + ") for the config's " + std::to_string(nb) + " bus(es)");
    }
    sum.mapping = "explicit";
    for (std::size_t b = 0; b < nb; ++b)
      iface_of_bus[b] = index_of(opt.interfaces[std::min(b, opt.interfaces.size() - 1)]);
  } else {
    bool all_named = !names.empty();
    for (const std::string& n : names) {
      bool is_bus = false;
      for (const CanBusConfig& bc : can.buses) is_bus = is_bus || bc.name == n;
      all_named = all_named && is_bus;
    }
    if (all_named) {
      sum.mapping = "by name";
      for (std::size_t b = 0; b < nb; ++b) iface_of_bus[b] = index_of(can.buses[b].name);
    } else {
      if (names.size() > nb) {
        throw std::runtime_error(path.string() + ": " + std::to_string(names.size()) + " interfaces (" + join(names) +
                                 ") for the config's " + std::to_string(nb) +
                                 " bus(es): name the interfaces of the buses, in order (--can IFACE[,IFACE])");
      }
      sum.mapping = "first appearance";
      for (std::size_t b = 0; b < nb && !names.empty(); ++b) iface_of_bus[b] = std::min(b, names.size() - 1);
    }
  }
  for (std::size_t b = 0; b < nb; ++b) {
    if (!opt.interfaces.empty())
      sum.bus_interfaces.push_back(opt.interfaces[std::min(b, opt.interfaces.size() - 1)]);
    else
      sum.bus_interfaces.push_back(iface_of_bus[b] == kNoIface ? "" : names[iface_of_bus[b]]);
  }
  return iface_of_bus;
}

}  // namespace

ReplaySummary replay_candump(const FirmwareConfig& cfg, const std::filesystem::path& path, const ReplayOptions& opt,
                             const std::function<void(const ReplayRow&)>& on_row) {
  if (!(opt.rate_hz >= 0.0) || !std::isfinite(opt.rate_hz))
    throw std::runtime_error("replay: the evaluation rate must be a positive number of Hz (or 0)");
  const double encoder_period_s = cfg.can.encoder_period_s;
  if (opt.rate_hz == 0.0 && !(encoder_period_s > 0.0))
    throw std::runtime_error("replay: can.encoder_period_s must be positive for a replay");

  ReplaySummary sum;
  std::vector<std::string> names = file_interfaces(path);
  sum.file_interfaces = names;
  const std::vector<std::size_t> iface_of_bus = map_buses(cfg.can, path, opt, names, sum);

  std::array<std::unique_ptr<WinchDrive>, kNumCables> drives;
  for (std::size_t i = 0; i < kNumCables; ++i) {
    const DriveConfig& d = cfg.can.drives[i];
    if (d.bus >= iface_of_bus.size())
      throw std::runtime_error("replay: can.drives: a drive is on a bus the config does not have");
    drives[i] = std::make_unique<WinchDrive>(d.node_id, d.bus);
  }
  const std::unique_ptr<Controller> controller = make_controller(opt.controller, cfg.model, cfg.gains);
  ControlCycle cycle(cfg.model, *controller, opt.cycle);

  Vec4 tension_N = Vec4::Zero();
  std::array<bool, kNumCables> fresh{};
  std::int64_t last_eval_ns = 0, next_eval_ns = 0;
  const std::int64_t fixed_period_ns = opt.rate_hz > 0.0 ? std::llround(1e9 / opt.rate_hz) : 0;
  if (opt.rate_hz > 0.0 && fixed_period_ns <= 0) throw std::runtime_error("replay: evaluation rate too high");

  auto encoders = [&drives] {
    EncoderSample s;
    for (int i = 0; i < kNumCables; ++i) {
      s.motor_turns(i) = drives[static_cast<std::size_t>(i)]->status().motor_turns;
      s.motor_turns_per_s(i) = drives[static_cast<std::size_t>(i)]->status().motor_turns_per_s;
    }
    return s;
  };
  auto evaluate = [&](std::int64_t t_ns, bool first) {
    double dt_s;
    if (opt.rate_hz > 0.0) {
      dt_s = 1.0 / opt.rate_hz;
    } else if (first) {
      dt_s = encoder_period_s;
    } else {
      const double periods =
          std::max(1.0, std::round(1e-9 * static_cast<double>(t_ns - last_eval_ns) / encoder_period_s));
      dt_s = periods * encoder_period_s;
    }
    last_eval_ns = t_ns;
    cycle.read(encoders());
    const CycleTelemetry& tm = cycle.observe(tension_N, dt_s);
    ReplayRow r;
    r.t_s = 1e-9 * static_cast<double>(t_ns);
    r.length_m = tm.length_m;
    r.p_WG_est_m = tm.p_WG_est_m;
    r.v_WG_est_mps = tm.v_WG_est_mps;
    r.fk_residual_m = tm.fk_residual_m;
    r.fk_flags = tm.fk_flags;
    r.d_hat_N = tm.law.d_hat_N;
    r.tension_cmd_N = tension_N;
    ++sum.evaluations;
    sum.max_fk_residual_m = std::max(sum.max_fk_residual_m, r.fk_residual_m);
    sum.last = r;
    if (on_row) on_row(r);
    fresh.fill(false);
  };

  CandumpFileReader reader(path);
  CandumpEntry e;
  bool any = false;
  while (reader.next(e)) {
    ++sum.frames;
    if (!any) sum.first_t_s = 1e-9 * static_cast<double>(e.time_ns);
    any = true;
    sum.last_t_s = 1e-9 * static_cast<double>(e.time_ns);
    if (sum.homed && fixed_period_ns > 0) {
      while (next_eval_ns < e.time_ns) {
        evaluate(next_eval_ns, false);
        next_eval_ns += fixed_period_ns;
      }
    }
    const auto it = std::find(names.begin(), names.end(), e.iface);
    const std::size_t iface = it == names.end() ? kNoIface : static_cast<std::size_t>(it - names.begin());
    bool carries_bus = false;
    for (std::size_t b = 0; b < iface_of_bus.size(); ++b) carries_bus = carries_bus || iface_of_bus[b] == iface;
    if (!carries_bus) {
      ++sum.frames_other_iface;
      continue;
    }
    const odrive::Decoded d = odrive::decode_any(e.frame);
    bool claimed = false;
    if (d.status == odrive::DecodeStatus::kOk && is_command(d.msg)) {
      // Host -> drive: the commands the firmware sent (the drives' own
      // receive path has no use for them).
      for (std::size_t i = 0; i < kNumCables && !claimed; ++i) {
        const WinchDrive& dr = *drives[i];
        if (dr.node_id() != d.node || iface_of_bus[dr.bus()] != iface) continue;
        claimed = true;
        ++sum.frames_commands;
        if (const auto* t = std::get_if<odrive::SetInputTorque>(&d.msg)) {
          ++sum.frames_torque;
          tension_N(static_cast<int>(i)) = tension_for_motor_torque_N(cfg.model.winch[i], t->torque_Nm);
        }
      }
    } else {
      const bool is_estimate = std::holds_alternative<odrive::EncoderEstimates>(d.msg);
      for (std::size_t b = 0; b < iface_of_bus.size() && !claimed; ++b) {
        if (iface_of_bus[b] != iface) continue;
        for (std::size_t i = 0; i < kNumCables; ++i) {
          const std::uint64_t used = drives[i]->status().frames_used;
          const std::uint64_t rejected = drives[i]->status().frames_rejected;
          if (drives[i]->handle(b, d, e.time_ns)) {
            claimed = true;
            if (drives[i]->status().frames_rejected != rejected) ++sum.frames_rejected;
            if (drives[i]->status().frames_used != used) {
              ++sum.frames_used;
              if (is_estimate) fresh[i] = true;
            }
            break;
          }
        }
      }
    }
    if (!claimed) ++sum.frames_unclaimed;

    if (!sum.homed) {
      bool all = true;
      for (const auto& dr : drives) all = all && dr->status().encoder_seen;
      if (all) {
        // The grab is at the configured home now (docs/firmware.md).
        cycle.home(encoders(), cfg.model.p_WHome);
        sum.homed = true;
        sum.home_t_s = 1e-9 * static_cast<double>(e.time_ns);
        evaluate(e.time_ns, true);
        next_eval_ns = e.time_ns + fixed_period_ns;
      }
    } else if (fixed_period_ns == 0 && std::all_of(fresh.begin(), fresh.end(), [](bool f) { return f; })) {
      evaluate(e.time_ns, false);
    }
  }
  return sum;
}

const char* replay_csv_header() noexcept {
  return "t_s,L1_m,L2_m,L3_m,L4_m,xe_m,ye_m,ze_m,vxe_mps,vye_mps,vze_mps,fk_residual_m,dhx_N,dhy_N,dhz_N,"
         "T1_N,T2_N,T3_N,T4_N";
}

void write_replay_csv_row(std::FILE* f, const ReplayRow& r) {
  std::fprintf(f, "%.6f", r.t_s);
  for (int i = 0; i < 4; ++i) std::fprintf(f, ",%.9g", r.length_m(i));
  for (int i = 0; i < 3; ++i) std::fprintf(f, ",%.9g", r.p_WG_est_m(i));
  for (int i = 0; i < 3; ++i) std::fprintf(f, ",%.9g", r.v_WG_est_mps(i));
  std::fprintf(f, ",%.9g", r.fk_residual_m);
  for (int i = 0; i < 3; ++i) std::fprintf(f, ",%.9g", r.d_hat_N(i));
  for (int i = 0; i < 4; ++i) std::fprintf(f, ",%.9g", r.tension_cmd_N(i));
  std::fputc('\n', f);
}

}  // namespace cdpr
