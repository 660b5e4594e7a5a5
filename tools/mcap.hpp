#pragma once
// MCAP (https://mcap.dev/spec, major version 0), the container of ROS 2 bags (rosbag2's default
// storage) and Foxglove's native format: a reader and a writer of our own (no C++ MCAP library is
// packaged in Debian). docs/INTEROP.md, "MCAP".
//
// Writer: Header, Schema/Channel/Message records in Chunks (uncompressed, zstd or lz4 frames),
// a Message Index per channel after each chunk, Attachments and Metadata in the data section,
// Data End with the data section's CRC32, then the summary (Schemas, Channels, Statistics, Chunk
// Indexes, Attachment Indexes, Metadata Indexes, grouped by opcode), Summary Offsets, Footer with
// the summary CRC32. Readers can seek with it (McapIndexedReader) or stream it.
//
// Reader: one pass over a whole file, every record checked against the file before anything is
// read or allocated for it: lengths, string/array/map prefixes, chunk sizes (at most
// kMaxChunkBytes uncompressed, the buffer grows only with real decompressed output), CRCs of
// chunks, attachments, the data section and the summary (a CRC of 0 means "not computed", as the
// spec says), message indexes pointing at messages of their channel and time, and the summary
// (statistics, chunk indexes) against the data it describes. Every problem throws McapError
// naming the file, the byte offset and the record. Nothing here prints.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace ugvreg::mcap {

// "FILE: offset N: problem" (or "FILE: problem" where no offset applies).
class McapError : public std::runtime_error {
 public:
  McapError(const std::filesystem::path& file, std::optional<std::uint64_t> offset,
            const std::string& problem);
};

inline constexpr std::uint64_t kMaxChunkBytes = 256ull << 20;  // a chunk's uncompressed records

enum class Compression { kNone, kZstd, kLz4 };
const char* compression_name(Compression c);                          // "", "zstd", "lz4"
std::optional<Compression> parse_compression(std::string_view name);  // also "none" for kNone

// CRC-32 (ISO-HDLC, as zlib and the MCAP spec use it); `crc` continues an earlier value.
std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0);

struct Header {
  std::string profile, library;
};
struct Schema {
  std::uint16_t id = 0;
  std::string name, encoding, data;
};
struct Channel {
  std::uint16_t id = 0, schema_id = 0;
  std::string topic, message_encoding;
  std::map<std::string, std::string> metadata;
};
struct Attachment {
  std::uint64_t log_time = 0, create_time = 0;
  std::string name, media_type, data;
};
struct Metadata {
  std::string name;
  std::map<std::string, std::string> metadata;
};
struct Statistics {
  std::uint64_t message_count = 0;
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0, attachment_count = 0, metadata_count = 0, chunk_count = 0;
  std::uint64_t message_start_time = 0, message_end_time = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
};
struct ChunkIndex {
  std::uint64_t message_start_time = 0, message_end_time = 0, chunk_start_offset = 0,
                chunk_length = 0;
  std::map<std::uint16_t, std::uint64_t> message_index_offsets;
  std::uint64_t message_index_length = 0;
  std::string compression;
  std::uint64_t compressed_size = 0, uncompressed_size = 0;
};

// A message as the reader hands it over: `data` is valid during the callback only.
struct MessageView {
  const Channel* channel = nullptr;
  const Schema* schema = nullptr;  // null for schema id 0
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0, publish_time = 0;
  std::string_view data;
  std::uint64_t offset = 0;  // of the Message record in the file, or of its Chunk record
};

struct WriterOptions {
  Compression compression = Compression::kZstd;
  std::size_t chunk_size = 4u << 20;  // a chunk is closed once its records reach this size
  std::string profile = "ros2";
  std::string library = "ugvreg";
};

// Writes one MCAP file as a stream; close() writes the data end, summary and footer. A writer
// destroyed without close() leaves an incomplete file (the caller writes to a temporary file and
// removes it). Throws McapError naming the file when it cannot be written.
class Writer {
 public:
  Writer(const std::filesystem::path& file, WriterOptions options);
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  std::uint16_t add_schema(const std::string& name, const std::string& encoding,
                           const std::string& data);
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic,
                            const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  void write_message(std::uint16_t channel_id, std::uint64_t log_time, std::uint64_t publish_time,
                     std::string_view data, std::uint32_t sequence = 0);
  void write_attachment(const Attachment& attachment);
  void write_metadata(const Metadata& metadata);
  void close();

 private:
  void emit(const std::string& bytes);  // to the file, counted in the data section CRC
  void flush_chunk();

  std::filesystem::path file_;
  WriterOptions options_;
  std::ofstream out_;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;
  bool closed_ = false;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  Statistics stats_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::string attachment_indexes_, metadata_indexes_;  // serialized summary records
  // The open chunk.
  std::string chunk_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  bool chunk_has_messages_ = false;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>>
      chunk_index_;  // channel -> (time, offset)
};

// What one pass over a file found.
struct ScanSummary {
  Header header;
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  std::map<std::uint16_t, std::uint64_t> message_counts;  // per channel
  std::uint64_t message_count = 0, message_start_time = 0, message_end_time = 0;
  std::uint64_t chunk_count = 0, attachment_count = 0, metadata_count = 0;
  std::map<std::string, std::uint64_t> chunk_compressions;  // compression -> chunks
  bool has_summary = false;  // the file has a summary section (checked against the data)
};

struct Visitor {
  // Which channels' messages to hand over (all when unset); skipped ones are still checked.
  std::function<bool(const Channel&)> wants;
  std::function<void(const MessageView&)> on_message;
  std::function<void(const Attachment&)> on_attachment;
  std::function<void(const Metadata&)> on_metadata;
};

class Reader {
 public:
  // Opens the file and checks the leading magic and Header, the Footer and the trailing magic.
  explicit Reader(const std::filesystem::path& file);

  const std::filesystem::path& file() const { return file_; }
  std::uint64_t size() const { return size_; }
  const Header& header() const { return header_; }

  // The summary section alone, as an indexed reader uses it (summary CRC and record kinds
  // checked); nullopt if the file has none. Fast: reads only the end of the file.
  struct Summary {
    std::map<std::uint16_t, Schema> schemas;
    std::map<std::uint16_t, Channel> channels;
    std::optional<Statistics> statistics;
    std::vector<ChunkIndex> chunk_indexes;
    std::uint64_t attachment_index_count = 0, metadata_index_count = 0;
  };
  std::optional<Summary> read_summary();

  // One pass over every record (see the top of this file); messages, attachments and metadata
  // go to `visitor` in file order. Throws McapError at the first problem.
  ScanSummary scan(const Visitor& visitor = {});

 private:
  std::string read_at(std::uint64_t offset, std::uint64_t length);

  std::filesystem::path file_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
  Header header_;
  std::uint64_t header_end_ = 0;
  std::uint64_t summary_start_ = 0, summary_offset_start_ = 0, footer_offset_ = 0;
  std::uint32_t summary_crc_ = 0;
};

}  // namespace ugvreg::mcap
