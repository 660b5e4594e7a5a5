#pragma once
// The simulator's random numbers are the project's (ugvreg/rng.hpp); this header gives them
// their sim:: names. sim::Rng(seed) is the sequential stream, splitmix64(splitmix64(seed) + n),
// with the recommended below().

#include <cstdint>

#include "ugvreg/rng.hpp"

namespace sim {

using ugvreg::hash_combine;
using ugvreg::splitmix64;
using ugvreg::to_unit;

// A sequential stream for single-threaded use (route planning, drift integration).
class Rng : public ugvreg::Rng {
 public:
  explicit Rng(std::uint64_t seed) : ugvreg::Rng(ugvreg::Rng::sequential(seed)) {}
};

}  // namespace sim
