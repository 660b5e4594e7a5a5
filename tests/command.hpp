#pragma once
// Test helpers: run a shell command line and take its stdout and stderr apart, and read or
// write a small file whole. cli.hpp adds the `ugvreg` program (UGVREG_EXE) on top; tests of
// other tools (gdalinfo, tcpdump) include this one alone.

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace cli {

namespace fs = std::filesystem;

struct Streams {
  int exit_code = -1;
  std::string out, err;
};

inline std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

inline fs::path write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary) << text;
  return file;
}

// A shell command line, stdout and stderr apart.
inline Streams run_command(const std::string& line) {
  const fs::path err_file =
      fs::temp_directory_path() / ("ugvreg_cli_stderr_" + std::to_string(::getpid()) + ".txt");
  const std::string command = "{ " + line + "; } 2>" + err_file.string();
  Streams r;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe)) r.out += buffer;
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = read_text(err_file);
  fs::remove(err_file);
  return r;
}

}  // namespace cli
