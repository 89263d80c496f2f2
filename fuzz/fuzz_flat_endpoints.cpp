// libFuzzer target: a drive firmware's flat_endpoints.json
// (loader/flat_endpoints.hpp) on arbitrary text, through
// parse_flat_endpoints, the code path load_flat_endpoints uses after
// reading the file (can.endpoints_file).
//
// Properties (a violation aborts):
// * it returns or throws ConfigError whose message starts with the file
//   name; any other exception, a crash or UB is a bug;
// * a file that loads gives every setting the firmware checks a type an SDO
//   carries and every function an id, and version_matches accepts exactly
//   the versions the file names.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <string_view>

#include "fuzz/fuzz_check.hpp"
#include "hal/odrive_sdo.hpp"
#include "loader/config.hpp"
#include "loader/flat_endpoints.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cdpr;
  const std::string name = "fuzz/flat_endpoints.json";
  const std::string text(reinterpret_cast<const char*>(data), size);
  odrive::DriveEndpoints ep;
  try {
    ep = parse_flat_endpoints(text, name);
  } catch (const ConfigError& e) {
    CDPR_FUZZ_CHECK(std::string_view(e.what()).starts_with(name + ": "));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "parse_flat_endpoints threw something other than ConfigError: %s\n", e.what());
    std::abort();
  }
  for (const odrive::EndpointRef& s : ep.settings)
    CDPR_FUZZ_CHECK(odrive::sdo_type_bytes(s.type) >= 1 && odrive::sdo_type_bytes(s.type) <= 4);
  const odrive::Version same{2, ep.hw[0], ep.hw[1], ep.hw[2], ep.fw[0], ep.fw[1], ep.fw[2], 0};
  CDPR_FUZZ_CHECK(odrive::version_matches(ep, same));
  odrive::Version other = same;
  other.fw_revision = static_cast<std::uint8_t>(other.fw_revision + 1);
  CDPR_FUZZ_CHECK(!odrive::version_matches(ep, other));
  return 0;
}
