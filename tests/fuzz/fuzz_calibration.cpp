// Fuzz target: localizer::read_calibration, the robot's mounts and camera
// (sensor/calibration.yaml).
#include <cmath>

#include "fuzz_common.hpp"
#include "localizer/dataset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static ugvreg_fuzz::InputFile input("calibration", "calibration.yaml");
  const std::filesystem::path& file = input.write(data, size);
  return ugvreg_fuzz::guarded<localizer::DatasetError>([&] {
    const localizer::Calibration c = localizer::read_calibration(file);
    for (const Eigen::Isometry3d* T : {&c.T_base_lidar, &c.T_base_camera}) {
      ugvreg_fuzz::check(T->matrix().allFinite(), "finite transforms");
      ugvreg_fuzz::check(T->linear().isUnitary(1e-6), "rotations are orthonormal");
    }
    if (c.camera) {
      const localizer::PinholeIntrinsics& k = *c.camera;
      ugvreg_fuzz::check(k.width_px > 0 && k.height_px > 0 && k.fx_px > 0 && k.fy_px > 0 &&
                             std::isfinite(k.fx_px) && std::isfinite(k.fy_px) &&
                             std::isfinite(k.cx_px) && std::isfinite(k.cy_px),
                         "camera intrinsics in range");
    }
  });
}
