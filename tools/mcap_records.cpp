#include "mcap_records.hpp"

#include <array>
#include <cstdio>

namespace ugvreg::mcap {
namespace fs = std::filesystem;

namespace detail {

std::string op_name(std::uint8_t op) {
  static const char* const names[] = {"",           "Header",           "Footer",
                                      "Schema",     "Channel",          "Message",
                                      "Chunk",      "Message Index",    "Chunk Index",
                                      "Attachment", "Attachment Index", "Statistics",
                                      "Metadata",   "Metadata Index",   "Summary Offset",
                                      "Data End"};
  if (op >= 1 && op <= 0x0F) return names[op];
  char buf[32];
  std::snprintf(buf, sizeof buf, "opcode 0x%02X", op);
  return buf;
}

std::string hex(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08X", v);
  return buf;
}

}  // namespace detail

namespace {

// --- CRC-32, slicing by 8 -------------------------------------------------------------------
struct CrcTables {
  std::array<std::array<std::uint32_t, 256>, 8> t{};
  CrcTables() {
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[0][i] = c;
    }
    for (std::uint32_t i = 0; i < 256; ++i)
      for (int s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFF];
  }
};
const CrcTables& crc_tables() {
  static const CrcTables tables;
  return tables;
}

}  // namespace

McapError::McapError(const fs::path& file, std::optional<std::uint64_t> offset,
                     const std::string& problem)
    : std::runtime_error(file.string() + ": " +
                         (offset ? "offset " + std::to_string(*offset) + ": " : std::string()) +
                         problem) {}

std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc) {
  const auto& t = crc_tables().t;
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  while (size >= 8) {
    const std::uint32_t a =
        crc ^ (static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
               static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24);
    crc = t[7][a & 0xFF] ^ t[6][(a >> 8) & 0xFF] ^ t[5][(a >> 16) & 0xFF] ^ t[4][a >> 24] ^
          t[3][p[4]] ^ t[2][p[5]] ^ t[1][p[6]] ^ t[0][p[7]];
    p += 8;
    size -= 8;
  }
  while (size-- > 0) crc = t[0][(crc ^ *p++) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

}  // namespace ugvreg::mcap
