// Plots of a run: calls tools/plot_run.py (Debian's python3 + matplotlib) on
// a CSV log, for `winchsim run --plots` and `winchctl --plots`.
#pragma once

#include <string>

namespace cdpr {

// Shell-quotes one argument ('...').
[[nodiscard]] std::string shell_quote(const std::string& s);

// Runs plot_run.py on `log` writing PNGs into `out_dir`; extra_args are
// appended as they are (already quoted). The script is found in
// $CDPR_TOOLS_DIR or the source tree, the interpreter in $CDPR_PYTHON or
// /usr/bin/python3. Returns true when the script succeeded.
bool run_plot_script(const std::string& log, const std::string& out_dir, const std::string& metrics_json,
                     const std::string& label, const std::string& extra_args = "");

}  // namespace cdpr
