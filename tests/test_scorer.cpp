// Scoring (§III-A): the fast paths against the plain-loop oracle, bit for bit.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "localizer/rng.hpp"
#include "localizer/scorer.hpp"
#include "ugvreg/check.hpp"

using namespace localizer;

namespace {

// The loops below name the paper's gamma = N / v by weight 0.
void set_weighting(ScoreConfig& c, double weight) {
  c.semantic_weighting = weight == 0.0 ? SemanticWeighting::kPaper : SemanticWeighting::kFixed;
  if (weight != 0.0) c.semantic_weight = weight;
}

// Ranges in 0..200 or invalid; labels in 0..3 or invalid; padding filled with garbage.
std::uint8_t random_range(Rng& rng, double p_invalid) {
  return rng.uniform() < p_invalid ? kInvalidRange : static_cast<std::uint8_t>(rng.below(201));
}
std::uint8_t random_label(Rng& rng, double p_invalid) {
  return rng.uniform() < p_invalid ? kInvalidLabel : static_cast<std::uint8_t>(rng.below(4));
}

// with_passed: a quarter of the lines also get a passed range (a crown the line went under).
MapDescriptors random_map(std::size_t n, int lines, std::uint64_t seed, bool with_passed = false) {
  MapDescriptors m;
  m.num_lines = lines;
  Rng rng(seed);
  for (std::size_t p = 0; p < n; ++p) {
    m.pixels.emplace_back(static_cast<int>(p % 100), static_cast<int>(p / 100));
    for (int i = 0; i < kDescriptorStride; ++i) {
      const bool pad = i >= lines;
      m.range.push_back(pad ? static_cast<std::uint8_t>(rng.below(256)) : random_range(rng, 0.2));
      m.label.push_back(pad ? static_cast<std::uint8_t>(rng.below(256)) : random_label(rng, 0.3));
      if (with_passed)
        m.passed.push_back(pad ? static_cast<std::uint8_t>(rng.below(256))
                               : random_range(rng, 0.75));
    }
  }
  return m;
}

Descriptor random_ugv(int lines, std::uint64_t seed, double p_invalid_label) {
  Descriptor d;
  d.num_lines = lines;
  Rng rng(seed);
  for (int i = 0; i < kDescriptorStride; ++i) {
    d.range[i] = i < lines ? random_range(rng, 0.2) : static_cast<std::uint8_t>(rng.below(256));
    d.label[i] =
        i < lines ? random_label(rng, p_invalid_label) : static_cast<std::uint8_t>(rng.below(256));
  }
  return d;
}

// The UGV descriptor as map pixel: map line (i + k) mod N = UGV line i.
void append_shifted(const Descriptor& ugv, int k, MapDescriptors* m) {
  const int n = ugv.num_lines;
  m->pixels.emplace_back(0, 0);
  for (int j = 0; j < kDescriptorStride; ++j) {
    const int i = ((j - k) % n + n) % n;
    m->range.push_back(j < n ? ugv.range[i] : kInvalidRange);
    m->label.push_back(j < n ? ugv.label[i] : kInvalidLabel);
  }
}

bool same_bits(const std::vector<PixelScore>& a, const std::vector<PixelScore>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(&a[i].score, &b[i].score, sizeof(float)) != 0 || a[i].shift != b[i].shift)
      return false;
  return true;
}

BestScore brute_force_argmax(const std::vector<PixelScore>& s) {
  BestScore b{0, s.at(0)};
  for (std::size_t i = 1; i < s.size(); ++i)
    if (s[i].score > b.score.score) b = BestScore{i, s[i]};
  return b;
}

}  // namespace

