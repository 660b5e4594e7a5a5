#pragma once
// What every fuzz target shares (docs/RELIABILITY.md "Fuzzing"): a per-process scratch folder
// for the readers that take paths (the input is written to a file there, created once), and the
// rule that tells a finding from a rejected input.
//
// A target calls its reader inside guarded<Documented>(...):
//   - returns, or throws Documented (the reader's documented error type): fine;
//   - lets a YAML::Exception or std::filesystem::filesystem_error through (a raw library
//     exception where the reader promises its own type), or another std::runtime_error /
//     std::invalid_argument: fine for the fuzzer, but noted (once per type) on stderr and counted
//     by the replay driver; with UGVREG_FUZZ_STRICT=1 in the environment it is a finding;
//   - anything else escaping (std::bad_alloc, std::length_error, std::out_of_range, ...): a
//     finding. Under libFuzzer a finding aborts (a crash artifact); under the replay driver
//     (replay_main.cpp) it is recorded and the driver goes on.
// Crashes, hangs and sanitizer reports are findings by themselves, and so is a result that breaks
// what the reader's header promises (check()).

#include <cxxabi.h>
#include <fcntl.h>
#include <unistd.h>
#include <yaml-cpp/exceptions.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <map>
#include <new>
#include <stdexcept>
#include <string>
#include <system_error>
#include <typeinfo>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace ugvreg_fuzz {

// Shared with replay_main.cpp. In libFuzzer builds `replay` stays false.
struct State {
  bool replay = false;
  std::string finding;  // set by finding() in replay mode, cleared by the driver
  std::map<std::string, std::string> notes;  // raw/undocumented exception type -> first what()
  std::string last_note;                     // the note of the last input, cleared by the driver
  bool rejected = false;                     // the last input was rejected as documented
};
inline State& state() {
  static State s;
  return s;
}

inline std::string type_name(const std::type_info& t) {
  int status = 0;
  char* name = abi::__cxa_demangle(t.name(), nullptr, nullptr, &status);
  std::string out = status == 0 && name != nullptr ? name : t.name();
  std::free(name);
  return out;
}

inline std::string current_exception_type() {
  const std::type_info* t = abi::__cxa_current_exception_type();
  return t != nullptr ? type_name(*t) : "(unknown)";
}

inline void finding(const std::string& what) {
  if (state().replay) {
    if (state().finding.empty()) state().finding = what;
    return;
  }
  std::fprintf(stderr, "==ugvreg-fuzz== FINDING: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

// A raw library exception or an undocumented std::runtime_error / std::invalid_argument.
inline void note(const std::string& kind, const std::string& what) {
  const char* strict = std::getenv("UGVREG_FUZZ_STRICT");
  if (strict != nullptr && std::string(strict) == "1") {
    finding(kind + " escaped (UGVREG_FUZZ_STRICT): " + what);
    return;
  }
  State& s = state();
  s.last_note = kind;
  if (s.notes.emplace(kind, what).second && !s.replay) {
    std::fprintf(stderr, "==ugvreg-fuzz== note: %s let through: %s\n", kind.c_str(), what.c_str());
    // scripts/fuzz.sh collects them from every fuzzing process: "kind<TAB>what" a line.
    if (const char* notes = std::getenv("UGVREG_FUZZ_NOTES")) {
      if (std::FILE* f = std::fopen(notes, "a")) {
        std::string line = kind + "\t" + what;
        for (std::size_t i = kind.size() + 1; i < line.size(); ++i)
          line[i] = line[i] == '\n' || line[i] == '\t' ? ' ' : line[i];
        std::fprintf(f, "%s\n", line.c_str());
        std::fclose(f);
      }
    }
  }
}

// A reader that documents no exception at all (read_map_descriptors returns nullopt instead).
struct NoException {
  virtual ~NoException() = default;
};

// A broken promise about a reader's result is a finding.
inline void check(bool ok, const std::string& what) {
  if (!ok) finding("result breaks the reader's contract: " + what);
}

template <typename Documented, typename F>
int guarded(F&& read) {
  auto documented = [](const std::exception& e) {
    return dynamic_cast<const Documented*>(&e) != nullptr;
  };
  try {
    read();
  } catch (const YAML::Exception& e) {  // before Documented, which may be std::runtime_error itself
    note("raw " + current_exception_type(), e.what());
  } catch (const std::filesystem::filesystem_error& e) {
    note("raw std::filesystem::filesystem_error", e.what());
  } catch (const std::runtime_error& e) {
    if (documented(e)) {
      state().rejected = true;  // the reader rejected the input as documented
    } else {
      note("undocumented " + current_exception_type(), e.what());
    }
  } catch (const std::invalid_argument& e) {
    if (documented(e)) {
      state().rejected = true;
    } else {
      note("undocumented " + current_exception_type(), e.what());
    }
  } catch (const std::exception& e) {  // std::bad_alloc, std::length_error, std::out_of_range, ...
    if (documented(e)) {
      state().rejected = true;
    } else {
      finding(current_exception_type() + " escaped: " + e.what());
    }
  } catch (...) {
    finding(current_exception_type() + " escaped (not a std::exception)");
  }
  return 0;
}

// A folder of this process's own, created on first use, removed at exit.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name) {
    // $TMPDIR, else /dev/shm (memory: inputs never reach the disk), else /tmp.
    const char* tmp = std::getenv("TMPDIR");
    std::error_code ec;
    const std::filesystem::path base = tmp != nullptr && *tmp != '\0'                  ? tmp
                                       : std::filesystem::is_directory("/dev/shm", ec) ? "/dev/shm"
                                                                                       : "/tmp";
    dir_ = base / ("ugvreg-fuzz-" + name + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& path() const { return dir_; }

 private:
  std::filesystem::path dir_;
};

// Overwrites `file` in place (no truncation to 0 first: ext4 flushes a file that is truncated to
// 0 and rewritten on close, which would make every input a disk write). False if it cannot be
// opened (e.g. a folder of that name).
inline bool try_write_file(const std::filesystem::path& file, const std::uint8_t* data,
                           std::size_t size) {
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return false;
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::pwrite(fd, data + done, size - done, static_cast<off_t>(done));
    if (n <= 0) std::abort();
    done += static_cast<std::size_t>(n);
  }
  if (::ftruncate(fd, static_cast<off_t>(size)) != 0 || ::close(fd) != 0) std::abort();
  return true;
}

inline void write_file(const std::filesystem::path& file, const std::uint8_t* data,
                       std::size_t size) {
  if (!try_write_file(file, data, size)) {
    std::perror(file.c_str());
    std::abort();  // the harness itself is broken, not the reader
  }
}

// One file in the scratch folder, named `file_name`, created once; each input overwrites it.
class InputFile {
 public:
  InputFile(const std::string& target, const std::string& file_name)
      : dir_(target), file_(dir_.path() / file_name) {}
  const std::filesystem::path& write(const std::uint8_t* data, std::size_t size) {
    write_file(file_, data, size);
    return file_;
  }
  const std::filesystem::path& dir() const { return dir_.path(); }

 private:
  ScratchDir dir_;
  std::filesystem::path file_;
};

}  // namespace ugvreg_fuzz
