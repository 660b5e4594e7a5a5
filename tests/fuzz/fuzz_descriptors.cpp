// Fuzz target: localizer::read_map_descriptors, the localizer's descriptor cache file
// (sensor/aerial/.ugvreg-cache/descriptors-*.bin). Documented: nullopt for a missing, truncated
// or foreign file; it throws nothing.
#include "fuzz_common.hpp"
#include "localizer/descriptor.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static ugvreg_fuzz::InputFile input("descriptors", "descriptors-0000000000000000.bin");
  const std::filesystem::path& file = input.write(data, size);
  return ugvreg_fuzz::guarded<ugvreg_fuzz::NoException>([&] {
    const std::optional<localizer::MapDescriptors> d = localizer::read_map_descriptors(file);
    if (!d) {
      ugvreg_fuzz::state().rejected = true;
      return;
    }
    const std::size_t bytes = d->size() * static_cast<std::size_t>(localizer::kDescriptorStride);
    ugvreg_fuzz::check(d->range.size() == bytes && d->label.size() == bytes,
                       "range/label hold size() * stride bytes");
    ugvreg_fuzz::check(d->passed.empty() || d->passed.size() == bytes,
                       "passed is empty or size() * stride bytes");
    ugvreg_fuzz::check(d->num_lines >= 1 && d->num_lines <= localizer::kDescriptorStride,
                       "num_lines in [1, stride]");
  });
}
