// The firmware's version: the project version and `git describe` of the
// tree it was built from ("0.1.0 (32b7c20-dirty)"), at the head of every
// log and metrics file. Generated at build time (cmake/version.cmake).
#pragma once

namespace cdpr {

[[nodiscard]] const char* firmware_version() noexcept;

}  // namespace cdpr
