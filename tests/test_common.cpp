// ugvreg_common: the one stream class reproduces, draw for draw, the three generators the
// simulator, the localizer and the scene generator had before they shared it (written out
// below as they were), so every published dataset and result keeps its bytes.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>

#include "localizer/rng.hpp"
#include "sim/rng.hpp"
#include "ugvreg/constants.hpp"
#include "ugvreg/rng.hpp"

namespace {

// ---- The three generators as they were (before the house, commit dacdd08) ----

std::uint64_t old_splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
double old_to_unit(std::uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

struct OldSimRng {
  explicit OldSimRng(std::uint64_t seed) : state(old_splitmix64(seed)) {}
  std::uint64_t next() { return old_splitmix64(state++); }
  double uniform() { return old_to_unit(next()); }
  double normal() {
    const double u1 = 1.0 - uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }
  std::uint64_t below(std::uint64_t n) { return next() % n; }
  std::uint64_t state;
};

struct OldLocalizerRng {
  explicit OldLocalizerRng(std::uint64_t k) : key(k) {}
  std::uint64_t next_u64() { return old_splitmix64(key + 0x632BE59BD9B4E019ull * counter++); }
  double uniform() { return old_to_unit(next_u64()); }
  std::uint64_t below(std::uint64_t n) {
    return static_cast<std::uint64_t>(uniform() * static_cast<double>(n)) % n;
  }
  double normal() {
    const double u1 = 1.0 - uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586476925 * u2);
  }
  std::uint64_t key, counter = 0;
};

struct OldGeneratorRng {
  OldGeneratorRng(std::uint64_t seed, std::uint64_t stream, std::uint64_t index)
      : state(old_splitmix64(old_splitmix64(seed) ^ old_splitmix64((stream << 40) ^ index))) {}
  std::uint64_t next() {
    state += 0x9E3779B97F4A7C15ull;
    return old_splitmix64(state);
  }
  float uniform() { return static_cast<float>(static_cast<double>(next() >> 11) * 0x1.0p-53); }
  int below(int n) { return std::min(n - 1, static_cast<int>(uniform() * static_cast<float>(n))); }
  std::uint64_t state;
};

const std::uint64_t kSeeds[] = {0, 1, 42, 0xDEADBEEFull, ~std::uint64_t{0}, 0x8000000000000000ull};

}  // namespace

TEST_CASE("splitmix64 hash_combine hash_key and to_unit are the old functions") {
  for (std::uint64_t a : kSeeds) {
    for (std::uint64_t b : kSeeds) {
      CHECK(ugvreg::splitmix64(a ^ b) == old_splitmix64(a ^ b));
      CHECK(ugvreg::hash_combine(a, b) ==
            old_splitmix64(a ^ (old_splitmix64(b) + 0x632BE59BD9B4E019ull)));
      CHECK(ugvreg::hash_key(a, b, a + b) ==
            old_splitmix64(old_splitmix64(old_splitmix64(a) ^ b) ^ (a + b)));
      CHECK(ugvreg::to_unit(a * 31 + b) == old_to_unit(a * 31 + b));
    }
  }
  CHECK(ugvreg::to_unit(~std::uint64_t{0}) < 1.0);
  CHECK(ugvreg::to_unit(0) == 0.0);
}

TEST_CASE("sim Rng draws what the simulator's sequential stream drew") {
  for (std::uint64_t seed : kSeeds) {
    sim::Rng now(seed);
    OldSimRng old(seed);
    for (int i = 0; i < 2000; ++i) {
      switch (i % 4) {
        case 0:
          REQUIRE(now.next() == old.next());
          break;
        case 1:
          REQUIRE(now.uniform() == old.uniform());
          break;
        case 2:
          REQUIRE(now.normal() == old.normal());
          break;
        default:
          REQUIRE(now.below(1 + i % 37) == old.below(1 + i % 37));
          break;
      }
    }
  }
}

TEST_CASE("localizer Rng draws what the localizer's keyed stream drew") {
  for (std::uint64_t key : kSeeds) {
    localizer::Rng now(key);
    OldLocalizerRng old(key);
    for (int i = 0; i < 2000; ++i) {
      switch (i % 4) {
        case 0:
          REQUIRE(now.next_u64() == old.next_u64());
          break;
        case 1:
          REQUIRE(now.uniform() == old.uniform());
          break;
        case 2:
          REQUIRE(now.normal() == old.normal());
          break;
        default:
          REQUIRE(now.below(1 + i % 37) == old.below(1 + i % 37));
          break;
      }
    }
    // The named mapping on the plain stream is the same draw as localizer::Rng::below().
    ugvreg::Rng plain = ugvreg::Rng::keyed(key);
    OldLocalizerRng again(key);
    for (std::uint64_t n = 1; n < 500; ++n) REQUIRE(plain.below_scaled(n) == again.below(n));
  }
}

TEST_CASE("Rng splitmix draws what the scene generator's streams drew") {
  for (std::uint64_t seed : kSeeds) {
    for (std::uint64_t stream : {1ull, 7ull, 20ull}) {
      const std::uint64_t index = seed % 1000;
      OldGeneratorRng old(seed, stream, index);
      ugvreg::Rng now = ugvreg::Rng::splitmix(ugvreg::splitmix64(
          ugvreg::splitmix64(seed) ^ ugvreg::splitmix64((stream << 40) ^ index)));
      for (int i = 0; i < 2000; ++i) {
        if (i % 2 == 0) {
          REQUIRE(now.uniform_float() == old.uniform());
        } else {
          REQUIRE(now.below_float(1 + i % 23) == old.below(1 + i % 23));
        }
      }
    }
  }
}

TEST_CASE("the integer mappings stay in range and differ as documented") {
  ugvreg::Rng a = ugvreg::Rng::keyed(5), b = ugvreg::Rng::keyed(5), c = ugvreg::Rng::keyed(5);
  int differ = 0;
  for (int i = 0; i < 1000; ++i) {
    const std::uint64_t n = 3 + static_cast<std::uint64_t>(i % 11);
    const std::uint64_t x = a.below(n), y = b.below_scaled(n);
    const int z = c.below_float(static_cast<int>(n));
    REQUIRE(x < n);
    REQUIRE(y < n);
    REQUIRE(z >= 0);
    REQUIRE(z < static_cast<int>(n));
    differ += x != y;
  }
  CHECK(differ > 500);  // the same draws, mapped differently: which one a call site uses matters
}

TEST_CASE("the angle constants and conversions") {
  CHECK(ugvreg::kPi == M_PI);
  CHECK(ugvreg::kTwoPi == 2.0 * M_PI);
  CHECK(ugvreg::kPiF == 3.14159265f);
  CHECK(ugvreg::deg_to_rad(180.0) == ugvreg::kPi);
  CHECK(ugvreg::rad_to_deg(ugvreg::kPi / 2.0) == 90.0);
  CHECK(ugvreg::kRadPerDegree == M_PI / 180.0);
  CHECK(ugvreg::kRadPerCentidegree * 18000.0 == Approx(M_PI).epsilon(1e-15));
}
