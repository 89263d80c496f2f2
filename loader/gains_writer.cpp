#include "loader/gains_writer.hpp"

#include "control/gain_table.hpp"
#include "loader/yaml_reader.hpp"

namespace cdpr {

std::string gains_yaml(const ControllerGains& gains) {
  std::string out = "controllers:\n";
  for_each_gain_section([&](const auto& section) {
    out.append("  ").append(controller_name(section.kind)).append(":\n");
    for (const auto& spec : section.gains) {
      if (!section.uses(spec)) continue;
      const double v = gains.*section.member.*spec.member;
      out.append("    ").append(spec.key).append(": ").append(yaml::fmt(v)).append("\n");
    }
  });
  return out;
}

}  // namespace cdpr
