// Rig file loader (YAML, yaml-cpp). Schema and error format: docs/config.md.
//
// Every error is a ConfigError of the form
//   <file>: <key.path>: <what is wrong> (got <value>)
// Sequence indices in key paths are 0-based: rig.pulleys_m[0] is pulley A1.
// Single-value constraints are checked while reading (the path is exactly
// where the value was written); constraints between values are checked once
// the whole section is read, so they see the final values (file or default).
#include "loader/config.hpp"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <functional>
#include <limits>
#include <set>
#include <sstream>
#include <string_view>
#include <utility>
#include <vector>

namespace cdpr {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPulleyHeightTolerance_m = 1e-9;

std::string fmt(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

std::string fmt(const Vec3& v) { return "[" + fmt(v.x()) + ", " + fmt(v.y()) + ", " + fmt(v.z()) + "]"; }

std::string join(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::string index(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

// Short description of a node for the "(got ...)" part.
std::string describe(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Undefined: return "nothing";
    case YAML::NodeType::Null: return "null";
    case YAML::NodeType::Sequence: return "a sequence of " + std::to_string(n.size());
    case YAML::NodeType::Map: return "a map";
    case YAML::NodeType::Scalar: {
      std::string s = n.Scalar();
      if (s.size() > 60) s = s.substr(0, 57) + "...";
      return n.Tag() == "!" ? "\"" + s + "\"" : s;
    }
  }
  return "?";
}

// A scalar written plainly (`1.5`), or explicitly tagged as a number
// (`!!float 1`, `!!int 3`). Quoted scalars have tag "!", `!!str 1` has the
// str tag and any other tag (`!custom 1`) its own: those are not numbers.
bool plain_or_numeric_tag(const YAML::Node& n) {
  const std::string& tag = n.Tag();
  return tag == "?" || tag == "tag:yaml.org,2002:float" || tag == "tag:yaml.org,2002:int";
}

// A tag as written: the YAML core schema's tags in their short form (`!!str`).
std::string tag_text(const YAML::Node& n) {
  constexpr std::string_view core = "tag:yaml.org,2002:";
  const std::string& tag = n.Tag();
  return tag.starts_with(core) ? "!!" + tag.substr(core.size()) : tag;
}

// Allowed interval of a number, with its own wording.
struct Range {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = false;
  bool hi_open = false;

  [[nodiscard]] bool contains(double v) const { return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi); }
  [[nodiscard]] std::string text() const {
    const bool has_lo = lo > -kInf;
    const bool has_hi = hi < kInf;
    if (has_lo && has_hi) {
      return std::string("must be in ") + (lo_open ? "(" : "[") + fmt(lo) + ", " + fmt(hi) + (hi_open ? ")" : "]");
    }
    if (has_lo) return std::string("must be ") + (lo_open ? "> " : ">= ") + fmt(lo);
    if (has_hi) return std::string("must be ") + (hi_open ? "< " : "<= ") + fmt(hi);
    return "";
  }
};

Range any() { return {}; }
Range gt(double lo) { return {lo, kInf, true, false}; }
Range ge(double lo) { return {lo, kInf, false, false}; }
Range in_oc(double lo, double hi) { return {lo, hi, true, false}; }
Range in_cc(double lo, double hi) { return {lo, hi, false, false}; }

using Handler = std::function<void(const YAML::Node& value, const std::string& path)>;

struct Key {
  std::string_view name;
  Handler handle;
  bool required = false;
};

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& what, const std::string& got) const {
    throw ConfigError(file_ + ": " + path + ": " + what + " (got " + got + ")");
  }

  // " (default value: not set in the file)" when `path` was not written, so a
  // cross-check that trips over a default does not look like a file error.
  [[nodiscard]] std::string default_hint(const std::string& path) const {
    return given_.contains(path) ? "" : " (default value: " + path + " is not set in the file)";
  }

  // A map with a fixed set of keys. Unknown and duplicate keys are errors.
  void map(const YAML::Node& node, const std::string& path, const std::vector<Key>& keys) {
    const std::string where = path.empty() ? "(top level)" : path;
    if (!node.IsMap()) fail(where, "expected a map", describe(node));
    std::vector<std::pair<std::string, YAML::Node>> entries;
    for (const auto& kv : node) {
      if (!kv.first.IsScalar()) fail(where, "keys must be plain names", describe(kv.first));
      const std::string name = kv.first.Scalar();
      bool known = false;
      for (const Key& k : keys) known = known || k.name == name;
      if (!known) {
        std::string allowed;
        for (const Key& k : keys) allowed += (allowed.empty() ? "" : ", ") + std::string(k.name);
        fail(join(path, name), "unknown key; allowed keys here: " + allowed, name);
      }
      for (const auto& e : entries) {
        if (e.first == name) fail(join(path, name), "duplicate key", name);
      }
      entries.emplace_back(name, kv.second);
    }
    for (const Key& k : keys) {
      const std::string key_path = join(path, k.name);
      const YAML::Node* value = nullptr;
      for (const auto& e : entries) {
        if (e.first == k.name) value = &e.second;
      }
      if (value == nullptr) {
        if (k.required) {
          std::string present;
          for (const auto& e : entries) present += (present.empty() ? "" : ", ") + e.first;
          fail(key_path, "missing required key", present.empty() ? "no keys" : "keys " + present);
        }
        continue;
      }
      given_.insert(key_path);
      k.handle(*value, key_path);
    }
  }

