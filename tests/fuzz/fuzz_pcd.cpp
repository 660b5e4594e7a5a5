// Fuzz target: localizer::read_pcd, a dataset's LiDAR scans (PCD, ascii or binary).
#include <cmath>

#include "fuzz_common.hpp"
#include "localizer/dataset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static ugvreg_fuzz::InputFile input("pcd", "scan.pcd");
  const std::filesystem::path& file = input.write(data, size);
  return ugvreg_fuzz::guarded<localizer::DatasetError>([&] {
    const localizer::PointCloud cloud = localizer::read_pcd(file);
    const std::size_t n = cloud.points.size();
    ugvreg_fuzz::check(cloud.intensity.empty() || cloud.intensity.size() == n,
                       "one intensity per point or none");
    ugvreg_fuzz::check(cloud.ring.empty() || cloud.ring.size() == n, "one ring per point or none");
    for (const Eigen::Vector3f& p : cloud.points) {
      if (!p.allFinite()) {  // non-finite points are "no return" and dropped
        ugvreg_fuzz::check(false, "every point is finite");
        break;
      }
    }
  });
}
