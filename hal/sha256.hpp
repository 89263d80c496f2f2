// SHA-256 (FIPS 180-4) of a byte string, as 64 lowercase hex digits: the
// rig file's fingerprint at the head of every log and metrics file (and in
// the state file of a later issue). Pure; allocation only for the result.
#pragma once

#include <string>
#include <string_view>

namespace cdpr {

[[nodiscard]] std::string sha256_hex(std::string_view bytes);

}  // namespace cdpr