  double number(const YAML::Node& n, const std::string& path, const Range& range) const {
    if (!n.IsScalar()) fail(path, "expected a number", describe(n));
    if (n.Tag() == "!") fail(path, "expected a number, not a quoted string", describe(n));
    if (!plain_or_numeric_tag(n)) fail(path, "expected a number, not a value tagged " + tag_text(n), describe(n));
    const std::string& s = n.Scalar();
    double v = 0.0;
    if (s == ".nan" || s == ".NaN" || s == ".NAN") {
      v = std::numeric_limits<double>::quiet_NaN();
    } else if (s == ".inf" || s == ".Inf" || s == ".INF" || s == "+.inf" || s == "+.Inf" || s == "+.INF") {
      v = kInf;
    } else if (s == "-.inf" || s == "-.Inf" || s == "-.INF") {
      v = -kInf;
    } else {
      std::string_view t = s;
      if (!t.empty() && t.front() == '+') t.remove_prefix(1);
      const auto res = std::from_chars(t.data(), t.data() + t.size(), v);
      if (t.empty() || res.ptr != t.data() + t.size() ||
          (res.ec != std::errc() && res.ec != std::errc::result_out_of_range)) {
        fail(path, "expected a number", describe(n));
      }
      if (res.ec == std::errc::result_out_of_range) fail(path, "number out of the range of a double", s);
    }
    if (!std::isfinite(v)) fail(path, "must be a finite number", s);
    if (!range.contains(v)) fail(path, range.text(), s);
    return v;
  }

  int integer(const YAML::Node& n, const std::string& path, const Range& range) const {
    const double v = number(n, path, any());
    if (v != std::floor(v) || std::abs(v) > 1e9) fail(path, "must be an integer", n.Scalar());
    if (!range.contains(v)) fail(path, range.text(), n.Scalar());
    return static_cast<int>(v);
  }

  // p, q of the terminal sliding surfaces: odd positive integers (real odd
  // roots of negative numbers). Stored as double, as in the gains structs.
  double odd(const YAML::Node& n, const std::string& path) const {
    const double v = number(n, path, any());
    if (v != std::floor(v) || v < 1 || v > 1e6 || std::fmod(v, 2.0) != 1.0) {
      fail(path, "must be a positive odd integer", n.Scalar());
    }
    return v;
  }

  bool boolean(const YAML::Node& n, const std::string& path) const {
    if (n.IsScalar() && (n.Tag() == "?" || n.Tag() == "tag:yaml.org,2002:bool")) {
      const std::string& s = n.Scalar();
      if (s == "true" || s == "True" || s == "TRUE") return true;
      if (s == "false" || s == "False" || s == "FALSE") return false;
    }
    fail(path, "expected true or false", describe(n));
  }

  Vec3 vec3(const YAML::Node& n, const std::string& path) const {
    if (!n.IsSequence()) fail(path, "expected a sequence of 3 numbers [x, y, z]", describe(n));
    if (n.size() != 3) fail(path, "expected 3 numbers [x, y, z]", describe(n));
    Vec3 v;
    for (std::size_t i = 0; i < 3; ++i) v[static_cast<Eigen::Index>(i)] = number(n[i], index(path, i), any());
    return v;
  }

  std::string text(const YAML::Node& n, const std::string& path) const {
    if (!n.IsScalar()) fail(path, "expected a string", describe(n));
    return n.Scalar();
  }

  // Handlers that store into a field.
  Handler num(double& out, Range range = {}) {
    return [this, &out, range](const YAML::Node& v, const std::string& p) { out = number(v, p, range); };
  }
  Handler integer_into(int& out, Range range) {
    return [this, &out, range](const YAML::Node& v, const std::string& p) { out = integer(v, p, range); };
  }
  Handler odd_into(double& out) {
    return [this, &out](const YAML::Node& v, const std::string& p) { out = odd(v, p); };
  }
  Handler vec_into(Vec3& out) {
    return [this, &out](const YAML::Node& v, const std::string& p) { out = vec3(v, p); };
  }
  Handler bool_into(bool& out) {
    return [this, &out](const YAML::Node& v, const std::string& p) { out = boolean(v, p); };
  }

 private:
  std::string file_;
  std::set<std::string> given_;
};

// ---------------------------------------------------------------------------
// rig:

// One winch field: a scalar for all four winches, or (map form only) a list
// of four, one per winch.
using WinchFieldSetter = std::function<void(WinchParams&, const YAML::Node&, const std::string&)>;

struct WinchField {
  std::string_view name;
  WinchFieldSetter set;
};

