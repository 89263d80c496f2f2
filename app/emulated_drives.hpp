// Who the simulated rig's drives say they are (sim/odrive_axis.hpp
// DriveIdentity), from the rig file: by default what the firmware expects
// (the endpoints file's versions and ids, the rig file's serial numbers and
// settings, the sim's encoder PLL bandwidth), then `sim.drives` on top, so
// that every check at BOOT can be failed on purpose (docs/config.md).
// Start-up only.
#pragma once

#include <array>
#include <optional>

#include "loader/config.hpp"
#include "sim/odrive_axis.hpp"

namespace cdpr {

// Nothing when the rig file names no can.endpoints_file (the drives then
// answer no Get_Version, Address or SDO).
[[nodiscard]] std::optional<std::array<DriveIdentity, kNumCables>> emulated_drive_identities(const RigConfig& rig);

// The serial number a simulated drive has when neither the rig file nor
// sim.drives gives one.
[[nodiscard]] constexpr std::uint64_t made_up_serial_number(std::size_t drive) noexcept {
  return 0x0D5100000000ull + 0x101ull * (drive + 1);
}

}  // namespace cdpr
