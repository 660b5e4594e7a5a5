// Descriptor similarity scoring (paper §III-A). Each map pixel keeps 64 uint8 counters, one per
// shift k. Range: one UGV descriptor becomes a lookup table once per frame; for map range value
// a and map line j, range_table[a][(N-1-j) + k], k = 0..63, holds delta_range for every shift
// at once, so a line costs one 64-byte table load + add. Labels: only the v UGV lines with a
// valid label can match, so for each of them the pixel's labels, repeated ([L, L, ...]), are
// compared at offset i, giving L[(i + k) mod N] in lane k. With AVX2 the 64 lanes are two
// registers; the portable path does the same in plain C++ (SWAR / auto-vectorised). A map with
// passed ranges (descriptor.hpp) ORs a second table row per line: the UGV range matches the
// map's range or its passed range. All paths count exactly, so they agree bit for bit with the
// reference. One file of ~530 lines on purpose: the weights, the table, the AVX2 and portable
// kernels and the dispatch that chooses between them are one computation, and keeping them
// side by side is what lets a reader check that the paths agree.
#include "localizer/scorer.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "ugvreg/check.hpp"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define UGVREG_HAVE_X86 1
#endif

namespace localizer {

const char* semantic_weighting_name(SemanticWeighting w) {
  return w == SemanticWeighting::kPaper ? "paper" : "fixed";
}

bool ScoreConfig::IsValid(std::string* why) const {
  auto fail = [why](const char* msg) {
    if (why != nullptr) *why = msg;
    return false;
  };
  if (!(range_threshold_m > 0.0) || !std::isfinite(range_threshold_m))
    return fail("range_threshold_m must be > 0");
  if (!(passed_threshold_m > 0.0) || !std::isfinite(passed_threshold_m))
    return fail("passed_threshold_m must be > 0");
  if (semantic_weighting != SemanticWeighting::kFixed &&
      semantic_weighting != SemanticWeighting::kPaper)
    return fail("semantic_weighting must be fixed or paper");
  if (semantic_weighting == SemanticWeighting::kFixed &&
      !(semantic_weight > 0.0 && semantic_weight <= 60.0))
    return fail(
        "semantic_weight must be in (0, 60] (the paper's N / v is semantic_weighting: paper)");
  return true;
}

bool ScoreConfig::fits_quantum(double range_quantum_m) const {
  const double q = std::round(range_threshold_m / range_quantum_m);
  const double qp = std::round(passed_threshold_m / range_quantum_m);
  return q >= 1.0 && q <= 255.0 && qp >= 1.0 && qp <= 255.0;
}

int ScoreConfig::threshold_q(double range_quantum_m) const {
  return static_cast<int>(std::round(range_threshold_m / range_quantum_m));
}
int ScoreConfig::passed_threshold_q(double range_quantum_m) const {
  return static_cast<int>(std::round(passed_threshold_m / range_quantum_m));
}

namespace {

constexpr int kRow = 128;  // table row length: shifts 0..63 from any start 0..N-1 (N <= 64)

// Eq. (1), quantised: invalid vs invalid is a match ("both open"), invalid vs valid is not.
bool range_match(std::uint8_t a, std::uint8_t b, int threshold_q) {
  const bool invalid_a = a == kInvalidRange, invalid_b = b == kInvalidRange;
  if (invalid_a || invalid_b) return invalid_a && invalid_b;
  return std::abs(int{a} - int{b}) < threshold_q;
}

// Map line with a passed range: the range matches within d_th, or the passed range within its own
// threshold.
bool line_match(std::uint8_t ugv, std::uint8_t map_range, std::uint8_t map_passed, int threshold_q,
                int passed_q) {
  return range_match(ugv, map_range, threshold_q) ||
         (map_passed != kInvalidRange && range_match(ugv, map_passed, passed_q));
}

// Eq. (2): equal and both valid.
bool label_match(std::uint8_t a, std::uint8_t b) { return a == b && a != kInvalidLabel; }

// Eq. (3) from integer counts; the one place a score is computed.
float make_score(int cr, int cs, double gamma) { return static_cast<float>(cr + gamma * cs); }

// What every path needs to know about one UGV descriptor.
struct Weights {
  int n = 0;
  int v = 0;           // valid UGV labels
  bool sem = false;    // use_semantics && v > 0
  int a = 1, b = 0;    // s = cr + (b / a) cs: the paper's a = v, b = N; a fixed gamma: a = 16
  double gamma = 0.0;  // b / a, or 0
  int key(int cr, int cs) const { return sem ? a * cr + b * cs : cr; }  // a * s, exact (< 2^16)
};

Weights make_weights(const Descriptor& ugv, const ScoreConfig& config) {
  Weights w;
  w.n = ugv.num_lines;
  for (int i = 0; i < w.n; ++i) w.v += ugv.label[i] != kInvalidLabel ? 1 : 0;
  w.sem = config.use_semantics && w.v > 0;
  if (w.sem) {
    const bool fixed = config.semantic_weighting == SemanticWeighting::kFixed;
    w.a = fixed ? 16 : w.v;
    w.b = fixed ? static_cast<int>(std::lround(16.0 * config.semantic_weight)) : w.n;
    w.gamma = static_cast<double>(w.b) / w.a;
  }
  return w;
}

void check_inputs(const MapDescriptors& map, const Descriptor& ugv, const ScoreConfig& config,
                  const char* where) {
  if (ugv.num_lines < 1 || ugv.num_lines > kDescriptorStride || ugv.num_lines != map.num_lines)
    throw ugvreg::ConfigError(std::string(where) +
                              ": UGV and map descriptors need the same num_lines in 1..64");
  if (!(ugv.range_quantum_m == map.range_quantum_m) || !(map.range_quantum_m > 0.0))
    throw ugvreg::ConfigError(std::string(where) +
                              ": UGV and map descriptors need the same range quantum (> 0)");
  if (!config.fits_quantum(map.range_quantum_m))
    throw ugvreg::ConfigError(std::string(where) +
                              ": range_threshold_m and passed_threshold_m must round to 1..255 "
                              "units of the descriptors' range quantum");
  const std::size_t bytes = map.pixels.size() * kDescriptorStride;
  if (map.range.size() != bytes || map.label.size() != bytes ||
      (!map.passed.empty() && map.passed.size() != bytes))
    throw std::runtime_error(std::string(where) +
                             ": MapDescriptors range/label/passed sizes do not match pixels");
}

// Per-frame tables (about 70 KB; read-only while scoring, shared by all threads).
struct Frame {
  Weights w;
  std::vector<std::uint8_t> range_table;  // [256][kRow] delta_range of map value a vs window x
  std::vector<std::uint8_t>
      passed_table;  // the same for a passed range (row kInvalidRange: 0), if needed
  std::vector<std::uint8_t> sem_line, sem_label;  // UGV lines with a valid label, and the label
  std::array<std::uint8_t, 256> range_any{};      // map value matches some UGV line (upper bound)
  std::array<std::uint8_t, 256> passed_any{};     // the same for a passed range
  std::array<std::int16_t, kDescriptorStride> lane_mask{};  // -1 for shifts < N
};

// Window index x of the UGV descriptor seen at map line j, shift k: x = (N-1-j) + k holds UGV
// line (j - k) mod N, so lane k pairs UGV line i with map line (i + k) mod N.
int window_line(int x, int n) { return (((n - 1 - x) % n) + n) % n; }

// with_passed: the map has passed ranges, so the passed tables are needed.
std::unique_ptr<Frame> make_frame(const Descriptor& ugv, const ScoreConfig& config,
                                  bool with_passed) {
  auto f = std::make_unique<Frame>();
  f->w = make_weights(ugv, config);
  const int n = f->w.n, th = config.threshold_q(ugv.range_quantum_m);
  f->range_table.assign(256 * kRow, 0);
  for (int a = 0; a < 256; ++a) {
    for (int x = 0; x < n + kDescriptorStride - 1; ++x) {
      const auto m = range_match(static_cast<std::uint8_t>(a), ugv.range[window_line(x, n)], th);
      f->range_table[a * kRow + x] = m ? 1 : 0;
    }
    for (int i = 0; i < n; ++i)
      f->range_any[a] |= range_match(static_cast<std::uint8_t>(a), ugv.range[i], th) ? 1 : 0;
  }
  if (with_passed) {  // a passed range is a valid range (kInvalidRange there means "none")
    const int pth = config.passed_threshold_q(ugv.range_quantum_m);
    f->passed_table.assign(256 * kRow, 0);
    for (int a = 0; a < kInvalidRange; ++a) {
      for (int x = 0; x < n + kDescriptorStride - 1; ++x)
        f->passed_table[a * kRow + x] =
            range_match(static_cast<std::uint8_t>(a), ugv.range[window_line(x, n)], pth) ? 1 : 0;
      for (int i = 0; i < n; ++i)
        f->passed_any[a] |= range_match(static_cast<std::uint8_t>(a), ugv.range[i], pth) ? 1 : 0;
    }
  }
  for (int i = 0; i < n && f->w.sem; ++i) {
    if (ugv.label[i] == kInvalidLabel) continue;
    f->sem_line.push_back(static_cast<std::uint8_t>(i));
    f->sem_label.push_back(ugv.label[i]);
  }
  for (int k = 0; k < kDescriptorStride; ++k) f->lane_mask[k] = k < n ? -1 : 0;
  return f;
}

// out[x] = label[x mod N] for x < N + 63 (out: kRepeated bytes), by copies of the 64-byte line.
constexpr int kRepeated = 192;
void repeat_labels(const std::uint8_t* label, int n, std::uint8_t* out) {
  for (int offset = 0; offset < n + kDescriptorStride - 1; offset += n)
    std::memcpy(out + offset, label, kDescriptorStride);
}

struct Eval {
  int cr = 0, cs = 0, shift = 0, key = 0;
};

// Best shift from per-shift counts: maximal key, lowest shift on ties.
Eval pick_best(const Weights& w, const std::uint8_t* cr, const std::uint8_t* cs) {
  Eval best;
  best.key = -1;
  for (int k = 0; k < w.n; ++k) {
    const int key = w.key(cr[k], cs[k]);
    if (key > best.key) best = Eval{cr[k], cs[k], k, key};
  }
  return best;
}

// Kernels: `repeated` = repeat_labels of the pixel's labels (read only with semantics).
// Portable kernel: 64 uint8 counters per pixel, one per shift.
template <bool kSem, bool kPassed>
Eval eval_portable(const Frame& f, const std::uint8_t* range, const std::uint8_t* passed,
                   const std::uint8_t* repeated) {
  constexpr int kWords = kDescriptorStride / 8;
  std::uint64_t acc[kWords] = {};  // 8 counters per word; counts <= 64 never carry
  const int n = f.w.n;
  for (int j = 0; j < n; ++j) {
    const std::uint8_t* t = f.range_table.data() + range[j] * kRow + (n - 1 - j);
    for (int w = 0; w < kWords; ++w) {
      std::uint64_t word = 0;
      std::memcpy(&word, t + 8 * w, 8);
      acc[w] += word;
    }
  }
  if constexpr (kPassed) {  // lines with a passed range add what their range did not match
    for (int j = 0; j < n; ++j) {
      if (passed[j] == kInvalidRange) continue;
      const std::uint8_t* t = f.range_table.data() + range[j] * kRow + (n - 1 - j);
      const std::uint8_t* tp = f.passed_table.data() + passed[j] * kRow + (n - 1 - j);
      for (int w = 0; w < kWords; ++w) {
        std::uint64_t word = 0, word_p = 0;
        std::memcpy(&word, t + 8 * w, 8);
        std::memcpy(&word_p, tp + 8 * w, 8);
        acc[w] += word_p & ~word;
      }
    }
  }
  std::uint64_t acc_s[kWords] = {};
  if constexpr (kSem) {
    constexpr std::uint64_t kLow7 = 0x7F7F7F7F7F7F7F7Full, kOnes = 0x0101010101010101ull;
    for (std::size_t s = 0; s < f.sem_line.size(); ++s) {
      const std::uint8_t* window = repeated + f.sem_line[s];
      const std::uint64_t l = kOnes * f.sem_label[s];
      for (int w = 0; w < kWords; ++w) {
        std::uint64_t word = 0;
        std::memcpy(&word, window + 8 * w, 8);
        const std::uint64_t x = word ^ l;  // byte 0 where equal
        const std::uint64_t nonzero =
            ((x & kLow7) + kLow7) | x;  // high bit set iff byte != 0 (exact)
        acc_s[w] += (~nonzero >> 7) & kOnes;
      }
    }
  }
  alignas(64) std::uint8_t cr[kDescriptorStride], cs[kDescriptorStride];
  std::memcpy(cr, acc, sizeof(cr));  // byte k of the words = lane k (same bytes in any byte order)
  std::memcpy(cs, acc_s, sizeof(cs));
  return pick_best(f.w, cr, cs);
}

#ifdef UGVREG_HAVE_X86
__attribute__((target("avx2"))) inline __m256i load32(const std::uint8_t* p) {
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
}

// The same counts with two 32-lane registers, and the argmax of the keys in 16-bit lanes.
template <bool kSem, bool kPassed>
__attribute__((target("avx2"))) Eval eval_avx2(const Frame& f, const std::uint8_t* range,
                                               const std::uint8_t* passed,
                                               const std::uint8_t* repeated) {
  __m256i r0 = _mm256_setzero_si256(), r1 = r0, s0 = r0, s1 = r0;
  const int n = f.w.n;
  for (int j = 0; j < n; ++j) {
    const std::uint8_t* t = f.range_table.data() + range[j] * kRow + (n - 1 - j);
    r0 = _mm256_add_epi8(r0, load32(t));
    r1 = _mm256_add_epi8(r1, load32(t + 32));
  }
  if constexpr (kPassed) {  // lines with a passed range add what their range did not match
    const __m256i none = _mm256_set1_epi8(static_cast<char>(kInvalidRange));
    std::uint64_t lines = ~(std::uint64_t{static_cast<std::uint32_t>(
                                _mm256_movemask_epi8(_mm256_cmpeq_epi8(load32(passed), none)))} |
                            std::uint64_t{static_cast<std::uint32_t>(
                                _mm256_movemask_epi8(_mm256_cmpeq_epi8(load32(passed + 32), none)))}
                                << 32);
    if (n < 64) lines &= (std::uint64_t{1} << n) - 1;
    for (; lines != 0; lines &= lines - 1) {
      const int j = __builtin_ctzll(lines);
      const std::uint8_t* t = f.range_table.data() + range[j] * kRow + (n - 1 - j);
      const std::uint8_t* tp = f.passed_table.data() + passed[j] * kRow + (n - 1 - j);
      r0 = _mm256_add_epi8(r0, _mm256_andnot_si256(load32(t), load32(tp)));
      r1 = _mm256_add_epi8(r1, _mm256_andnot_si256(load32(t + 32), load32(tp + 32)));
    }
  }
  if constexpr (kSem) {
    for (std::size_t s = 0; s < f.sem_line.size(); ++s) {  // cmpeq gives -1: subtract
      const std::uint8_t* window = repeated + f.sem_line[s];
      const __m256i l = _mm256_set1_epi8(static_cast<char>(f.sem_label[s]));
      s0 = _mm256_sub_epi8(s0, _mm256_cmpeq_epi8(load32(window), l));
      s1 = _mm256_sub_epi8(s1, _mm256_cmpeq_epi8(load32(window + 32), l));
    }
  }
  alignas(32) std::uint8_t cr[kDescriptorStride], cs[kDescriptorStride];
  _mm256_store_si256(reinterpret_cast<__m256i*>(cr), r0);
  _mm256_store_si256(reinterpret_cast<__m256i*>(cr + 32), r1);
  _mm256_store_si256(reinterpret_cast<__m256i*>(cs), s0);
  _mm256_store_si256(reinterpret_cast<__m256i*>(cs + 32), s1);
  // keys[k] = a * cr + b * cs (or cr), 16-bit, zero for shifts >= N.
  __m256i keys[4];
  for (int q = 0; q < 4; ++q) {
    const __m256i c =
        _mm256_cvtepu8_epi16(_mm_load_si128(reinterpret_cast<const __m128i*>(cr + 16 * q)));
    __m256i k = c;
    if constexpr (kSem) {
      const __m256i s =
          _mm256_cvtepu8_epi16(_mm_load_si128(reinterpret_cast<const __m128i*>(cs + 16 * q)));
      k = _mm256_add_epi16(_mm256_mullo_epi16(c, _mm256_set1_epi16(static_cast<short>(f.w.a))),
                           _mm256_mullo_epi16(s, _mm256_set1_epi16(static_cast<short>(f.w.b))));
    }
    const __m256i mask =
        _mm256_loadu_si256(reinterpret_cast<const __m256i*>(f.lane_mask.data() + 16 * q));
    keys[q] = _mm256_and_si256(k, mask);
  }
  const __m256i m =
      _mm256_max_epu16(_mm256_max_epu16(keys[0], keys[1]), _mm256_max_epu16(keys[2], keys[3]));
  const __m128i m8 = _mm_max_epu16(_mm256_castsi256_si128(m), _mm256_extracti128_si256(m, 1));
  const __m128i inv_min =
      _mm_minpos_epu16(_mm_xor_si128(m8, _mm_set1_epi16(-1)));  // min of ~key = max key
  const int max_key = 0xFFFF - (_mm_cvtsi128_si32(inv_min) & 0xFFFF);
  const __m256i bmax = _mm256_set1_epi16(static_cast<short>(max_key));
  std::uint64_t lo = 0, hi = 0;  // 2 mask bits per 16-bit lane
  lo |= static_cast<std::uint32_t>(_mm256_movemask_epi8(_mm256_cmpeq_epi16(keys[0], bmax)));
  lo |= std::uint64_t{static_cast<std::uint32_t>(
            _mm256_movemask_epi8(_mm256_cmpeq_epi16(keys[1], bmax)))}
        << 32;
  hi |= static_cast<std::uint32_t>(_mm256_movemask_epi8(_mm256_cmpeq_epi16(keys[2], bmax)));
  hi |= std::uint64_t{static_cast<std::uint32_t>(
            _mm256_movemask_epi8(_mm256_cmpeq_epi16(keys[3], bmax)))}
        << 32;
  const int k = lo != 0 ? __builtin_ctzll(lo) / 2 : 32 + __builtin_ctzll(hi) / 2;
  return Eval{cr[k], kSem ? cs[k] : 0, k, max_key};
}
#endif

using EvalFn = Eval (*)(const Frame&, const std::uint8_t*, const std::uint8_t*,
                        const std::uint8_t*);

EvalFn choose_kernel(const Frame& f, bool passed, detail::ScoreKernel kernel) {
  if (kernel == detail::ScoreKernel::kAuto)
    kernel = detail::avx2_available() ? detail::ScoreKernel::kAvx2 : detail::ScoreKernel::kPortable;
  if (kernel == detail::ScoreKernel::kAvx2) {
#ifdef UGVREG_HAVE_X86
    if (detail::avx2_available()) {
      if (passed) return f.w.sem ? &eval_avx2<true, true> : &eval_avx2<false, true>;
      return f.w.sem ? &eval_avx2<true, false> : &eval_avx2<false, false>;
    }
#endif
    throw std::runtime_error("score_map: the AVX2 kernel was requested on a CPU without AVX2");
  }
  if (passed) return f.w.sem ? &eval_portable<true, true> : &eval_portable<false, true>;
  return f.w.sem ? &eval_portable<true, false> : &eval_portable<false, false>;
}

// The map's passed ranges of pixel p, or nullptr.
const std::uint8_t* passed_of(const MapDescriptors& map, std::size_t p) {
  return map.passed.empty() ? nullptr : map.passed_of(p);
}

// Heading-independent upper bound on the key: cr_k <= #{map lines matching some UGV line}
// (one lookup per line), cs_k <= v. (The tighter sum over labels of min(map count, UGV count)
// cost more than it pruned on the benchmark map.)
int upper_bound_key(const Frame& f, const std::uint8_t* range, const std::uint8_t* passed) {
  int ub_r = 0;
  for (int j = 0; j < f.w.n; ++j)
    ub_r += f.range_any[range[j]] | (passed != nullptr ? f.passed_any[passed[j]] : 0);
  return f.w.key(ub_r, f.w.v);
}

}  // namespace

namespace detail {

bool avx2_available() {
#ifdef UGVREG_HAVE_X86
  static const bool available = __builtin_cpu_supports("avx2") != 0;
  return available;
#else
  return false;
#endif
}

}  // namespace detail

namespace {

// Scores the pixels index(0..count-1) into out (TBB over them).
template <class Index>
void score_pixels(const MapDescriptors& map, const Descriptor& ugv, const ScoreConfig& config,
                  detail::ScoreKernel kernel, std::size_t count, Index index,
                  std::vector<PixelScore>& out) {
  const auto frame = make_frame(ugv, config, !map.passed.empty());
  const EvalFn eval = choose_kernel(*frame, !map.passed.empty(), kernel);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 2048),
                    [&](const tbb::blocked_range<std::size_t>& b) {
                      // Labels are repeated one pixel ahead, so the loads never wait for
                      // just-written bytes.
                      alignas(64) std::uint8_t repeated[2][kRepeated];
                      if (frame->w.sem)
                        repeat_labels(map.label_of(index(b.begin())), frame->w.n, repeated[0]);
                      for (std::size_t k = b.begin(); k != b.end(); ++k) {
                        const std::size_t slot = (k - b.begin()) & 1, p = index(k);
                        if (frame->w.sem && k + 1 != b.end())
                          repeat_labels(map.label_of(index(k + 1)), frame->w.n, repeated[slot ^ 1]);
                        const Eval e =
                            eval(*frame, map.range_of(p), passed_of(map, p), repeated[slot]);
                        out[p] = PixelScore{make_score(e.cr, e.cs, frame->w.gamma),
                                            static_cast<std::uint8_t>(e.shift)};
                      }
                    });
}

}  // namespace

