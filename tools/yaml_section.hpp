#pragma once
// Strict YAML reading for ugvreg's own files (scenario_yaml.cpp): a mapping whose keys are plain
// strings given once, each consumed by a typed getter that checks its range, so that every
// unknown key, wrong type or bad value becomes "FILE: 'KEY' problem (line N)" (ConfigError).

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "scenario_yaml.hpp"

namespace ugvreg::yaml {

namespace fs = std::filesystem;

// Error messages quote at most this much of an offending value.
constexpr std::size_t kMaxQuoted = 40;

inline std::string line_of(const YAML::Node& node) {
  if (!node.IsDefined() || node.Mark().line < 0) return "";
  return " (line " + std::to_string(node.Mark().line + 1) + ")";
}

// What a node is, for "must be X, not Y": its text (shortened, control characters escaped) or its
// kind.
inline std::string describe(const YAML::Node& node) {
  if (node.IsMap()) return "a mapping";
  if (node.IsSequence()) return "a list";
  if (!node.IsScalar()) return "nothing";
  std::string out = "'";
  const std::string& text = node.Scalar();
  for (std::size_t i = 0; i < text.size() && i < kMaxQuoted; ++i) {
    const unsigned char ch = static_cast<unsigned char>(text[i]);
    if (ch < 0x20 || ch == 0x7f) {
      char esc[8];
      std::snprintf(esc, sizeof esc, "\\x%02x", ch);
      out += esc;
    } else {
      out += static_cast<char>(ch);
    }
  }
  if (text.size() > kMaxQuoted) out += "...";
  return out + "'";
}

template <typename T>
std::string range_text(T lo, T hi) {
  return "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
}

// A decimal (or 0x hexadecimal) integer, optionally signed; nothing else (no 1e3, no 2.0).
template <typename T>
std::optional<T> parse_integer(std::string text) {
  if (!text.empty() && text[0] == '+') text.erase(0, 1);
  int base = 10;
  bool negative = false;
  std::string digits = text;
  if (!digits.empty() && digits[0] == '-') {
    negative = true;
    digits.erase(0, 1);
  }
  if (digits.size() > 2 && digits[0] == '0' && (digits[1] == 'x' || digits[1] == 'X')) {
    base = 16;
    digits.erase(0, 2);
  }
  if (digits.empty() || digits[0] == '-' || digits[0] == '+') return std::nullopt;
  if (negative) digits.insert(0, "-");
  T value{};
  const char* end = digits.data() + digits.size();
  const auto [ptr, ec] = std::from_chars(digits.data(), end, value, base);
  if (ec != std::errc() || ptr != end) return std::nullopt;
  return value;
}

// A YAML mapping read strictly: keys are plain strings, each given once (yaml-cpp itself keeps the
// first of duplicate keys silently), and every key must be consumed by a getter, else finish()
// throws. Every error is "FILE: 'KEY' problem (line N)".
class Section {
 public:
  Section(const YAML::Node& node, std::string path, const fs::path& file)
      : path_(std::move(path)), file_(file), node_(node) {
    if (!node.IsDefined() || node.IsNull()) return;
    const std::string here = path_.empty() ? "(top level)" : path_;
    if (!node.IsMap()) throw_at(here, node, "must be a mapping, not " + describe(node));
    std::map<std::string, int> lines;
    for (const auto& kv : node) {
      if (!kv.first.IsScalar()) throw_at(here, kv.first, "has a key that is not a plain string");
      const std::string key = kv.first.Scalar();
      const int line = kv.first.Mark().line + 1;
      if (!lines.emplace(key, line).second) {
        throw ConfigError(file_.string() + ": '" + full(key) + "' is given twice, on lines " +
                          std::to_string(lines[key]) + " and " + std::to_string(line));
      }
      children_.emplace(key, kv.second);
      keys_.emplace(key, kv.first);
    }
  }
  // Passed and returned as prvalues only (guaranteed copy elision): each mapping is checked once.
  Section(const Section&) = delete;
  Section(Section&&) = delete;
  Section& operator=(const Section&) = delete;
  ~Section() noexcept(false) {
    if (std::uncaught_exceptions() == 0) finish();
  }