TEST_CASE("a map pixel equal to the UGV descriptor shifted by k scores N + gamma v at shift k",
          "[scorer]") {
  const Descriptor ugv = random_ugv(60, 3, 0.5);
  int v = 0;
  for (int i = 0; i < 60; ++i) v += ugv.label[i] != kInvalidLabel ? 1 : 0;
  REQUIRE(v > 0);
  MapDescriptors m;
  m.num_lines = 60;
  for (int k : {0, 1, 17, 59}) append_shifted(ugv, k, &m);
  ScoreConfig config;
  config.semantic_weighting = SemanticWeighting::kPaper;  // the paper's gamma = N / v
  const auto ref = score_reference(m, ugv, config);
  const int ks[] = {0, 1, 17, 59};
  for (std::size_t p = 0; p < 4; ++p) {
    CHECK(ref[p].shift == ks[p]);
    CHECK(ref[p].score == 120.0f);  // 60 range matches + (60 / v) * v label matches
  }
  config.semantic_weighting = SemanticWeighting::kFixed;  // the default: gamma = 1
  const auto unit = score_map(m, ugv, config);
  for (std::size_t p = 0; p < 4; ++p) {
    CHECK(unit[p].shift == ks[p]);
    CHECK(unit[p].score == static_cast<float>(60 + v));
  }
  config.use_semantics = false;
  const auto range_only = score_map(m, ugv, config);
  for (std::size_t p = 0; p < 4; ++p) CHECK(range_only[p].score == 60.0f);
}

TEST_CASE("quantised thresholds: |a - b| < round(d_th / quantum), and invalid only matches invalid",
          "[scorer]") {
  Descriptor ugv;
  ugv.num_lines = 1;
  ugv.range[0] = 100;
  ugv.label[0] = kInvalidLabel;
  MapDescriptors m;
  m.num_lines = 1;
  for (std::uint8_t r :
       {std::uint8_t{80}, std::uint8_t{81}, std::uint8_t{119}, std::uint8_t{120}, kInvalidRange}) {
    m.pixels.emplace_back(0, 0);
    for (int i = 0; i < kDescriptorStride; ++i) {
      m.range.push_back(i == 0 ? r : kInvalidRange);
      m.label.push_back(kInvalidLabel);
    }
  }
  const ScoreConfig config;  // 4 m / 0.2 m = 20 units
  REQUIRE(config.threshold_q(DescriptorConfig{}.range_quantum_m) == 20);
  const auto s = score_map(m, ugv, config);
  CHECK(s[0].score == 0.0f);
  CHECK(s[1].score == 1.0f);
  CHECK(s[2].score == 1.0f);
  CHECK(s[3].score == 0.0f);
  CHECK(s[4].score == 0.0f);
  ugv.range[0] = kInvalidRange;
  const auto open = score_map(m, ugv, config);
  CHECK(open[0].score == 0.0f);
  CHECK(open[4].score == 1.0f);
  m.range[0] = 240;  // valid, within 20 units of the invalid code 255: still no match
  CHECK(score_map(m, ugv, config)[0].score == 0.0f);
  CHECK(score_reference(m, ugv, config)[0].score == 0.0f);
  CHECK(same_bits(open, score_reference(m, ugv, config)));
}

TEST_CASE("score_map equals score_reference bit for bit, AVX2 and portable kernels", "[scorer]") {
  const bool avx2 = detail::avx2_available();
  if (!avx2) WARN("no AVX2 on this CPU: only the portable kernel is checked");
  for (int lines : {60, 64, 37, 1}) {
    for (bool with_passed : {false, true}) {
      const MapDescriptors m =
          random_map(3000, lines, 100 + static_cast<std::uint64_t>(lines), with_passed);
      for (double p_invalid_label : {0.4, 1.0}) {  // 1.0: v = 0, gamma = 0
        const Descriptor ugv =
            random_ugv(lines, 200 + static_cast<std::uint64_t>(lines), p_invalid_label);
        for (bool sem : {true, false}) {
          for (double weight : {0.0, 1.0, 2.5}) {  // 0: the paper's N / v
            ScoreConfig config;
            config.use_semantics = sem;
            set_weighting(config, weight);
            config.passed_threshold_m = 0.6 + weight;  // 3, 8 and 16 range units
            INFO("lines " << lines << " passed " << with_passed << " p_invalid_label "
                          << p_invalid_label << " semantics " << sem << " weight " << weight);
            const auto ref = score_reference(m, ugv, config);
            CHECK(same_bits(
                ref, detail::score_map_with(m, ugv, config, detail::ScoreKernel::kPortable)));
            if (avx2)
              CHECK(same_bits(ref,
                              detail::score_map_with(m, ugv, config, detail::ScoreKernel::kAvx2)));
            CHECK(same_bits(ref, score_map(m, ugv, config)));
            const BestScore best = best_score(m, ugv, config);
            CHECK(best.index == brute_force_argmax(ref).index);
          }
        }
      }
    }
  }
}