std::vector<WinchField> winch_fields(const Reader& r) {
  return {
      {"drum_radius_m",
       [&r](WinchParams& w, const YAML::Node& v, const std::string& p) { w.drum_radius_m = r.number(v, p, gt(0)); }},
      {"gear_ratio",
       [&r](WinchParams& w, const YAML::Node& v, const std::string& p) { w.gear_ratio = r.number(v, p, gt(0)); }},
      {"direction",
       [&r](WinchParams& w, const YAML::Node& v, const std::string& p) {
         const double d = r.number(v, p, any());
         if (d != 1.0 && d != -1.0) r.fail(p, "must be +1 or -1", v.Scalar());
         w.direction = static_cast<int>(d);
       }},
      {"drum_inertia_kgm2", [&r](WinchParams& w, const YAML::Node& v,
                                 const std::string& p) { w.drum_inertia_kgm2 = r.number(v, p, gt(0)); }},
      {"viscous_friction_Nms", [&r](WinchParams& w, const YAML::Node& v,
                                    const std::string& p) { w.viscous_friction_Nms = r.number(v, p, ge(0)); }},
      {"motor_torque_limit_Nm", [&r](WinchParams& w, const YAML::Node& v,
                                     const std::string& p) { w.motor_torque_limit_Nm = r.number(v, p, gt(0)); }},
      {"encoder_counts_per_turn", [&r](WinchParams& w, const YAML::Node& v,
                                       const std::string& p) { w.encoder_counts_per_turn = r.integer(v, p, ge(1)); }},
      {"brake", [&r](WinchParams& w, const YAML::Node& v, const std::string& p) { w.brake = r.boolean(v, p); }},
  };
}

void read_winches(Reader& r, const YAML::Node& n, const std::string& path, std::array<WinchParams, kNumCables>& winch) {
  const std::vector<WinchField> fields = winch_fields(r);
  if (n.IsSequence()) {
    // List form: four maps, one per winch (A1..A4), scalar values.
    if (n.size() != kNumCables) {
      r.fail(path, "expected one map for all winches or a sequence of 4 maps (A1..A4)", describe(n));
    }
    for (std::size_t i = 0; i < kNumCables; ++i) {
      WinchParams& w = winch[i];
      std::vector<Key> keys;
      for (const WinchField& f : fields) {
        keys.push_back({f.name, [&w, &f](const YAML::Node& v, const std::string& p) { f.set(w, v, p); }});
      }
      r.map(n[i], index(path, i), keys);
    }
    return;
  }
  // Map form: each value is a scalar (all winches) or a sequence of 4 (per winch).
  auto per_winch = [&](const WinchField& f) {
    return [&winch, &r, &f](const YAML::Node& v, const std::string& p) {
      if (v.IsSequence()) {
        if (v.size() != kNumCables) {
          r.fail(p, "expected one value for all winches or a sequence of 4 (A1..A4)", describe(v));
        }
        for (std::size_t i = 0; i < kNumCables; ++i) f.set(winch[i], v[i], index(p, i));
      } else {
        for (WinchParams& w : winch) f.set(w, v, p);
      }
    };
  };
  if (!n.IsMap()) r.fail(path, "expected one map for all winches or a sequence of 4 maps (A1..A4)", describe(n));
  std::vector<Key> keys;
  for (const WinchField& f : fields) keys.push_back({f.name, per_winch(f)});
  r.map(n, path, keys);
}

void read_pulleys(const Reader& r, const YAML::Node& n, const std::string& path, std::array<Vec3, kNumCables>& p_WA) {
  if (!n.IsSequence() || n.size() != kNumCables) {
    r.fail(path, "expected a sequence of 4 pulleys [x, y, z] (A1..A4)", describe(n));
  }
  for (std::size_t i = 0; i < kNumCables; ++i) p_WA[i] = r.vec3(n[i], index(path, i));
}

double cross2(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }

std::string xy_list(const std::array<Vec3, kNumCables>& p) {
  std::string s;
  for (std::size_t i = 0; i < kNumCables; ++i) {
    s += (i ? ", " : "") + std::string("A") + std::to_string(i + 1) + " (" + fmt(p[i].x()) + ", " + fmt(p[i].y()) + ")";
  }
  return s;
}

