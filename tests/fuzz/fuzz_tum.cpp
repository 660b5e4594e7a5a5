// Fuzz target: localizer::read_tum, a dataset's trajectories (slam.txt, truth/*.txt; TUM format).
#include <cmath>

#include "fuzz_common.hpp"
#include "localizer/dataset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static ugvreg_fuzz::InputFile input("tum", "slam.txt");
  const std::filesystem::path& file = input.write(data, size);
  return ugvreg_fuzz::guarded<localizer::DatasetError>([&] {
    const std::vector<localizer::StampedPose> poses = localizer::read_tum(file);
    for (std::size_t i = 0; i < poses.size(); ++i) {
      const localizer::StampedPose& p = poses[i];
      ugvreg_fuzz::check(std::isfinite(p.t_s) && p.T.matrix().allFinite(),
                         "finite times and poses");
      ugvreg_fuzz::check(i == 0 || p.t_s > poses[i - 1].t_s, "increasing timestamps");
      ugvreg_fuzz::check(p.T.linear().isUnitary(1e-6), "rotations are orthonormal");
    }
  });
}
