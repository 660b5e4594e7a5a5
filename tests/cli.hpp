#pragma once
// Test helpers for the tests that run the `ugvreg` program (UGVREG_EXE): run it with stdout and
// stderr apart (command.hpp, which also reads and writes small files), and take a snapshot of a
// folder tree to show that a command left it as it was.

#include <sys/stat.h>

#include <filesystem>
#include <map>
#include <sstream>
#include <string>

#include "command.hpp"

namespace cli {

// `ugvreg ARGS` (ARGS is shell text: quote paths).
inline Streams run(const std::string& args) {
  return run_command(std::string(UGVREG_EXE) + " " + args);
}

// The same with `dir` as the current folder.
inline Streams run_in(const fs::path& dir, const std::string& args) {
  return run_command("cd '" + dir.string() + "' && " + std::string(UGVREG_EXE) + " " + args);
}

// Every entry below `dir` (hidden ones included); files with their size, inode and modification
// time: equal snapshots mean nothing was added, removed, replaced or rewritten.
using Snapshot = std::map<std::string, std::string>;
inline Snapshot snapshot(const fs::path& dir) {
  Snapshot s;
  if (!fs::exists(dir)) return s;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    struct stat st {};
    ::lstat(e.path().c_str(), &st);
    std::ostringstream v;
    if (S_ISDIR(st.st_mode))
      v << "dir";  // a folder's time changes when a staging folder comes and goes
    else
      v << (S_ISREG(st.st_mode) ? "file " : "other ") << st.st_size << ' ' << st.st_ino << ' '
        << st.st_mtim.tv_sec << '.' << st.st_mtim.tv_nsec;
    s[fs::relative(e.path(), dir).string()] = v.str();
  }
  return s;
}

// The entries that differ between two snapshots, one per line, for a failure message.
inline std::string difference(const Snapshot& before, const Snapshot& after) {
  std::string d;
  for (const auto& [path, v] : before) {
    const auto it = after.find(path);
    if (it == after.end())
      d += "removed " + path + "\n";
    else if (it->second != v)
      d += "changed " + path + "\n";
  }
  for (const auto& [path, v] : after)
    if (!before.count(path)) d += "added " + path + "\n";
  return d;
}

}  // namespace cli
