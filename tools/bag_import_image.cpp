#include <opencv2/imgproc.hpp>

#include "bag_import.hpp"

namespace ugvreg::bags {

std::optional<std::pair<int, int>> compressed_size(const std::string& d) {
  auto be16 = [&](std::size_t i) {
    return static_cast<int>(static_cast<unsigned char>(d[i])) << 8 |
           static_cast<unsigned char>(d[i + 1]);
  };
  if (d.size() >= 24 && d.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0) {
    const auto be32 = [&](std::size_t i) {
      return static_cast<std::uint32_t>(be16(i)) << 16 | static_cast<std::uint32_t>(be16(i + 2));
    };
    if (be32(16) > 100000 || be32(20) > 100000) return std::pair<int, int>{100001, 100001};
    return std::pair<int, int>{static_cast<int>(be32(16)), static_cast<int>(be32(20))};
  }
  if (d.size() >= 4 && static_cast<unsigned char>(d[0]) == 0xFF &&
      static_cast<unsigned char>(d[1]) == 0xD8) {
    std::size_t i = 2;
    while (i + 9 < d.size()) {
      if (static_cast<unsigned char>(d[i]) != 0xFF) return std::nullopt;
      const unsigned marker = static_cast<unsigned char>(d[i + 1]);
      if (marker == 0xFF) {
        ++i;
        continue;
      }
      const std::size_t length = static_cast<std::size_t>(be16(i + 2));
      if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC)
        return std::pair<int, int>{be16(i + 7), be16(i + 5)};
      i += 2 + length;
    }
  }
  return std::nullopt;
}

cv::Mat to_bgr8(const cv::Mat& m, const std::string& at) {
  if (m.depth() != CV_8U) throw std::runtime_error(at + ": the image is not 8-bit");
  cv::Mat out;
  if (m.channels() == 3) return m;
  if (m.channels() == 1)
    cv::cvtColor(m, out, cv::COLOR_GRAY2BGR);
  else if (m.channels() == 4)
    cv::cvtColor(m, out, cv::COLOR_BGRA2BGR);
  else
    throw std::runtime_error(at + ": an image of " + std::to_string(m.channels()) + " channels");
  return out;
}

cv::Mat raw_image(const ros::Image& im, const std::string& at) {
  struct Enc {
    int type, code, bytes_per_pixel;
  };
  static const std::map<std::string, Enc> encodings = {
      {"bgr8", {CV_8UC3, -1, 3}},
      {"rgb8", {CV_8UC3, cv::COLOR_RGB2BGR, 3}},
      {"mono8", {CV_8UC1, cv::COLOR_GRAY2BGR, 1}},
      {"8UC1", {CV_8UC1, cv::COLOR_GRAY2BGR, 1}},
      {"8UC3", {CV_8UC3, -1, 3}},
      {"bgra8", {CV_8UC4, cv::COLOR_BGRA2BGR, 4}},
      {"rgba8", {CV_8UC4, cv::COLOR_RGBA2BGR, 4}},
      {"bayer_rggb8", {CV_8UC1, cv::COLOR_BayerBG2BGR, 1}},
      {"bayer_bggr8", {CV_8UC1, cv::COLOR_BayerRG2BGR, 1}},
      {"bayer_gbrg8", {CV_8UC1, cv::COLOR_BayerGR2BGR, 1}},
      {"bayer_grbg8", {CV_8UC1, cv::COLOR_BayerGB2BGR, 1}}};
  const auto it = encodings.find(im.encoding);
  if (it == encodings.end())
    throw std::runtime_error(at + ": sensor_msgs/msg/Image encoding '" + im.encoding +
                             "' is not supported (bgr8, rgb8, mono8, bgra8, rgba8, bayer_*8)");
  const std::uint64_t bytes_per_row =
      static_cast<std::uint64_t>(im.width) * static_cast<std::uint64_t>(it->second.bytes_per_pixel);
  if (im.width == 0 || im.height == 0 || im.width > 10000 || im.height > 10000)
    throw std::runtime_error(at + ": image size " + std::to_string(im.width) + " x " +
                             std::to_string(im.height) + " px");
  if (im.step < bytes_per_row || static_cast<std::uint64_t>(im.step) * im.height > im.data.size())
    throw std::runtime_error(at + ": step " + std::to_string(im.step) + " and data of " +
                             std::to_string(im.data.size()) + " bytes do not hold " +
                             std::to_string(im.height) + " rows of " +
                             std::to_string(bytes_per_row) + " bytes");
  const cv::Mat view(static_cast<int>(im.height), static_cast<int>(im.width), it->second.type,
                     const_cast<char*>(im.data.data()), im.step);
  cv::Mat out;
  if (it->second.code < 0)
    out = view.clone();
  else
    cv::cvtColor(view, out, it->second.code);
  return out;
}

}  // namespace ugvreg::bags
