// The soak (docs/safety.md, "Soak"): one hour of simulated time of the real
// firmware against the simulated rig over VirtualBus on the virtual clock
// (faster than real time): pick-and-place cycles to random points with a
// payload picked up and put down in every cycle, random force disturbances,
// slow rope creep on every cable, and at the end of the hour a rope slipping
// on one drum. Asserts: no fault at all during the hour (creep included),
// the slip detected from the forward-kinematics residual within a stated
// time, the grab never on the floor, the log complete, and resident memory
// sampled every simulated minute flat. Prints the figures for the table.
#include <fcntl.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>
#include <vector>

#include "app/sim_run.hpp"
#include "control/trajectory.hpp"
#include "control/trajectory_verify.hpp"
#include "loader/config.hpp"
#include "rig_configs.hpp"

namespace cdpr {
namespace {

constexpr double kHour_s = 3600.0;
constexpr double kCycle_s = 25.0;             // one pick-and-place cycle
constexpr double kPickAt_s = 6.5;             // in the cycle: mid-dwell at the pick point
constexpr double kPayloadHold_s = 9;          // put down mid-dwell at the drop point
constexpr double kPayload_kg = 0.5;           // half the grab's own mass
constexpr double kSlipAt_s = kHour_s + 20.0;  // trajectory time of the slip: after the hour
constexpr double kSlip_m = 0.03;
constexpr int kSlipAxis = 1;
// Creep per cable over the hour: 0.3 .. 1 mm (synthetic rope under a few N).
const Vec4 kCreepPerHour_m(0.8e-3, 0.5e-3, 1.0e-3, 0.3e-3);

// Resident set size now, bytes (/proc/self/statm, read without allocating).
long rss_bytes() {
  const int fd = ::open("/proc/self/statm", O_RDONLY);
  if (fd < 0) return -1;
  char buf[128] = {};
  const ssize_t n = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  if (n <= 0) return -1;
  long size_pages = 0, resident_pages = 0;
  if (std::sscanf(buf, "%ld %ld", &size_pages, &resident_pages) != 2) return -1;
  return resident_pages * ::sysconf(_SC_PAGESIZE);
}

// Pick-and-place: home -> pick (5 s move, 3 s dwell) -> drop (6 s move, 3 s
// dwell) -> home (5 s move, 3 s dwell); points drawn from a seeded stream
// inside the workspace's lower half, away from its walls.
struct SoakTrajectory {
  std::vector<std::shared_ptr<const Trajectory>> storage;
  std::unique_ptr<PiecewiseTrajectory> path;
};

SoakTrajectory make_soak_trajectory(const Vec3& home_m, double duration_s, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(-2.5, 2.5), uy(-1.2, 1.2), uz(0.3, 0.9);
  SoakTrajectory t;
  std::vector<PiecewiseTrajectory::Segment> segs;
  auto move = [&](double t0_s, double move_s, const Vec3& from, const Vec3& to) {
    TrajectorySample a, b;
    a.p_WD_m = from;
    b.p_WD_m = to;
    auto q = std::make_shared<QuinticTrajectory>(t0_s, move_s, a, b);
    segs.push_back({t0_s, q.get()});
    t.storage.push_back(std::move(q));
  };
  for (double c0 = 0.0; c0 < duration_s; c0 += kCycle_s) {
    const Vec3 pick(ux(rng), uy(rng), uz(rng));
    const Vec3 drop(ux(rng), uy(rng), uz(rng));
    move(c0, 5.0, home_m, pick);
    move(c0 + 8.0, 6.0, pick, drop);
    move(c0 + 17.0, 5.0, drop, home_m);
  }
  t.path = std::make_unique<PiecewiseTrajectory>(std::move(segs));
  return t;
}

struct SoakStats {
  double slip_rig_s = 0.0;  // rig time of the slip (set before the run)
  std::uint64_t rows = 0;
  bool k_contiguous = true;
  long faults_before_slip = 0;
  double first_fault_fw_s = -1.0;
  double max_error_m = 0.0;  // |true - reference| while TRACKING, before the slip
  double max_error_t_s = 0.0;
  double max_error_first10_m = 0.0, max_error_last10_m = 0.0;
  double fk_residual_max_before_slip_m = 0.0;
  double min_z_airborne_m = 1e9;
  bool lifted = false;
  std::vector<long> rss;  // every simulated minute (reserved before the run)
};
SoakStats g_stats;

bool soak_sink(void*, const SimLogRow& r) {
  SoakStats& s = g_stats;
  if (r.fw.k != s.rows) s.k_contiguous = false;
  ++s.rows;
  const bool before_slip = r.fw.fw_t_s < s.slip_rig_s;
  if (r.fw.fault != 0) {
    if (s.first_fault_fw_s < 0.0) s.first_fault_fw_s = r.fw.fw_t_s;
    if (before_slip) ++s.faults_before_slip;
  }
  if (!r.truth.held) s.lifted = true;
  if (s.lifted && before_slip) s.min_z_airborne_m = std::min(s.min_z_airborne_m, r.truth.p_WG_m[2]);
  if (static_cast<FirmwareState>(r.fw.state) == FirmwareState::kTracking && before_slip) {
    const double e = std::hypot(r.truth.p_WG_m[0] - r.fw.p_WD_m[0], r.truth.p_WG_m[1] - r.fw.p_WD_m[1],
                                r.truth.p_WG_m[2] - r.fw.p_WD_m[2]);
    if (e > s.max_error_m) {
      s.max_error_m = e;
      s.max_error_t_s = r.fw.t_s;
    }
    if (r.fw.t_s < 600.0) s.max_error_first10_m = std::max(s.max_error_first10_m, e);
    if (r.fw.t_s >= kHour_s - 600.0) s.max_error_last10_m = std::max(s.max_error_last10_m, e);
    s.fk_residual_max_before_slip_m = std::max(s.fk_residual_max_before_slip_m, r.fw.fk_residual_m);
  }
  if (r.fw.k % 60000 == 0 && s.rss.size() < s.rss.capacity()) s.rss.push_back(rss_bytes());
  return true;
}

TEST(Soak, AnHourOfPickAndPlaceWithPayloadsDisturbancesAndCreepRunsFaultFreeAndTheSlipIsCaughtByTheFkResidual) {
  const RigConfig cfg =
      testing::rig_with_tuned_gains("paper", /*brakes=*/true);  // a rig that runs for hours has brakes

  const double duration_s = kHour_s + 60.0;
  SoakTrajectory traj = make_soak_trajectory(cfg.model.p_WHome, duration_s, 20261213);
  const TrajectoryVerdict verdict = verify_trajectory(cfg.model, *traj.path, duration_s, 1e-3);
  ASSERT_TRUE(verdict.ok) << verdict.message;

  // Trajectory time = firmware time - boot_to_tracking: a probe run finds
  // the (deterministic) start of TRACKING, so the payload lands mid-dwell.
  Scenario sc;
  sc.name = "soak";
  sc.p_WG_start_m = cfg.model.p_WHome;
  sc.trajectory = traj.path.get();
  sc.duration_s = duration_s;
  FirmwareSimOptions probe;
  probe.plant = PlantKind::kWinch;
  probe.firmware.tracking_duration_s = 0.5;
  probe.keep_log = false;
  const double boot_s = run_firmware_sim(cfg, sc, probe).boot_to_tracking_s;
  ASSERT_GT(boot_s, 0.0);

  DisturbanceParams& d = sc.disturbance;
  d = DisturbanceParams::paper();  // 0.25 sin(t) N per axis
  d.noise_std_N = 0.2;             // and seeded noise, a new value every 50 ms
  d.noise_hold_s = 0.05;
  d.noise_seed = 7;
  d.added_mass_kg = kPayload_kg;
  d.pickup_time_s = boot_s + kPickAt_s;
  d.payload_hold_s = kPayloadHold_s;
  d.payload_period_s = kCycle_s;

  FirmwareSimOptions opt;
  opt.plant = PlantKind::kWinch;
  opt.firmware.tracking_duration_s = duration_s;
  opt.faults.creep_rate_mps = kCreepPerHour_m / kHour_s;
  opt.faults.slip_axis = kSlipAxis;
  opt.faults.slip_at_s = boot_s + kSlipAt_s;
  opt.faults.slip_m = kSlip_m;
  opt.keep_log = false;
  opt.log_sink = &soak_sink;
  opt.max_run_s = duration_s + 120.0;
  opt.after_end_s = 1.0;
  g_stats = SoakStats{};
  g_stats.slip_rig_s = opt.faults.slip_at_s;
  g_stats.rss.reserve(static_cast<std::size_t>(opt.max_run_s / 60.0) + 8);

  const FirmwareSimResult r = run_firmware_sim(cfg, sc, opt);
  const SoakStats& s = g_stats;

  const double detect_s = s.first_fault_fw_s - opt.faults.slip_at_s;
  const long rss_ref = s.rss.size() > 5 ? s.rss[5] : -1;  // after five simulated minutes
  long rss_max = 0;
  for (std::size_t i = 5; i < s.rss.size(); ++i) rss_max = std::max(rss_max, s.rss[i]);
  std::printf("soak: %.0f s simulated (%llu periods, %zu RSS samples), %d payload cycles, boot %.3f s\n",
              r.counters.steps / 1000.0, static_cast<unsigned long long>(s.rows), s.rss.size(),
              static_cast<int>(kHour_s / kCycle_s), boot_s);
  std::printf("soak: faults before the slip %ld; max |error| %.2f mm at %.3f s (first 10 min %.2f, last 10 min %.2f)\n",
              s.faults_before_slip, 1e3 * s.max_error_m, s.max_error_t_s, 1e3 * s.max_error_first10_m,
              1e3 * s.max_error_last10_m);
  std::printf("soak: max FK residual before the slip %.3f mm (threshold %.1f mm); min height %.3f m\n",
              1e3 * s.fk_residual_max_before_slip_m, 1e3 * cfg.safety.fk_residual_max_m, s.min_z_airborne_m);
  std::printf("soak: slip of %.0f mm on drive %d detected as %s (drive %d) after %.3f s, reaction %s, final %s\n",
              1e3 * kSlip_m, kSlipAxis, std::string(firmware_fault_name(r.fault)).c_str(), r.fault_drive, detect_s,
              std::string(fault_reaction_name(r.reaction)).c_str(),
              std::string(firmware_state_name(r.final_state)).c_str());
  std::printf("soak: RSS at 5 min %.2f MiB, max after %.2f MiB, last %.2f MiB\n", rss_ref / 1048576.0,
              rss_max / 1048576.0, s.rss.empty() ? 0.0 : s.rss.back() / 1048576.0);

  // The hour itself: no fault at all, close tracking, never low.
  EXPECT_EQ(s.faults_before_slip, 0);
  EXPECT_LT(s.max_error_m, 0.02);
  EXPECT_LT(s.fk_residual_max_before_slip_m, 0.5 * cfg.safety.fk_residual_max_m);
  EXPECT_GT(s.min_z_airborne_m, 0.2);
  // The slip: caught by the FK residual within its filter time plus 150 ms
  // (the residual builds up as the torque-controlled drum winds the slip in).
  EXPECT_EQ(r.fault, FirmwareFault::kFkResidual);
  EXPECT_GE(detect_s, 0.0);
  EXPECT_LE(detect_s, cfg.safety.fk_residual_s + 0.15);
  EXPECT_EQ(r.reaction, FaultReaction::kDisarmOnBrakes);
  EXPECT_FALSE(r.floor_hit);
  // Nothing lost.
  EXPECT_TRUE(s.k_contiguous);
  EXPECT_EQ(s.rows, r.counters.steps);
  EXPECT_EQ(r.log_rows_dropped, 0u);
  // Memory: flat after start-up (every buffer is sized before the loop).
  ASSERT_GE(s.rss.size(), 60u);
  ASSERT_GT(rss_ref, 0);
  EXPECT_LE(rss_max - rss_ref, 256 * 1024) << "resident memory grew during the soak";
}

}  // namespace
}  // namespace cdpr