// Constraints between rig values (after the whole rig map is read).
void check_rig(const Reader& r, const RigModel& m) {
  // Tension bounds.
  if (!(m.tension_max_N > m.tension_min_N)) {
    r.fail("rig.tension.max_N", "must be > rig.tension.min_N = " + fmt(m.tension_min_N), fmt(m.tension_max_N));
  }
  if (m.tension_reference_N < m.tension_min_N || m.tension_reference_N > m.tension_max_N) {
    r.fail("rig.tension.reference_N",
           "must be in [min_N, max_N] = [" + fmt(m.tension_min_N) + ", " + fmt(m.tension_max_N) + "]" +
               r.default_hint("rig.tension.reference_N"),
           fmt(m.tension_reference_N));
  }

  // Workspace box.
  const std::string workspace_hint =
      r.default_hint("rig.workspace.min_m").empty() || r.default_hint("rig.workspace.max_m").empty()
          ? ""
          : r.default_hint("rig.workspace");
  for (int k = 0; k < 3; ++k) {
    if (!(m.workspace_max_m[k] > m.workspace_min_m[k])) {
      const std::string ks = std::to_string(k);
      r.fail("rig.workspace.max_m[" + ks + "]",
             "must be > rig.workspace.min_m[" + ks + "] = " + fmt(m.workspace_min_m[k]) + workspace_hint,
             fmt(m.workspace_max_m[k]));
    }
  }

  // Pulleys: one height (closed-form forward kinematics), convex quadrilateral
  // A1 -> A2 -> A3 -> A4 in x-y, above and around the workspace.
  const double h = m.p_WA[0].z();
  for (std::size_t i = 1; i < kNumCables; ++i) {
    if (std::abs(m.p_WA[i].z() - h) > kPulleyHeightTolerance_m) {
      r.fail(index("rig.pulleys_m", i) + "[2]",
             "all pulleys must be at the same height as A1 (z = " + fmt(h) + ", within 1e-9 m): pulley A" +
                 std::to_string(i + 1) + " differs",
             fmt(m.p_WA[i].z()));
    }
  }
  double perimeter = 0.0;
  for (std::size_t i = 0; i < kNumCables; ++i) {
    perimeter += (m.p_WA[(i + 1) % kNumCables] - m.p_WA[i]).head<2>().norm();
  }
  const double area_eps = 1e-9 * perimeter * perimeter;
  double orientation = 0.0;
  for (std::size_t i = 0; i < kNumCables; ++i) {
    const Vec3& a = m.p_WA[i];
    const Vec3& b = m.p_WA[(i + 1) % kNumCables];
    const Vec3& c = m.p_WA[(i + 2) % kNumCables];
    const double turn = cross2(b.x() - a.x(), b.y() - a.y(), c.x() - b.x(), c.y() - b.y());
    if (orientation == 0.0) orientation = turn > 0 ? 1.0 : -1.0;
    if (std::abs(turn) <= area_eps || turn * orientation <= 0) {
      r.fail("rig.pulleys_m",
             "pulleys A1 -> A2 -> A3 -> A4 must go round the frame as a convex quadrilateral in x-y "
             "(fails at A" +
                 std::to_string((i + 1) % kNumCables + 1) + ")",
             xy_list(m.p_WA));
    }
  }
  if (!(m.workspace_max_m.z() < h)) {
    r.fail("rig.workspace.max_m[2]",
           "workspace top must be below the pulley height " + fmt(h) + " m" + r.default_hint("rig.workspace.max_m"),
           fmt(m.workspace_max_m.z()));
  }
  const double corners[4][2] = {{m.workspace_min_m.x(), m.workspace_min_m.y()},
                                {m.workspace_max_m.x(), m.workspace_min_m.y()},
                                {m.workspace_max_m.x(), m.workspace_max_m.y()},
                                {m.workspace_min_m.x(), m.workspace_max_m.y()}};
  for (const auto& c : corners) {
    for (std::size_t i = 0; i < kNumCables; ++i) {
      const Vec3& a = m.p_WA[i];
      const Vec3& b = m.p_WA[(i + 1) % kNumCables];
      if (orientation * cross2(b.x() - a.x(), b.y() - a.y(), c[0] - a.x(), c[1] - a.y()) <= 0) {
        r.fail(
            "rig.workspace",
            "the workspace's x-y footprint must lie strictly inside the pulleys' x-y quadrilateral; corner (" +
                fmt(c[0]) + ", " + fmt(c[1]) + ") is outside edge A" + std::to_string(i + 1) + "-A" +
                std::to_string((i + 1) % kNumCables + 1) + workspace_hint,
            "min_m " + fmt(m.workspace_min_m) + ", max_m " + fmt(m.workspace_max_m) + "; pulleys " + xy_list(m.p_WA));
      }
    }
  }
  for (int k = 0; k < 3; ++k) {
    if (m.p_WHome[k] < m.workspace_min_m[k] || m.p_WHome[k] > m.workspace_max_m[k]) {
      r.fail("rig.home_m",
             "must lie inside the workspace box " + fmt(m.workspace_min_m) + " .. " + fmt(m.workspace_max_m) +
                 r.default_hint("rig.home_m"),
             fmt(m.p_WHome));
    }
  }
}

