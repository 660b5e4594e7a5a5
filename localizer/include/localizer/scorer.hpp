#pragma once
// Descriptor similarity scoring (paper §III-A, Eqs. 1-4), exhaustive over the N headings.
//
//   delta_range,i = |f_i - F_{(i+k) mod N}| < d_th   (quantised: |a - b| < round(d_th / quantum)
//                   range units; invalid vs invalid matches, invalid vs valid never does)
//                   or, where the map line passed under a crown (MapDescriptors::passed, P),
//                   |f_i - P_{(i+k) mod N}| < passed threshold (f_i valid)
//   delta_sem,i   = labels equal and both valid
//   s_k = cr_k + gamma * cs_k,  gamma = N / v  (v = valid UGV labels; gamma = 0 if v = 0 or
//                                               semantics are off)
//   S(p) = max_k s_k
// For exact reproducibility the best shift maximises the integer key v * cr + N * cs (just cr
// when gamma = 0), lowest shift on ties, and score = float(cr + gamma * cs) computed by one
// function in every path. A shift k means UGV line i faces map line (i + k) mod N, i.e. the
// UGV's heading in the map is k * 360/N degrees. Only lines 0..N-1 are ever read.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "localizer/descriptor.hpp"

namespace localizer {

// How a label match weighs against a range match (gamma of Eq. 3).
enum class SemanticWeighting {
  kFixed,  // gamma = ScoreConfig::semantic_weight, in steps of 1/16
  kPaper,  // the paper's gamma = N / v
};
const char* semantic_weighting_name(SemanticWeighting w);  // "fixed", "paper"

// The range quantum is not a setting here: thresholds are converted with the quantum of the
// descriptors being scored (DescriptorConfig::range_quantum_m, carried by Descriptor and
// MapDescriptors), which must be the same on both sides.
struct ScoreConfig {
  double range_threshold_m = 4.0;  // d_th (10 % of the 40 m max range)
  bool use_semantics = true;       // false: RANGE variants (gamma = 0)
  // Decision (measured in docs/RESULTS.md): a fixed gamma of 1, a label match counts like a
  // range match. With a camera that sees a quarter of the lines, the paper's N / v weighs each
  // label match like four to six range matches, and labels are the noisier cue.
  SemanticWeighting semantic_weighting = SemanticWeighting::kFixed;
  double semantic_weight = 1.0;  // kFixed's gamma, in (0, 60]; not read by kPaper
  // Where a map line passed under a crown, a UGV range also matches within this of where it
  // entered the crown: what stands under a crown's rim (a parked car, a hedge) is seen there.
  // Decision (measured in docs/RESULTS.md): 1 m. With d_th (4 m) the crown-lined streets
  // matched short ranges almost everywhere and the predictions lost precision.
  double passed_threshold_m = 1.0;
  bool IsValid(std::string* why) const;
  // Whether both thresholds round to 1..255 units of the quantum (what the scorer requires of
  // the descriptors it scores; LocalizerConfig::IsValid checks it against its descriptors').
  bool fits_quantum(double range_quantum_m) const;
  int threshold_q(double range_quantum_m) const;         // round(d_th / quantum) in range units
  int passed_threshold_q(double range_quantum_m) const;  // round(passed_threshold_m / quantum)
};

struct PixelScore {
  float score = 0.0f;
  std::uint8_t shift = 0;  // heading of the UGV in the map = shift * 360/N degrees
};

// Every scorer takes `config` as valid (ScoreConfig::IsValid; LocalizerConfig::IsValid checks it
// once, where a config enters) and checks per call only what depends on the descriptors: the
// same num_lines and range quantum on both sides, consistent sizes and config.fits_quantum
// (ugvreg::ConfigError, or std::runtime_error for inconsistent descriptor arrays).

// Plain loops, obviously correct: the oracle for the fast paths.
std::vector<PixelScore> score_reference(const MapDescriptors& map, const Descriptor& ugv,
                                        const ScoreConfig& config);

// Fast (table lookups + SIMD, TBB over pixels); bit-identical to score_reference.
std::vector<PixelScore> score_map(const MapDescriptors& map, const Descriptor& ugv,
                                  const ScoreConfig& config);

// score_map at the pixels `at` only (indices into map.pixels, strictly ascending): the others
// are {kNotScored, 0}. What a tracker that keeps only a window of the map needs (pipeline.hpp,
// Tracker::wanted_pixels). Bit-identical to score_map where scored; std::runtime_error on
// indices out of order or range.
inline constexpr float kNotScored = -1.0f;
std::vector<PixelScore> score_map_at(const MapDescriptors& map, const Descriptor& ugv,
                                     const ScoreConfig& config,
                                     const std::vector<std::uint32_t>& at);

struct BestScore {
  std::size_t index = 0;  // into map.pixels
  PixelScore score;
};

// argmax_p S(p) (ties: lowest index), the independent prediction x^_t (Eq. 5). Skips pixels
// whose exact heading-independent upper bound cannot beat the best found; equals the argmax
// of score_reference. Throws std::runtime_error on an empty map.
BestScore best_score(const MapDescriptors& map, const Descriptor& ugv, const ScoreConfig& config);

namespace detail {
enum class ScoreKernel { kAuto, kPortable, kAvx2 };
bool avx2_available();
// score_map with a chosen kernel (tests: the portable path must equal the AVX2 path).
// kAvx2 on a CPU without AVX2 throws std::runtime_error.
std::vector<PixelScore> score_map_with(const MapDescriptors& map, const Descriptor& ugv,
                                       const ScoreConfig& config, ScoreKernel kernel);
std::vector<PixelScore> score_map_at_with(const MapDescriptors& map, const Descriptor& ugv,
                                          const ScoreConfig& config,
                                          const std::vector<std::uint32_t>& at, ScoreKernel kernel);
BestScore best_score_with(const MapDescriptors& map, const Descriptor& ugv,
                          const ScoreConfig& config, ScoreKernel kernel);
}  // namespace detail

}  // namespace localizer