TEST_CASE("score_map_at scores exactly the pixels asked for, as score_map does", "[scorer]") {
  for (bool with_passed : {false, true}) {
    const MapDescriptors m = random_map(5000, 60, 300 + (with_passed ? 1 : 0), with_passed);
    const Descriptor ugv = random_ugv(60, 301, 0.4);
    Rng rng(302);
    std::vector<std::uint32_t> at;
    for (std::uint32_t p = 0; p < m.size(); ++p)
      if (rng.below(5) == 0 || (p >= 1000 && p < 1400)) at.push_back(p);  // scattered and a run
    for (bool sem : {true, false}) {
      ScoreConfig config;
      config.use_semantics = sem;
      const auto all = score_map(m, ugv, config);
      for (auto kernel : {detail::ScoreKernel::kPortable, detail::ScoreKernel::kAuto}) {
        const auto some = detail::score_map_at_with(m, ugv, config, at, kernel);
        REQUIRE(some.size() == m.size());
        std::size_t next = 0, scored = 0;
        for (std::size_t p = 0; p < m.size(); ++p) {
          const bool wanted = next < at.size() && at[next] == p;
          INFO("pixel " << p << " wanted " << wanted << " semantics " << sem);
          if (wanted) {
            ++next, ++scored;
            REQUIRE(std::memcmp(&some[p].score, &all[p].score, sizeof(float)) == 0);
            REQUIRE(some[p].shift == all[p].shift);
          } else {
            REQUIRE(some[p].score == kNotScored);
          }
        }
        CHECK(scored == at.size());
      }
    }
    CHECK_THROWS_AS(score_map_at(m, ugv, ScoreConfig{}, {3, 2}), std::runtime_error);
    CHECK_THROWS_AS(score_map_at(m, ugv, ScoreConfig{}, {static_cast<std::uint32_t>(m.size())}),
                    std::runtime_error);
    CHECK(std::all_of(score_map_at(m, ugv, ScoreConfig{}, {}).begin(),
                      score_map_at(m, ugv, ScoreConfig{}, {}).end(),
                      [](const PixelScore& s) { return s.score == kNotScored; }));
  }
}

