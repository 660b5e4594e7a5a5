#pragma once
// Counter-based random numbers for the simulator and the localizer. Draw n of a stream is
// splitmix64(origin + n * step), a pure function of where the stream was opened and of n, so
// results do not depend on thread count or on the order in which items are evaluated. Every
// distribution is written out here: std:: distributions are implementation-defined, and the
// published datasets and results are reproduced bit for bit from these formulas.
//
// One stream class, Rng, opened three ways. Each way reproduces the draws of one of the three
// generators the project had before they became one (the simulator's, the localizer's and the
// scene generator's); they differ only in origin and step:
//   Rng::keyed(key)        draw n = splitmix64(key + n * kKeyedStep)          (the localizer's)
//   Rng::sequential(seed)  draw n = splitmix64(splitmix64(seed) + n)          (the simulator's)
//   Rng::splitmix(state)   draw n = splitmix64(state + (n + 1) * kGolden)     (the scene
//   generator's;
//                          this is SplitMix64 proper: state += golden, then mix)
// For new code, open streams with Rng::keyed(hash_combine(seed, what)): keyed streams cost
// nothing to open, so one per item (particle, sample, object) keeps items independent of each
// other and of the order they are visited in.
//
// Integers in [0, n) are mapped from the draws in three ways, each named, because each is what
// some published dataset or result was made with, and changing one would change those bytes:
//   below(n)         next() % n. The recommended mapping: exact integer arithmetic on all 64
//                    bits (bias below n / 2^64). The simulator's route and change draws use it.
//   below_scaled(n)  floor(uniform() * n) % n: 53 bits (bias below n / 2^53). The localizer's
//                    particle seeding and RANSAC samples use it.
//   below_float(n)   min(n - 1, floor(uniform_float() * n)) in float: 24 bits (bias up to
//                    n / 2^24). The scene generator's, with its float uniform_float().
// Keep each call site on the mapping it has; use below() in new code.

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "ugvreg/constants.hpp"

namespace ugvreg {

// 2^64 / golden ratio, odd: SplitMix64's increment.
inline constexpr std::uint64_t kGolden = 0x9E3779B97F4A7C15ull;
// The keyed streams' step (odd, so a stream visits 2^64 distinct inputs before it repeats).
inline constexpr std::uint64_t kKeyedStep = 0x632BE59BD9B4E019ull;

// The SplitMix64 output function of its argument plus kGolden: a bijective 64-bit mix.
constexpr std::uint64_t splitmix64(std::uint64_t x) {
  x += kGolden;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A key for an independent stream from two values, e.g. hash_combine(seed, 0x51A4) for one
// feature's draws, or hash_combine(feature_key, item) for one item's. The simulator's.
constexpr std::uint64_t hash_combine(std::uint64_t a, std::uint64_t b) {
  return splitmix64(a ^ (splitmix64(b) + kKeyedStep));
}

// A key for an independent stream from up to three values, e.g. hash_key(seed, step, particle).
// The localizer's; a different function from hash_combine (both stay: each made published
// results).
constexpr std::uint64_t hash_key(std::uint64_t a, std::uint64_t b, std::uint64_t c = 0) {
  return splitmix64(splitmix64(splitmix64(a) ^ b) ^ c);
}

// Uniform double in [0, 1) from the top 53 bits.
constexpr double to_unit(std::uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

// One stream of draws. Cheap to copy and to open; not thread-safe (use one per thread or item).
class Rng {
 public:
  // Draw n is splitmix64(origin + n * step), mod 2^64. Prefer the named openings below.
  constexpr Rng(std::uint64_t origin, std::uint64_t step) : origin_(origin), step_(step) {}

  // Recommended: a stream from a key (made with hash_combine or hash_key).
  static constexpr Rng keyed(std::uint64_t key) { return Rng(key, kKeyedStep); }
  // splitmix64(splitmix64(seed) + n): the simulator's sequential stream.
  static constexpr Rng sequential(std::uint64_t seed) { return Rng(splitmix64(seed), 1); }
  // SplitMix64 from `state`: each draw adds kGolden to the state, then mixes it.
  static constexpr Rng splitmix(std::uint64_t state) { return Rng(state + kGolden, kGolden); }

  std::uint64_t next() { return splitmix64(origin_ + step_ * counter_++); }

  double uniform() { return to_unit(next()); }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  // Standard normal via Box-Muller (one of the pair; u1 in (0, 1] avoids log(0)).
  double normal() {
    const double u1 = 1.0 - uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
  }

  // Uniform integer in [0, n), n > 0: the recommended mapping (see the top of this file).
  std::uint64_t below(std::uint64_t n) { return next() % n; }
  // Uniform integer in [0, n), n > 0, scaled from uniform(): the localizer's mapping.
  std::uint64_t below_scaled(std::uint64_t n) {
    return static_cast<std::uint64_t>(uniform() * static_cast<double>(n)) % n;
  }

  // uniform() rounded to float: in [0, 1], as rounding can reach 1 (the scene generator's).
  float uniform_float() { return static_cast<float>(uniform()); }
  // Uniform integer in [0, n), n > 0, from uniform_float(): the scene generator's mapping.
  int below_float(int n) {
    return std::min(n - 1, static_cast<int>(uniform_float() * static_cast<float>(n)));
  }

 private:
  std::uint64_t origin_;
  std::uint64_t step_;
  std::uint64_t counter_ = 0;
};

}  // namespace ugvreg