  bool has(const std::string& key) const { return static_cast<bool>(child(key)); }

  void get_double(const std::string& key, double& value) {
    if (const YAML::Node c = take(key)) value = as_double(key, c);
  }
  void get_float(const std::string& key, float& value) {
    if (const YAML::Node c = take(key)) {
      const double v = as_double(key, c);
      if (std::abs(v) > std::numeric_limits<float>::max()) fail_node(key, c, "is out of range");
      value = static_cast<float>(v);
    }
  }
  void get_int(const std::string& key, int& value, int lo, int hi) {
    const YAML::Node c = take(key);
    if (!c) return;
    const std::optional<long long> v =
        c.IsScalar() ? parse_integer<long long>(c.Scalar()) : std::nullopt;
    if (!v)
      fail_node(key, c,
                "has the wrong type: must be an integer in " + range_text(lo, hi) + ", not " +
                    describe(c));
    if (*v < lo || *v > hi)
      fail_node(key, c, "must be an integer in " + range_text(lo, hi) + ", not " + describe(c));
    value = static_cast<int>(*v);
  }
  void get_seed(const std::string& key, std::uint64_t& value) {
    const YAML::Node c = take(key);
    if (!c) return;
    const std::optional<std::uint64_t> v =
        c.IsScalar() ? parse_integer<std::uint64_t>(c.Scalar()) : std::nullopt;
    if (!v) {
      const bool negative = c.IsScalar() && parse_integer<long long>(c.Scalar()).has_value();
      fail_node(
          key, c,
          negative ? "must be >= 0"
                   : "has the wrong type: must be an integer in [0, 2^64 - 1], not " + describe(c));
    }
    value = *v;
  }
  void get_bool(const std::string& key, bool& value) {
    const YAML::Node c = take(key);
    if (!c) return;
    if (!c.IsScalar() || !YAML::convert<bool>::decode(c, value)) {
      fail_node(key, c, "has the wrong type: must be true or false, not " + describe(c));
    }
  }
  void get_string(const std::string& key, std::string& value) {
    const YAML::Node c = take(key);
    if (!c) return;
    if (!c.IsScalar())
      fail_node(key, c, "has the wrong type: must be a string, not " + describe(c));
    value = c.Scalar();
  }
  // A list of exactly n numbers, or nullopt when the key is not given.
  std::optional<std::vector<double>> get_numbers(const std::string& key, std::size_t n,
                                                 const std::string& what) {
    const YAML::Node c = take(key);
    if (!c) return std::nullopt;
    if (!c.IsSequence())
      fail_node(key, c, "has the wrong type: must be " + what + ", not " + describe(c));
    if (c.size() != n)
      fail_node(
          key, c,
          "needs " + std::to_string(n) + " values " + what + ", not " + std::to_string(c.size()));
    std::vector<double> out;
    for (std::size_t i = 0; i < n; ++i)
      out.push_back(as_double(key + "[" + std::to_string(i) + "]", c[i]));
    return out;
  }
  // A list of at most max_count non-empty strings.
  std::vector<std::string> get_strings(const std::string& key, std::size_t max_count) {
    std::vector<std::string> out;
    const YAML::Node c = take(key);
    if (!c) return out;
    if (!c.IsSequence())
      fail_node(key, c, "has the wrong type: must be a list of strings, not " + describe(c));
    if (c.size() > max_count)
      fail_node(key, c,
                "has " + std::to_string(c.size()) + " entries, more than the limit of " +
                    std::to_string(max_count));
    for (std::size_t i = 0; i < c.size(); ++i) {
      const YAML::Node e = c[i];
      if (!e.IsScalar() || e.Scalar().empty()) {
        fail_node(key + "[" + std::to_string(i) + "]", e,
                  "must be a non-empty string, not " + describe(e));
      }
      out.push_back(e.Scalar());
    }
    return out;
  }
  // A list of at most max_count [x, y] points.
  std::vector<Eigen::Vector2d> get_points(const std::string& key, std::size_t max_count) {
    std::vector<Eigen::Vector2d> out;
    const YAML::Node c = take(key);
    if (!c) return out;
    if (!c.IsSequence())
      fail_node(key, c, "has the wrong type: must be a list of [x, y], not " + describe(c));
    if (c.size() > max_count)
      fail_node(key, c,
                "has " + std::to_string(c.size()) + " points, more than the limit of " +
                    std::to_string(max_count));
    for (std::size_t i = 0; i < c.size(); ++i) {
      const std::string k = key + "[" + std::to_string(i) + "]";
      const YAML::Node e = c[i];
      if (!e.IsSequence() || e.size() != 2) fail_node(k, e, "must be [x, y], not " + describe(e));
      const double x = as_double(k + "[0]", e[0]);  // in order: the first bad value is named
      const double y = as_double(k + "[1]", e[1]);
      out.emplace_back(x, y);
    }
    return out;
  }