void read_rig(Reader& r, const YAML::Node& n, const std::string& path, RigModel& m) {
  r.map(n, path,
        {{"name", [&r](const YAML::Node& v, const std::string& p) { (void)r.text(v, p); }},
         {"pulleys_m", [&](const YAML::Node& v, const std::string& p) { read_pulleys(r, v, p, m.p_WA); }, true},
         {"mass_kg", r.num(m.mass_kg, gt(0)), true},
         {"gravity_mps2", r.num(m.gravity_mps2, gt(0))},
         {"home_m", r.vec_into(m.p_WHome)},
         {"workspace",
          [&](const YAML::Node& v, const std::string& p) {
            r.map(v, p, {{"min_m", r.vec_into(m.workspace_min_m)}, {"max_m", r.vec_into(m.workspace_max_m)}});
          }},
         {"limits",
          [&](const YAML::Node& v, const std::string& p) {
            r.map(
                v, p,
                {{"max_speed_mps", r.num(m.max_speed_mps, gt(0))}, {"max_accel_mps2", r.num(m.max_accel_mps2, gt(0))}});
          }},
         {"tension",
          [&](const YAML::Node& v, const std::string& p) {
            r.map(v, p,
                  {{"min_N", r.num(m.tension_min_N, gt(0)), true},
                   {"max_N", r.num(m.tension_max_N, gt(0)), true},
                   {"reference_N", r.num(m.tension_reference_N, gt(0))}});
          },
          true},
         {"cable",
          [&](const YAML::Node& v, const std::string& p) {
            r.map(v, p,
                  {{"axial_stiffness_N", r.num(m.cable.axial_stiffness_N, gt(0))},
                   {"damping_ratio", r.num(m.cable.damping_ratio, ge(0))},
                   {"linear_density_kgpm", r.num(m.cable.linear_density_kgpm, ge(0))}});
          }},
         {"winches", [&](const YAML::Node& v, const std::string& p) { read_winches(r, v, p, m.winch); }}});
  check_rig(r, m);
}

// ---------------------------------------------------------------------------
// controllers:

// 1 < p/q < 2 and 1 + gamma > p/q (NFTSM surfaces: paper, nftsmc, do-nftsmc).
void check_nftsm_exponents(const Reader& r, const std::string& path, double p, double q, double gamma) {
  const double ratio = p / q;
  if (!(ratio > 1.0 && ratio < 2.0)) {
    r.fail(join(path, "p"), "p/q must be in (1, 2)", "p/q = " + fmt(p) + "/" + fmt(q) + " = " + fmt(ratio));
  }
  if (!(1.0 + gamma > ratio)) {
    r.fail(join(path, "gamma"), "1 + gamma must be > p/q = " + fmt(ratio), fmt(gamma));
  }
}

void read_nftsmc(Reader& r, const YAML::Node& n, const std::string& path, NftsmcGains& g) {
  r.map(n, path,
        {{"alpha", r.num(g.alpha, gt(0))},
         {"beta", r.num(g.beta, gt(0))},
         {"gamma", r.num(g.gamma, gt(0))},
         {"p", r.odd_into(g.p)},
         {"q", r.odd_into(g.q)},
         {"k_switch_mps2", r.num(g.k_switch_mps2, ge(0))},
         {"boundary_layer", r.num(g.boundary_layer, ge(0))},
         {"k_linear_per_s2", r.num(g.k_linear_per_s2, ge(0))},
         {"rho_kg_per_s", r.num(g.rho_kg_per_s, ge(0))}});
  check_nftsm_exponents(r, path, g.p, g.q, g.gamma);
}

void read_paper(Reader& r, const YAML::Node& n, const std::string& path, PaperGains& g) {
  r.map(n, path,
        {{"alpha", r.num(g.alpha, gt(0))},
         {"beta", r.num(g.beta, gt(0))},
         {"gamma", r.num(g.gamma, gt(0))},
         {"p", r.odd_into(g.p)},
         {"q", r.odd_into(g.q)},
         {"k_switch_mps2", r.num(g.k_switch_mps2, ge(0))},
         {"boundary_layer", r.num(g.boundary_layer, ge(0))},
         {"xi_floor_mps", r.num(g.xi_floor_mps, gt(0))},
         {"rho_kg_per_s", r.num(g.rho_kg_per_s, ge(0))}});
  check_nftsm_exponents(r, path, g.p, g.q, g.gamma);
}

void read_ftsmc(Reader& r, const YAML::Node& n, const std::string& path, FtsmcGains& g) {
  r.map(n, path,
        {{"a_per_s", r.num(g.a_per_s, gt(0))},
         {"b", r.num(g.b, gt(0))},
         {"p", r.odd_into(g.p)},
         {"q", r.odd_into(g.q)},
         {"k_switch_mps2", r.num(g.k_switch_mps2, ge(0))},
         {"boundary_layer", r.num(g.boundary_layer, ge(0))},
         {"k_linear_per_s", r.num(g.k_linear_per_s, ge(0))},
         {"e_floor_m", r.num(g.e_floor_m, gt(0))}});
  if (!(g.q < g.p)) {
    r.fail(join(path, "q"), "q/p must be < 1", "q/p = " + fmt(g.q) + "/" + fmt(g.p) + " = " + fmt(g.q / g.p));
  }
}

void read_pd(Reader& r, const YAML::Node& n, const std::string& path, PdGains& g) {
  r.map(n, path, {{"kp_per_s2", r.num(g.kp_per_s2, gt(0))}, {"kd_per_s", r.num(g.kd_per_s, gt(0))}});
}

