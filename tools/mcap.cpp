#include "mcap.hpp"

#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <memory>
#include <set>

namespace ugvreg::mcap {
namespace fs = std::filesystem;

namespace {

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

// --- little-endian serialization ------------------------------------------------------------
void put_u8(std::string& s, std::uint8_t v) { s.push_back(static_cast<char>(v)); }
template <class T>
void put_le(std::string& s, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i)
    s.push_back(static_cast<char>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xFF));
}
void put_str(std::string& s, std::string_view v) {
  put_le<std::uint32_t>(s, static_cast<std::uint32_t>(v.size()));
  s.append(v);
}
void put_map_ss(std::string& s, const std::map<std::string, std::string>& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    put_str(body, k);
    put_str(body, v);
  }
  put_str(s, body);
}
void put_map_u16_u64(std::string& s, const std::map<std::uint16_t, std::uint64_t>& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    put_le<std::uint16_t>(body, k);
    put_le<std::uint64_t>(body, v);
  }
  put_str(s, body);
}
std::string record(std::uint8_t op, const std::string& content) {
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

Schema parse_schema(Cursor& c) {
  Schema s;
  s.id = c.u16("id");
  s.name = c.str("name");
  s.encoding = c.str("encoding");
  s.data = c.str("data");
  return s;
}
Channel parse_channel(Cursor& c) {
  Channel ch;
  ch.id = c.u16("id");
  ch.schema_id = c.u16("schema_id");
  ch.topic = c.str("topic");
  ch.message_encoding = c.str("message_encoding");
  ch.metadata = c.map_ss("metadata");
  return ch;
}
ChunkIndex parse_chunk_index(Cursor& c) {
  ChunkIndex i;
  i.message_start_time = c.u64("message_start_time");
  i.message_end_time = c.u64("message_end_time");
  i.chunk_start_offset = c.u64("chunk_start_offset");
  i.chunk_length = c.u64("chunk_length");
  i.message_index_offsets = c.map_u16_u64("message_index_offsets");
  i.message_index_length = c.u64("message_index_length");
  i.compression = c.str("compression");
  i.compressed_size = c.u64("compressed_size");
  i.uncompressed_size = c.u64("uncompressed_size");
  return i;
}
Statistics parse_statistics(Cursor& c) {
  Statistics s;
  s.message_count = c.u64("message_count");
  s.schema_count = c.u16("schema_count");
  s.channel_count = c.u32("channel_count");
  s.attachment_count = c.u32("attachment_count");
  s.metadata_count = c.u32("metadata_count");
  s.chunk_count = c.u32("chunk_count");
  s.message_start_time = c.u64("message_start_time");
  s.message_end_time = c.u64("message_end_time");
  s.channel_message_counts = c.map_u16_u64("channel_message_counts");
  return s;
}

std::string serialize_schema(const Schema& s) {
  std::string c;
  put_le<std::uint16_t>(c, s.id);
  put_str(c, s.name);
  put_str(c, s.encoding);
  put_str(c, s.data);
  return record(kSchema, c);
}
std::string serialize_channel(const Channel& ch) {
  std::string c;
  put_le<std::uint16_t>(c, ch.id);
  put_le<std::uint16_t>(c, ch.schema_id);
  put_str(c, ch.topic);
  put_str(c, ch.message_encoding);
  put_map_ss(c, ch.metadata);
  return record(kChannel, c);
}

// Grows `out` only as real output arrives (never beyond `expected`).
void grow(std::string& out, std::size_t used, std::size_t expected) {
  const std::size_t next =
      std::min<std::size_t>(expected, std::max<std::size_t>(2 * out.size(), 1u << 16));
  out.resize(std::max(next, used));
}

std::string decompress(std::string_view in, const std::string& compression, std::uint64_t expected,
                       const Cursor& where) {
  std::string out;
  const std::size_t want = static_cast<std::size_t>(expected);
  out.resize(std::min<std::size_t>(want, std::max<std::size_t>(in.size() * 4, 1u << 16)));
  std::size_t used = 0;
  if (compression == "zstd") {
    std::unique_ptr<ZSTD_DStream, decltype(&ZSTD_freeDStream)> ds(ZSTD_createDStream(),
                                                                  ZSTD_freeDStream);
    if (!ds) where.fail("zstd: out of memory");
    ZSTD_inBuffer input{in.data(), in.size(), 0};
    std::size_t last = 1;
    while (input.pos < input.size || last != 0) {
      if (used == out.size()) {
        if (used == want)
          where.fail("zstd data decompresses to more than the chunk's uncompressed_size " +
                     std::to_string(expected));
        grow(out, used, want);
      }
      ZSTD_outBuffer output{out.data() + used, out.size() - used, 0};
      const std::size_t before_in = input.pos;
      last = ZSTD_decompressStream(ds.get(), &output, &input);
      if (ZSTD_isError(last))
        where.fail(std::string("corrupt zstd data: ") + ZSTD_getErrorName(last));
      used += output.pos;
      if (output.pos == 0 && input.pos == before_in && output.size > 0)
        where.fail("zstd data ends in the middle of a frame (truncated chunk)");
    }
  } else if (compression == "lz4") {
    LZ4F_dctx* raw = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION)))
      where.fail("lz4: out of memory");
    std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> dctx(
        raw, LZ4F_freeDecompressionContext);
    std::size_t pos = 0, hint = 1;
    while (pos < in.size() || hint != 0) {
      if (used == out.size()) {
        if (used == want)
          where.fail("lz4 data decompresses to more than the chunk's uncompressed_size " +
                     std::to_string(expected));
        grow(out, used, want);
      }
      std::size_t out_size = out.size() - used, in_size = in.size() - pos;
      hint = LZ4F_decompress(dctx.get(), out.data() + used, &out_size, in.data() + pos, &in_size,
                             nullptr);
      if (LZ4F_isError(hint))
        where.fail(std::string("corrupt lz4 data: ") + LZ4F_getErrorName(hint));
      used += out_size;
      pos += in_size;
      if (out_size == 0 && in_size == 0 && hint != 0)
        where.fail("lz4 data ends in the middle of a frame (truncated chunk)");
    }
  } else {
    where.fail("unknown compression '" + compression +
               "' (this reader knows '', 'zstd' and 'lz4')");
  }
  if (used != want)
    where.fail("decompresses to " + std::to_string(used) +
               " bytes, the chunk's uncompressed_size says " + std::to_string(expected));
  out.resize(used);
  return out;
}