  // A list of at most max_count entries (their nodes), empty when the key is not given.
  std::vector<YAML::Node> get_list(const std::string& key, std::size_t max_count,
                                   const std::string& what) {
    std::vector<YAML::Node> out;
    const YAML::Node c = take(key);
    if (!c) return out;
    if (!c.IsSequence())
      fail_node(key, c, "has the wrong type: must be " + what + ", not " + describe(c));
    if (c.size() > max_count)
      fail_node(key, c,
                "has " + std::to_string(c.size()) + " entries, more than the limit of " +
                    std::to_string(max_count));
    for (std::size_t i = 0; i < c.size(); ++i) out.push_back(c[i]);
    return out;
  }
  // An error for a key that must be given (the line of this mapping).
  void require(const std::string& key) const {
    if (!has(key)) throw_at(full(key), node_, "is required");
  }
  // Appended to "is not a known key" (e.g. which keys a fault of this type has).
  void set_unknown_key_hint(std::string hint) { hint_ = std::move(hint); }
  std::string full_key(const std::string& key) const { return full(key); }

  Section sub(const std::string& key) {
    const YAML::Node c = take(key);
    return Section(c ? c : YAML::Node(YAML::NodeType::Undefined), full(key), file_);
  }
  [[noreturn]] void fail(const std::string& key, const std::string& problem) const {
    fail_node(key, child_or_key(key), problem);
  }
  void finish() const {
    for (const auto& [key, node] : keys_) {
      if (!used_.count(key))
        fail_node(key, node, "is not a known key" + (hint_.empty() ? "" : " " + hint_));
    }
  }

 private:
  std::string full(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  [[noreturn]] void throw_at(const std::string& full_key, const YAML::Node& node,
                             const std::string& problem) const {
    throw ConfigError(file_.string() + ": '" + full_key + "' " + problem + line_of(node));
  }
  // `key` is relative to this section ("size_m", "waypoints_m[3][0]").
  [[noreturn]] void fail_node(const std::string& key, const YAML::Node& node,
                              const std::string& problem) const {
    throw_at(full(key), node, problem);
  }
  YAML::Node child_or_key(const std::string& key) const {
    const auto it = children_.find(key);
    if (it != children_.end()) return it->second;
    const auto k = keys_.find(key);
    return k != keys_.end() ? k->second : YAML::Node(YAML::NodeType::Undefined);
  }
  // The value of `key`, undefined when absent or null (null = "use the default").
  YAML::Node child(const std::string& key) const {
    const auto it = children_.find(key);
    if (it == children_.end() || it->second.IsNull()) return YAML::Node(YAML::NodeType::Undefined);
    return it->second;
  }
  YAML::Node take(const std::string& key) {
    used_.insert(key);
    return child(key);
  }
  double as_double(const std::string& key, const YAML::Node& node) const {
    double value = 0.0;
    if (!node.IsScalar() || !YAML::convert<double>::decode(node, value)) {
      fail_node(key, node, "has the wrong type: must be a number, not " + describe(node));
    }
    if (!std::isfinite(value)) fail_node(key, node, "is not finite");
    return value;
  }

  std::string path_;
  const fs::path& file_;
  YAML::Node node_;
  std::string hint_;
  std::map<std::string, YAML::Node> children_;
  std::map<std::string, YAML::Node> keys_;
  std::set<std::string> used_;
};

}  // namespace ugvreg::yaml
