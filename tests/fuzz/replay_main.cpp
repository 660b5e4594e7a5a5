// The replay driver of the fuzz targets in the normal (GCC) build, run by `ctest -L fuzz`
// (docs/RELIABILITY.md "Fuzzing"). It links against one target's LLVMFuzzerTestOneInput and runs
//   - every file of the given corpus folders, then a fixed number of deterministic mutations of
//     each (bit flips, byte and integer sets, number replacements, truncations, deletions,
//     duplications, dictionary tokens, splices with other corpus files, line operations; seeded
//     by --seed, the file's name and the mutation's number, so every mutated input is
//     reproducible and adding a file changes no other file's mutations);
//   - every file of the --regressions folders as is (bugs found once, fixed since): each must be
//     accepted or rejected as documented; a finding or an undocumented exception fails.
// A finding (fuzz_common.hpp: an exception that must not escape, a broken result contract) is
// recorded, its first input written to --artifacts, and the driver goes on; crashes and hangs
// (--timeout-s per input) print which input it was and leave it in --artifacts too. Exit status 1
// if any finding occurred that --pending does not list as known and not yet fixed (a finding on
// a regression input always counts).
//
// Usage: fuzz_<target> [--mutations N] [--seed S] [--dict FILE] [--pending FILE]
//                      [--regressions DIR]... [--artifacts DIR] [--timeout-s T] PATH...
// One allocation above UGVREG_FUZZ_MALLOC_LIMIT_MB (default 256) throws std::bad_alloc, as
// libFuzzer's -malloc_limit_mb reports it: an input of a few KB must not claim that much.

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <new>
#include <string>
#include <vector>

#include "fuzz_common.hpp"

namespace fs = std::filesystem;

// --- One allocation's limit --------------------------------------------------------------------
namespace {
std::atomic<std::size_t> g_malloc_limit{0};  // 0: no limit (before main sets it)
std::atomic<std::size_t> g_refused{0};       // the last refused allocation's size

void* checked_alloc(std::size_t n, std::size_t align) {
  const std::size_t limit = g_malloc_limit.load(std::memory_order_relaxed);
  if (limit != 0 && n > limit) {
    g_refused.store(n, std::memory_order_relaxed);
    throw std::bad_alloc();
  }
  if (n == 0) n = 1;
  void* p = nullptr;
  if (align <= alignof(std::max_align_t)) {
    p = std::malloc(n);
  } else {
    p = std::aligned_alloc(align, (n + align - 1) / align * align);
  }
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* checked_alloc_nothrow(std::size_t n, std::size_t align) noexcept {
  try {
    return checked_alloc(n, align);
  } catch (...) {
    return nullptr;
  }
}
}  // namespace

void* operator new(std::size_t n) { return checked_alloc(n, 0); }
void* operator new[](std::size_t n) { return checked_alloc(n, 0); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  return checked_alloc_nothrow(n, 0);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return checked_alloc_nothrow(n, 0);
}
void* operator new(std::size_t n, std::align_val_t a) {
  return checked_alloc(n, static_cast<std::size_t>(a));
}
void* operator new[](std::size_t n, std::align_val_t a) {
  return checked_alloc(n, static_cast<std::size_t>(a));
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return checked_alloc_nothrow(n, static_cast<std::size_t>(a));
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return checked_alloc_nothrow(n, static_cast<std::size_t>(a));
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }

// Sanitizer builds (UGVREG_SANITIZE): name the input before the sanitizer exits.
extern "C" void __sanitizer_set_death_callback(void (*)(void)) __attribute__((weak));

namespace {

using Bytes = std::vector<std::uint8_t>;

// --- The input now running, for the crash and timeout handlers ---------------------------------
char g_current[512] = "(no input yet)";
char g_crash_file[512] = "";
const Bytes* g_current_bytes = nullptr;
std::atomic<bool> g_reported{false};

void write_all(int fd, const void* data, std::size_t size) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n <= 0) return;
    p += n;
    size -= static_cast<std::size_t>(n);
  }
}

