#pragma once
// The scene generator's random numbers: counter-based streams (splitmix64 of seed, stream,
// index), so one feature's draws never shift another's, and uniform numbers made from raw bits
// (portable, unlike std::uniform_real_distribution). Every published scene depends on these
// draws to the bit: a new feature appends a Stream, it never reuses or reorders one.

#include <algorithm>
#include <cstdint>

namespace sim::gen {

inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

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

class Rng {
 public:
  Rng(std::uint64_t seed, Stream stream, std::uint64_t index = 0)
      : state_(splitmix64(splitmix64(seed) ^
                          splitmix64((static_cast<std::uint64_t>(stream) << 40) ^ index))) {}
  std::uint64_t next() {
    state_ += 0x9E3779B97F4A7C15ull;
    return splitmix64(state_);
  }
  float uniform() {
    return static_cast<float>(static_cast<double>(next() >> 11) * 0x1.0p-53);
  }  // [0, 1)
  float uniform(float lo, float hi) { return lo + (hi - lo) * uniform(); }
  int below(int n) { return std::min(n - 1, static_cast<int>(uniform() * static_cast<float>(n))); }
  bool chance(float p) { return uniform() < p; }

 private:
  std::uint64_t state_;
};

}  // namespace sim::gen
