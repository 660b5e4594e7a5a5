#pragma once
// Test helper: removes a test program's temporary folder when the program exits.

#include <filesystem>
#include <system_error>

struct RemoveAtExit {
  std::filesystem::path dir;
  ~RemoveAtExit() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};