void read_controllers(Reader& r, const YAML::Node& n, const std::string& path, ControllerGains& g) {
  r.map(n, path,
        {{"do-nftsmc", [&](const YAML::Node& v, const std::string& p) { read_nftsmc(r, v, p, g.do_nftsmc); }},
         {"nftsmc", [&](const YAML::Node& v, const std::string& p) { read_nftsmc(r, v, p, g.nftsmc); }},
         {"paper", [&](const YAML::Node& v, const std::string& p) { read_paper(r, v, p, g.paper); }},
         {"ftsmc", [&](const YAML::Node& v, const std::string& p) { read_ftsmc(r, v, p, g.ftsmc); }},
         {"pd", [&](const YAML::Node& v, const std::string& p) { read_pd(r, v, p, g.pd); }}});
}

// ---------------------------------------------------------------------------
// sim:

void read_sim(Reader& r, const YAML::Node& n, const std::string& path, SimParams& s) {
  r.map(n, path,
        {{"substep_s", r.num(s.substep_s, in_oc(0, 0.01))},
         {"floor_z_m", r.num(s.floor_z_m, any())},
         {"model_error",
          [&](const YAML::Node& v, const std::string& p) {
            r.map(v, p,
                  {{"mass_fraction", r.num(s.model_error.mass_fraction, gt(-1))},
                   {"drum_radius_fraction", r.num(s.model_error.drum_radius_fraction, gt(-1))}});
          }},
         {"sensors", [&](const YAML::Node& v, const std::string& p) {
            SensorParams& q = s.sensors;
            r.map(v, p,
                  {{"quantise_encoders", r.bool_into(q.quantise_encoders)},
                   {"encoder_pll_bandwidth_rad_s", r.num(q.encoder_pll_bandwidth_rad_s, ge(0))},
                   {"measurement_delay_periods", r.integer_into(q.measurement_delay_periods, in_cc(0, 10))},
                   {"command_delay_periods", r.integer_into(q.command_delay_periods, in_cc(0, 10))}});
          }}});
}

// ---------------------------------------------------------------------------
// safety:

void read_safety(Reader& r, const YAML::Node& n, const std::string& path, SafetyConfig& s) {
  r.map(n, path,
        {{"landing_m",
          [&](const YAML::Node& v, const std::string& p) {
            s.landing_m = r.vec3(v, p);
            s.landing_set = true;
          }},
         {"landing_speed_mps", r.num(s.landing_speed_mps, in_oc(0, 10))},
         {"unload_s", r.num(s.unload_s, in_oc(0, 60))},
         {"fault_hold_s", r.num(s.fault_hold_s, ge(0))},
         {"fault_stop_decel_mps2", r.num(s.fault_stop_decel_mps2, gt(0))},
         {"stop_force_tolerance", r.num(s.stop_force_tolerance, in_cc(0, 1))},
         {"open_loop_hold_s", r.num(s.open_loop_hold_s, ge(0))},
         {"encoder_bridge_cycles", r.integer_into(s.encoder_bridge_cycles, in_cc(0, 10000))},
         {"infeasible_max_s", r.num(s.infeasible_max_s, ge(0))},
         {"workspace_margin_m", r.num(s.workspace_margin_m, ge(0))},
         {"speed_margin", r.num(s.speed_margin, ge(1))},
         {"slack_rate_mps", r.num(s.slack_rate_mps, gt(0))},
         {"slack_s", r.num(s.slack_s, gt(0))},
         {"send_failure_periods", r.integer_into(s.send_failure_periods, in_cc(1, 1000000))},
         {"rx_overflow_max",
          [&](const YAML::Node& v, const std::string& p) {
            s.rx_overflow_max = static_cast<std::uint64_t>(r.integer(v, p, ge(0)));
          }},
         {"error_passive_max_s", r.num(s.error_passive_max_s, gt(0))},
         {"overrun_periods", r.integer_into(s.overrun_periods, in_cc(1, 1000000))},
         {"fk_residual_max_m", r.num(s.fk_residual_max_m, gt(0))},
         {"fk_residual_s", r.num(s.fk_residual_s, gt(0))}});
}

void check_safety(Reader& r, const RigConfig& c) {
  const Vec3 land = landing_pose_m(c);
  const RigModel& m = c.model;
  for (int k = 0; k < 3; ++k) {
    if (land[k] < m.workspace_min_m[k] || land[k] > m.workspace_max_m[k]) {
      r.fail("safety.landing_m", "must lie inside the workspace (rig.workspace)", std::to_string(land[k]));
    }
  }
}

// ---------------------------------------------------------------------------
// can:

