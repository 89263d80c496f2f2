#include "loader/yaml_reader.hpp"

#include <yaml-cpp/eventhandler.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <utility>

#include "loader/config.hpp"

namespace cdpr::yaml {
namespace {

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

// After the first document of `parser`: refuses a second one with content,
// and text after the top-level node (see parse_document).
void refuse_more_documents(YAML::Parser& parser, const std::string& text, const std::string& name, int previous_start) {
  std::size_t documents = 1;
  for (;;) {
    DocumentProbe doc;
    if (!parser.HandleNextDocument(doc)) return;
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
}

}  // namespace

std::string fmt(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

// Appended piece by piece: GCC 12 warns (-Wrestrict, a false positive) on
// "[" + std::string once this is an external function.
std::string fmt(const Vec3& v) {
  std::string s = "[";
  s.append(fmt(v.x())).append(", ").append(fmt(v.y())).append(", ").append(fmt(v.z())).append("]");
  return s;
}

std::string join(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::string index(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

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

std::string interval_text(const Interval& range) {
  const auto& [lo, hi, lo_open, hi_open] = range;
  if (range.has_lo() && range.has_hi()) {
    return std::string("must be in ") + (lo_open ? "(" : "[") + fmt(lo) + ", " + fmt(hi) + (hi_open ? ")" : "]");
  }
  if (range.has_lo()) return std::string("must be ") + (lo_open ? "> " : ">= ") + fmt(lo);
  if (range.has_hi()) return std::string("must be ") + (hi_open ? "< " : "<= ") + fmt(hi);
  return "";
}

void Reader::fail(const std::string& path, const std::string& what, const std::string& got) const {
  throw ConfigError(file_ + ": " + path + ": " + what + " (got " + got + ")");
}

std::string Reader::default_hint(const std::string& path) const {
  return given_.contains(path) ? "" : " (default value: " + path + " is not set in the file)";
}

void Reader::map(const YAML::Node& node, const std::string& path, const std::vector<Key>& keys) {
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

double Reader::number(const YAML::Node& n, const std::string& path, const Interval& range) const {
  if (!n.IsScalar()) fail(path, "expected a number", describe(n));
  if (n.Tag() == "!") fail(path, "expected a number, not a quoted string", describe(n));
  if (!plain_or_numeric_tag(n)) fail(path, "expected a number, not a value tagged " + tag_text(n), describe(n));
  const std::string& s = n.Scalar();
  double v = 0.0;
  if (s == ".nan" || s == ".NaN" || s == ".NAN") {
    v = std::numeric_limits<double>::quiet_NaN();
  } else if (s == ".inf" || s == ".Inf" || s == ".INF" || s == "+.inf" || s == "+.Inf" || s == "+.INF") {
    v = Interval::kInf;
  } else if (s == "-.inf" || s == "-.Inf" || s == "-.INF") {
    v = -Interval::kInf;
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
  if (!range.contains(v)) fail(path, interval_text(range), s);
  return v;
}

int Reader::integer(const YAML::Node& n, const std::string& path, const Interval& range) const {
  const double v = number(n, path, any());
  if (v != std::floor(v) || std::abs(v) > 1e9) fail(path, "must be an integer", n.Scalar());
  if (!range.contains(v)) fail(path, interval_text(range), n.Scalar());
  return static_cast<int>(v);
}

bool Reader::boolean(const YAML::Node& n, const std::string& path) const {
  if (n.IsScalar() && (n.Tag() == "?" || n.Tag() == "tag:yaml.org,2002:bool")) {
    const std::string& s = n.Scalar();
    if (s == "true" || s == "True" || s == "TRUE") return true;
    if (s == "false" || s == "False" || s == "FALSE") return false;
  }
  fail(path, "expected true or false", describe(n));
}

Vec3 Reader::vec3(const YAML::Node& n, const std::string& path) const {
  if (!n.IsSequence()) fail(path, "expected a sequence of 3 numbers [x, y, z]", describe(n));
  if (n.size() != 3) fail(path, "expected 3 numbers [x, y, z]", describe(n));
  Vec3 v;
  for (std::size_t i = 0; i < 3; ++i) v[static_cast<Eigen::Index>(i)] = number(n[i], index(path, i), any());
  return v;
}

std::string Reader::text(const YAML::Node& n, const std::string& path) const {
  if (!n.IsScalar()) fail(path, "expected a string", describe(n));
  return n.Scalar();
}

Handler Reader::num(double& out, Interval range) {
  return [this, &out, range](const YAML::Node& v, const std::string& p) { out = number(v, p, range); };
}
Handler Reader::integer_into(int& out, Interval range) {
  return [this, &out, range](const YAML::Node& v, const std::string& p) { out = integer(v, p, range); };
}
Handler Reader::vec_into(Vec3& out) {
  return [this, &out](const YAML::Node& v, const std::string& p) { out = vec3(v, p); };
}
Handler Reader::bool_into(bool& out) {
  return [this, &out](const YAML::Node& v, const std::string& p) { out = boolean(v, p); };
}

YAML::Node parse_document(const std::string& text, const std::string& name) {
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
    refuse_more_documents(parser, text, name, first.start.pos);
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

void read_document(const std::string& text, const std::string& name,
                   const std::function<void(Reader&, const YAML::Node& root)>& read) {
  const YAML::Node root = parse_document(text, name);
  Reader r(name);
  try {
    read(r, root);
  } catch (const YAML::Exception& e) {  // not expected: the reader checks types itself
    throw ConfigError(name + ": YAML error: " + e.what());
  }
}

}  // namespace cdpr::yaml
