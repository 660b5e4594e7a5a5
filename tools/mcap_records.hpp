#pragma once
// The MCAP record layer shared by the writer (mcap_writer.cpp) and the reader (mcap_reader.cpp,
// mcap_scan.cpp): opcodes, little-endian serialization, the bounds-checked Cursor that reads one
// record's content, the fields of the records both sides handle, and chunk compression. Internal
// to ugvreg_mcap; users include mcap.hpp.

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>

#include "mcap.hpp"

namespace ugvreg::mcap::detail {
namespace fs = std::filesystem;

constexpr char kMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};
constexpr std::uint64_t kRecordPrefix = 9;  // opcode + uint64 length
constexpr std::uint64_t kFooterContent = 20;
constexpr std::uint64_t kFooterRecord = kRecordPrefix + kFooterContent;

enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

std::string op_name(std::uint8_t op);  // "Chunk Index", or "opcode 0x42"
std::string hex(std::uint32_t v);      // "0x0000ABCD"

// --- little-endian serialization ------------------------------------------------------------
inline void put_u8(std::string& s, std::uint8_t v) { s.push_back(static_cast<char>(v)); }
template <class T>
void put_le(std::string& s, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i)
    s.push_back(static_cast<char>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xFF));
}
inline void put_str(std::string& s, std::string_view v) {
  put_le<std::uint32_t>(s, static_cast<std::uint32_t>(v.size()));
  s.append(v);
}
inline void put_map_ss(std::string& s, const std::map<std::string, std::string>& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    put_str(body, k);
    put_str(body, v);
  }
  put_str(s, body);
}
inline void put_map_u16_u64(std::string& s, const std::map<std::uint16_t, std::uint64_t>& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    put_le<std::uint16_t>(body, k);
    put_le<std::uint64_t>(body, v);
  }
  put_str(s, body);
}
inline std::string record(std::uint8_t op, const std::string& content) {
  std::string r;
  r.reserve(content.size() + kRecordPrefix);
  put_u8(r, op);
  put_le<std::uint64_t>(r, content.size());
  r += content;
  return r;
}

template <class T>
T get_le(const char* p) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i)
    v |= static_cast<std::uint64_t>(static_cast<unsigned char>(p[i])) << (8 * i);
  return static_cast<T>(v);
}

// Bounds-checked reads of one record's content; errors name the file, offset and record.
class Cursor {
 public:
  Cursor(std::string_view data, const fs::path& file, std::uint64_t offset, std::string where)
      : data_(data), file_(file), offset_(offset), where_(std::move(where)) {}

  [[noreturn]] void fail(const std::string& problem) const {
    throw McapError(file_, offset_, where_ + ": " + problem);
  }

  std::size_t remaining() const { return data_.size() - pos_; }
  std::size_t pos() const { return pos_; }

