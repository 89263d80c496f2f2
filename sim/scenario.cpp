#include "sim/scenario.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace cdpr {

const Trajectory* make_paper_smooth_trajectory(const Vec3& home_m, double move_s,
                                               std::vector<std::shared_ptr<const Trajectory>>& storage) {
  // The paper's sinusoid, shifted so that its own time 1 s (x=3, y=2, z=1.5,
  // v = 0) falls at t = move_s.
  auto sinus = std::make_shared<SinusoidTrajectory>(SinusoidTrajectory::paper(1.0 - move_s));
  TrajectorySample start;
  start.p_WD_m = home_m;
  const TrajectorySample end = sinus->sample(move_s);
  auto move = std::make_shared<QuinticTrajectory>(0.0, move_s, start, end);
  auto whole = std::make_shared<PiecewiseTrajectory>(
      std::vector<PiecewiseTrajectory::Segment>{{0.0, move.get()}, {move_s, sinus.get()}});
  storage.push_back(sinus);
  storage.push_back(move);
  storage.push_back(whole);
  return whole.get();
}

Scenario waypoint_scenario(std::shared_ptr<const WaypointTrajectory> wp) {
  if (wp == nullptr || wp->waypoints().empty()) throw std::invalid_argument("waypoint scenario: no waypoints");
  Scenario sc;
  sc.name = "csv";
  sc.p_WG_start_m = wp->waypoints().front().p_WD_m;
  sc.duration_s = wp->end_time_s() + 2.0;
  sc.settle_s = 0.0;
  sc.trajectory = wp.get();
  sc.storage.push_back(std::move(wp));
  return sc;
}

