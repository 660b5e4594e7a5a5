#pragma once
// The scene generator's random numbers: counter-based streams (splitmix64 of seed, stream,
// index), so one feature's draws never shift another's, and uniform numbers made from raw bits
// (portable, unlike std::uniform_real_distribution). Every published scene depends on these
// draws to the bit: a new feature appends a Stream, it never reuses or reorders one.

#include <cstdint>

#include "ugvreg/rng.hpp"

namespace sim::gen {

enum Stream : std::uint64_t {
  kStreetsX = 1,
  kStreetsY,
  kBlockKind,
  kBlockLayout,
  kArcadePick,
  kStreetTree,
  kLawnTree,
  kShrub,
  kTreeShape,
  kContainer,
  kVehicleSlot,
  kVehicleType,
  kRoadVariant,
  // the organic layout's (appended: the grid's draws stay as they were)
  kOrganicLattice,
  kOrganicEdges,
  kOrganicBlock,
  kOrganicBuilding,
  kOrganicParking,
  kOrganicTree,
  kOrganicCulDeSac,
};

// One stream: a float view of ugvreg::Rng::splitmix opened at the mix of (seed, stream, index).
// uniform() is the double draw rounded to float (it can round up to 1), below() maps that float
// (ugvreg::Rng::below_float), and uniform(lo, hi) and chance() are float arithmetic on it: the
// draws every generated scene was made with, so none of them may change.
class Rng {
 public:
  Rng(std::uint64_t seed, Stream stream, std::uint64_t index = 0)
      : s_(ugvreg::Rng::splitmix(ugvreg::splitmix64(
            ugvreg::splitmix64(seed) ^
            ugvreg::splitmix64((static_cast<std::uint64_t>(stream) << 40) ^ index)))) {}
  std::uint64_t next() { return s_.next(); }
  float uniform() { return s_.uniform_float(); }
  float uniform(float lo, float hi) { return lo + (hi - lo) * uniform(); }
  int below(int n) { return s_.below_float(n); }
  bool chance(float p) { return uniform() < p; }

 private:
  ugvreg::Rng s_;
};

}  // namespace sim::gen