std::string compress(const std::string& in, Compression c) {
  if (c == Compression::kZstd) {
    std::string out(ZSTD_compressBound(in.size()), '\0');
    const std::size_t n = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), 3);
    if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
    out.resize(n);
    return out;
  }
  if (c == Compression::kLz4) {
    LZ4F_preferences_t prefs{};
    prefs.frameInfo.contentSize = in.size();
    std::string out(LZ4F_compressFrameBound(in.size(), &prefs), '\0');
    const std::size_t n = LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), &prefs);
    if (LZ4F_isError(n)) throw std::runtime_error(std::string("lz4: ") + LZ4F_getErrorName(n));
    out.resize(n);
    return out;
  }
  return in;
}

}  // namespace

McapError::McapError(const fs::path& file, std::optional<std::uint64_t> offset,
                     const std::string& problem)
    : std::runtime_error(file.string() + ": " +
                         (offset ? "offset " + std::to_string(*offset) + ": " : std::string()) +
                         problem) {}

const char* compression_name(Compression c) {
  switch (c) {
    case Compression::kZstd:
      return "zstd";
    case Compression::kLz4:
      return "lz4";
    default:
      return "";
  }
}

std::optional<Compression> parse_compression(std::string_view name) {
  if (name.empty() || name == "none") return Compression::kNone;
  if (name == "zstd") return Compression::kZstd;
  if (name == "lz4") return Compression::kLz4;
  return std::nullopt;
}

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

// ============================================================================================
// Writer

Writer::Writer(const fs::path& file, WriterOptions options)
    : file_(file), options_(std::move(options)) {
  out_.open(file, std::ios::binary | std::ios::trunc);
  if (!out_) throw McapError(file, std::nullopt, "cannot be written");
  emit(std::string(kMagic, sizeof kMagic));
  std::string h;
  put_str(h, options_.profile);
  put_str(h, options_.library);
  emit(record(kHeader, h));
}

Writer::~Writer() = default;

void Writer::emit(const std::string& bytes) {
  out_.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out_) throw McapError(file_, offset_, "write failed (disk full?)");
  data_crc_ = crc32(bytes.data(), bytes.size(), data_crc_);
  offset_ += bytes.size();
}

std::uint16_t Writer::add_schema(const std::string& name, const std::string& encoding,
                                 const std::string& data) {
  if (closed_ || schemas_.size() >= 0xFFFE)
    throw std::logic_error("mcap::Writer: closed, or too many schemas");
  Schema s{static_cast<std::uint16_t>(schemas_.size() + 1), name, encoding, data};
  schemas_.push_back(s);
  chunk_ += serialize_schema(s);  // in the data section before any channel that uses it
  return s.id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, const std::string& topic,
                                  const std::string& message_encoding,
                                  const std::map<std::string, std::string>& metadata) {
  if (closed_ || channels_.size() >= 0xFFFF)
    throw std::logic_error("mcap::Writer: closed, or too many channels");
  if (schema_id > schemas_.size()) throw std::logic_error("mcap::Writer: unknown schema id");
  Channel ch{static_cast<std::uint16_t>(channels_.size()), schema_id, topic, message_encoding,
             metadata};
  channels_.push_back(ch);
  chunk_ += serialize_channel(ch);
  return ch.id;
}