namespace {

void paper_scenario(Scenario& sc, const RigModel& /*model*/) {
  // The paper's Section 4 exactly: grab at rest at the origin, reference
  // starting at (1,1,1) m moving at (pi, pi/2, pi/4) m/s, d = 0.25 sin t.
  auto s = std::make_shared<SinusoidTrajectory>(SinusoidTrajectory::paper());
  sc.p_WG_start_m = Vec3::Zero();
  sc.disturbance = DisturbanceParams::paper();
  sc.trajectory = s.get();
  sc.storage.push_back(s);
}

void paper_smooth_scenario(Scenario& sc, const RigModel& model) {
  // Rig-safe variant: start at rest at home, quintic into the sinusoid.
  sc.p_WG_start_m = model.p_WHome;
  sc.disturbance = DisturbanceParams::paper();
  sc.trajectory = make_paper_smooth_trajectory(model.p_WHome, 3.0, sc.storage);
}

void payload_scenario(Scenario& sc, const RigModel& model) {
  // The grab's real job: paper-smooth, picking up a load of half its own
  // mass at t = 8 s that the model does not know about (a mass step, a
  // non-zero-mean disturbance).
  paper_smooth_scenario(sc, model);
  sc.disturbance.added_mass_kg = 0.5 * model.mass_kg;
  sc.disturbance.pickup_time_s = 8.0;
}

void hold_scenario(Scenario& sc, const RigModel& model) {
  // Pretension and hold home: what commissioning runs first.
  TrajectorySample at_home;  // zero velocity and acceleration
  at_home.p_WD_m = model.p_WHome;
  auto q = std::make_shared<QuinticTrajectory>(0.0, 1.0, at_home, at_home);
  sc.p_WG_start_m = model.p_WHome;
  sc.duration_s = 10.0;
  sc.settle_s = 1.0;
  sc.trajectory = q.get();
  sc.storage.push_back(q);
}

void tune_lissajous_scenario(Scenario& sc, const RigModel& model) {
  // Tuning only (never reported): a different Lissajous figure with a
  // different disturbance, so gains are not fitted to the reported runs.
  TrajectorySample start;
  start.p_WD_m = model.p_WHome;
  auto sinus = std::make_shared<SinusoidTrajectory>(Vec3(0.0, 0.0, 1.5), Vec3(1.5, 0.8, 0.4), Vec3(1.1, 1.7, 0.9),
                                                    Vec3(0.0, 0.3, -0.6), 0.0);
  auto move = std::make_shared<QuinticTrajectory>(0.0, 2.0, start, sinus->sample(2.0));
  auto whole = std::make_shared<PiecewiseTrajectory>(
      std::vector<PiecewiseTrajectory::Segment>{{0.0, move.get()}, {2.0, sinus.get()}});
  sc.storage = {sinus, move, whole};
  sc.trajectory = whole.get();
  sc.p_WG_start_m = model.p_WHome;
  sc.duration_s = 12.0;
  sc.settle_s = 3.0;
  sc.disturbance.sinus_amplitude_N = Vec3(0.3, 0.2, 0.35);
  sc.disturbance.sinus_omega_rad_s = 1.7;
  sc.disturbance.sinus_phase_rad = 0.4;
  sc.disturbance.constant_N = Vec3(0.1, -0.1, -0.2);
  sc.disturbance.noise_std_N = 0.05;
  sc.disturbance.noise_hold_s = 0.01;
  sc.disturbance.noise_seed = 7;
}

void tune_recovery_scenario(Scenario& sc, const RigModel& /*model*/) {
  // Tuning only: like the paper's start (at rest, far from a moving
  // reference, saturating the cables) but another place, path and disturbance.
  auto sinus = std::make_shared<SinusoidTrajectory>(Vec3(0.5, 0.0, 1.6), Vec3(1.5, 0.8, 0.4), Vec3(1.2, 1.9, 0.8),
                                                    Vec3(0.0, 1.0, 0.5), 0.0);
  sc.storage = {sinus};
  sc.trajectory = sinus.get();
  sc.p_WG_start_m = Vec3(-1.0, -0.8, 0.4);
  sc.duration_s = 12.0;
  sc.settle_s = 5.0;
  sc.disturbance.sinus_amplitude_N = Vec3(0.3, -0.25, 0.2);
  sc.disturbance.sinus_omega_rad_s = 0.7;
  sc.disturbance.constant_N = Vec3(-0.1, 0.05, 0.1);
}

void tune_steps_scenario(Scenario& sc, const RigModel& model) {
  // Tuning only: rest-to-rest moves between three points, a payload step.
  TrajectorySample a, b, c;
  a.p_WD_m = model.p_WHome;
  b.p_WD_m = model.p_WHome + Vec3(1.5, 0.8, 0.5);
  c.p_WD_m = model.p_WHome + Vec3(-1.2, -0.6, 0.8);
  auto m1 = std::make_shared<QuinticTrajectory>(0.0, 2.0, a, b);
  auto m2 = std::make_shared<QuinticTrajectory>(4.0, 2.5, b, c);
  auto m3 = std::make_shared<QuinticTrajectory>(8.0, 2.0, c, a);
  auto whole = std::make_shared<PiecewiseTrajectory>(
      std::vector<PiecewiseTrajectory::Segment>{{0.0, m1.get()}, {4.0, m2.get()}, {8.0, m3.get()}});
  sc.storage = {m1, m2, m3, whole};
  sc.trajectory = whole.get();
  sc.p_WG_start_m = model.p_WHome;
  sc.duration_s = 12.0;
  sc.settle_s = 0.0;
  sc.disturbance.added_mass_kg = 0.3 * model.mass_kg;
  sc.disturbance.pickup_time_s = 5.0;
  sc.disturbance.noise_std_N = 0.05;
  sc.disturbance.noise_hold_s = 0.01;
  sc.disturbance.noise_seed = 11;
}

// The workspace box and the limits of `model`, for the tune-box-* scenarios:
// every rig gets moves of the same shape scaled to its own box and limits.
struct Box {
  Vec3 centre_m, half_m;
  double speed_mps, accel_mps2;
};

Box box_of(const RigModel& model) {
  // The acceleration is capped at 0.3 g: four hanging cables cannot pull the
  // grab down faster than gravity, and a rig whose limit is set higher (the
  // paper's, 50 m/s^2) would otherwise get an infeasible reference.
  return Box{0.5 * (model.workspace_min_m + model.workspace_max_m),
             0.5 * (model.workspace_max_m - model.workspace_min_m), model.max_speed_mps,
             std::min(model.max_accel_mps2, 0.3 * model.gravity_mps2)};
}

// Rest-to-rest quintic from a to b no faster than `fraction` of the limits
// (a quintic peaks at 1.875 D / T in speed and 5.774 D / T^2 in acceleration).
double quintic_duration_s(const Vec3& a, const Vec3& b, const Box& box, double fraction) {
  const double d = (b - a).norm();
  return std::max({1.875 * d / (fraction * box.speed_mps), std::sqrt(5.774 * d / (fraction * box.accel_mps2)), 0.5});
}

void tune_box_lissajous_scenario(Scenario& sc, const RigModel& model) {
  // Tuning only, any rig: a Lissajous figure round the centre of the lower
  // half of the workspace box, 40 % of the half-extent in x and y, 25 % in z,
  // each axis at half its speed and acceleration limit, after a quintic from
  // home; a disturbance scaled by the mass (0.15 g-fraction sinusoid, noise).
  const Box box = box_of(model);
  const Vec3 centre(box.centre_m.x(), box.centre_m.y(), box.centre_m.z() - 0.2 * box.half_m.z());
  const Vec3 amp(0.4 * box.half_m.x(), 0.4 * box.half_m.y(), 0.25 * box.half_m.z());
  const Vec3 ratio(1.0, 0.8, 0.65);
  Vec3 omega;
  for (int i = 0; i < 3; ++i)
    omega(i) = ratio(i) * std::min(0.5 * box.speed_mps / amp(i), std::sqrt(0.5 * box.accel_mps2 / amp(i)));
  auto sinus = std::make_shared<SinusoidTrajectory>(centre, amp, omega, Vec3(0.0, 0.3, -0.6), 0.0);
  TrajectorySample start;
  start.p_WD_m = model.p_WHome;
  const double move_s = 2.0 * quintic_duration_s(model.p_WHome, sinus->sample(3.0).p_WD_m, box, 0.5);
  auto move = std::make_shared<QuinticTrajectory>(0.0, move_s, start, sinus->sample(move_s));
  auto whole = std::make_shared<PiecewiseTrajectory>(
      std::vector<PiecewiseTrajectory::Segment>{{0.0, move.get()}, {move_s, sinus.get()}});
  sc.storage = {sinus, move, whole};
  sc.trajectory = whole.get();
  sc.p_WG_start_m = model.p_WHome;
  sc.duration_s = move_s + 10.0;
  sc.settle_s = 2.0;
  const double weight_N = model.mass_kg * model.gravity_mps2;
  sc.disturbance.sinus_amplitude_N = weight_N * Vec3(0.03, 0.02, 0.035);
  sc.disturbance.sinus_omega_rad_s = 1.7;
  sc.disturbance.sinus_phase_rad = 0.4;
  sc.disturbance.constant_N = weight_N * Vec3(0.01, -0.01, -0.02);
  sc.disturbance.noise_std_N = 0.005 * weight_N;
  sc.disturbance.noise_hold_s = 0.01;
  sc.disturbance.noise_seed = 17;
}

void tune_box_steps_scenario(Scenario& sc, const RigModel& model) {
  // Tuning only, any rig: rest-to-rest moves at 90 % of the limits from home
  // to a top corner (94 % of the half-extent), along the top front edge
  // (short cables: the stiffest drum-on-cable modes), down to a low back
  // corner, home; a payload of 30 % of the mass picked up on the way.
  const Box box = box_of(model);
  const Vec3 h = 0.94 * box.half_m;
  const std::array<Vec3, 5> points{model.p_WHome, box.centre_m + Vec3(-h.x(), -h.y(), h.z()),
                                   box.centre_m + Vec3(h.x(), -h.y(), h.z()),
                                   box.centre_m + Vec3(h.x(), h.y(), -0.85 * h.z()), model.p_WHome};
  constexpr double kDwell_s = 1.5;
  std::vector<PiecewiseTrajectory::Segment> segments;
  double t_s = 0.0;
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    TrajectorySample from, to;
    from.p_WD_m = points[i];
    to.p_WD_m = points[i + 1];
    const double move_s = quintic_duration_s(points[i], points[i + 1], box, 0.9);
    auto q = std::make_shared<QuinticTrajectory>(t_s, move_s, from, to);
    segments.push_back({t_s, q.get()});
    sc.storage.push_back(q);
    if (i == 1) sc.disturbance.pickup_time_s = t_s + move_s + 0.5 * kDwell_s;
    t_s += move_s + kDwell_s;
  }
  auto whole = std::make_shared<PiecewiseTrajectory>(std::move(segments));
  sc.storage.push_back(whole);
  sc.trajectory = whole.get();
  sc.p_WG_start_m = model.p_WHome;
  sc.duration_s = t_s;
  sc.settle_s = 0.5;
  sc.disturbance.added_mass_kg = 0.3 * model.mass_kg;
  sc.disturbance.noise_std_N = 0.005 * model.mass_kg * model.gravity_mps2;
  sc.disturbance.noise_hold_s = 0.01;
  sc.disturbance.noise_seed = 23;
}

struct NamedScenario {
  const char* name;
  void (*make)(Scenario&, const RigModel&);
};

// Every scenario by name, in the order scenario_names() lists them.
constexpr NamedScenario kScenarios[] = {
    {"paper", &paper_scenario},
    {"paper-smooth", &paper_smooth_scenario},
    {"payload", &payload_scenario},
    {"hold", &hold_scenario},
    {"tune-lissajous", &tune_lissajous_scenario},
    {"tune-steps", &tune_steps_scenario},
    {"tune-recovery", &tune_recovery_scenario},
    {"tune-box-lissajous", &tune_box_lissajous_scenario},
    {"tune-box-steps", &tune_box_steps_scenario},
};

}  // namespace

std::vector<std::string> scenario_names() {
  std::vector<std::string> names;
  for (const NamedScenario& s : kScenarios) names.emplace_back(s.name);
  return names;
}

Scenario make_scenario(const std::string& name, const RigModel& model) {
  Scenario sc;
  sc.name = name;
  for (const NamedScenario& s : kScenarios) {
    if (name == s.name) {
      s.make(sc, model);
      return sc;
    }
  }
  std::string known;
  for (const auto& n : scenario_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown scenario '" + name + "' (known: " + known + ")");
}

}  // namespace cdpr
