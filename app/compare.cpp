#include "app/compare.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <stdexcept>

#include "control/gain_table.hpp"
#include "loader/gains_writer.hpp"

namespace cdpr {
namespace {

const ControllerKind kAllLaws[] = {ControllerKind::kDoNftsmc, ControllerKind::kPaper, ControllerKind::kFtsmc,
                                   ControllerKind::kNftsmc, ControllerKind::kPd};

Metrics run_case(const RigConfig& base, const CompareCase& c, ControllerKind law, const ControllerGains& gains) {
  RigConfig cfg = base;
  cfg.sim = c.sim;
  cfg.gains = gains;
  const Scenario sc = make_scenario(c.scenario, cfg.model);
  RunOptions opt;
  opt.plant = c.plant;
  opt.controller = law;
  opt.keep_log = false;
  opt.cycle.latency_compensation_s = c.latency_compensation_s;
  return run_closed_loop(cfg.model, cfg.gains, cfg.sim, sc, opt).metrics;
}

SimParams with_sensor_effects(SimParams s) {
  s.sensors.quantise_encoders = true;
  s.sensors.encoder_pll_bandwidth_rad_s = 1000.0;  // ODrive's default encoder bandwidth
  s.sensors.measurement_delay_periods = 1;
  return s;
}

// One tunable gain: a reference into ControllerGains, searched log-uniformly
// in [lo, hi]. From the law's gain table, in table order.
struct Knob {
  std::function<double&(ControllerGains&)> ref;
  double lo, hi;
};

std::vector<Knob> knobs_for(ControllerKind law) {
  std::vector<Knob> knobs;
  visit_gain_section(law, [&knobs](const auto& section) {
    for (const auto& spec : section.gains) {
      if (spec.tuning.scale != TuneScale::kLog || !section.uses(spec)) continue;
      knobs.push_back(Knob{[&section, &spec](ControllerGains& c) -> double& { return c.*section.member.*spec.member; },
                           spec.tuning.lo, spec.tuning.hi});
    }
  });
  return knobs;
}

std::string fmt(double v, int prec = 3) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

std::string table_row(const std::string& name, const Metrics& m) {
  if (m.diverged) return "| " + name + " | diverged | | | | | | | |\n";
  const Vec3 r = 1e3 * m.rms_position_error_m, x = 1e3 * m.max_position_error_m, v = m.max_velocity_error_pct;
  // Smoothness, worst cable, commanded / true, 3 significant digits (not
  // measured: n/a).
  auto sm = [](double cmd, double tru, double scale) {
    auto one = [scale](double y) {
      if (std::isnan(y)) return std::string("n/a");
      char b[32];
      std::snprintf(b, sizeof b, "%.3g", scale * y);
      return std::string(b);
    };
    return one(cmd) + " / " + one(tru);
  };
  const TensionSmoothness &sc = m.tension_cmd_smoothness, &st = m.tension_true_smoothness;
  std::ostringstream os;
  os << "| " << name << " | " << fmt(r.x()) << " / " << fmt(r.y()) << " / " << fmt(r.z()) << " | " << fmt(x.x())
     << " / " << fmt(x.y()) << " / " << fmt(x.z()) << " | " << fmt(v.x(), 2) << " / " << fmt(v.y(), 2) << " / "
     << fmt(v.z(), 2) << " | " << (m.time_to_1mm_s ? fmt(*m.time_to_1mm_s) : std::string("never")) << " | "
     << m.tension_infeasible_cycles << " (" << m.tension_infeasible_cycles_after_settle << ") | "
     << fmt(m.tension_min_N, 2) << " .. " << fmt(m.tension_max_N, 1) << " | "
     << sm(sc.worst_ripple_N, st.worst_ripple_N, 1.0) << " | " << sm(sc.worst_hf_share, st.worst_hf_share, 100.0)
     << " |\n";
  return os.str();
}

}  // namespace

std::vector<CompareCase> reported_cases(const RigConfig& cfg) {
  return {
      {"paper, ideal plant", "paper", PlantKind::kIdeal, cfg.sim},
      {"paper, winch plant", "paper", PlantKind::kWinch, cfg.sim},
      {"payload pickup (+50 % mass at 8 s), ideal plant", "payload", PlantKind::kIdeal, cfg.sim},
      {"paper, 1-period delay + encoder quantisation, ideal plant", "paper", PlantKind::kIdeal,
       with_sensor_effects(cfg.sim)},
      {"paper, 1-period delay + encoder quantisation, latency compensated, ideal plant", "paper", PlantKind::kIdeal,
       with_sensor_effects(cfg.sim), 1e-3},
  };
}

std::vector<CompareCase> tuning_cases(const RigConfig& cfg) {
  return {
      {"tune-lissajous, ideal", "tune-lissajous", PlantKind::kIdeal, cfg.sim},
      {"tune-steps, ideal", "tune-steps", PlantKind::kIdeal, cfg.sim},
      {"tune-recovery, ideal", "tune-recovery", PlantKind::kIdeal, cfg.sim},
      {"tune-recovery, winch", "tune-recovery", PlantKind::kWinch, cfg.sim},
      {"tune-lissajous, winch + sensors", "tune-lissajous", PlantKind::kWinch, with_sensor_effects(cfg.sim)},
  };
}

double tuning_cost(const RigConfig& cfg, ControllerKind law, const ControllerGains& gains) {
  double cost = 0.0;
  for (const CompareCase& c : tuning_cases(cfg)) {
    const Metrics m = run_case(cfg, c, law, gains);
    if (m.diverged || !m.rms_position_error_m.allFinite()) return 1e12;
    // mm of RMS and max error, a penalty per infeasible cycle after settling.
    cost += 1e3 * m.rms_position_error_m.norm() + 0.2e3 * m.max_position_error_m.norm() +
            0.01 * static_cast<double>(m.tension_infeasible_cycles_after_settle);
  }
  return cost;
}

std::string gains_to_yaml(const ControllerGains& g) { return gains_yaml(g); }

int tune_gains(const RigConfig& cfg, const std::string& controllers, int budget, unsigned seed,
               const std::string& out_path) {
  std::vector<ControllerKind> laws;
  if (controllers == "all") {
    laws.assign(std::begin(kAllLaws), std::end(kAllLaws));
  } else {
    std::stringstream ss(controllers);
    std::string item;
    while (std::getline(ss, item, ',')) {
      ControllerKind k;
      if (!parse_controller_name(item, k)) throw std::invalid_argument("unknown controller '" + item + "'");
      laws.push_back(k);
    }
  }
  ControllerGains best_all = cfg.gains;
  std::mt19937_64 rng(seed);
  for (ControllerKind law : laws) {
    const std::vector<Knob> knobs = knobs_for(law);
    ControllerGains best = cfg.gains;
    double best_cost = tuning_cost(cfg, law, best);
    std::printf("tune %-9s start cost %.4g (%zu gains, budget %d)\n", std::string(controller_name(law)).c_str(),
                best_cost, knobs.size(), budget);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    std::normal_distribution<double> n01(0.0, 1.0);
    const int global = budget * 2 / 5;
    for (int it = 1; it < budget; ++it) {
      ControllerGains cand = best;
      const double scale = 1.0 * std::pow(0.02, static_cast<double>(it - global) / std::max(1, budget - global));
      for (const Knob& k : knobs) {
        double& v = k.ref(cand);
        const double llo = std::log(k.lo), lhi = std::log(k.hi);
        double lv;
        if (it < global)
          lv = llo + (lhi - llo) * u01(rng);  // global: log-uniform
        else
          lv = std::clamp(std::log(std::max(v, k.lo)) + scale * n01(rng), llo, lhi);  // local, shrinking
        v = std::exp(lv);
      }
      const double c = tuning_cost(cfg, law, cand);
      if (c < best_cost) {
        best_cost = c;
        best = cand;
        std::printf("  eval %4d cost %.5g\n", it, c);
      }
    }
    for (const Knob& k : knobs) k.ref(best_all) = k.ref(best);
    std::printf("tune %-9s best cost %.5g\n", std::string(controller_name(law)).c_str(), best_cost);
  }
  std::ofstream out(out_path);
  if (!out) throw std::runtime_error(out_path + ": cannot open for writing");
  out << "# Written by `winchsim tune --budget " << budget << " --seed " << seed << "` on the tuning scenarios\n"
      << "# (tune-lissajous, tune-steps, tune-recovery; ideal plant, winch plant, sensor effects), never on the\n"
      << "# reported ones. Same budget for every law. Rig: " << cfg.source.string() << "\n"
      << gains_to_yaml(best_all);
  std::printf("wrote %s\n", out_path.c_str());
  return 0;
}

std::string compare_controllers(const RigConfig& cfg, const std::string& gains_source) {
  std::ostringstream md;
  md << "# Controller comparison\n\n"
     << "Generated by `winchsim compare --config " << cfg.source.string() << "` with gains from " << gains_source
     << ".\nAll laws: same rig, same tension limits [" << cfg.model.tension_min_N << ", " << cfg.model.tension_max_N
     << "] N, 1 kHz, steady state over t >= settle_s. Errors are true grab position minus reference. Ripple and "
        "HF: the worst cable's tension ripple and HF share, commanded / true (docs/metrics.md).\n\n";
  for (const CompareCase& c : reported_cases(cfg)) {
    md << "## " << c.label << "\n\n"
       << "| controller | RMS error x/y/z [mm] | max error x/y/z [mm] | max velocity error x/y/z [%] | time to 1 mm "
          "[s] "
          "| infeasible cycles (after settle) | tensions [N] | ripple cmd / true [N] | HF cmd / true [%] |\n"
       << "|---|---|---|---|---|---|---|---|---|\n";
    std::string best_name;
    double best = 1e300;
    for (ControllerKind law : kAllLaws) {
      const Metrics m = run_case(cfg, c, law, cfg.gains);
      const std::string name(controller_name(law));
      md << table_row(name, m);
      if (!m.diverged && m.rms_position_error_m.norm() < best) {
        best = m.rms_position_error_m.norm();
        best_name = name;
      }
    }
    // The paper's law with the paper's own Section 4 gains (from the rig
    // file, not the tuner): the reproduction row, not a contestant.
    const RigConfig published = load_rig_config(cfg.source);
    md << table_row("paper (published gains)", run_case(published, c, ControllerKind::kPaper, published.gains));
    md << "\nLowest RMS position error (norm): **" << best_name << "**"
       << (best_name != "do-nftsmc" ? " (a baseline wins this case)." : ".") << "\n\n";
  }
  return md.str();
}

}  // namespace cdpr