void Writer::write_message(std::uint16_t channel_id, std::uint64_t log_time,
                           std::uint64_t publish_time, std::string_view data,
                           std::uint32_t sequence) {
  if (closed_ || channel_id >= channels_.size())
    throw std::logic_error("mcap::Writer: closed, or unknown channel");
  if (chunk_.size() + data.size() > kMaxChunkBytes - 64 && !chunk_.empty()) flush_chunk();
  if (data.size() + 64 > kMaxChunkBytes)
    throw McapError(
        file_, std::nullopt,
        "a message of " + std::to_string(data.size()) + " bytes exceeds the chunk limit");
  std::string c;
  c.reserve(22 + data.size());
  put_le<std::uint16_t>(c, channel_id);
  put_le<std::uint32_t>(c, sequence);
  put_le<std::uint64_t>(c, log_time);
  put_le<std::uint64_t>(c, publish_time);
  c.append(data);
  chunk_index_[channel_id].emplace_back(log_time, chunk_.size());
  chunk_ += record(kMessage, c);
  if (!chunk_has_messages_) chunk_start_ = chunk_end_ = log_time;
  chunk_start_ = std::min(chunk_start_, log_time);
  chunk_end_ = std::max(chunk_end_, log_time);
  chunk_has_messages_ = true;
  if (stats_.message_count == 0) stats_.message_start_time = stats_.message_end_time = log_time;
  stats_.message_start_time = std::min(stats_.message_start_time, log_time);
  stats_.message_end_time = std::max(stats_.message_end_time, log_time);
  ++stats_.message_count;
  ++stats_.channel_message_counts[channel_id];
  if (chunk_.size() >= options_.chunk_size) flush_chunk();
}

void Writer::flush_chunk() {
  if (chunk_.empty()) return;
  ChunkIndex index;
  index.message_start_time = chunk_has_messages_ ? chunk_start_ : 0;
  index.message_end_time = chunk_has_messages_ ? chunk_end_ : 0;
  index.compression = compression_name(options_.compression);
  index.uncompressed_size = chunk_.size();
  const std::string compressed = compress(chunk_, options_.compression);
  index.compressed_size = compressed.size();
  std::string c;
  put_le<std::uint64_t>(c, index.message_start_time);
  put_le<std::uint64_t>(c, index.message_end_time);
  put_le<std::uint64_t>(c, chunk_.size());
  put_le<std::uint32_t>(c, crc32(chunk_.data(), chunk_.size()));
  put_str(c, index.compression);
  put_le<std::uint64_t>(c, compressed.size());
  c += compressed;
  index.chunk_start_offset = offset_;
  const std::string r = record(kChunk, c);
  index.chunk_length = r.size();
  emit(r);
  const std::uint64_t indexes_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    std::string m;
    put_le<std::uint16_t>(m, channel);
    put_le<std::uint32_t>(m, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      put_le<std::uint64_t>(m, t);
      put_le<std::uint64_t>(m, off);
    }
    index.message_index_offsets[channel] = offset_;
    emit(record(kMessageIndex, m));
  }
  index.message_index_length = offset_ - indexes_start;
  chunk_indexes_.push_back(index);
  ++stats_.chunk_count;
  chunk_.clear();
  chunk_index_.clear();
  chunk_has_messages_ = false;
}

void Writer::write_attachment(const Attachment& a) {
  if (closed_) throw std::logic_error("mcap::Writer: closed");
  std::string c;
  put_le<std::uint64_t>(c, a.log_time);
  put_le<std::uint64_t>(c, a.create_time);
  put_str(c, a.name);
  put_str(c, a.media_type);
  put_le<std::uint64_t>(c, a.data.size());
  c += a.data;
  put_le<std::uint32_t>(c, crc32(c.data(), c.size()));
  const std::uint64_t at = offset_;
  const std::string r = record(kAttachment, c);
  emit(r);
  std::string i;
  put_le<std::uint64_t>(i, at);
  put_le<std::uint64_t>(i, r.size());
  put_le<std::uint64_t>(i, a.log_time);
  put_le<std::uint64_t>(i, a.create_time);
  put_le<std::uint64_t>(i, a.data.size());
  put_str(i, a.name);
  put_str(i, a.media_type);
  attachment_indexes_ += record(kAttachmentIndex, i);
  ++stats_.attachment_count;
}

void Writer::write_metadata(const Metadata& m) {
  if (closed_) throw std::logic_error("mcap::Writer: closed");
  std::string c;
  put_str(c, m.name);
  put_map_ss(c, m.metadata);
  const std::uint64_t at = offset_;
  const std::string r = record(kMetadata, c);
  emit(r);
  std::string i;
  put_le<std::uint64_t>(i, at);
  put_le<std::uint64_t>(i, r.size());
  put_str(i, m.name);
  metadata_indexes_ += record(kMetadataIndex, i);
  ++stats_.metadata_count;
}

