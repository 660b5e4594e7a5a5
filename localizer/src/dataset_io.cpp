#include "dataset_io.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <sstream>
#include <system_error>

namespace localizer::dataset_io {

std::uintmax_t regular_file_size(const fs::path& file) {
  std::error_code ec;
  const fs::file_status status = fs::status(file, ec);
  if (!fs::exists(status)) throw DatasetError(file, "file not found");
  if (!fs::is_regular_file(status)) throw DatasetError(file, "is not a regular file");
  const std::uintmax_t size = fs::file_size(file, ec);
  if (ec) throw DatasetError(file, "cannot be read (" + ec.message() + ")");
  return size;
}

std::ifstream open_input(const fs::path& file, std::uintmax_t* size) {
  const std::uintmax_t n = regular_file_size(file);
  if (size != nullptr) *size = n;
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DatasetError(file, "cannot be opened");
  return in;
}

bool file_exists(const fs::path& file) {
  std::error_code ec;
  return fs::exists(file, ec);
}

std::string line_at(std::size_t number) { return "line " + std::to_string(number) + ": "; }

std::vector<std::string_view> split_whitespace(std::string_view line) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const std::size_t start = i;
    while (i < line.size() && !(line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

bool parse_double(std::string_view s, double& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && end == s.data() + s.size();
}

bool parse_u64(std::string_view s, std::uint64_t& v, std::uint64_t max) {
  if (s.empty()) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && end == s.data() + s.size() && v <= max;
}

std::string quote_text(std::string_view s) {
  std::string out = "'";
  for (char c : s.substr(0, 40))
    out += (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) ? '?' : c;
  return out + (s.size() > 40 ? "...'" : "'");
}

bool mul_overflows(std::uint64_t a, std::uint64_t b, std::uint64_t& product) {
  return __builtin_mul_overflow(a, b, &product);
}

// yaml-cpp keeps both entries of a repeated key and its lookups return the first: a file that
// says a thing twice is an error instead (`where` is the path of keys to `node`). Aliases make
// the document a graph (`a: &x [*x]` contains itself; nested aliases multiply): the walk is
// bounded in depth and in nodes, far beyond what a dataset file holds.
constexpr int kMaxYamlDepth = 64;
constexpr int kMaxYamlNodes = 100000;

void reject_duplicate_keys(const YAML::Node& node, const std::string& where, const fs::path& file,
                           int depth, int& visited) {
  if (depth > kMaxYamlDepth || ++visited > kMaxYamlNodes)
    throw DatasetError(file, "nested too deeply or repeated through aliases (more than " +
                                 std::to_string(kMaxYamlDepth) + " levels or " +
                                 std::to_string(kMaxYamlNodes) + " nodes)");
  if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i)
      reject_duplicate_keys(node[i], where + "[" + std::to_string(i) + "]", file, depth + 1,
                            visited);
    return;
  }
  if (!node.IsMap()) return;
  std::vector<std::string> seen;
  for (const auto& entry : node) {
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : std::string("?");
    const std::string path = where.empty() ? key : where + "." + key;
    if (std::find(seen.begin(), seen.end(), key) != seen.end())
      throw DatasetError(file, "key '" + path + "' appears twice");
    seen.push_back(key);
    reject_duplicate_keys(entry.second, path, file, depth + 1, visited);
  }
}

YAML::Node load_yaml(const fs::path& file) {
  const std::uintmax_t size = regular_file_size(file);
  if (size > kMaxYamlBytes)
    throw DatasetError(file, "is " + std::to_string(size) +
                                 " bytes; a dataset YAML file may have at most " +
                                 std::to_string(kMaxYamlBytes));
  YAML::Node n;
  try {
    n = YAML::LoadFile(file.string());
  } catch (const YAML::Exception& e) {
    throw DatasetError(file, std::string("malformed YAML: ") + e.what());
  }
  if (!n.IsMap()) throw DatasetError(file, "is not a YAML mapping of keys to values");
  int visited = 0;
  reject_duplicate_keys(n, "", file, 0, visited);
  return n;
}

YAML::Node yaml_child(const YAML::Node& node, const std::string& key, const fs::path& file) {
  try {
    return node[key];
  } catch (const YAML::Exception&) {
    throw DatasetError(file, "'" + key + "' is looked up in something that is not a mapping");
  }
}

YAML::Node yaml_map(const YAML::Node& node, const std::string& key, const fs::path& file) {
  const YAML::Node v = yaml_child(node, key, file);
  if (!v) throw DatasetError(file, "missing key '" + key + "'");
  if (!v.IsMap()) throw DatasetError(file, "'" + key + "' must be a mapping ({key: value, ...})");
  return v;
}

void check_format(const YAML::Node& n, const std::string& expected, const fs::path& file) {
  const std::string format = yaml_get<std::string>(n, "format", file);
  if (format != expected)
    throw DatasetError(file, "format is " + quote_text(format) + ", expected '" + expected + "'");
}

double finite(double v, const std::string& what, const fs::path& file) {
  if (!std::isfinite(v)) throw DatasetError(file, what + " is not finite");
  return v;
}

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

double in_range(double v, double lo, double hi, const std::string& what, const fs::path& file) {
  if (!(v >= lo && v <= hi))
    throw DatasetError(file, what + " = " + num(v) + " is outside the plausible range [" + num(lo) +
                                 ", " + num(hi) + "]");
  return v;
}

Eigen::Isometry3d read_transform(const YAML::Node& node, const std::string& key,
                                 const fs::path& file) {
  const YAML::Node t = yaml_map(node, key, file);
  const auto xyz = yaml_get<std::vector<double>>(t, "translation_m", file);
  const auto q = yaml_get<std::vector<double>>(t, "rotation_xyzw", file);
  if (xyz.size() != 3 || q.size() != 4)
    throw DatasetError(file, key + " needs 3 translation and 4 quaternion values");
  for (double v : xyz) finite(v, key + ".translation_m", file);
  const Eigen::Vector3d translation(xyz[0], xyz[1], xyz[2]);
  if (!(translation.norm() < kMaxTranslation_m))
    throw DatasetError(file, key + ".translation_m is " + num(translation.norm()) +
                                 " m from the base; a mount is within " + num(kMaxTranslation_m) +
                                 " m");
  const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
  if (!(std::abs(quat.norm() - 1.0) < kQuaternionTolerance))
    throw DatasetError(file,
                       key + " quaternion is not unit length (|q| = " + num(quat.norm()) + ")");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = quat.normalized().toRotationMatrix();
  T.translation() = translation;
  return T;
}

}  // namespace localizer::dataset_io
