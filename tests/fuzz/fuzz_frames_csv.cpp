// Fuzz target: a dataset's sensor/frames.csv, read by localizer::Dataset::open. Every other file
// of the dataset is fixed and valid (a 4 x 4 map, a camera, three SLAM poses at 0, 0.5 and 1 s),
// so the input alone decides how far open() gets.
#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "fuzz_common.hpp"
#include "localizer/dataset.hpp"

namespace {

void write_text(const std::filesystem::path& file, const std::string& text) {
  ugvreg_fuzz::write_file(file, reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
}

// The dataset around the input; returns the path of frames.csv.
struct FixedDataset {
  ugvreg_fuzz::ScratchDir dir{"frames_csv"};
  std::filesystem::path frames_csv;
  FixedDataset() {
    const std::filesystem::path sensor = dir.path() / "sensor", aerial = sensor / "aerial";
    std::filesystem::create_directories(aerial);
    write_text(aerial / "map.yaml",
               "format: ugvreg-map-1\nresolution_m: 1.0\norigin_x_m: 0.0\norigin_y_m: "
               "4.0\nwidth_px: 4\nheight_px: 4\n");
    if (!cv::imwrite((aerial / "orthophoto.png").string(),
                     cv::Mat(4, 4, CV_8UC3, cv::Scalar(90, 120, 60))) ||
        !cv::imwrite((aerial / "dem.tiff").string(), cv::Mat(4, 4, CV_32F, cv::Scalar(0.0f))))
      std::abort();
    write_text(
        sensor / "calibration.yaml",
        "format: ugvreg-calibration-1\n"
        "T_base_lidar: {translation_m: [0, 0, 0.85], rotation_xyzw: [0, 0, 0, 1]}\n"
        "T_base_camera: {translation_m: [0.35, 0, 0.7], rotation_xyzw: [0.5, -0.5, 0.5, -0.5]}\n"
        "camera: {model: pinhole, width_px: 64, height_px: 48, fx_px: 32, fy_px: 32, cx_px: 31.5, "
        "cy_px: 23.5}\n");
    write_text(
        sensor / "slam.txt",
        "# t x y z qx qy qz qw\n0.0 0 0 0 0 0 0 1\n0.5 0.7 0 0 0 0 0 1\n1.0 1.5 0 0 0 0 0 1\n");
    frames_csv = sensor / "frames.csv";
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static FixedDataset dataset;
  ugvreg_fuzz::write_file(dataset.frames_csv, data, size);
  return ugvreg_fuzz::guarded<localizer::DatasetError>([&] {
    const localizer::Dataset d = localizer::Dataset::open(dataset.dir.path());
    const std::vector<localizer::Frame>& frames = d.frames();
    ugvreg_fuzz::check(!frames.empty() && frames.size() == d.slam().size(),
                       "one SLAM pose per frame");
    for (std::size_t i = 0; i < frames.size(); ++i) {
      ugvreg_fuzz::check(
          std::isfinite(frames[i].t_s) && (i == 0 || frames[i].t_s > frames[i - 1].t_s),
          "finite, increasing frame times");
      ugvreg_fuzz::check(!frames[i].scan.empty(), "every frame has a scan");
    }
  });
}
