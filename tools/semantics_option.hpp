#pragma once
// The --semantics option of `ugvreg run`, `sweep` and `localize`: where the RANGE-SEMANTIC
// variants' labels come from. A command parses it once, where it reads the option; what
// metrics.json, summary.json and the sweep's plan record is semantics_name().

#include <optional>
#include <string>
#include <string_view>

namespace ugvreg {

enum class Semantics {
  kLearned,  // the trained segmenters of `ugvreg train-segmenter` (--models)
  kOracle,   // the dataset's truth/ labels: an ablation
};

inline const char* semantics_name(Semantics s) {
  return s == Semantics::kOracle ? "oracle" : "learned";
}

// "learned" or "oracle"; nullopt for anything else.
inline std::optional<Semantics> parse_semantics(std::string_view name) {
  if (name == "learned") return Semantics::kLearned;
  if (name == "oracle") return Semantics::kOracle;
  return std::nullopt;
}

}  // namespace ugvreg