TEST_CASE("a map line with a passed range matches a UGV range near either of its two ranges",
          "[scorer]") {
  // The UGV sees, at shift k, what the map sees except on lines 0..9: there the map's line
  // passed under a crown (passed range = the UGV's range) and stops 10 m farther on.
  const Descriptor ugv = [] {
    Descriptor d = random_ugv(60, 21, 1.0);  // no labels: pure range
    Rng rng(22);
    for (int i = 0; i < 60; ++i)
      d.range[i] = static_cast<std::uint8_t>(rng.below(201));  // all valid
    return d;
  }();
  const int k = 17;
  MapDescriptors m;
  m.num_lines = 60;
  append_shifted(ugv, k, &m);
  m.passed.assign(kDescriptorStride, kInvalidRange);
  for (int i = 0; i < 10; ++i) {
    const int j = (i + k) % 60;
    m.passed[j] = m.range[j];
    m.range[j] = static_cast<std::uint8_t>(m.range[j] + 50);  // 10 m beyond: no match by itself
  }
  ScoreConfig config;
  config.use_semantics = false;
  const auto with = score_reference(m, ugv, config);
  CHECK(with[0].score == 60.0f);
  CHECK(with[0].shift == k);
  CHECK(same_bits(with, score_map(m, ugv, config)));
  MapDescriptors without = m;
  without.passed.clear();
  CHECK(score_reference(without, ugv, config)[0].score == 50.0f);
  // The passed range has its own threshold (default 1 m = 5 units): 1.2 m off no longer
  // matches, though it is within d_th; with a 2 m passed threshold it does again.
  MapDescriptors off = m;
  for (int i = 0; i < 10; ++i)
    off.passed[(i + k) % 60] = static_cast<std::uint8_t>(off.passed[(i + k) % 60] + 6);
  CHECK(score_reference(off, ugv, config)[0].score == 50.0f);
  CHECK(same_bits(score_reference(off, ugv, config), score_map(off, ugv, config)));
  ScoreConfig wide = config;
  wide.passed_threshold_m = 2.0;
  CHECK(score_reference(off, ugv, wide)[0].score == 60.0f);
  CHECK(same_bits(score_reference(off, ugv, wide), score_map(off, ugv, wide)));
  // A passed range never matches an invalid UGV range, and an invalid one is no alternative.
  Descriptor open = ugv;
  for (int i = 0; i < 10; ++i) open.range[i] = kInvalidRange;
  const auto o = score_reference(m, open, config);
  CHECK(o[0].score <= 50.0f);
  for (int j = 0; j < 60; ++j) m.passed[j] = kInvalidRange;
  CHECK(same_bits(score_reference(m, ugv, config), score_reference(without, ugv, config)));
  // Sizes are checked.
  m.passed.resize(10);
  CHECK_THROWS_AS(score_map(m, ugv, config), std::runtime_error);
}

TEST_CASE("a fixed semantic weight gamma scores s = cr + gamma cs", "[scorer]") {
  const Descriptor ugv = random_ugv(60, 9, 0.5);
  MapDescriptors m;
  m.num_lines = 60;
  append_shifted(ugv, 7, &m);  // every range and every valid label matches at shift 7
  int v = 0;
  for (int i = 0; i < 60; ++i) v += ugv.label[static_cast<std::size_t>(i)] != kInvalidLabel;
  ScoreConfig config;
  config.semantic_weight = 1.5;
  const auto s = score_reference(m, ugv, config);
  CHECK(s[0].shift == 7);
  CHECK(s[0].score == Approx(60.0 + 1.5 * v));
  config.semantic_weighting = SemanticWeighting::kPaper;  // reads no semantic_weight
  CHECK(score_reference(m, ugv, config)[0].score == Approx(120.0));
  config.semantic_weight = 0.0;
  CHECK(config.IsValid(nullptr));
  config.semantic_weighting = SemanticWeighting::kFixed;
  CHECK_FALSE(config.IsValid(nullptr));  // 0 is no longer a hidden name for N / v
  config.semantic_weight = -1.0;
  CHECK_FALSE(config.IsValid(nullptr));
}

TEST_CASE("a map of near copies: scores are mostly high, still bit-identical", "[scorer]") {
  // Map pixels = UGV descriptor shifted, with a few lines perturbed, so many shifts tie-break.
  const Descriptor ugv = random_ugv(60, 9, 0.3);
  MapDescriptors m;
  m.num_lines = 60;
  Rng rng(5);
  for (int p = 0; p < 2000; ++p) {
    append_shifted(ugv, static_cast<int>(rng.below(60)), &m);
    for (int e = 0; e < 6; ++e) {
      const std::size_t at = static_cast<std::size_t>(p) * kDescriptorStride + rng.below(60);
      m.range[at] = random_range(rng, 0.2);
      m.label[at] = random_label(rng, 0.3);
    }
  }
  for (bool sem : {true, false}) {
    ScoreConfig config;
    config.use_semantics = sem;
    const auto ref = score_reference(m, ugv, config);
    CHECK(same_bits(ref, detail::score_map_with(m, ugv, config, detail::ScoreKernel::kPortable)));
    if (detail::avx2_available())
      CHECK(same_bits(ref, detail::score_map_with(m, ugv, config, detail::ScoreKernel::kAvx2)));
    const BestScore best = best_score(m, ugv, config);
    const BestScore expected = brute_force_argmax(ref);
    CHECK(best.index == expected.index);
    CHECK(best.score.score == expected.score.score);
    CHECK(best.score.shift == expected.score.shift);
  }
}

