// Fuzz target: localizer::read_velodyne_pcap, a real robot's HDL-32E capture (libpcap file).
#include "fuzz_common.hpp"
#include "localizer/velodyne_pcap.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static ugvreg_fuzz::InputFile input("pcap", "lidar.pcap");
  const std::filesystem::path& file = input.write(data, size);
  return ugvreg_fuzz::guarded<localizer::DatasetError>([&] {
    const std::vector<localizer::VelodyneRevolution> revolutions =
        localizer::read_velodyne_pcap(file);
    for (const localizer::VelodyneRevolution& r : revolutions) {
      const std::size_t n = r.cloud.points.size();
      ugvreg_fuzz::check(n > 0, "every revolution has a return");
      ugvreg_fuzz::check(r.cloud.intensity.size() == n && r.cloud.ring.size() == n &&
                             r.time_s.size() == n && r.azimuth_centideg.size() == n &&
                             r.range_m.size() == n,
                         "per-point arrays of one size");
      for (std::size_t i = 0; i < n; ++i) {
        if (!r.cloud.points[i].allFinite() || r.cloud.ring[i] >= 32 ||
            r.azimuth_centideg[i] >= 36000) {
          ugvreg_fuzz::check(false, "finite points, ring < 32, azimuth < 36000");
          break;
        }
      }
    }
  });
}
