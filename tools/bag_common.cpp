#include "bag_common.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "localizer/dataset.hpp"

namespace ugvreg::bags {
using localizer::DatasetError;

std::string read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  if (!in && !in.eof()) throw std::runtime_error(file.string() + ": read failed");
  return s.str();
}

void write_bytes(const fs::path& file, const std::string& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw std::runtime_error(file.string() + ": write failed (disk full?)");
}

std::string num(double v) {
  char buf[64];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

std::int64_t stamp_ns(double t_s, const fs::path& file) {
  if (!(std::abs(t_s) < 1e9)) throw DatasetError(file, "time " + num(t_s) + " s is beyond 10^9 s");
  return kEpochNs + std::llround(t_s * 1e9);
}

ros::Header header(std::int64_t ns, const std::string& frame) { return {ros::from_ns(ns), frame}; }

ros::Vector3 to_ros(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
ros::Quaternion to_ros(const Eigen::Quaterniond& q) { return {q.x(), q.y(), q.z(), q.w()}; }

std::optional<Eigen::Isometry3d> isometry(const ros::Vector3& t, const ros::Quaternion& q) {
  const double values[] = {t.x, t.y, t.z, q.x, q.y, q.z, q.w};
  for (double v : values)
    if (!std::isfinite(v)) return std::nullopt;
  Eigen::Quaterniond r(q.w, q.x, q.y, q.z);
  if (std::abs(r.norm() - 1.0) > 1e-3) return std::nullopt;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = r.normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(t.x, t.y, t.z);
  return T;
}

ros::TransformStamped transform(std::int64_t ns, const std::string& parent,
                                const std::string& child, const Eigen::Isometry3d& T) {
  ros::TransformStamped t;
  t.header = header(ns, parent);
  t.child_frame_id = child;
  t.translation = to_ros(Eigen::Vector3d(T.translation()));
  t.rotation = to_ros(Eigen::Quaterniond(T.linear()).normalized());
  return t;
}

std::map<std::string, std::string> qos(bool latched) {
  const std::string forever = "\n    sec: 9223372036\n    nsec: 854775807";
  return {{"offered_qos_profiles", "- history: 3\n  depth: 0\n  reliability: 1\n  durability: " +
                                       std::string(latched ? "1" : "2") +
                                       "\n  deadline:" + forever + "\n  lifespan:" + forever +
                                       "\n  liveliness: 1\n  liveliness_lease_duration:" + forever +
                                       "\n  avoid_ros_namespace_conventions: false"}};
}

ros::TransformStamped transform(std::int64_t ns, const std::string& parent,
                                const std::string& child, const RawTransform& T) {
  ros::TransformStamped t;
  t.header = header(ns, parent);
  t.child_frame_id = child;
  t.translation = T.t;
  t.rotation = T.q;
  return t;
}

}  // namespace ugvreg::bags