  std::string_view take(std::uint64_t n, const char* field) {
    if (n > remaining())
      fail(std::string("field '") + field + "' needs " + std::to_string(n) +
           " bytes, the record has " + std::to_string(remaining()) + " left");
    const std::string_view v = data_.substr(pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return v;
  }
  template <class T>
  T num(const char* field) {
    return get_le<T>(take(sizeof(T), field).data());
  }
  std::uint8_t u8(const char* f) { return num<std::uint8_t>(f); }
  std::uint16_t u16(const char* f) { return num<std::uint16_t>(f); }
  std::uint32_t u32(const char* f) { return num<std::uint32_t>(f); }
  std::uint64_t u64(const char* f) { return num<std::uint64_t>(f); }
  std::string_view str(const char* f) { return take(u32(f), f); }
  std::string_view rest() { return take(remaining(), "data"); }

  std::map<std::string, std::string> map_ss(const char* field) {
    Cursor body(str(field), file_, offset_, where_ + ", " + field);
    std::map<std::string, std::string> m;
    while (body.remaining() > 0) {
      std::string key(body.str("key"));
      std::string value(body.str("value"));
      if (!m.emplace(std::move(key), std::move(value)).second) body.fail("a key appears twice");
    }
    return m;
  }
  std::map<std::uint16_t, std::uint64_t> map_u16_u64(const char* field) {
    Cursor body(str(field), file_, offset_, where_ + ", " + field);
    std::map<std::uint16_t, std::uint64_t> m;
    while (body.remaining() > 0) {
      const std::uint16_t key = body.u16("key");
      const std::uint64_t value = body.u64("value");
      if (!m.emplace(key, value).second)
        body.fail("channel id " + std::to_string(key) + " appears twice");
    }
    return m;
  }

 private:
  std::string_view data_;
  const fs::path& file_;
  std::uint64_t offset_;
  std::string where_;
  std::size_t pos_ = 0;
};

// --- the records read and written alike -------------------------------------------------------
// Each of these records' fields is described once, in file order, by a `fields(io, record)`:
// Put writes them (for the writer), Get reads them through a Cursor (for the reader).
struct Put {
  template <class T>
  using Ref = const T&;
  std::string& s;
  void u16(std::uint16_t v, const char*) { put_le<std::uint16_t>(s, v); }
  void u32(std::uint32_t v, const char*) { put_le<std::uint32_t>(s, v); }
  void u64(std::uint64_t v, const char*) { put_le<std::uint64_t>(s, v); }
  void str(const std::string& v, const char*) { put_str(s, v); }
  void map_ss(const std::map<std::string, std::string>& m, const char*) { put_map_ss(s, m); }
  void map_u16_u64(const std::map<std::uint16_t, std::uint64_t>& m, const char*) {
    put_map_u16_u64(s, m);
  }
};
struct Get {
  template <class T>
  using Ref = T&;
  Cursor& c;
  void u16(std::uint16_t& v, const char* field) { v = c.u16(field); }
  void u32(std::uint32_t& v, const char* field) { v = c.u32(field); }
  void u64(std::uint64_t& v, const char* field) { v = c.u64(field); }
  void str(std::string& v, const char* field) { v = c.str(field); }
  void map_ss(std::map<std::string, std::string>& m, const char* field) { m = c.map_ss(field); }
  void map_u16_u64(std::map<std::uint16_t, std::uint64_t>& m, const char* field) {
    m = c.map_u16_u64(field);
  }
};
template <class Io, class M>
using Ref = typename Io::template Ref<M>;

template <class Io>
void fields(Io& io, Ref<Io, Schema> s) {
  io.u16(s.id, "id");
  io.str(s.name, "name");
  io.str(s.encoding, "encoding");
  io.str(s.data, "data");
}
template <class Io>
void fields(Io& io, Ref<Io, Channel> ch) {
  io.u16(ch.id, "id");
  io.u16(ch.schema_id, "schema_id");
  io.str(ch.topic, "topic");
  io.str(ch.message_encoding, "message_encoding");
  io.map_ss(ch.metadata, "metadata");
}
template <class Io>
void fields(Io& io, Ref<Io, ChunkIndex> i) {
  io.u64(i.message_start_time, "message_start_time");
  io.u64(i.message_end_time, "message_end_time");
  io.u64(i.chunk_start_offset, "chunk_start_offset");
  io.u64(i.chunk_length, "chunk_length");
  io.map_u16_u64(i.message_index_offsets, "message_index_offsets");
  io.u64(i.message_index_length, "message_index_length");
  io.str(i.compression, "compression");
  io.u64(i.compressed_size, "compressed_size");
  io.u64(i.uncompressed_size, "uncompressed_size");
}
template <class Io>
void fields(Io& io, Ref<Io, Statistics> s) {
  io.u64(s.message_count, "message_count");
  io.u16(s.schema_count, "schema_count");
  io.u32(s.channel_count, "channel_count");
  io.u32(s.attachment_count, "attachment_count");
  io.u32(s.metadata_count, "metadata_count");
  io.u32(s.chunk_count, "chunk_count");
  io.u64(s.message_start_time, "message_start_time");
  io.u64(s.message_end_time, "message_end_time");
  io.map_u16_u64(s.channel_message_counts, "channel_message_counts");
}

// A Schema, Channel, Chunk Index or Statistics record's content, read or written.
template <class M>
M parse(Cursor& c) {
  M m;
  Get io{c};
  fields(io, m);
  return m;
}
template <class M>
std::string serialized(const M& m) {
  std::string s;
  Put io{s};
  fields(io, m);
  return s;
}

// --- chunk compression (mcap_compression.cpp) -------------------------------------------------
// The records of a chunk, decompressed to exactly `expected` bytes; `where` names the chunk in
// errors.
std::string decompress(std::string_view in, const std::string& compression, std::uint64_t expected,
                       const Cursor& where);
std::string compress(const std::string& in, Compression c);

}  // namespace ugvreg::mcap::detail
