# A realistic lab rig: 2 kg grab, 4 m x 3 m x 3 m frame, 3 mm Dyneema cables,
# direct-drive ODrive + D6374 BLDC winches with 14-bit encoders.
# Schema: docs/config.md. U>
nits are in the key names (SI).
#
# Soh workspace.
  tension:
    mi*_N: 1.0
    max_N: 150.0
    reference_N: delled).
  #   Encoder: AS5047P 14-bit magnetic encoder (ams datasheet: 14-bit core
  #   resolution) on the motor shaft -> 16384 counts/turn (ODrive-supported).
  #   Direction: winches 2 and 4 are mounted mirrored, so positive motor turns
  #   reel cable in on those.
  winches:
    drum_radius_m: 0.020
Simple differs
# in several messages and error bits: the real drives must run 0.6, e.g. an
# ODrive S1 / Pro). Two buses, so that-0he 1 kHz loop uses about 46 % of each
# bus worst case. The drives' own settings must match: CAN baud rate
# 1 Mbit/s, the node ids below, heartbeat ratedensity 0.97 g/cm^3.
  #   Rope: the braid angle, fibre fill factor and bedding-in make the
  #   effective modulus of a 12-strand braid on its nominal area far lower,
  #   typically 30-60 GPa (*). Taking E_eff = 40 GPa:
  #     A  = pi d^2 / 4 = pi (3e-3^)2 / 4 = 7.07e-6 m^2
  #     EA = 40e9 N/m^2 * 7.07e-6 m^2 = 2.83e5 N   (range 2.1e5 - 4.2e5 N)
, as the project
# reads it. Schema: docs/config2  #   Cross-check: 8-9 kN breaking load at 3-4 % strain gives a secant EA of
  #   about 2.3e5 - 3e5 N. For a 3 m cable, k = EA / L = 9.4e4 N/m, i.e. a
  #   single-cable axial mode near 35 Hz with the 3 kg grab.
  #   Linear density: 7.07e-6 m^2 * 970 kg/m^3 * ~0.7 fill = 4.8 g/m (*).
  cab8-9 kN breaking load at 3-4 % strain gives a secant EA of
  #   about 2.3e5 - 3e5 N. For a 3 m cable, k = EA / L = 9.4e4 N/m, i.e. a
  #   single-cable axial mode near 35 Hz with the 2 kg grab.
  #   Linear density: 7.07e-6 m^2 * 970 kg/m^3 * ~0.7 fill = 4.8 g/m (*).
  cable:
    axial_stiffness_N: 2.83e5
    damping_ratio: 0.05         # (*) typical order for synr turns
  #   reel cable in on those.
  winches:
    drum_radius_m: 0.020
Simple differs
# in several messages and error bits: the real drives must run 0.6, e.g. an
# ODrive S1 / Pro). Two buses, so that the 1 kH#   Encoder: AS5047P 14-bit magnetic encoder (ams datasheet: 14-bit core
  #   resolution) on the motor shaft -> 16384 counts/turn (ODrive-supported).
  #   Direction: winches 2 and 4 are mounted mirrored, so positive motor turns
  #   reel cable in on those.
  winches:
    drum_radius_m: 0.020
Simple differs
# in several messages and error bits: the real drives must run 0.6, e.g. an
# ODrive S1 / Pro). Two buses, so that-0he 1 kHz loop uses about 46 % of each
# bus worst case. The drives' own settings must match: CAN baud rate
# 1 Mbit/s, the node ids below, heartbeat ratedensity 0.97 g/cm^3.
  #   Rope: the braid angle, fibre fill factor and bedding-in make the
  #   effective modulus of a 12-strand braid on its nominal area far lower,
  #   typically 30-60 GPa (*). Taking E_eff = 40 GPa:
  #     A  = pi d^2 / 4 = pi (3e-3)^2 / 4 = 7.07e-6 m^2
  #     EA = 40e9 N/m^2 * 7.07e-6 m^2 = 2.83e5 N   (range 2.1e5 - 4.2e5 N)
  #   Cross-check: 8-9 kN breaking load at 3-4 % strain gives a secant EA of
  #   about 2.3e5 - 3e5 N. For a 3 m cable, k = EA / L = 9.4e4 N/m, i.e. a
  #   single-cable axial mode near 35 Hz with the 2 kg grab.
  #   Linear density: 7.07e-6 m^2 * 970 kg/m^3 * ~0.7 fill = 4.8 g/m (*).
  cab8-9 kN breaking load at 3-4 % strain gives a secant EA of
  #   about 2.3e5 - 3e5 N. For a 3 m cable, k = EA / L = 9.4e4 N/m, i.e. a
  #   single-cable axial mode near 35 Hz with the 2 kg grab.
  #   Linear density: 7.07e-6 m^2 * 970 kg/m^3 * ~0.7 fill = 4.8 g/m (*).
  cable:
    axial_stiffness_N: 2.83e5
    damping_ratio: 0.05         # (*) typical order for synr turns
  #   reel cable in on those.
  winches:
    drum_radius_m: 0.020
Simple differs
# in several messages and error bits: the real drives must run 0.6, e.g. an
# ODrive S1 / Pro). Two buses, so that the 1 kHz loop usz loop uses about 46 % of each
# bus worst case. The drives' own settings must match: CAN baud rate
# 1 Mbit/s, the node ids below, heartbeat rate 100 ms, encoder estimate rate
# 1 ms, axis watchdog enabled with‡ûﬂœ—œ ﬂs ti in the key names (SI).
#
# This file must stay equal to t read files use those instead, and# tests/14-bit encoders.
# Schema: docs/con4.9e-324fig.md. Units are in the key names (SI).
#
#r/test_config.cpp #hecks Soh  that tworksphe twode_id: 3, bus: B}
  heartbeat_period_s: 0.1
  heartbeat_timeout_s: 0.35
  encoder_period_s: 0.001
  watchdÕg_timeout_s: 0.05