void Writer::close() {
  if (closed_) return;
  flush_chunk();
  std::string end;
  put_le<std::uint32_t>(end, data_crc_);
  emit(record(kDataEnd, end));
  const std::uint64_t summary_start = offset_;

  // The summary, grouped by opcode, and an offset record per group.
  std::string summary, offsets;
  auto group = [&](std::uint8_t op, const std::string& records) {
    if (records.empty()) return;
    std::string o;
    put_u8(o, op);
    put_le<std::uint64_t>(o, summary_start + summary.size());
    put_le<std::uint64_t>(o, records.size());
    offsets += record(kSummaryOffset, o);
    summary += records;
  };
  std::string schemas, channels, chunk_indexes, statistics;
  for (const Schema& s : schemas_) schemas += serialize_schema(s);
  for (const Channel& ch : channels_) channels += serialize_channel(ch);
  for (const ChunkIndex& i : chunk_indexes_) {
    std::string c;
    put_le<std::uint64_t>(c, i.message_start_time);
    put_le<std::uint64_t>(c, i.message_end_time);
    put_le<std::uint64_t>(c, i.chunk_start_offset);
    put_le<std::uint64_t>(c, i.chunk_length);
    put_map_u16_u64(c, i.message_index_offsets);
    put_le<std::uint64_t>(c, i.message_index_length);
    put_str(c, i.compression);
    put_le<std::uint64_t>(c, i.compressed_size);
    put_le<std::uint64_t>(c, i.uncompressed_size);
    chunk_indexes += record(kChunkIndex, c);
  }
  {
    std::string c;
    put_le<std::uint64_t>(c, stats_.message_count);
    put_le<std::uint16_t>(c, static_cast<std::uint16_t>(schemas_.size()));
    put_le<std::uint32_t>(c, static_cast<std::uint32_t>(channels_.size()));
    put_le<std::uint32_t>(c, stats_.attachment_count);
    put_le<std::uint32_t>(c, stats_.metadata_count);
    put_le<std::uint32_t>(c, stats_.chunk_count);
    put_le<std::uint64_t>(c, stats_.message_start_time);
    put_le<std::uint64_t>(c, stats_.message_end_time);
    put_map_u16_u64(c, stats_.channel_message_counts);
    statistics = record(kStatistics, c);
  }
  group(kSchema, schemas);
  group(kChannel, channels);
  group(kStatistics, statistics);
  group(kChunkIndex, chunk_indexes);
  group(kAttachmentIndex, attachment_indexes_);
  group(kMetadataIndex, metadata_indexes_);
  const std::uint64_t offsets_start = summary_start + summary.size();
  std::string footer;
  put_u8(footer, kFooter);
  put_le<std::uint64_t>(footer, kFooterContent);
  put_le<std::uint64_t>(footer, summary_start);
  put_le<std::uint64_t>(footer, offsets.empty() ? 0 : offsets_start);
  std::uint32_t crc = crc32(summary.data(), summary.size());
  crc = crc32(offsets.data(), offsets.size(), crc);
  crc = crc32(footer.data(), footer.size(), crc);
  put_le<std::uint32_t>(footer, crc);
  emit(summary + offsets + footer + std::string(kMagic, sizeof kMagic));
  out_.close();
  if (!out_) throw McapError(file_, std::nullopt, "write failed (disk full?)");
  closed_ = true;
}

// ============================================================================================
// Reader

Reader::Reader(const fs::path& file) : file_(file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw McapError(file, std::nullopt, "no such file");
  in_.open(file, std::ios::binary);
  if (!in_) throw McapError(file, std::nullopt, "cannot be opened");
  size_ = fs::file_size(file, ec);
  if (ec) throw McapError(file, std::nullopt, "cannot be read: " + ec.message());
  if (size_ < sizeof kMagic || read_at(0, sizeof kMagic) != std::string_view(kMagic, sizeof kMagic))
    throw McapError(file, 0, "not an MCAP file (no MCAP magic at the start)");
  // Header.
  if (size_ < sizeof kMagic + kRecordPrefix)
    throw McapError(file, sizeof kMagic, "truncated: the file ends before the Header record");
  const std::string prefix = read_at(sizeof kMagic, kRecordPrefix);
  if (static_cast<std::uint8_t>(prefix[0]) != kHeader)
    throw McapError(
        file, sizeof kMagic,
        "the first record is " + op_name(static_cast<std::uint8_t>(prefix[0])) + ", not a Header");
  const std::uint64_t length = get_le<std::uint64_t>(prefix.data() + 1);
  if (length > size_ - sizeof kMagic - kRecordPrefix)
    throw McapError(file, sizeof kMagic,
                    "truncated: the Header record claims " + std::to_string(length) +
                        " bytes, the file has " +
                        std::to_string(size_ - sizeof kMagic - kRecordPrefix) + " after it");
  const std::string content = read_at(sizeof kMagic + kRecordPrefix, length);
  Cursor c(content, file_, sizeof kMagic, "Header record");
  header_.profile = c.str("profile");
  header_.library = c.str("library");
  header_end_ = sizeof kMagic + kRecordPrefix + length;
  // Footer and trailing magic.
  if (size_ < header_end_ + kFooterRecord + sizeof kMagic)
    throw McapError(
        file, size_,
        "truncated: no Footer and trailing magic at the end (an unfinished recording?)");
  const std::string tail =
      read_at(size_ - kFooterRecord - sizeof kMagic, kFooterRecord + sizeof kMagic);
  footer_offset_ = size_ - kFooterRecord - sizeof kMagic;
  if (tail.compare(kFooterRecord, sizeof kMagic, kMagic, sizeof kMagic) != 0)
    throw McapError(file, size_ - sizeof kMagic,
                    "truncated: no MCAP magic at the end of the file (an unfinished recording?)");
  if (static_cast<std::uint8_t>(tail[0]) != kFooter ||
      get_le<std::uint64_t>(tail.data() + 1) != kFooterContent)
    throw McapError(file, footer_offset_,
                    "truncated or corrupt: no Footer record before the trailing magic");
  summary_start_ = get_le<std::uint64_t>(tail.data() + 9);
  summary_offset_start_ = get_le<std::uint64_t>(tail.data() + 17);
  summary_crc_ = get_le<std::uint32_t>(tail.data() + 25);
  if (summary_start_ != 0 && (summary_start_ < header_end_ || summary_start_ > footer_offset_))
    throw McapError(file, footer_offset_,
                    "Footer: summary_start " + std::to_string(summary_start_) +
                        " lies outside the file's records");
  if (summary_offset_start_ != 0 &&
      (summary_offset_start_ < std::max(summary_start_, header_end_) ||
       summary_offset_start_ > footer_offset_))
    throw McapError(file, footer_offset_,
                    "Footer: summary_offset_start " + std::to_string(summary_offset_start_) +
                        " lies outside the summary");
}

