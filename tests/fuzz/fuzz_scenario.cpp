// Fuzz target: ugvreg::load_scenario, the scenario files of `ugvreg simulate|run` (tools/).
#include "fuzz_common.hpp"
#include "scenario_yaml.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static ugvreg_fuzz::InputFile input("scenario", "scenario.yaml");
  const std::filesystem::path& file = input.write(data, size);
  return ugvreg_fuzz::guarded<ugvreg::ConfigError>([&] {
    const ugvreg::Scenario s = ugvreg::load_scenario(file);
    std::string why;
    ugvreg_fuzz::check(s.simulation.IsValid(&why) && s.localizer.IsValid(&why),
                       "a loaded scenario is valid");
  });
}