TEST_CASE("best_score equals the brute-force argmax (ties: lowest index)", "[scorer]") {
  for (std::uint64_t seed = 0; seed < 4; ++seed) {
    MapDescriptors m = random_map(5000, 60, seed);  // two pruning chunks
    const Descriptor ugv = random_ugv(60, 50 + seed, 0.5);
    // Plant two exact copies late in the map: the earlier one must win the tie.
    const std::size_t first = m.size();
    append_shifted(ugv, static_cast<int>(seed * 7), &m);
    append_shifted(ugv, static_cast<int>(seed * 7), &m);
    for (bool sem : {true, false}) {
      ScoreConfig config;
      config.use_semantics = sem;
      const auto ref = score_reference(m, ugv, config);
      const BestScore expected = brute_force_argmax(ref);
      CHECK(expected.index == first);
      for (auto kernel : {detail::ScoreKernel::kPortable, detail::ScoreKernel::kAuto}) {
        const BestScore best = detail::best_score_with(m, ugv, config, kernel);
        CHECK(best.index == expected.index);
        CHECK(best.score.score == expected.score.score);
        CHECK(best.score.shift == expected.score.shift);
      }
    }
    // Without the planted copies, the argmax of a random map.
    m.pixels.resize(first);
    m.range.resize(first * kDescriptorStride);
    m.label.resize(first * kDescriptorStride);
    const ScoreConfig config;
    const BestScore expected = brute_force_argmax(score_reference(m, ugv, config));
    const BestScore best = best_score(m, ugv, config);
    CHECK(best.index == expected.index);
    CHECK(best.score.score == expected.score.score);
  }
}

TEST_CASE("scorer rejects inconsistent inputs", "[scorer]") {
  MapDescriptors m = random_map(10, 60, 1);
  const Descriptor ugv = random_ugv(59, 1, 0.5);
  CHECK_THROWS_AS(score_map(m, ugv, ScoreConfig{}), ugvreg::ConfigError);
  Descriptor finer = random_ugv(60, 1, 0.5);
  finer.range_quantum_m = 0.1;  // the map's is 0.2 m
  CHECK_THROWS_AS(score_map(m, finer, ScoreConfig{}), ugvreg::ConfigError);
  m.range.pop_back();
  CHECK_THROWS_AS(score_reference(m, random_ugv(60, 1, 0.5), ScoreConfig{}), std::runtime_error);
  ScoreConfig bad;
  bad.range_threshold_m = 0.0;
  CHECK_FALSE(bad.IsValid(nullptr));
  CHECK_THROWS_AS(best_score(random_map(10, 60, 1), random_ugv(60, 1, 0.5), bad),
                  ugvreg::ConfigError);
  CHECK_THROWS_AS(best_score(random_map(0, 60, 1), random_ugv(60, 1, 0.5), ScoreConfig{}),
                  std::runtime_error);
  ScoreConfig bad_passed;
  bad_passed.passed_threshold_m = std::nan("");
  CHECK_FALSE(bad_passed.IsValid(nullptr));
  bad_passed.passed_threshold_m = 0.05;  // rounds to 0 units of a 0.2 m quantum, 1 of 0.05 m
  CHECK(bad_passed.IsValid(nullptr));
  CHECK_FALSE(bad_passed.fits_quantum(0.2));
  CHECK(bad_passed.fits_quantum(0.05));
  CHECK_THROWS_AS(score_map(random_map(10, 60, 1), random_ugv(60, 1, 0.5), bad_passed),
                  ugvreg::ConfigError);
}