namespace detail {

std::vector<PixelScore> score_map_with(const MapDescriptors& map, const Descriptor& ugv,
                                       const ScoreConfig& config, ScoreKernel kernel) {
  check_inputs(map, ugv, config, "score_map");
  std::vector<PixelScore> out(map.size());
  score_pixels(
      map, ugv, config, kernel, map.size(), [](std::size_t k) { return k; }, out);
  return out;
}

std::vector<PixelScore> score_map_at_with(const MapDescriptors& map, const Descriptor& ugv,
                                          const ScoreConfig& config,
                                          const std::vector<std::uint32_t>& at,
                                          ScoreKernel kernel) {
  check_inputs(map, ugv, config, "score_map_at");
  for (std::size_t k = 0; k < at.size(); ++k)
    if (at[k] >= map.size() || (k > 0 && at[k] <= at[k - 1]))
      throw std::runtime_error(
          "score_map_at: pixel indices must be ascending and below the map's size");
  std::vector<PixelScore> out(map.size(), PixelScore{kNotScored, 0});
  score_pixels(
      map, ugv, config, kernel, at.size(), [&at](std::size_t k) { return std::size_t{at[k]}; },
      out);
  return out;
}

BestScore best_score_with(const MapDescriptors& map, const Descriptor& ugv,
                          const ScoreConfig& config, ScoreKernel kernel) {
  check_inputs(map, ugv, config, "best_score");
  if (map.size() == 0) throw std::runtime_error("best_score: the map has no descriptors");
  const auto frame = make_frame(ugv, config, !map.passed.empty());
  const EvalFn eval = choose_kernel(*frame, !map.passed.empty(), kernel);
  constexpr std::size_t kChunk = 4096;
  const std::size_t num_chunks = (map.size() + kChunk - 1) / kChunk;
  struct ChunkBest {
    std::size_t index = 0;
    Eval eval{0, 0, 0, -1};
  };
  std::vector<ChunkBest> chunks(num_chunks);
  std::atomic<int> global_key{-1};  // only prunes; the result never depends on its timing
  tbb::parallel_for(std::size_t{0}, num_chunks, [&](std::size_t c) {
    ChunkBest& best = chunks[c];
    for (std::size_t p = c * kChunk; p < std::min(map.size(), (c + 1) * kChunk); ++p) {
      const int ub = upper_bound_key(*frame, map.range_of(p), passed_of(map, p));
      // Exact pruning: p cannot beat a strictly better key, nor tie with a lower index.
      if (ub <= best.eval.key || ub < global_key.load(std::memory_order_relaxed)) continue;
      alignas(64) std::uint8_t repeated[kRepeated];
      if (frame->w.sem) repeat_labels(map.label_of(p), frame->w.n, repeated);
      const Eval e = eval(*frame, map.range_of(p), passed_of(map, p), repeated);
      if (e.key <= best.eval.key) continue;
      best = ChunkBest{p, e};
      int g = global_key.load(std::memory_order_relaxed);
      while (e.key > g && !global_key.compare_exchange_weak(g, e.key, std::memory_order_relaxed)) {
      }
    }
  });
  ChunkBest best;
  for (const ChunkBest& c : chunks)
    if (c.eval.key > best.eval.key) best = c;  // chunks in index order: ties keep the lowest
  return BestScore{best.index, PixelScore{make_score(best.eval.cr, best.eval.cs, frame->w.gamma),
                                          static_cast<std::uint8_t>(best.eval.shift)}};
}

}  // namespace detail

