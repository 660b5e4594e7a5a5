#pragma once
// Test helper: the one way a test program makes its temporary folders. Each is named
// <system temp>/ugvreg_<name>_<pid> (the name says which test made it, the process id keeps
// two runs apart) and is removed when the program exits, or, with ScopedTempDir, when the
// scope ends.

#include <unistd.h>

#include <filesystem>
#include <list>
#include <string>
#include <system_error>

struct RemoveAtExit {
  std::filesystem::path dir;
  ~RemoveAtExit() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

// <system temp>/ugvreg_<name>_<pid>, not there (what an earlier process of the same id left
// is removed), and removed again when the program exits.
inline std::filesystem::path temp_path(const std::string& name) {
  const std::filesystem::path p = std::filesystem::temp_directory_path() /
                                  ("ugvreg_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  static std::list<RemoveAtExit> cleanup;  // a list: its elements never move
  cleanup.push_back(RemoveAtExit{p});
  return p;
}

// The same, created empty.
inline std::filesystem::path empty_temp_dir(const std::string& name) {
  const std::filesystem::path p = temp_path(name);
  std::filesystem::create_directories(p);
  return p;
}

// A fresh, empty folder for one scope: empty_temp_dir(name), removed when the scope ends.
struct ScopedTempDir {
  std::filesystem::path path;
  explicit ScopedTempDir(const std::string& name) : path(empty_temp_dir(name)) {}
  ScopedTempDir(const ScopedTempDir&) = delete;
  ScopedTempDir& operator=(const ScopedTempDir&) = delete;
  ~ScopedTempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};