namespace {

// Eqs. (1)-(4) written out again from the paper, in metres, sharing no code with scorer.cpp:
// line i of the UGV faces map line (i + k) mod N; a range matches when both are open or both
// are closer than d_th to each other (or, where the map line passed under a crown, the UGV
// range is within the passed threshold of where it entered it); labels match when equal and
// known; s_k = cr + gamma cs with gamma = N / v (the paper) or a fixed weight; S = max_k s_k at
// the lowest k that reaches it.
struct OracleScore {
  double score = 0.0;
  int shift = 0;
};

OracleScore oracle(const MapDescriptors& map, std::size_t p, const Descriptor& ugv,
                   const ScoreConfig& c) {
  const int n = ugv.num_lines;
  const double q = map.range_quantum_m, eps = 1e-9;
  auto open = [](std::uint8_t r) { return r == 255; };
  auto metres = [q](std::uint8_t r) { return r * q; };
  int v = 0;
  for (int i = 0; i < n; ++i) v += ugv.label[i] != 255;
  const double gamma =
      !c.use_semantics || v == 0
          ? 0.0
          : (c.semantic_weighting == SemanticWeighting::kFixed ? c.semantic_weight : double(n) / v);
  OracleScore best{-1.0, 0};
  for (int k = 0; k < n; ++k) {
    int cr = 0, cs = 0;
    for (int i = 0; i < n; ++i) {
      const std::size_t j = p * kDescriptorStride + static_cast<std::size_t>((i + k) % n);
      const std::uint8_t f = ugv.range[i], F = map.range[j];
      bool match = open(f) && open(F);
      if (!open(f) && !open(F)) match = std::abs(metres(f) - metres(F)) < c.range_threshold_m - eps;
      if (!map.passed.empty() && !open(f) && !open(map.passed[j]))
        match = match || std::abs(metres(f) - metres(map.passed[j])) < c.passed_threshold_m - eps;
      cr += match;
      cs += ugv.label[i] != 255 && ugv.label[i] == map.label[j];
    }
    const double s = cr + gamma * cs;
    if (s > best.score + eps) best = {s, k};
  }
  return best;
}

}  // namespace

TEST_CASE("score_map agrees with the equations written out independently in metres", "[scorer]") {
  for (int lines : {60, 17}) {
    for (bool with_passed : {false, true}) {
      const MapDescriptors m =
          random_map(600, lines, 700 + static_cast<std::uint64_t>(lines), with_passed);
      for (double p_invalid_label : {0.3, 1.0}) {
        const Descriptor ugv =
            random_ugv(lines, 800 + static_cast<std::uint64_t>(lines), p_invalid_label);
        for (bool sem : {true, false}) {
          // Thresholds on the range quantum (0.2 m): the paper's 4 m, 1 m and 0.6 m, and weights in
          // steps of 1/16 (0 is the paper's N / v).
          for (double d_th : {4.0, 1.0}) {
            for (double weight : {0.0, 1.0, 0.5, 2.25}) {
              ScoreConfig config;
              config.use_semantics = sem;
              set_weighting(config, weight);
              config.range_threshold_m = d_th;
              config.passed_threshold_m = weight == 0.5 ? 0.6 : 1.0;
              INFO("lines " << lines << " passed " << with_passed << " p_invalid_label "
                            << p_invalid_label << " semantics " << sem << " d_th " << d_th
                            << " weight " << weight);
              const std::vector<PixelScore> fast = score_map(m, ugv, config);
              int mismatches = 0;
              std::size_t first = 0;
              for (std::size_t p = 0; p < m.size(); ++p) {
                const OracleScore o = oracle(m, p, ugv, config);
                const bool same =
                    std::abs(fast[p].score - o.score) < 1e-4 && fast[p].shift == o.shift;
                if (!same && mismatches++ == 0) first = p;
              }
              if (mismatches > 0) {
                const OracleScore o = oracle(m, first, ugv, config);
                UNSCOPED_INFO("pixel " << first << ": score_map " << fast[first].score
                                       << " at shift " << int{fast[first].shift} << ", equations "
                                       << o.score << " at shift " << o.shift);
              }
              CHECK(mismatches == 0);
            }
          }
        }
      }
    }
  }
}