std::string Reader::read_at(std::uint64_t offset, std::uint64_t length) {
  if (offset > size_ || length > size_ - offset)
    throw McapError(file_, offset,
                    "truncated: " + std::to_string(length) + " bytes needed, the file ends at " +
                        std::to_string(size_));
  std::string s(static_cast<std::size_t>(length), '\0');
  in_.clear();
  in_.seekg(static_cast<std::streamoff>(offset));
  in_.read(s.data(), static_cast<std::streamsize>(length));
  if (!in_) throw McapError(file_, offset, "read failed");
  return s;
}

std::optional<Reader::Summary> Reader::read_summary() {
  if (summary_start_ == 0) return std::nullopt;
  const std::string bytes = read_at(summary_start_, footer_offset_ - summary_start_);
  if (summary_crc_ != 0) {
    std::uint32_t crc = crc32(bytes.data(), bytes.size());
    const std::string footer_prefix = read_at(footer_offset_, kFooterRecord - 4);
    crc = crc32(footer_prefix.data(), footer_prefix.size(), crc);
    if (crc != summary_crc_)
      throw McapError(file_, summary_start_,
                      "summary CRC mismatch: the Footer says " + hex(summary_crc_) +
                          ", the summary's bytes give " + hex(crc));
  }
  Summary s;
  std::size_t pos = 0;
  std::uint8_t last_op = 0;
  std::set<std::uint8_t> groups_seen;
  const std::uint64_t offsets_at =
      summary_offset_start_ == 0 ? footer_offset_ : summary_offset_start_;
  std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>> declared_groups;
  std::map<std::uint8_t, std::pair<std::uint64_t, std::uint64_t>>
      actual_groups;  // op -> (start, length)
  while (pos < bytes.size()) {
    const std::uint64_t at = summary_start_ + pos;
    if (bytes.size() - pos < kRecordPrefix)
      throw McapError(file_, at, "summary: a record prefix runs into the Footer");
    const std::uint8_t op = static_cast<std::uint8_t>(bytes[pos]);
    const std::uint64_t length = get_le<std::uint64_t>(bytes.data() + pos + 1);
    if (length > bytes.size() - pos - kRecordPrefix)
      throw McapError(file_, at,
                      "summary: " + op_name(op) + " record claims " + std::to_string(length) +
                          " bytes, runs into the Footer");
    Cursor c(std::string_view(bytes).substr(pos + kRecordPrefix, static_cast<std::size_t>(length)),
             file_, at, "summary " + op_name(op) + " record");
    const bool in_offsets = at >= offsets_at;
    if (in_offsets != (op == kSummaryOffset))
      c.fail(in_offsets ? "only Summary Offset records may follow summary_offset_start"
                        : "a Summary Offset record before summary_offset_start");
    if (op != last_op) {
      if (op != kSummaryOffset && !groups_seen.insert(op).second)
        c.fail("summary records are not grouped by opcode");
      last_op = op;
    }
    if (op != kSummaryOffset) {
      auto& g = actual_groups[op];
      if (g.second == 0) g.first = at;
      g.second += kRecordPrefix + length;
    }
    switch (op) {
      case kSchema: {
        Schema sc = parse_schema(c);
        if (sc.id == 0) break;
        s.schemas[sc.id] = std::move(sc);
        break;
      }
      case kChannel: {
        Channel ch = parse_channel(c);
        s.channels[ch.id] = std::move(ch);
        break;
      }
      case kStatistics:
        if (s.statistics) c.fail("a second Statistics record");
        s.statistics = parse_statistics(c);
        break;
      case kChunkIndex:
        s.chunk_indexes.push_back(parse_chunk_index(c));
        break;
      case kAttachmentIndex:
        ++s.attachment_index_count;
        break;
      case kMetadataIndex:
        ++s.metadata_index_count;
        break;
      case kSummaryOffset: {
        const std::uint8_t g = c.u8("group_opcode");
        const std::uint64_t start = c.u64("group_start"), len = c.u64("group_length");
        declared_groups.emplace_back(g, start, len);
        break;
      }
      case kHeader:
      case kFooter:
      case kMessage:
      case kChunk:
      case kMessageIndex:
      case kAttachment:
      case kMetadata:
      case kDataEnd:
        c.fail("not allowed in the summary section");
      default:
        break;  // a private or future record
    }
    pos += static_cast<std::size_t>(kRecordPrefix + length);
  }
  for (const auto& [op, start, length] : declared_groups) {
    const auto it = actual_groups.find(op);
    if (it == actual_groups.end() || it->second.first != start || it->second.second != length)
      throw McapError(file_, offsets_at,
                      "Summary Offset for " + op_name(op) + " records points at " +
                          std::to_string(start) + " (+" + std::to_string(length) +
                          "), not at that group");
  }
  for (const auto& [id, ch] : s.channels)
    if (ch.schema_id != 0 && !s.schemas.count(ch.schema_id))
      throw McapError(file_, summary_start_,
                      "summary: channel " + std::to_string(id) + " (" + ch.topic +
                          ") names schema " + std::to_string(ch.schema_id) +
                          ", which the summary lacks");
  return s;
}

