#pragma once
// The localizer's random numbers are the project's (ugvreg/rng.hpp); this header gives them
// their localizer:: names and adds the one draw that needs Eigen. localizer::Rng(key) is the
// keyed stream, splitmix64(key + n * ugvreg::kKeyedStep).

#include <Eigen/Core>
#include <cmath>
#include <cstdint>

#include "ugvreg/constants.hpp"
#include "ugvreg/rng.hpp"

namespace localizer {

using ugvreg::hash_key;
using ugvreg::kTwoPi;
using ugvreg::splitmix64;
using ugvreg::to_unit;

// Uniform in the disc of radius r centred at 0 (area-uniform: radius = r * sqrt(u)).
inline Eigen::Vector2d in_disc(ugvreg::Rng& rng, double r) {
  const double rho = r * std::sqrt(rng.uniform());
  const double phi = kTwoPi * rng.uniform();
  return {rho * std::cos(phi), rho * std::sin(phi)};
}

// One keyed stream per item, e.g. Rng rng(hash_key(seed, step, particle)).
//
// below() here is the localizer's published mapping, ugvreg::Rng::below_scaled(); it hides the
// recommended ugvreg::Rng::below() so that the callers not yet saying below_scaled() draw what
// they drew before. Once every caller names below_scaled(), this class becomes
// `using Rng = ugvreg::Rng` (with ugvreg::Rng::keyed(key) at the call sites).
class Rng : public ugvreg::Rng {
 public:
  explicit Rng(std::uint64_t key) : ugvreg::Rng(ugvreg::Rng::keyed(key)) {}
  std::uint64_t next_u64() { return next(); }
  std::uint64_t below(std::uint64_t n) { return below_scaled(n); }
  Eigen::Vector2d in_disc(double r) { return localizer::in_disc(*this, r); }
};

}  // namespace localizer