std::vector<PixelScore> score_reference(const MapDescriptors& map, const Descriptor& ugv,
                                        const ScoreConfig& config) {
  check_inputs(map, ugv, config, "score_reference");
  const Weights w = make_weights(ugv, config);
  const int n = w.n, th = config.threshold_q(ugv.range_quantum_m),
            pth = config.passed_threshold_q(ugv.range_quantum_m);
  std::vector<PixelScore> out(map.size());
  for (std::size_t p = 0; p < map.size(); ++p) {
    const std::uint8_t* range = map.range_of(p);
    const std::uint8_t* label = map.label_of(p);
    const std::uint8_t* passed = passed_of(map, p);
    int best_key = -1;
    for (int k = 0; k < n; ++k) {  // Eq. (4): max over headings
      int cr = 0, cs = 0;
      for (int i = 0, j = k; i < n; ++i, j = j + 1 == n ? 0 : j + 1) {  // j = (i + k) mod N
        const bool match = passed != nullptr
                               ? line_match(ugv.range[i], range[j], passed[j], th, pth)
                               : range_match(ugv.range[i], range[j], th);
        cr += match ? 1 : 0;
        cs += w.sem && label_match(ugv.label[i], label[j]) ? 1 : 0;
      }
      const int key = w.key(cr, cs);
      if (key > best_key) {
        best_key = key;
        out[p] = PixelScore{make_score(cr, cs, w.gamma), static_cast<std::uint8_t>(k)};
      }
    }
  }
  return out;
}

std::vector<PixelScore> score_map(const MapDescriptors& map, const Descriptor& ugv,
                                  const ScoreConfig& config) {
  return detail::score_map_with(map, ugv, config, detail::ScoreKernel::kAuto);
}

std::vector<PixelScore> score_map_at(const MapDescriptors& map, const Descriptor& ugv,
                                     const ScoreConfig& config,
                                     const std::vector<std::uint32_t>& at) {
  return detail::score_map_at_with(map, ugv, config, at, detail::ScoreKernel::kAuto);
}

BestScore best_score(const MapDescriptors& map, const Descriptor& ugv, const ScoreConfig& config) {
  return detail::best_score_with(map, ugv, config, detail::ScoreKernel::kAuto);
}

}  // namespace localizer
