#pragma once
// Test helper: two folders hold the same files, byte for byte (a dataset written twice, with one
// thread and with two, must be the same).

#include <catch2/catch.hpp>
#include <cstddef>
#include <filesystem>

#include "command.hpp"

// Every regular file below `a` is below `b` too, with the same bytes (one check per file);
// returns how many files `a` holds.
inline std::size_t check_same_files(const std::filesystem::path& a,
                                    const std::filesystem::path& b) {
  std::size_t files = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const std::filesystem::path rel = std::filesystem::relative(e.path(), a);
    INFO(rel);
    REQUIRE(std::filesystem::exists(b / rel));
    CHECK(cli::read_text(e.path()) == cli::read_text(b / rel));
    ++files;
  }
  return files;
}
