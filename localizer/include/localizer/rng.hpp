#pragma once
// Counter-based deterministic random numbers (splitmix64). Every draw is a pure function of
// (seed, stream, counter), so results do not depend on thread count or scheduling, and the
// distributions are written out here (std:: distributions are implementation-defined).

#include <Eigen/Core>
#include <cmath>
#include <cstdint>

namespace localizer {

inline constexpr double kTwoPi = 6.283185307179586476925;

// splitmix64 finaliser: a bijective 64-bit mix.
inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A key for an independent stream, e.g. hash_key(seed, step, particle).
inline std::uint64_t hash_key(std::uint64_t a, std::uint64_t b, std::uint64_t c = 0) {
  return splitmix64(splitmix64(splitmix64(a) ^ b) ^ c);
}

// Uniform double in [0, 1) from the top 53 bits.
inline double uniform_from_bits(std::uint64_t bits) {
  return static_cast<double>(bits >> 11) * 0x1.0p-53;
}

// One stream: draw n is splitmix64(key + n * golden). Cheap to construct per item.
// Not thread-safe; use one per thread/item.
class Rng {
 public:
  explicit Rng(std::uint64_t key) : key_(key) {}
  std::uint64_t next_u64() { return splitmix64(key_ + 0x632BE59BD9B4E019ull * counter_++); }
  double uniform() { return uniform_from_bits(next_u64()); }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n), n > 0 (multiply-shift; bias < 2^-32 for n < 2^32).
  std::uint64_t below(std::uint64_t n) {
    return static_cast<std::uint64_t>(uniform() * static_cast<double>(n)) % n;
  }
  // Standard normal via Box-Muller (one of the pair; u1 in (0, 1] avoids log(0)).
  double normal() {
    const double u1 = 1.0 - uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
  }
  // Uniform in the disc of radius r centred at 0 (area-uniform: radius = r * sqrt(u)).
  Eigen::Vector2d in_disc(double r) {
    const double rho = r * std::sqrt(uniform());
    const double phi = kTwoPi * uniform();
    return {rho * std::cos(phi), rho * std::sin(phi)};
  }

 private:
  std::uint64_t key_;
  std::uint64_t counter_ = 0;
};

}  // namespace localizer
