// Fuzz target: localizer::read_map_grid, the aerial map's grid (sensor/aerial/map.yaml).
#include <cmath>

#include "fuzz_common.hpp"
#include "localizer/dataset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static ugvreg_fuzz::InputFile input("map_yaml", "map.yaml");
  const std::filesystem::path& file = input.write(data, size);
  return ugvreg_fuzz::guarded<localizer::DatasetError>([&] {
    const localizer::MapGrid g = localizer::read_map_grid(file);
    ugvreg_fuzz::check(std::isfinite(g.resolution_m) && g.resolution_m > 0.0,
                       "resolution_m finite and > 0");
    ugvreg_fuzz::check(std::isfinite(g.origin_x_m) && std::isfinite(g.origin_y_m), "finite origin");
    ugvreg_fuzz::check(
        g.width_px > 0 && g.height_px > 0 && g.width_px <= 100000 && g.height_px <= 100000,
        "width_px/height_px in (0, 100000]");
  });
}