// The bit rates an ODrive's CAN peripheral supports (0.6: can.config.baud_rate).
constexpr int kCanBitrates_bps[] = {125'000, 250'000, 500'000, 1'000'000};

std::string bus_names(const std::vector<CanBusConfig>& buses) {
  std::string s;
  for (const CanBusConfig& b : buses) s += (s.empty() ? "" : ", ") + b.name;
  return s;
}

void read_can_buses(Reader& r, const YAML::Node& n, const std::string& path, std::vector<CanBusConfig>& buses) {
  if (!n.IsSequence() || n.size() < 1 || n.size() > 4) {
    r.fail(path, "expected a sequence of 1 to 4 buses [{name, bitrate_bps}, ...]", describe(n));
  }
  std::vector<CanBusConfig> out(n.size());
  for (std::size_t i = 0; i < n.size(); ++i) {
    CanBusConfig& b = out[i];
    const std::string bp = index(path, i);
    r.map(n[i], bp,
          {{"name",
            [&](const YAML::Node& v, const std::string& p) {
              b.name = r.text(v, p);
              if (b.name.empty()) r.fail(p, "must not be empty", describe(v));
              for (std::size_t j = 0; j < i; ++j) {
                if (out[j].name == b.name) r.fail(p, "duplicate bus name; already used by " + index(path, j), b.name);
              }
            },
            true},
           {"bitrate_bps", [&](const YAML::Node& v, const std::string& p) {
              const int bps = r.integer(v, p, gt(0));
              bool ok = false;
              for (const int allowed : kCanBitrates_bps) ok = ok || bps == allowed;
              if (!ok) r.fail(p, "must be one of 125000, 250000, 500000, 1000000 (ODrive CAN bit rates)", v.Scalar());
              b.bitrate_bps = static_cast<std::uint32_t>(bps);
            }}});
  }
  buses = std::move(out);
}

void read_can_drives(Reader& r, const YAML::Node& n, const std::string& path, CanConfig& c) {
  if (!n.IsSequence() || n.size() != kNumCables) {
    r.fail(path, "expected a sequence of 4 drives [{node_id, bus}, ...] (A1..A4)", describe(n));
  }
  std::array<DriveConfig, kNumCables> out{};
  for (std::size_t i = 0; i < kNumCables; ++i) {
    DriveConfig& d = out[i];
    const std::string dp = index(path, i);
    std::string node_text;
    r.map(n[i], dp,
          {{"node_id",
            [&](const YAML::Node& v, const std::string& p) {
              d.node_id = static_cast<std::uint8_t>(r.integer(v, p, in_cc(0, 63)));
              node_text = v.Scalar();
            },
            true},
           {"bus",
            [&](const YAML::Node& v, const std::string& p) {
              const std::string name = r.text(v, p);
              std::size_t k = 0;
              while (k < c.buses.size() && c.buses[k].name != name) ++k;
              if (k == c.buses.size()) r.fail(p, "names no bus in can.buses (" + bus_names(c.buses) + ")", name);
              d.bus = k;
            },
            true}});
    for (std::size_t j = 0; j < i; ++j) {
      if (out[j].bus == d.bus && out[j].node_id == d.node_id) {
        r.fail(join(dp, "node_id"),
               "node id already used by " + index(path, j) + " on bus " + c.buses[d.bus].name +
                   " (node ids must be unique per bus)",
               node_text);
      }
    }
  }
  c.drives = out;
}

// Constraints between can values (after the whole can map is read).
void check_can(const Reader& r, const CanConfig& c) {
  if (!(c.heartbeat_timeout_s > c.heartbeat_period_s)) {
    // Name the default the check tripped over (the timeout first, else the period).
    const std::string timeout_hint = r.default_hint("can.heartbeat_timeout_s");
    const std::string hint = timeout_hint.empty() ? r.default_hint("can.heartbeat_period_s") : timeout_hint;
    r.fail("can.heartbeat_timeout_s", "must be > can.heartbeat_period_s = " + fmt(c.heartbeat_period_s) + hint,
           fmt(c.heartbeat_timeout_s));
  }
  // Only the default drives can point past a shorter bus list.
  for (std::size_t i = 0; i < kNumCables; ++i) {
    if (c.drives[i].bus >= c.buses.size()) {
      r.fail(index("can.drives", i) + ".bus",
             "refers to bus index " + std::to_string(c.drives[i].bus) + " but can.buses has " +
                 std::to_string(c.buses.size()) + " (" + bus_names(c.buses) + "); set can.drives" +
                 r.default_hint("can.drives"),
             std::to_string(c.drives[i].bus));
    }
  }
}

void read_can(Reader& r, const YAML::Node& n, const std::string& path, CanConfig& c) {
  r.map(n, path,
        {{"buses", [&](const YAML::Node& v, const std::string& p) { read_can_buses(r, v, p, c.buses); }},
         {"drives", [&](const YAML::Node& v, const std::string& p) { read_can_drives(r, v, p, c); }},
         {"heartbeat_period_s", r.num(c.heartbeat_period_s, gt(0))},
         {"heartbeat_timeout_s", r.num(c.heartbeat_timeout_s, gt(0))},
         {"encoder_period_s", r.num(c.encoder_period_s, gt(0))},
         {"watchdog_timeout_s", r.num(c.watchdog_timeout_s, ge(0))}});
  check_can(r, c);
}

// ---------------------------------------------------------------------------

// What a document of the event stream holds: where it starts, whether it
// has any node other than an empty one, and where its first node is.
class DocumentProbe final : public YAML::EventHandler {
 public:
  void OnDocumentStart(const YAML::Mark& mark) override { start = mark; }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t) override { node(mark); }
  void OnScalar(const YAML::Mark& mark, const std::string&, YAML::anchor_t, const std::string&) override { node(mark); }
  void OnSequenceStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    node(mark);
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    node(mark);
  }
  void OnMapEnd() override {}

  YAML::Mark start = YAML::Mark::null_mark();
  YAML::Mark first_node = YAML::Mark::null_mark();
  bool has_content = false;

 private:
  void node(const YAML::Mark& mark) {
    if (!has_content) first_node = mark;
    has_content = true;
  }
};

