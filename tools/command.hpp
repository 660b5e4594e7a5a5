#pragma once
// What every `ugvreg` command shares: the wrapper that runs a command from its CLI11 callback and
// turns its result or exception into the exit code, and the one progress printer.
//
// Exit codes (ugvreg.cpp): 0 done, 1 bad input or a failure (the message names the file and the
// problem), 2 a bad command line, 3 a regression check or gate that does not hold.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <new>
#include <string>

namespace ugvreg {

// Runs a throwing command inside a CLI11 callback: ends the parse with CLI::Success, or prints
// `ugvreg: error: ...` and ends it with the command's exit code (1 for an exception).
template <class F>
void run_command(F&& f) {
  int rc = 1;
  try {
    rc = f();
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr,
                 "ugvreg: error: out of memory (an input asks for more than this machine has)\n");
    throw CLI::RuntimeError(1);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ugvreg: error: %s\n", e.what());
    throw CLI::RuntimeError(1);
  }
  if (rc != 0) throw CLI::RuntimeError(rc);
  throw CLI::Success();
}

// Progress on stderr: a rewritten line on a terminal, a line every 10 % of a stage otherwise
// (a log file or CI). Call it with the stage's name, the work done and the total.
class Progress {
 public:
  void operator()(const std::string& stage, std::size_t done, std::size_t total) {
    if (total == 0) return;
    const int percent = static_cast<int>(100 * done / total);
    if (tty_) {
      std::fprintf(stderr, "\r%-26s %5zu/%zu (%3d%%)%s", stage.c_str(), done, total, percent,
                   done == total ? "\n" : "");
    } else if (stage != stage_ || percent >= next_ || done == total) {
      if (stage != stage_) next_ = 0;
      std::fprintf(stderr, "%s %zu/%zu (%d%%)\n", stage.c_str(), done, total, percent);
      next_ = percent + 10;
    }
    stage_ = stage;
  }

 private:
  bool tty_ = ::isatty(2) != 0;
  std::string stage_;
  int next_ = 0;
};

}  // namespace ugvreg
