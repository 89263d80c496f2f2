#include "firmware/firmware_log.hpp"

#include <cmath>
#include <limits>
#include <string>

namespace cdpr {

namespace {

template <typename V>
std::array<double, 3> a3(const V& v) {
  return {v(0), v(1), v(2)};
}
template <typename V>
std::array<double, 4> a4(const V& v) {
  return {v(0), v(1), v(2), v(3)};
}
template <std::size_t N>
void put(std::FILE* f, const std::array<double, N>& a) {
  for (double x : a) std::fprintf(f, ",%.9g", x);
}

}  // namespace

FirmwareLogRow make_firmware_log_row(const FirmwareTelemetry& tm, std::uint64_t k, std::int64_t now_ns,
                                     double wake_us) noexcept {
  FirmwareLogRow r;
  r.k = k;
  r.mono_s = 1e-9 * static_cast<double>(now_ns);
  r.fw_t_s = tm.t_s;
  r.t_s = tm.tracking_t_s >= 0.0 ? tm.tracking_t_s : std::numeric_limits<double>::quiet_NaN();
  r.state = static_cast<std::uint8_t>(tm.state);
  r.fault = static_cast<std::uint16_t>(tm.fault);
  const CycleTelemetry& c = tm.cycle;
  r.p_WD_m = a3(c.reference.p_WD_m);
  r.v_WD_mps = a3(c.reference.v_WD_mps);
  r.p_WG_est_m = a3(c.p_WG_est_m);
  r.v_WG_est_mps = a3(c.v_WG_est_mps);
  r.d_hat_N = a3(c.law.d_hat_N);
  r.tension_cmd_N = a4(c.tension_cmd_N);
  r.torque_cmd_Nm = a4(tm.torque_cmd_Nm);
  r.length_m = a4(c.length_m);
  r.fk_residual_m = c.fk_residual_m;
  r.tension_feasible = c.tension_feasible;
  r.overran = tm.overran;
  r.wake_us = wake_us;
  r.rx_to_tx_us = tm.rx_to_tx_us;
  for (std::size_t i = 0; i < 4; ++i) {
    const DriveDiagnostics& d = tm.drives[i];
    r.fet_C[i] = d.fet_C;
    r.motor_C[i] = d.motor_C;
    r.bus_V[i] = d.bus_V;
    r.bus_A[i] = d.bus_A;
    r.electrical_W[i] = d.electrical_W;
    r.mechanical_W[i] = d.mechanical_W;
  }
  return r;
}

// The firmware's columns in two parts, so that winchctl --sim's log can put
// the true tensions right after the commanded ones.
constexpr const char* kFirmwareHeaderHead =
    "k,mono_s,fw_t_s,t_s,state,fault,xd_m,yd_m,zd_m,vxd_mps,vyd_mps,vzd_mps,xe_m,ye_m,ze_m,"
    "vxe_mps,vye_mps,vze_mps,dhx_N,dhy_N,dhz_N,T1_N,T2_N,T3_N,T4_N";
constexpr const char* kFirmwareHeaderTail =
    "tau1_Nm,tau2_Nm,tau3_Nm,tau4_Nm,L1_m,L2_m,L3_m,L4_m,fk_residual_m,feasible,overran,wake_us,rx_to_tx_us,"
    "fet1_C,fet2_C,fet3_C,fet4_C,motor1_C,motor2_C,motor3_C,motor4_C,bus1_V,bus2_V,bus3_V,bus4_V,"
    "bus1_A,bus2_A,bus3_A,bus4_A,Pe1_W,Pe2_W,Pe3_W,Pe4_W,Pm1_W,Pm2_W,Pm3_W,Pm4_W";

const char* firmware_log_header() noexcept {
  static const std::string h = std::string(kFirmwareHeaderHead) + "," + kFirmwareHeaderTail;
  return h.c_str();
}

namespace {

// Through T4_N.
void write_firmware_head(std::FILE* f, const FirmwareLogRow& r) {
  const std::string_view state = firmware_state_name(static_cast<FirmwareState>(r.state));
  const std::string_view fault = firmware_fault_name(static_cast<FirmwareFault>(r.fault));
  std::fprintf(f, "%llu,%.9f,%.6f,%.6f,%.*s,%.*s", static_cast<unsigned long long>(r.k), r.mono_s, r.fw_t_s, r.t_s,
               static_cast<int>(state.size()), state.data(), static_cast<int>(fault.size()), fault.data());
  put(f, r.p_WD_m);
  put(f, r.v_WD_mps);
  put(f, r.p_WG_est_m);
  put(f, r.v_WG_est_mps);
  put(f, r.d_hat_N);
  put(f, r.tension_cmd_N);
}

// From tau1_Nm on.
void write_firmware_tail(std::FILE* f, const FirmwareLogRow& r) {
  put(f, r.torque_cmd_Nm);
  put(f, r.length_m);
  std::fprintf(f, ",%.9g,%d,%d,%.3f,%.3f", r.fk_residual_m, r.tension_feasible ? 1 : 0, r.overran ? 1 : 0, r.wake_us,
               r.rx_to_tx_us);
  for (const auto* a : {&r.fet_C, &r.motor_C, &r.bus_V, &r.bus_A, &r.electrical_W, &r.mechanical_W})
    for (double x : *a) std::fprintf(f, ",%.5g", x);
}

}  // namespace

void write_firmware_log_row(std::FILE* f, const FirmwareLogRow& r) {
  write_firmware_head(f, r);
  write_firmware_tail(f, r);
}

const char* sim_log_header() noexcept {
  static const std::string h = std::string(kFirmwareHeaderHead) + ",Tt1_N,Tt2_N,Tt3_N,Tt4_N," + kFirmwareHeaderTail +
                               ",x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,dx_N,dy_N,dz_N,held";
  return h.c_str();
}

void write_sim_log_row(std::FILE* f, const SimLogRow& r) {
  write_firmware_head(f, r.fw);
  put(f, r.truth.tension_N);
  write_firmware_tail(f, r.fw);
  put(f, r.truth.p_WG_m);
  put(f, r.truth.v_WG_mps);
  put(f, r.truth.d_true_N);
  std::fprintf(f, ",%d", r.truth.held ? 1 : 0);
}

}  // namespace cdpr