ScanSummary Reader::scan(const Visitor& visitor) {
  ScanSummary out;
  out.header = header_;
  std::map<std::uint16_t, bool> wanted;
  // Chunks found: start offset -> (record length, the index entries the chunk's messages need).
  struct FoundChunk {
    std::uint64_t length = 0, start_time = 0, end_time = 0, compressed = 0, uncompressed = 0,
                  index_length = 0;
    std::string compression;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
  };
  std::map<std::uint64_t, FoundChunk> chunks;
  FoundChunk* last_chunk = nullptr;
  std::map<std::uint64_t, std::pair<std::uint16_t, std::uint64_t>>
      chunk_messages;        // offset in chunk -> (channel, time)
  bool after_chunk = false;  // Message Index records may follow
  bool data_end = false, first_message = true;

  auto add_schema = [&](Schema s, const Cursor& c) {
    if (s.id == 0) return;  // "invalid and should be ignored"
    const auto it = out.schemas.find(s.id);
    if (it != out.schemas.end()) {
      if (it->second.name != s.name || it->second.encoding != s.encoding ||
          it->second.data != s.data)
        c.fail("schema " + std::to_string(s.id) +
               " differs from the earlier Schema record of that id");
      return;
    }
    out.schemas.emplace(s.id, std::move(s));
  };
  auto add_channel = [&](Channel ch, const Cursor& c) {
    if (ch.schema_id != 0 && !out.schemas.count(ch.schema_id))
      c.fail("channel " + std::to_string(ch.id) + " (" + ch.topic + ") names schema " +
             std::to_string(ch.schema_id) + ", which no earlier Schema record defines");
    const auto it = out.channels.find(ch.id);
    if (it != out.channels.end()) {
      const Channel& e = it->second;
      if (e.schema_id != ch.schema_id || e.topic != ch.topic ||
          e.message_encoding != ch.message_encoding || e.metadata != ch.metadata)
        c.fail("channel " + std::to_string(ch.id) +
               " differs from the earlier Channel record of that id");
      return;
    }
    wanted[ch.id] = !visitor.wants || visitor.wants(ch);
    out.channels.emplace(ch.id, std::move(ch));
  };
  auto on_message = [&](Cursor& c, std::uint64_t record_offset) {
    MessageView m;
    const std::uint16_t channel = c.u16("channel_id");
    m.sequence = c.u32("sequence");
    m.log_time = c.u64("log_time");
    m.publish_time = c.u64("publish_time");
    m.data = c.rest();
    m.offset = record_offset;
    const auto it = out.channels.find(channel);
    if (it == out.channels.end())
      c.fail("message on channel " + std::to_string(channel) +
             ", which no earlier Channel record defines");
    m.channel = &it->second;
    const auto sc = out.schemas.find(it->second.schema_id);
    m.schema = sc == out.schemas.end() ? nullptr : &sc->second;
    ++out.message_count;
    ++out.message_counts[channel];
    if (first_message) out.message_start_time = out.message_end_time = m.log_time;
    first_message = false;
    out.message_start_time = std::min(out.message_start_time, m.log_time);
    out.message_end_time = std::max(out.message_end_time, m.log_time);
    if (wanted[channel] && visitor.on_message) visitor.on_message(m);
    return std::make_pair(channel, m.log_time);
  };

  std::uint64_t pos = header_end_;
  const std::uint64_t end = footer_offset_;
  std::uint32_t data_crc_expected = 0;
  std::uint64_t data_end_at = 0;
  while (!data_end) {
    if (pos >= end) throw McapError(file_, pos, "no Data End record before the Footer");
    if (end - pos < kRecordPrefix)
      throw McapError(file_, pos, "truncated record prefix before the Footer");
    const std::string prefix = read_at(pos, kRecordPrefix);
    const std::uint8_t op = static_cast<std::uint8_t>(prefix[0]);
    const std::uint64_t length = get_le<std::uint64_t>(prefix.data() + 1);
    if (length > end - pos - kRecordPrefix)
      throw McapError(file_, pos,
                      op_name(op) + " record claims " + std::to_string(length) + " bytes; only " +
                          std::to_string(end - pos - kRecordPrefix) +
                          " remain before the Footer (truncated or corrupt file)");
    const std::string content = read_at(pos + kRecordPrefix, length);
    Cursor c(content, file_, pos, op_name(op) + " record");
    if (op != kMessageIndex) after_chunk = false;
    switch (op) {
      case kHeader:
        c.fail("a second Header record");
      case kFooter:
        c.fail("a Footer record before the end of the file");
      case kSchema:
        add_schema(parse_schema(c), c);
        break;
      case kChannel:
        add_channel(parse_channel(c), c);
        break;
      case kMessage:
        on_message(c, pos);
        break;
      case kChunk: {
        FoundChunk f;
        f.length = kRecordPrefix + length;
        f.start_time = c.u64("message_start_time");
        f.end_time = c.u64("message_end_time");
        f.uncompressed = c.u64("uncompressed_size");
        const std::uint32_t crc = c.u32("uncompressed_crc");
        f.compression = c.str("compression");
        f.compressed = c.u64("records length");
        const std::string_view stored = c.take(f.compressed, "records");
        if (f.uncompressed > kMaxChunkBytes)
          c.fail("uncompressed_size " + std::to_string(f.uncompressed) +
                 " exceeds this reader's limit of " + std::to_string(kMaxChunkBytes) +
                 " bytes per chunk");
        std::string inflated;
        std::string_view records = stored;
        if (!f.compression.empty()) {
          inflated = decompress(stored, f.compression, f.uncompressed, c);
          records = inflated;
        } else if (stored.size() != f.uncompressed) {
          c.fail("uncompressed_size " + std::to_string(f.uncompressed) + " disagrees with the " +
                 std::to_string(stored.size()) + " bytes of its uncompressed records");
        }
        if (crc != 0 && crc32(records.data(), records.size()) != crc)
          c.fail("chunk CRC mismatch: the record says " + hex(crc) + ", its records give " +
                 hex(crc32(records.data(), records.size())));
        chunk_messages.clear();
        bool any = false;
        std::uint64_t t0 = 0, t1 = 0;
        std::size_t p = 0;
        while (p < records.size()) {
          if (records.size() - p < kRecordPrefix)
            c.fail("a record prefix in the chunk runs past its end (at byte " + std::to_string(p) +
                   ")");
          const std::uint8_t iop = static_cast<std::uint8_t>(records[p]);
          const std::uint64_t ilen = get_le<std::uint64_t>(records.data() + p + 1);
          if (ilen > records.size() - p - kRecordPrefix)
            c.fail(op_name(iop) + " record at byte " + std::to_string(p) + " of the chunk claims " +
                   std::to_string(ilen) + " bytes, past the chunk's end");
          Cursor ic(records.substr(p + kRecordPrefix, static_cast<std::size_t>(ilen)), file_, pos,
                    "Chunk record, " + op_name(iop) + " record at byte " + std::to_string(p) +
                        " of its records");
          switch (iop) {
            case kSchema:
              add_schema(parse_schema(ic), ic);
              break;
            case kChannel:
              add_channel(parse_channel(ic), ic);
              break;
            case kMessage: {
              const auto [channel, t] = on_message(ic, pos);
              chunk_messages[p] = {channel, t};
              if (!any) t0 = t1 = t;
              any = true;
              t0 = std::min(t0, t);
              t1 = std::max(t1, t);
              break;
            }
            case kHeader:
            case kFooter:
            case kChunk:
            case kMessageIndex:
            case kChunkIndex:
            case kAttachment:
            case kAttachmentIndex:
            case kStatistics:
            case kMetadata:
            case kMetadataIndex:
            case kSummaryOffset:
            case kDataEnd:
              ic.fail("not allowed inside a chunk");
            default:
              break;  // private or future records
          }
          p += static_cast<std::size_t>(kRecordPrefix + ilen);
        }
        if (any && (f.start_time != t0 || f.end_time != t1))
          c.fail("message_start_time/end_time " + std::to_string(f.start_time) + "/" +
                 std::to_string(f.end_time) + " disagree with its messages' log times " +
                 std::to_string(t0) + "/" + std::to_string(t1));
        ++out.chunk_count;
        ++out.chunk_compressions[f.compression];
        last_chunk = &(chunks[pos] = f);
        after_chunk = true;
        break;
      }
      case kMessageIndex: {
        if (!after_chunk || last_chunk == nullptr)
          c.fail("a Message Index record that does not follow a chunk");
        const std::uint16_t channel = c.u16("channel_id");
        Cursor entries(c.str("records"), file_, pos, "Message Index record, records");
        if (!last_chunk->index_offsets.emplace(channel, pos).second)
          c.fail("a second Message Index for channel " + std::to_string(channel));
        last_chunk->index_length += kRecordPrefix + length;
        while (entries.remaining() > 0) {
          const std::uint64_t t = entries.u64("log_time"), off = entries.u64("offset");
          const auto it = chunk_messages.find(off);
          if (it == chunk_messages.end() || it->second.first != channel || it->second.second != t)
            c.fail("entry (log_time " + std::to_string(t) + ", offset " + std::to_string(off) +
                   ") is not a message of channel " + std::to_string(channel) +
                   " in the preceding chunk");
        }
        break;
      }
      case kAttachment: {
        Attachment a;
        a.log_time = c.u64("log_time");
        a.create_time = c.u64("create_time");
        a.name = c.str("name");
        a.media_type = c.str("media_type");
        a.data = c.take(c.u64("data length"), "data");
        const std::size_t crc_len = c.pos();
        const std::uint32_t crc = c.u32("crc");
        if (crc != 0 && crc32(content.data(), crc_len) != crc)
          c.fail("attachment '" + a.name + "': CRC mismatch (the record says " + hex(crc) +
                 ", its bytes give " + hex(crc32(content.data(), crc_len)) + ")");
        ++out.attachment_count;
        if (visitor.on_attachment) visitor.on_attachment(a);
        break;
      }
      case kMetadata: {
        Metadata m;
        m.name = c.str("name");
        m.metadata = c.map_ss("metadata");
        ++out.metadata_count;
        if (visitor.on_metadata) visitor.on_metadata(m);
        break;
      }
      case kDataEnd:
        data_crc_expected = c.u32("data_section_crc");
        data_end = true;
        data_end_at = pos;
        break;
      case kChunkIndex:
      case kAttachmentIndex:
      case kStatistics:
      case kMetadataIndex:
      case kSummaryOffset:
        c.fail("a summary record in the data section (before Data End)");
      default:
        break;  // private or future records are skipped
    }
    pos += kRecordPrefix + length;
  }
  if (data_crc_expected != 0) {
    std::uint32_t crc = 0;
    for (std::uint64_t p = 0; p < data_end_at;) {
      const std::uint64_t n = std::min<std::uint64_t>(8u << 20, data_end_at - p);
      const std::string block = read_at(p, n);
      crc = crc32(block.data(), block.size(), crc);
      p += n;
    }
    if (crc != data_crc_expected)
      throw McapError(file_, data_end_at,
                      "data section CRC mismatch: Data End says " + hex(data_crc_expected) +
                          ", the data gives " + hex(crc));
  }
  if (summary_start_ != 0 && summary_start_ != pos)
    throw McapError(file_, footer_offset_,
                    "Footer: summary_start " + std::to_string(summary_start_) +
                        " is not the record after Data End (" + std::to_string(pos) + ")");
  if (summary_start_ == 0 && pos != footer_offset_)
    throw McapError(
        file_, pos,
        "records between Data End and the Footer, whose summary_start says there is no summary");
  const std::optional<Summary> summary = read_summary();
  if (summary) {
    out.has_summary = true;
    auto mismatch = [&](const std::string& what) {
      throw McapError(file_, summary_start_,
                      "the summary disagrees with the data section: " + what);
    };
    for (const auto& [id, sc] : summary->schemas) {
      const auto it = out.schemas.find(id);
      if (it == out.schemas.end() || it->second.name != sc.name || it->second.data != sc.data)
        mismatch("schema " + std::to_string(id));
    }
    for (const auto& [id, ch] : summary->channels) {
      const auto it = out.channels.find(id);
      if (it == out.channels.end() || it->second.topic != ch.topic ||
          it->second.schema_id != ch.schema_id)
        mismatch("channel " + std::to_string(id) + " (" + ch.topic + ")");
    }
    if (const auto& st = summary->statistics) {
      if (st->message_count != out.message_count)
        mismatch("Statistics counts " + std::to_string(st->message_count) +
                 " messages, the file has " + std::to_string(out.message_count));
      if (st->chunk_count != out.chunk_count)
        mismatch("Statistics counts " + std::to_string(st->chunk_count) + " chunks, the file has " +
                 std::to_string(out.chunk_count));
      if (st->attachment_count != out.attachment_count || st->metadata_count != out.metadata_count)
        mismatch("Statistics' attachment or metadata count");
      if (out.message_count > 0 && (st->message_start_time != out.message_start_time ||
                                    st->message_end_time != out.message_end_time))
        mismatch("Statistics' message start/end time");
      for (const auto& [id, n] : st->channel_message_counts) {
        const auto it = out.message_counts.find(id);
        if ((it == out.message_counts.end() ? 0 : it->second) != n)
          mismatch("Statistics counts " + std::to_string(n) + " messages on channel " +
                   std::to_string(id) + ", the file has " +
                   std::to_string(it == out.message_counts.end() ? 0 : it->second));
      }
    }
    if (!summary->chunk_indexes.empty() && summary->chunk_indexes.size() != chunks.size())
      mismatch(std::to_string(summary->chunk_indexes.size()) + " Chunk Index records for " +
               std::to_string(chunks.size()) + " chunks");
    for (const ChunkIndex& i : summary->chunk_indexes) {
      const auto it = chunks.find(i.chunk_start_offset);
      if (it == chunks.end())
        mismatch("a Chunk Index points at offset " + std::to_string(i.chunk_start_offset) +
                 ", where no chunk starts");
      const FoundChunk& f = it->second;
      const std::string at =
          "the Chunk Index of the chunk at " + std::to_string(i.chunk_start_offset) + ": ";
      if (i.chunk_length != f.length) mismatch(at + "chunk_length");
      if (i.compression != f.compression || i.compressed_size != f.compressed ||
          i.uncompressed_size != f.uncompressed)
        mismatch(at + "compression or sizes");
      if (i.message_start_time != f.start_time || i.message_end_time != f.end_time)
        mismatch(at + "message times");
      if (!i.message_index_offsets.empty() &&
          (i.message_index_offsets != f.index_offsets || i.message_index_length != f.index_length))
        mismatch(at + "message index offsets or length");
    }
  }
  return out;
}

}  // namespace ugvreg::mcap
