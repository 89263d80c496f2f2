#include "sim/runner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <stdexcept>

#include "sim/plant.hpp"
#include "sim/sensors.hpp"

namespace cdpr {

const char* plant_name(PlantKind k) noexcept { return k == PlantKind::kIdeal ? "ideal" : "winch"; }

bool parse_plant_name(const std::string& name, PlantKind& out) noexcept {
  if (name == "ideal")
    out = PlantKind::kIdeal;
  else if (name == "winch")
    out = PlantKind::kWinch;
  else
    return false;
  return true;
}

std::unique_ptr<Plant> make_plant(PlantKind kind, const RigModel& model, const SimParams& sim) {
  // The ideal plant is smooth (rigid cables, tensions held): one RK4 step per
  // millisecond is accurate to far below a micrometre. The winch plant's
  // cable/drum modes need sim.substep_s.
  if (kind == PlantKind::kIdeal)
    return std::make_unique<IdealPlant>(model, sim.model_error, std::max(sim.substep_s, 1e-3));
  return std::make_unique<WinchPlant>(model, sim.model_error, sim.substep_s);
}

RunResult run_closed_loop(const RigModel& model, const ControllerGains& gains, const SimParams& sim, const Scenario& sc,
                          const RunOptions& opt) {
  if (!(opt.rate_hz > 0.0) || !std::isfinite(opt.rate_hz)) throw std::invalid_argument("rate must be > 0 Hz");
  if (sc.trajectory == nullptr) throw std::invalid_argument("scenario has no trajectory");
  const double dt_s = 1.0 / opt.rate_hz;
  const double duration_s = opt.duration_s.value_or(sc.duration_s);
  const double settle_s = opt.settle_s.value_or(sc.settle_s);
  const long n_steps = static_cast<long>(std::llround(duration_s * opt.rate_hz));

  // Before any motion: the whole reference must be finite, inside the
  // workspace and within the speed and acceleration limits.
  const TrajectoryLimits limits{model.workspace_min_m, model.workspace_max_m, model.max_speed_mps,
                                model.max_accel_mps2};
  const TrajectoryCheck check = check_trajectory(*sc.trajectory, limits, 0.0, duration_s, 1e-3);
  if (!check.ok) {
    char msg[256];
    std::snprintf(msg, sizeof msg, "scenario %s: reference %s at t = %.3f s%s%s", sc.name.c_str(), check.reason,
                  check.first_bad_time_s, check.axis >= 0 ? " on axis " : "",
                  check.axis >= 0 ? (check.axis == 0   ? "x"
                                     : check.axis == 1 ? "y"
                                                       : "z")
                                  : "");
    throw std::invalid_argument(msg);
  }

  // Everything is allocated here, before the loop.
  std::unique_ptr<Controller> controller = make_controller(opt.controller, model, gains);
  ControlCycle cycle(model, *controller, opt.cycle);
  std::unique_ptr<Plant> plant = make_plant(opt.plant, model, sim);
  SensorModel sensors(model, sim.sensors, dt_s);
  CommandDelay command_delay(sim.sensors.command_delay_periods);
  const Disturbance disturbance(sc.disturbance);

  RunResult result;
  if (opt.keep_log) result.log.reserve(static_cast<std::size_t>(n_steps));

  // Power-up: the grab hangs at rest at the start position, carried by the
  // tensions the firmware's pretension would set; the firmware knows where it is.
  const TensionResult hold = cycle.holding_tensions(sc.p_WG_start_m);
  plant->reset(sc.p_WG_start_m, hold.tension_N);
  sensors.reset(plant->encoders());
  cycle.home(plant->encoders(), sc.p_WG_start_m);
  command_delay.reset(motor_torques_for_tensions_Nm(model, hold.tension_N));

  MetricsAccumulator acc(settle_s, dt_s);
  Metrics& m = result.metrics;

  if (opt.on_loop_begin) opt.on_loop_begin(opt.hook_context);
  const auto wall_start = std::chrono::steady_clock::now();
  for (long k = 0; k < n_steps; ++k) {
    const double t_s = static_cast<double>(k) * dt_s;
    const PlantTruth before = plant->truth();
    cycle.read(sensors.process(plant->encoders()));
    const TrajectorySample ref = sc.trajectory->sample(t_s);

    const auto t0 = std::chrono::steady_clock::now();
    const Fault fault = cycle.update(ref, dt_s);
    const auto t1 = std::chrono::steady_clock::now();
    const double step_ns = static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count());

    const CycleTelemetry& tm = cycle.telemetry();
    plant->advance(t_s, dt_s, command_delay.push(cycle.motor_torque_Nm()), disturbance);
    const PlantTruth after = plant->truth();

    const Vec3 d_true_N =
        lumped_disturbance_N(model, before.p_WG_m, before.v_WG_mps, after.v_WG_mps, tm.tension_cmd_N, dt_s);

    const Vec3 e = before.p_WG_m - ref.p_WD_m;
    acc.add(t_s, e, before.v_WG_mps - ref.v_WD_mps, ref.v_WD_mps, tm.tension_cmd_N, tm.tension_feasible,
            fault != Fault::kNone && fault != Fault::kTensionInfeasible, tm.fk_residual_m, step_ns);
    if (opt.keep_log) {
      result.log.push_back(LogRow{t_s, before.p_WG_m, ref.p_WD_m, before.v_WG_mps, ref.v_WD_mps, tm.tension_cmd_N,
                                  tm.law.d_hat_N, d_true_N, tm.length_m, tm.p_WG_est_m});
    }
    if (!after.p_WG_m.allFinite() || after.p_WG_m.norm() > 100.0) {
      m.diverged = true;
      break;
    }
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (opt.on_loop_end) opt.on_loop_end(opt.hook_context);

  m.scenario = sc.name;
  m.controller = std::string(controller_name(opt.controller));
  m.plant = plant_name(opt.plant);
  m.rate_hz = opt.rate_hz;
  m.duration_s = duration_s;
  m.settle_s = settle_s;
  acc.finish(m);
  m.tension_min_limit_N = model.tension_min_N;
  m.tension_max_limit_N = model.tension_max_N;
  if (wall_s > 0) m.realtime_factor = duration_s / wall_s;
  return result;
}

}  // namespace cdpr
