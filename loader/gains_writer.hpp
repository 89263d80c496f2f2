// The gains file writer: the `controllers:` section of every law, from the
// gain tables (control/gain_table.hpp), in the form load_gains_file() and
// parse_gains() read back to the same doubles.
#pragma once

#include <string>

#include "control/controller.hpp"

namespace cdpr {

// "controllers:\n  do-nftsmc:\n    alpha: 3\n ..." Every gain a law uses,
// in table order, each number in its shortest text that reads back exactly.
// A gain only a law with an observer uses is left out of a law without one.
[[nodiscard]] std::string gains_yaml(const ControllerGains& gains);

}  // namespace cdpr