// Async-signal-safe: names the input and saves it to g_crash_file.
void report_current(const char* what) {
  if (g_reported.exchange(true)) return;
  write_all(2, "==ugvreg-fuzz== ", 16);
  write_all(2, what, std::strlen(what));
  write_all(2, " while running ", 15);
  write_all(2, g_current, std::strlen(g_current));
  if (g_current_bytes != nullptr && g_crash_file[0] != '\0') {
    const int fd = ::open(g_crash_file, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      write_all(fd, g_current_bytes->data(), g_current_bytes->size());
      ::close(fd);
      write_all(2, "; input saved as ", 17);
      write_all(2, g_crash_file, std::strlen(g_crash_file));
    }
  }
  write_all(2, "\n", 1);
}

void on_signal(int sig) {
  report_current(sig == SIGALRM ? "TIMEOUT" : "CRASH (signal)");
  if (sig == SIGALRM) ::_exit(124);
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

void on_sanitizer_death() { report_current("SANITIZER REPORT"); }

// --- Deterministic mutations -------------------------------------------------------------------
struct Rng {
  std::uint64_t s;
  std::uint64_t next() {  // splitmix64
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  std::size_t below(std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(next() % n); }
};

std::uint64_t fnv1a(const std::string& s, std::uint64_t h = 0xCBF29CE484222325ull) {
  for (const char ch : s) h = (h ^ static_cast<std::uint8_t>(ch)) * 0x100000001B3ull;
  return h;
}

const char* const kNumbers[] = {"0",
                                "-1",
                                "1",
                                "-0",
                                "2",
                                "3",
                                "255",
                                "256",
                                "65535",
                                "65536",
                                "36000",
                                "2147483647",
                                "2147483648",
                                "-2147483649",
                                "4294967295",
                                "4294967296",
                                "9223372036854775807",
                                "18446744073709551615",
                                "18446744073709551616",
                                "4611686018427387904",
                                "99999999999",
                                "1e308",
                                "1e39",
                                "-1e39",
                                "1e-320",
                                "nan",
                                "inf",
                                "-inf",
                                "0x10",
                                "1.5",
                                "0.0001",
                                "1e9",
                                "-1e9",
                                ""};
const std::uint64_t kIntegers[] = {0,          1,          2,          0x7F,
                                   0x80,       0xFF,       0x100,      0x7FFF,
                                   0x8000,     0xFFFF,     0x10000,    0x7FFFFFFF,
                                   0x80000000, 0xFFFFFFFF, 1ull << 28, (1ull << 28) + 1,
                                   1ull << 32, 1ull << 62, ~0ull,      1206,
                                   1248,       2368,       36000,      262144,
                                   262145};
const std::uint8_t kBytes[] = {0,    1,    0x7F, 0x80, 0xFF, '0', '9', '-', '.', ' ',
                               '\t', '\n', '\r', ',',  ':',  '[', ']', '{', '}', '#',
                               '"',  '\'', '&',  '*',  '!',  '|', '>', 'e', 'x'};

struct Mutator {
  const std::vector<Bytes>* corpus;
  const std::vector<Bytes>* dict;
  std::size_t max_len;

  void apply(Rng& rng, Bytes& b) const {
    const std::size_t ops = 1 + rng.below(4);
    for (std::size_t k = 0; k < ops; ++k) one(rng, b);
    if (b.size() > max_len) b.resize(max_len);
  }

 private:
  template <typename T, std::size_t N>
  static const T& pick(Rng& rng, const T (&a)[N]) {
    return a[rng.below(N)];
  }

  static bool is_number_char(std::uint8_t c) {
    return (c >= '0' && c <= '9') || c == '.' || c == '-' || c == '+' || c == 'e' || c == 'E';
  }

  void one(Rng& rng, Bytes& b) const {
    const std::size_t n = b.size();
    switch (rng.below(12)) {
      case 0:  // bit flip
        if (n > 0) b[rng.below(n)] ^= static_cast<std::uint8_t>(1u << rng.below(8));
        break;
      case 1:  // byte set
        if (n > 0)
          b[rng.below(n)] =
              rng.below(2) ? pick(rng, kBytes) : static_cast<std::uint8_t>(rng.next());
        break;
      case 2: {  // an interesting integer of 1, 2, 4 or 8 bytes, little or big endian
        const std::size_t width = std::size_t{1} << rng.below(4);
        if (n < width) break;
        const std::size_t at = rng.below(n - width + 1);
        std::uint64_t v = pick(rng, kIntegers);
        if (rng.below(4) == 0) v += rng.below(3) - 1;
        const bool big = rng.below(2) != 0;
        for (std::size_t i = 0; i < width; ++i) {
          const std::size_t shift = 8 * (big ? width - 1 - i : i);
          b[at + i] = static_cast<std::uint8_t>(v >> shift);
        }
        break;
      }
      case 3: {  // an ASCII number replaced by an interesting one
        if (n == 0) break;
        std::size_t at = rng.below(n);
        std::size_t tries = 0;
        while (tries < n && !(b[at] >= '0' && b[at] <= '9')) at = (at + 1) % n, ++tries;
        if (tries == n) break;
        std::size_t begin = at, end = at;
        while (begin > 0 && is_number_char(b[begin - 1])) --begin;
        while (end < n && is_number_char(b[end])) ++end;
        const char* s = pick(rng, kNumbers);
        b.erase(b.begin() + static_cast<std::ptrdiff_t>(begin),
                b.begin() + static_cast<std::ptrdiff_t>(end));
        b.insert(b.begin() + static_cast<std::ptrdiff_t>(begin), s, s + std::strlen(s));
        break;
      }
      case 4:  // truncation
        b.resize(rng.below(n + 1));
        break;
      case 5: {  // deletion of a chunk
        if (n == 0) break;
        const std::size_t at = rng.below(n), len = 1 + rng.below(std::min<std::size_t>(64, n - at));
        b.erase(b.begin() + static_cast<std::ptrdiff_t>(at),
                b.begin() + static_cast<std::ptrdiff_t>(at + len));
        break;
      }
      case 6: {  // duplication of a chunk, inserted anywhere
        if (n == 0) break;
        const std::size_t at = rng.below(n),
                          len = 1 + rng.below(std::min<std::size_t>(256, n - at));
        const Bytes chunk(b.begin() + static_cast<std::ptrdiff_t>(at),
                          b.begin() + static_cast<std::ptrdiff_t>(at + len));
        const std::size_t to = rng.below(n + 1);
        b.insert(b.begin() + static_cast<std::ptrdiff_t>(to), chunk.begin(), chunk.end());
        break;
      }
      case 7:    // a dictionary token inserted
      case 8: {  // ... or written over the bytes there
        Bytes token;
        if (!dict->empty()) {
          token = (*dict)[rng.below(dict->size())];
        } else {
          for (std::size_t i = 0, len = 1 + rng.below(8); i < len; ++i)
            token.push_back(static_cast<std::uint8_t>(rng.next()));
        }
        const std::size_t at = rng.below(n + 1);
        if (rng.below(2) == 0) {
          b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), token.begin(), token.end());
        } else {
          if (b.size() < at + token.size()) b.resize(at + token.size());
          std::copy(token.begin(), token.end(), b.begin() + static_cast<std::ptrdiff_t>(at));
        }
        break;
      }
      case 9: {  // splice: this file's head, another corpus file's tail
        const Bytes& other = (*corpus)[rng.below(corpus->size())];
        const std::size_t cut = rng.below(n + 1), from = rng.below(other.size() + 1);
        b.resize(cut);
        b.insert(b.end(), other.begin() + static_cast<std::ptrdiff_t>(from), other.end());
        break;
      }
      case 10: {  // a line deleted, duplicated or moved
        std::vector<std::size_t> starts{0};
        for (std::size_t i = 0; i < n; ++i)
          if (b[i] == '\n' && i + 1 < n) starts.push_back(i + 1);
        const std::size_t line = rng.below(starts.size());
        const std::size_t begin = starts[line],
                          end = line + 1 < starts.size() ? starts[line + 1] : n;
        const Bytes text(b.begin() + static_cast<std::ptrdiff_t>(begin),
                         b.begin() + static_cast<std::ptrdiff_t>(end));
        const std::size_t op = rng.below(3);
        if (op != 1)
          b.erase(b.begin() + static_cast<std::ptrdiff_t>(begin),
                  b.begin() + static_cast<std::ptrdiff_t>(end));
        if (op != 0) {
          const std::size_t to = starts[rng.below(starts.size())];
          const std::size_t where = std::min(to, b.size());
          b.insert(b.begin() + static_cast<std::ptrdiff_t>(where), text.begin(), text.end());
        }
        break;
      }
      default: {  // random bytes inserted
        const std::size_t at = rng.below(n + 1), len = 1 + rng.below(8);
        Bytes r;
        for (std::size_t i = 0; i < len; ++i) r.push_back(static_cast<std::uint8_t>(rng.next()));
        b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), r.begin(), r.end());
        break;
      }
    }
  }
};

