#include "app/serve.hpp"

#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

#include "app/emulated_drives.hpp"
#include "hal/clock.hpp"
#include "hal/socketcan_bus.hpp"

namespace cdpr {

ServeResult serve_rig(const RigConfig& cfg, const std::vector<std::string>& ifaces, const ServeOptions& opt) {
  if (ifaces.empty()) throw std::invalid_argument("serve: no CAN interface given");
  std::vector<std::unique_ptr<SocketCanBus>> sockets;
  for (const std::string& name : ifaces) sockets.push_back(std::make_unique<SocketCanBus>(name, SocketCanOptions{}));
  std::vector<CanBus*> buses;
  for (std::size_t b = 0; b < cfg.can.buses.size(); ++b)
    buses.push_back(sockets[std::min(b, sockets.size() - 1)].get());
  SimulatedRig rig(cfg.model, cfg.can, cfg.sim, opt.plant, buses, opt.faults, opt.disturbance, cfg.model.p_WHome);
  if (const auto ids = emulated_drive_identities(cfg)) rig.set_drive_identities(*ids);

  std::FILE* log = nullptr;
  if (!opt.truth_log.empty()) {
    log = std::fopen(opt.truth_log.c_str(), "w");
    if (log == nullptr) throw std::runtime_error(opt.truth_log + ": cannot open for writing");
    std::fprintf(log, "mono_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,held,Tt1_N,Tt2_N,Tt3_N,Tt4_N\n");
  }
  MonotonicClock clock;
  const std::int64_t dt_ns = static_cast<std::int64_t>(std::llround(1e9 / opt.rate_hz));
  const long steps = static_cast<long>(std::llround(opt.duration_s * opt.rate_hz));
  std::int64_t deadline = clock.now_ns() + dt_ns, last_ns = clock.now_ns();
  ServeResult res;
  for (long k = 0; k < steps; ++k) {
    if (opt.stop != nullptr && opt.stop->load()) break;
    clock.sleep_until(deadline);
    const std::int64_t now = clock.now_ns();
    // Real time: the plant advances by the time that really passed.
    const double dt_s = std::min(0.05, 1e-9 * static_cast<double>(now - last_ns));
    last_ns = now;
    rig.step(now, dt_s > 0.0 ? dt_s : 1.0 / opt.rate_hz);
    ++res.steps;
    if (log != nullptr) {  // every rig step; buffered stdio
      const PlantTruth t = rig.truth();
      std::fprintf(log, "%.9f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d,%.9g,%.9g,%.9g,%.9g\n", 1e-9 * static_cast<double>(now),
                   t.p_WG_m.x(), t.p_WG_m.y(), t.p_WG_m.z(), t.v_WG_mps.x(), t.v_WG_mps.y(), t.v_WG_mps.z(),
                   rig.held() ? 1 : 0, t.tension_N(0), t.tension_N(1), t.tension_N(2), t.tension_N(3));
    }
    deadline += dt_ns;
    if (clock.now_ns() > deadline + 100 * dt_ns) deadline = clock.now_ns() + dt_ns;  // far behind: re-phase
  }
  if (log != nullptr) std::fclose(log);
  res.counters = rig.counters();
  res.plant_steps = rig.counters().plant_steps;
  for (std::size_t i = 0; i < kNumCables; ++i) {
    const AxisCounters& a = rig.axis(i).counters;
    res.axes.frames_accepted += a.frames_accepted;
    res.axes.set_input_torque += a.set_input_torque;
    res.axes.set_input_vel += a.set_input_vel;
    res.axes.set_input_pos += a.set_input_pos;
    res.axes.set_controller_mode += a.set_controller_mode;
  }
  return res;
}

}  // namespace cdpr
