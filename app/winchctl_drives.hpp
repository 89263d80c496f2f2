// `winchctl scan` and `winchctl configure-drives` (docs/commissioning.md):
// the drives on each bus, and the rig file's settings written into them.
// Both run instead of the loop, on real interfaces (--can) or against the
// simulated rig's emulated ODrives in this process (--sim), through
// firmware/drive_session.hpp. Neither arms an axis or moves anything.
#pragma once

#include <optional>
#include <string>

#include "hal/drive_endpoints.hpp"
#include "hal/odrive_can.hpp"
#include "loader/config.hpp"

namespace cdpr::winchctl {

struct DriveTarget {
  bool sim = false;
  std::string can_ifaces;    // --can IFACE[,IFACE]
  std::string metrics_path;  // the findings as JSON ("" : none)
};

// Lists node, serial number, versions, axis state and errors of every
// drive on each bus, and which drive of the rig file each is. Exit 0, or
// kExitRefused before any bus is opened.
[[nodiscard]] int run_scan(const RigConfig& cfg, const DriveTarget& target);

// Why configure-drives must not write to a drive: no heartbeat (its axis
// state unknown), an axis not idle, no answer to Get_Version, another
// firmware or board than the endpoints file. Nothing: it may.
[[nodiscard]] std::optional<std::string> configure_refusal(const std::optional<odrive::Heartbeat>& heartbeat,
                                                           const std::optional<odrive::Version>& version,
                                                           const odrive::DriveEndpoints& endpoints);

// Writes every setting BOOT checks that a drive does not already hold,
// reads every one back, and only when all of every drive agree saves them
// (save_configuration, which reboots the drive), then reads them again
// after the reboot. Refused, with nothing written, when a drive is armed,
// sends no heartbeat (its axis state is unknown), runs another firmware
// than the endpoints file's, or does not answer. Exit 0: every drive holds
// the rig file's settings; kExitFault: a read-back disagreed (nothing
// saved); kExitDrivesRefused: refused; kExitRefused: bad input.
[[nodiscard]] int run_configure_drives(const RigConfig& cfg, const DriveTarget& target);

}  // namespace cdpr::winchctl
