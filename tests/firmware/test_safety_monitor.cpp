// The safety monitor's rules one by one (firmware/safety_monitor.hpp): each
// raises its fault in the period its threshold or timer is crossed and not
// the period before, names the drive or bus, and starts again once the
// condition clears. Plain inputs, no bus and no state machine.
#include "firmware/safety_monitor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <vector>

#include "hal/odrive_can.hpp"
#include "loader/config.hpp"

namespace cdpr {
namespace {

constexpr double kPeriod_s = 1e-3;
constexpr std::int64_t kPeriod_ns = 1'000'000;

FirmwareConfig paper_config() {
  return load_rig_config(std::filesystem::path(CDPR_SOURCE_DIR) / "config/paper.yaml").firmware();
}

std::int64_t ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

// Periods until a timer counting kPeriod_s a period first reaches limit_s
// (>=) or passes it (>): the count the rules' own accumulation gives.
int periods_to_reach(double limit_s, bool strictly_above) {
  double t = 0.0;
  int n = 0;
  while (strictly_above ? !(t > limit_s) : !(t >= limit_s)) {
    t += kPeriod_s;
    ++n;
  }
  return n;
}

struct Monitor {
  FirmwareConfig config = paper_config();
  SafetyMonitor monitor{config, kPeriod_s, 2e-3, 2};
};

// ---------------------------------------------------------------- overruns

TEST(SafetyMonitor, OverrunsAreAFaultOnTheNthConsecutiveLatePeriodAndACleanPeriodStartsAgain) {
  Monitor m;
  const int n = m.config.safety.overrun_periods;
  for (int i = 1; i < n; ++i) EXPECT_FALSE(m.monitor.check_overruns(true)) << i;
  EXPECT_FALSE(m.monitor.check_overruns(false));
  for (int i = 1; i < n; ++i) EXPECT_FALSE(m.monitor.check_overruns(true)) << i;
  const FaultVerdict v = m.monitor.check_overruns(true);
  EXPECT_EQ(v.fault, FirmwareFault::kOverruns);
  EXPECT_EQ(v.drive, -1);
}

// ------------------------------------------------------------------ buses

std::vector<BusReading> healthy_buses() { return {BusReading{}, BusReading{}}; }

TEST(SafetyMonitor, BusOffIsAFaultNamingTheBusOnceItOutlastsTheEncoderBridge) {
  Monitor m;
  const std::int64_t bridge_ns = ns((m.config.safety.encoder_bridge_cycles + 1) * kPeriod_s);
  std::vector<BusReading> buses = healthy_buses();
  buses[1].state = BusState::kBusOff;
  const std::int64_t t0 = 5 * kPeriod_ns;
  for (std::int64_t t = t0; t < t0 + bridge_ns; t += kPeriod_ns) EXPECT_FALSE(m.monitor.check_buses(buses, t)) << t;
  EXPECT_TRUE(m.monitor.any_bus_off());
  const FaultVerdict v = m.monitor.check_buses(buses, t0 + bridge_ns);
  EXPECT_EQ(v.fault, FirmwareFault::kBusOff);
  EXPECT_EQ(v.detail, 1u);
}

TEST(SafetyMonitor, ABusOffShorterThanTheBridgeIsRiddenThroughAndItsTimerStartsAgain) {
  Monitor m;
  const std::int64_t bridge_ns = ns((m.config.safety.encoder_bridge_cycles + 1) * kPeriod_s);
  std::vector<BusReading> buses = healthy_buses();
  std::int64_t t = kPeriod_ns;
  buses[0].state = BusState::kBusOff;
  for (const std::int64_t end = t + bridge_ns; t < end; t += kPeriod_ns) EXPECT_FALSE(m.monitor.check_buses(buses, t));
  buses[0].state = BusState::kErrorActive;
  EXPECT_FALSE(m.monitor.check_buses(buses, t));
  EXPECT_FALSE(m.monitor.any_bus_off());
  t += kPeriod_ns;
  buses[0].state = BusState::kBusOff;
  for (const std::int64_t end = t + bridge_ns; t < end; t += kPeriod_ns) EXPECT_FALSE(m.monitor.check_buses(buses, t));
  EXPECT_EQ(m.monitor.check_buses(buses, t).fault, FirmwareFault::kBusOff);
}

TEST(SafetyMonitor, ErrorPassiveIsABusErrorsFaultNamingTheBusAfterItsTime) {
  Monitor m;
  const std::int64_t limit_ns = ns(m.config.safety.error_passive_max_s);
  std::vector<BusReading> buses = healthy_buses();
  buses[1].state = BusState::kErrorPassive;
  const std::int64_t t0 = kPeriod_ns;
  EXPECT_FALSE(m.monitor.check_buses(buses, t0));
  EXPECT_FALSE(m.monitor.check_buses(buses, t0 + limit_ns - kPeriod_ns));
  const FaultVerdict v = m.monitor.check_buses(buses, t0 + limit_ns);
  EXPECT_EQ(v.fault, FirmwareFault::kBusErrors);
  EXPECT_EQ(v.detail, 1u);
}

TEST(SafetyMonitor, ReceiveOverflowCountsFromTheFirstCheckAndIsAFaultAboveItsMaximum) {
  Monitor m;
  const std::uint64_t max = m.config.safety.rx_overflow_max;
  std::vector<BusReading> buses = healthy_buses();
  buses[0].rx_overflow = 100;  // lost before the firmware started: not counted
  EXPECT_FALSE(m.monitor.check_buses(buses, kPeriod_ns));
  buses[0].rx_overflow = 100 + max / 2;
  buses[1].rx_overflow = max - max / 2;  // summed over the buses: exactly the maximum
  EXPECT_FALSE(m.monitor.check_buses(buses, 2 * kPeriod_ns));
  buses[1].rx_overflow += 1;
  const FaultVerdict v = m.monitor.check_buses(buses, 3 * kPeriod_ns);
  EXPECT_EQ(v.fault, FirmwareFault::kBusErrors);
  EXPECT_EQ(v.detail, 0u);
}

TEST(SafetyMonitor, AConfigBusSharingAnotherOnesCanBusIsNotCheckedTwice) {
  Monitor m;
  std::vector<BusReading> buses = healthy_buses();
  buses[1] = BusReading{false, BusState::kBusOff, 1000};  // not read: its values mean nothing
  for (std::int64_t t = kPeriod_ns; t < ns(1.0); t += kPeriod_ns) ASSERT_FALSE(m.monitor.check_buses(buses, t)) << t;
  EXPECT_FALSE(m.monitor.any_bus_off());
}

TEST(SafetyMonitor, SendFailuresInConsecutivePeriodsAreAFaultExceptWhileABusIsOff) {
  Monitor m;
  const int n = m.config.safety.send_failure_periods;
  for (int i = 1; i < n; ++i) EXPECT_FALSE(m.monitor.check_send_failures(true));
  EXPECT_FALSE(m.monitor.check_send_failures(false));  // a clean period: the run starts again
  for (int i = 1; i < n; ++i) EXPECT_FALSE(m.monitor.check_send_failures(true));
  EXPECT_EQ(m.monitor.check_send_failures(true).fault, FirmwareFault::kBusErrors);

  Monitor off;
  std::vector<BusReading> buses = healthy_buses();
  buses[0].state = BusState::kBusOff;
  EXPECT_FALSE(off.monitor.check_buses(buses, kPeriod_ns));
  for (int i = 0; i < 3 * n; ++i) EXPECT_FALSE(off.monitor.check_send_failures(true)) << i;
}

// ----------------------------------------------------------------- drives

struct Drives {
  std::array<WinchDrive, kNumCables> d{WinchDrive(0, 0), WinchDrive(1, 0), WinchDrive(2, 1), WinchDrive(3, 1)};
  void heartbeat(int i, std::int64_t t, odrive::AxisState state = odrive::AxisState::kClosedLoopControl,
                 std::uint32_t error = 0) {
    WinchDrive& w = d[static_cast<std::size_t>(i)];
    (void)w.handle(w.bus(), odrive::decode_any(odrive::encode(w.node_id(), odrive::Heartbeat{error, state})), t);
  }
  void encoder(int i, std::int64_t t) {
    WinchDrive& w = d[static_cast<std::size_t>(i)];
    (void)w.handle(w.bus(), odrive::decode_any(odrive::encode(w.node_id(), odrive::EncoderEstimates{1.0f, 0.0f})), t);
  }
  void all(std::int64_t t) {
    for (int i = 0; i < kNumCables; ++i) {
      heartbeat(i, t);
      encoder(i, t);
    }
  }
};

TEST(SafetyMonitor, ADriveWhoseHeartbeatIsOlderThanTheTimeoutIsLostByName) {
  Monitor m;
  Drives d;
  d.all(0);
  const std::int64_t timeout_ns = ns(m.config.can.heartbeat_timeout_s);
  for (int i = 0; i < kNumCables; ++i)
    if (i != 2) d.heartbeat(i, timeout_ns);
  EXPECT_FALSE(m.monitor.check_drives(d.d, false, timeout_ns));  // exactly the timeout: still alive
  const FaultVerdict v = m.monitor.check_drives(d.d, false, timeout_ns + 1);
  EXPECT_EQ(v.fault, FirmwareFault::kDriveLost);
  EXPECT_EQ(v.drive, 2);
}

TEST(SafetyMonitor, AxisErrorsAndAnAxisOutOfClosedLoopAreFaultsOnlyOnceArmed) {
  Monitor m;
  Drives d;
  d.all(0);
  d.heartbeat(1, 0, odrive::AxisState::kClosedLoopControl, 0x20);
  EXPECT_FALSE(m.monitor.check_drives(d.d, false, kPeriod_ns));  // arming clears errors
  FaultVerdict v = m.monitor.check_drives(d.d, true, kPeriod_ns);
  EXPECT_EQ(v.fault, FirmwareFault::kDriveError);
  EXPECT_EQ(v.drive, 1);
  EXPECT_EQ(v.detail, 0x20u);

  d.heartbeat(1, 0);
  d.heartbeat(3, 0, odrive::AxisState::kIdle);
  EXPECT_FALSE(m.monitor.check_drives(d.d, false, kPeriod_ns));
  v = m.monitor.check_drives(d.d, true, kPeriod_ns);
  EXPECT_EQ(v.fault, FirmwareFault::kDriveLeftClosedLoop);
  EXPECT_EQ(v.drive, 3);
  EXPECT_EQ(v.detail, static_cast<std::uint32_t>(odrive::AxisState::kIdle));
  d.heartbeat(3, 0);
  EXPECT_FALSE(m.monitor.check_drives(d.d, true, kPeriod_ns));
}

TEST(SafetyMonitor, AnEncoderEstimateOlderThanTheBridgeIsStaleByName) {
  Monitor m;
  Drives d;
  d.all(0);
  const std::int64_t bridge_ns = ns((m.config.safety.encoder_bridge_cycles + 1) * kPeriod_s);
  for (int i = 0; i < kNumCables; ++i) {
    d.heartbeat(i, bridge_ns);
    if (i != 0) d.encoder(i, bridge_ns);
  }
  EXPECT_FALSE(m.monitor.check_drives(d.d, true, bridge_ns));  // bridged up to its last period
  const FaultVerdict v = m.monitor.check_drives(d.d, true, bridge_ns + 1);
  EXPECT_EQ(v.fault, FirmwareFault::kEncoderStale);
  EXPECT_EQ(v.drive, 0);
  EXPECT_FALSE(m.monitor.check_drives(d.d, false, bridge_ns + 1));  // before arming: not checked
}

// ---------------------------------------------------------------- control

// A period of a grab hanging still inside the workspace, every rule quiet.
CycleTelemetry quiet(const FirmwareConfig& c) {
  CycleTelemetry tm;
  tm.p_WG_est_m = c.model.p_WHome;
  tm.tension_cmd_N = Vec4::Constant(c.model.tension_min_N + 5.0);
  return tm;
}

struct ControlMonitor : Monitor {
  FaultVerdict control(const CycleTelemetry& tm, MotionRules rules = MotionRules::kTracking, bool bridged = false) {
    return monitor.check_control(tm, Fault::kNone, bridged, rules);
  }
  // `periods` periods of tm that raise nothing.
  [[nodiscard]] bool silent_for(int periods, const CycleTelemetry& tm, MotionRules rules = MotionRules::kTracking,
                                bool bridged = false) {
    for (int i = 0; i < periods; ++i)
      if (control(tm, rules, bridged)) return false;
    return true;
  }
  [[nodiscard]] CycleTelemetry fk_bad() const {
    CycleTelemetry tm = quiet(config);
    tm.fk_residual_m = 2.0 * config.safety.fk_residual_max_m;
    return tm;
  }
};

TEST(SafetyMonitor, AQuietPeriodRaisesNothingUnderAnyRules) {
  ControlMonitor m;
  for (const MotionRules r : {MotionRules::kTracking, MotionRules::kStopping, MotionRules::kReacting})
    EXPECT_TRUE(m.silent_for(1000, quiet(m.config), r));
}

TEST(SafetyMonitor, ANonFiniteOrUnsolvableCycleIsAControlFaultWithTheCyclesFault) {
  for (const Fault f : {Fault::kNonFiniteInput, Fault::kNonFiniteOutput, Fault::kFkNoRealSolution}) {
    Monitor m;
    const FaultVerdict v = m.monitor.check_control(quiet(m.config), f, false, MotionRules::kReacting);
    EXPECT_EQ(v.fault, FirmwareFault::kControl);
    EXPECT_EQ(v.detail, static_cast<std::uint32_t>(f));
  }
}

TEST(SafetyMonitor, AnFkResidualAboveItsMaximumIsAFaultAfterItsTimeAndAGoodPeriodResetsIt) {
  ControlMonitor m;
  const int n = periods_to_reach(m.config.safety.fk_residual_s, false);
  EXPECT_TRUE(m.silent_for(n - 1, m.fk_bad()));
  EXPECT_TRUE(m.silent_for(1, quiet(m.config)));
  EXPECT_TRUE(m.silent_for(n - 1, m.fk_bad()));
  const FaultVerdict v = m.control(m.fk_bad(), MotionRules::kReacting);  // under every rule set
  EXPECT_EQ(v.fault, FirmwareFault::kFkResidual);
  EXPECT_EQ(v.drive, -1);
}

TEST(SafetyMonitor, TheGeometricRulesHoldTheirTimersWhileAnEstimateIsBridged) {
  ControlMonitor m;
  const int n = periods_to_reach(m.config.safety.fk_residual_s, false);
  ASSERT_TRUE(m.silent_for(n - 1, m.fk_bad()));
  // Bridged: a bad residual (and a good one) neither counts nor resets.
  for (int i = 0; i < 50; ++i) {
    ASSERT_TRUE(m.silent_for(1, m.fk_bad(), MotionRules::kTracking, true));
    ASSERT_TRUE(m.silent_for(1, quiet(m.config), MotionRules::kTracking, true));
  }
  EXPECT_EQ(m.control(m.fk_bad()).fault, FirmwareFault::kFkResidual);
}

TEST(SafetyMonitor, ACableAtItsFloorPayingOutWhileTheLengthsDisagreeIsSlackByName) {
  ControlMonitor m;
  const SafetyConfig& sc = m.config.safety;
  const int n = periods_to_reach(sc.slack_s, false);
  CycleTelemetry tm = quiet(m.config);
  tm.tension_cmd_N(2) = m.config.model.tension_min_N;
  tm.length_rate_mps(2) = 2.0 * sc.slack_rate_mps;
  // At the floor and paying out with the lengths meeting: the law letting it out.
  ASSERT_TRUE(m.silent_for(3 * n, tm));
  tm.fk_residual_m = 3e-3;  // above the home tolerance (2 mm), below fk_residual_max_m
  ASSERT_LT(tm.fk_residual_m, sc.fk_residual_max_m);
  EXPECT_TRUE(m.silent_for(n - 1, tm));
  EXPECT_TRUE(m.silent_for(10, tm, MotionRules::kTracking, true));  // bridged periods hold the timer
  const FaultVerdict v = m.control(tm);
  EXPECT_EQ(v.fault, FirmwareFault::kSlackCable);
  EXPECT_EQ(v.drive, 2);
}

TEST(SafetyMonitor, LeavingTheWorkspaceByMoreThanTheMarginIsAFaultExceptWhileReacting) {
  ControlMonitor m;
  const double margin_m = m.config.safety.workspace_margin_m;
  CycleTelemetry tm = quiet(m.config);
  tm.p_WG_est_m.x() = m.config.model.workspace_max_m.x() + 0.99 * margin_m;
  EXPECT_TRUE(m.silent_for(1, tm));
  tm.p_WG_est_m.x() = m.config.model.workspace_max_m.x() + 1.01 * margin_m;
  EXPECT_TRUE(m.silent_for(1, tm, MotionRules::kReacting));
  EXPECT_EQ(m.control(tm, MotionRules::kStopping).fault, FirmwareFault::kWorkspace);
  tm = quiet(m.config);
  tm.p_WG_est_m.z() = m.config.model.workspace_min_m.z() - 1.01 * margin_m;
  EXPECT_EQ(m.control(tm).fault, FirmwareFault::kWorkspace);
}

TEST(SafetyMonitor, AnEstimatedSpeedAboveTheLimitTimesTheMarginIsAFaultExceptWhileReacting) {
  ControlMonitor m;
  const double limit_mps = m.config.model.max_speed_mps * m.config.safety.speed_margin;
  CycleTelemetry tm = quiet(m.config);
  tm.v_WG_est_mps = Vec3(0.0, 0.999 * limit_mps, 0.0);
  EXPECT_TRUE(m.silent_for(1, tm));
  tm.v_WG_est_mps = Vec3(0.0, 1.001 * limit_mps, 0.0);
  EXPECT_TRUE(m.silent_for(1, tm, MotionRules::kReacting));
  EXPECT_EQ(m.control(tm).fault, FirmwareFault::kSpeedLimit);
}

TEST(SafetyMonitor, InfeasibleTensionsAreAFaultPastTheirTimeOnlyWhileTracking) {
  ControlMonitor m;
  const int n = periods_to_reach(m.config.safety.infeasible_max_s, true);
  CycleTelemetry tm = quiet(m.config);
  tm.tension_feasible = false;
  ASSERT_TRUE(m.silent_for(3 * n, tm, MotionRules::kStopping));
  EXPECT_TRUE(m.silent_for(1, quiet(m.config)));  // a feasible period resets the timer
  EXPECT_TRUE(m.silent_for(n - 1, tm));
  EXPECT_EQ(m.control(tm).fault, FirmwareFault::kTensionInfeasible);
}

}  // namespace
}  // namespace cdpr