std::string line_column(const YAML::Mark& m) {
  return "line " + std::to_string(m.line + 1) + ", column " + std::to_string(m.column + 1);
}

YAML::Node parse_yaml(const std::string& text, const std::string& name) {
  try {
    // One document: YAML::Load reads the first and silently ignores the
    // rest, so the rest is read as events and must be empty (a trailing `---`
    // with nothing after it is harmless). Not YAML::LoadAll: at text yaml-cpp
    // 0.7 cannot read after a complete top-level node (`{a: 1}` then a line
    // `,`, or `!t, x`) its parser stops advancing and returns empty documents
    // for ever; here a document that starts where the previous one did ends
    // the loop as that syntax error (found by fuzz/fuzz_rig_config).
    YAML::Node root = YAML::Load(text);
    std::istringstream in(text);
    YAML::Parser parser(in);
    DocumentProbe first;
    if (!parser.HandleNextDocument(first)) return root;
    std::size_t documents = 1;
    int previous_start = first.start.pos;
    for (;;) {
      DocumentProbe doc;
      if (!parser.HandleNextDocument(doc)) break;
      ++documents;
      const bool stuck = doc.start.pos <= previous_start;
      const std::size_t at = std::min(static_cast<std::size_t>(std::max(doc.start.pos, 0)), text.size());
      const bool starts_with_marker = text.compare(at, 3, "---") == 0;
      if (stuck || (doc.has_content && !starts_with_marker)) {
        throw ConfigError(name + ": " + line_column(doc.start) +
                          ": YAML syntax error: text after the end of the top-level node that is not part of it");
      }
      if (doc.has_content) {
        // Count the documents for the message (stopping where the parser would).
        std::size_t total = documents;
        for (int last = doc.start.pos;;) {
          DocumentProbe more;
          if (!parser.HandleNextDocument(more) || more.start.pos <= last) break;
          last = more.start.pos;
          ++total;
        }
        throw ConfigError(name + ": line " + std::to_string(doc.first_node.line + 1) +
                          ": a second YAML document (after '---'); a config file is one document (got " +
                          std::to_string(total) + " documents)");
      }
      previous_start = doc.start.pos;
    }
    return root;
  } catch (const YAML::ParserException& e) {
    std::string where = e.mark.is_null() ? std::string() : line_column(e.mark) + ": ";
    throw ConfigError(name + ": " + where + "YAML syntax error: " + e.msg);
  } catch (const YAML::Exception& e) {
    throw ConfigError(name + ": YAML error: " + e.what());
  }
}

std::string read_text_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ConfigError(path.string() + ": cannot open file (is a directory)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path.string() + ": cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path.string() + ": cannot read file");
  return ss.str();
}

}  // namespace

RigConfig parse_rig_config(const std::string& yaml_text, const std::string& name) {
  const YAML::Node root = parse_yaml(yaml_text, name);
  RigConfig cfg;
  cfg.source = name;
  Reader r(name);
  try {
    r.map(root, "",
          {{"rig", [&](const YAML::Node& v, const std::string& p) { read_rig(r, v, p, cfg.model); }, true},
           {"controllers", [&](const YAML::Node& v, const std::string& p) { read_controllers(r, v, p, cfg.gains); }},
           {"sim", [&](const YAML::Node& v, const std::string& p) { read_sim(r, v, p, cfg.sim); }},
           {"can", [&](const YAML::Node& v, const std::string& p) { read_can(r, v, p, cfg.can); }},
           {"safety", [&](const YAML::Node& v, const std::string& p) { read_safety(r, v, p, cfg.safety); }}});
    check_safety(r, cfg);
  } catch (const YAML::Exception& e) {  // not expected: the reader checks types itself
    throw ConfigError(name + ": YAML error: " + e.what());
  }
  return cfg;
}

RigConfig load_rig_config(const std::filesystem::path& path) {
  return parse_rig_config(read_text_file(path), path.string());
}

void load_gains_file(const std::filesystem::path& path, ControllerGains& gains) {
  parse_gains(read_text_file(path), path.string(), gains);
}

void parse_gains(const std::string& yaml_text, const std::string& name, ControllerGains& gains) {
  const YAML::Node root = parse_yaml(yaml_text, name);
  ControllerGains merged = gains;  // strong guarantee: `gains` is untouched on error
  Reader r(name);
  try {
    r.map(
        root, "",
        {{"controllers", [&](const YAML::Node& v, const std::string& p) { read_controllers(r, v, p, merged); }, true}});
  } catch (const YAML::Exception& e) {
    throw ConfigError(name + ": YAML error: " + e.what());
  }
  gains = merged;
}

}  // namespace cdpr