// --- Files -------------------------------------------------------------------------------------
Bytes read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::vector<fs::path> files_under(const fs::path& p) {
  std::vector<fs::path> out;
  if (fs::is_regular_file(p)) {
    out.push_back(p);
  } else if (fs::is_directory(p)) {
    for (const auto& e : fs::recursive_directory_iterator(p)) {
      const std::string name = e.path().filename().string();
      if (e.is_regular_file() && name != "README.md" && name[0] != '.') out.push_back(e.path());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

// libFuzzer's dictionary format: one token a line, `name="value"` or `"value"`, \\ \" \xNN escapes.
std::vector<Bytes> read_dict(const fs::path& file) {
  std::vector<Bytes> out;
  std::ifstream in(file);
  if (!in) {
    std::fprintf(stderr, "cannot read dictionary %s\n", file.c_str());
    std::exit(2);
  }
  for (std::string line; std::getline(in, line);) {
    const std::size_t q = line.find('"');
    if (line.empty() || line[0] == '#' || q == std::string::npos || line.back() != '"' ||
        line.size() < q + 2)
      continue;
    Bytes token;
    for (std::size_t i = q + 1; i + 1 < line.size(); ++i) {
      if (line[i] == '\\' && i + 2 < line.size()) {
        if (line[i + 1] == 'x' && i + 4 < line.size()) {
          token.push_back(static_cast<std::uint8_t>(std::stoi(line.substr(i + 2, 2), nullptr, 16)));
          i += 3;
        } else {
          token.push_back(static_cast<std::uint8_t>(line[++i]));
        }
      } else {
        token.push_back(static_cast<std::uint8_t>(line[i]));
      }
    }
    out.push_back(token);
  }
  return out;
}

std::vector<std::string> read_pending(const fs::path& file) {
  std::vector<std::string> out;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);) {
    while (!line.empty() && (line.back() == ' ' || line.back() == '\r')) line.pop_back();
    if (!line.empty() && line[0] != '#') out.push_back(line);
  }
  return out;
}

struct Outcome {
  std::size_t count = 0;
  std::string first_input;
  std::string saved_as;
  std::string detail;  // of the first input
  bool pending = false;
};

[[noreturn]] void usage(const char* argv0) {
  std::fprintf(
      stderr,
      "usage: %s [--mutations N] [--seed S] [--dict FILE] [--pending FILE] [--regressions DIR]...\n"
      "          [--artifacts DIR] [--timeout-s T] PATH...\n",
      argv0);
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t mutations = 1000, timeout_s = 10;
  std::uint64_t seed = 1;
  std::vector<fs::path> corpus_paths, regression_paths;
  fs::path dict_file, pending_file, artifacts = "fuzz-findings";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(argv[0]);
      return argv[++i];
    };
    if (a == "--mutations")
      mutations = std::stoul(value());
    else if (a == "--seed")
      seed = std::stoull(value());
    else if (a == "--dict")
      dict_file = value();
    else if (a == "--pending")
      pending_file = value();
    else if (a == "--regressions")
      regression_paths.emplace_back(value());
    else if (a == "--artifacts")
      artifacts = value();
    else if (a == "--timeout-s")
      timeout_s = std::stoul(value());
    else if (a.rfind("--", 0) == 0)
      usage(argv[0]);
    else
      corpus_paths.emplace_back(a);
  }
  const std::string target = fs::path(argv[0]).filename().string();
  if (corpus_paths.empty()) usage(argv[0]);

  // Inputs.
  std::vector<fs::path> corpus_files, regression_files;
  for (const fs::path& p : corpus_paths) {
    const std::vector<fs::path> f = files_under(p);
    if (f.empty()) {
      std::fprintf(stderr, "%s: no corpus files in %s\n", target.c_str(), p.c_str());
      return 2;
    }
    corpus_files.insert(corpus_files.end(), f.begin(), f.end());
  }
  for (const fs::path& p : regression_paths) {  // a folder that does not exist yet holds none
    const std::vector<fs::path> f = files_under(p);
    regression_files.insert(regression_files.end(), f.begin(), f.end());
  }
  std::vector<Bytes> corpus;
  for (const fs::path& f : corpus_files) corpus.push_back(read_bytes(f));
  const std::vector<Bytes> dict = dict_file.empty() ? std::vector<Bytes>{} : read_dict(dict_file);
  const std::vector<std::string> pending =
      pending_file.empty() ? std::vector<std::string>{} : read_pending(pending_file);
  std::size_t max_len = 4096;
  for (const Bytes& b : corpus) max_len = std::max(max_len, 2 * b.size());
  const Mutator mutator{&corpus, &dict, max_len};

  // Findings are kept; crashes leave their input here.
  const fs::path artifact_dir = artifacts / target;
  fs::create_directories(artifact_dir);
  std::snprintf(g_crash_file, sizeof g_crash_file, "%s",
                (artifact_dir / "crash-or-timeout.bin").c_str());
  // On an alternate stack, so that a stack overflow is reported too.
  static char alt_stack[1 << 16];
  stack_t ss{};
  ss.ss_sp = alt_stack;
  ss.ss_size = sizeof alt_stack;
  ::sigaltstack(&ss, nullptr);
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sa.sa_flags = SA_ONSTACK;
  for (int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT, SIGALRM})
    ::sigaction(sig, &sa, nullptr);
  if (__sanitizer_set_death_callback != nullptr) __sanitizer_set_death_callback(on_sanitizer_death);
  const char* limit_mb = std::getenv("UGVREG_FUZZ_MALLOC_LIMIT_MB");
  g_malloc_limit = static_cast<std::size_t>(limit_mb != nullptr ? std::atoll(limit_mb) : 256) << 20;
  ugvreg_fuzz::state().replay = true;

  std::map<std::string, Outcome> findings;  // finding -> how often, first input
  std::map<std::string, Outcome> notes;
  std::size_t runs = 0, accepted = 0, rejected = 0, regression_failures = 0;
  const auto t0 = std::chrono::steady_clock::now();
  auto run = [&](const Bytes& input, const std::string& name, bool is_regression) {
    std::snprintf(g_current, sizeof g_current, "%s (%zu bytes)", name.c_str(), input.size());
    g_current_bytes = &input;
    ugvreg_fuzz::State& st = ugvreg_fuzz::state();
    st.finding.clear();
    st.last_note.clear();
    st.rejected = false;
    g_refused = 0;
    ::alarm(static_cast<unsigned>(timeout_s));
    LLVMFuzzerTestOneInput(input.data(), input.size());
    ::alarm(0);
    ++runs;
    if (!st.last_note.empty()) {
      Outcome& o = notes[st.last_note];
      if (o.count++ == 0) o.first_input = name;
      if (is_regression) {  // a regression input must be accepted or rejected as documented
        ++regression_failures;
        std::printf("  regression input %s lets %s through\n", name.c_str(), st.last_note.c_str());
      }
    }
    if (st.finding.empty()) {
      accepted += st.last_note.empty() && !st.rejected ? 1 : 0;
      rejected += st.rejected ? 1 : 0;
      return;
    }
    const std::string& what = st.finding;
    Outcome& o = findings[what];
    if (o.count++ == 0) {
      o.first_input = name;
      if (what.find("bad_alloc") != std::string::npos && g_refused != 0) {
        o.detail = "a single allocation of " + std::to_string(g_refused.load()) +
                   " bytes, over the limit of " + std::to_string(g_malloc_limit.load() >> 20) +
                   " MiB; ";
      }
      o.pending =
          !is_regression && std::any_of(pending.begin(), pending.end(), [&](const std::string& p) {
            return st.finding.find(p) != std::string::npos;
          });
      o.saved_as = (artifact_dir / ((o.pending ? "pending-" : "finding-") +
                                    std::to_string(findings.size()) + ".bin"))
                       .string();
      std::ofstream(o.saved_as, std::ios::binary)
          .write(reinterpret_cast<const char*>(input.data()),
                 static_cast<std::streamsize>(input.size()));
    }
    if (is_regression) ++regression_failures;
  };

  for (std::size_t f = 0; f < corpus.size(); ++f) run(corpus[f], corpus_files[f].string(), false);
  for (const fs::path& f : regression_files) run(read_bytes(f), f.string(), true);
  for (std::size_t f = 0; f < corpus.size(); ++f) {
    const std::uint64_t file_seed =
        fnv1a(corpus_files[f].filename().string(), fnv1a(std::to_string(seed)));
    for (std::size_t m = 0; m < mutations; ++m) {
      Rng rng{file_seed ^ (0xD1B54A32D192ED03ull * (m + 1))};
      Bytes input = corpus[f];
      mutator.apply(rng, input);
      run(input, corpus_files[f].string() + " mutation " + std::to_string(m), false);
    }
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::printf(
      "%s: %zu corpus files, %zu regression files, %zu mutations each (seed %llu): %zu inputs in "
      "%.1f s\n",
      target.c_str(), corpus.size(), regression_files.size(), mutations,
      static_cast<unsigned long long>(seed), runs, seconds);
  std::size_t noted = 0, found = 0;
  for (const auto& [kind, o] : notes) noted += o.count;
  for (const auto& [what, o] : findings) found += o.count;
  std::printf(
      "  accepted %zu, rejected as documented %zu, undocumented exception let through %zu, "
      "findings %zu\n",
      accepted, rejected, noted, found);
  for (const auto& [kind, o] : notes) {
    std::printf("  note: %s let through by %zu inputs (first: %s: %s)\n", kind.c_str(), o.count,
                o.first_input.c_str(), ugvreg_fuzz::state().notes[kind].c_str());
  }
  int status = 0;
  for (const auto& [what, o] : findings) {
    std::printf("  %s: %s\n    %zu inputs, first: %s (%ssaved as %s)\n",
                o.pending ? "PENDING (known, listed in --pending, not fixed yet)" : "FINDING",
                what.c_str(), o.count, o.first_input.c_str(), o.detail.c_str(), o.saved_as.c_str());
    if (!o.pending) status = 1;
  }
  if (regression_failures > 0) {
    std::printf("  %zu regression inputs fail again\n", regression_failures);
    status = 1;
  }
  for (const std::string& p : pending) {
    const bool seen = std::any_of(findings.begin(), findings.end(), [&](const auto& kv) {
      return kv.first.find(p) != std::string::npos;
    });
    if (!seen)
      std::printf(
          "  pending finding not seen in this run (fixed? then move its reproducer to "
          "regressions/): %s\n",
          p.c_str());
  }
  std::printf("  %s\n", status == 0 ? "OK" : "FAILED");
  std::fflush(stdout);
  return status;
}
