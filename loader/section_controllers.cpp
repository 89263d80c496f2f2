// controllers: every law's gains, read through the gain tables
// (control/gain_table.hpp): the keys, their order and their bounds are the
// table's.
#include "control/gain_table.hpp"
#include "loader/sections.hpp"

namespace cdpr::yaml {
namespace {

double read_gain(const Reader& r, const YAML::Node& n, const std::string& path, const GainBound& bound) {
  if (!bound.odd_integer) return r.number(n, path, bound.range);
  const double v = r.number(n, path, any());
  if (!admits(bound, v)) r.fail(path, "must be a positive odd integer", n.Scalar());
  return v;
}

// The section's ExponentRule on the final values.
template <class Gains>
void check_exponents(const Reader& r, const std::string& path, const GainSection<Gains>& s, const Gains& g) {
  switch (s.rule) {
    case ExponentRule::kNone: return;
    case ExponentRule::kNonsingularTerminal: {
      const double p = g.*s.p, q = g.*s.q, ratio = p / q;
      if (!(ratio > 1.0 && ratio < 2.0)) {
        r.fail(join(path, "p"), "p/q must be in (1, 2)", "p/q = " + fmt(p) + "/" + fmt(q) + " = " + fmt(ratio));
      }
      if (!(1.0 + g.*s.gamma > ratio)) {
        r.fail(join(path, "gamma"), "1 + gamma must be > p/q = " + fmt(ratio), fmt(g.*s.gamma));
      }
      return;
    }
    case ExponentRule::kTerminal: {
      const double p = g.*s.p, q = g.*s.q;
      if (!(q < p)) r.fail(join(path, "q"), "q/p must be < 1", "q/p = " + fmt(q) + "/" + fmt(p) + " = " + fmt(q / p));
      return;
    }
  }
}

template <class Gains>
void read_section(Reader& r, const YAML::Node& n, const std::string& path, const GainSection<Gains>& s, Gains& g) {
  std::vector<Key> keys;
  for (const GainSpec<Gains>& spec : s.gains) {
    double& out = g.*spec.member;
    keys.push_back({spec.key, [&r, &out, &spec](const YAML::Node& v, const std::string& p) {
                      out = read_gain(r, v, p, spec.bound);
                    }});
  }
  r.map(n, path, keys);
  check_exponents(r, path, s, g);
}

}  // namespace

void read_controllers(Reader& r, const YAML::Node& n, const std::string& path, ControllerGains& g) {
  std::vector<Key> keys;
  for_each_gain_section([&](const auto& s) {
    keys.push_back({controller_name(s.kind), [&r, &g, &s](const YAML::Node& v, const std::string& p) {
                      read_section(r, v, p, s, g.*s.member);
                    }});
  });
  r.map(n, path, keys);
}

}  // namespace cdpr::yaml
