// mcap::Writer: records into chunks, chunks compressed and indexed, then the summary and footer
// (mcap.hpp says what a file holds).
#include <algorithm>

#include "mcap_records.hpp"

namespace ugvreg::mcap {

using namespace detail;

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
  chunk_ += record(kSchema, serialized(s));  // in the data section before any channel that uses it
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
  chunk_ += record(kChannel, serialized(ch));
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
  for (const Schema& s : schemas_) schemas += record(kSchema, serialized(s));
  for (const Channel& ch : channels_) channels += record(kChannel, serialized(ch));
  for (const ChunkIndex& i : chunk_indexes_) chunk_indexes += record(kChunkIndex, serialized(i));
  stats_.schema_count = static_cast<std::uint16_t>(schemas_.size());
  stats_.channel_count = static_cast<std::uint32_t>(channels_.size());
  statistics = record(kStatistics, serialized(stats_));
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

}  // namespace ugvreg::mcap
