// Reader::scan, one pass over every record of a file, each checked against the file before it is
// read (mcap.hpp, "Reader"), then the summary checked against what the pass found.
#include <algorithm>
#include <map>
#include <utility>

#include "mcap_records.hpp"

namespace ugvreg::mcap {

using namespace detail;

namespace {

// A chunk found by the pass: its record length and what its Chunk Index must say.
struct FoundChunk {
  std::uint64_t length = 0, start_time = 0, end_time = 0, compressed = 0, uncompressed = 0,
                index_length = 0;
  std::string compression;
  std::map<std::uint16_t, std::uint64_t> index_offsets;
};

// What the pass has found so far, and the check of each data-section record against it.
struct Pass {
  Pass(const fs::path& f, const Visitor& v, ScanSummary& o) : file(f), visitor(v), out(o) {}

  const fs::path& file;
  const Visitor& visitor;
  ScanSummary& out;
  std::map<std::uint16_t, bool> wanted;
  std::map<std::uint64_t, FoundChunk> chunks;  // by start offset
  FoundChunk* last_chunk = nullptr;
  std::map<std::uint64_t, std::pair<std::uint16_t, std::uint64_t>>
      chunk_messages;        // offset in chunk -> (channel, time)
  bool after_chunk = false;  // Message Index records may follow
  bool first_message = true;

  void add_schema(Schema s, const Cursor& c) {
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
  }
  void add_channel(Channel ch, const Cursor& c) {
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
  }
  // Returns the message's (channel, log time).
  std::pair<std::uint16_t, std::uint64_t> on_message(Cursor& c, std::uint64_t record_offset) {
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
  }
  // A Chunk record at `pos` of `length` content bytes: decompressed, its CRC and every record in
  // it checked.
  void chunk(Cursor& c, std::uint64_t pos, std::uint64_t length) {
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
      Cursor ic(records.substr(p + kRecordPrefix, static_cast<std::size_t>(ilen)), file, pos,
                "Chunk record, " + op_name(iop) + " record at byte " + std::to_string(p) +
                    " of its records");
      switch (iop) {
        case kSchema:
          add_schema(parse<Schema>(ic), ic);
          break;
        case kChannel:
          add_channel(parse<Channel>(ic), ic);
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
  }
  // A Message Index record: each entry must be a message of its channel in the preceding chunk.
  void message_index(Cursor& c, std::uint64_t pos, std::uint64_t length) {
    if (!after_chunk || last_chunk == nullptr)
      c.fail("a Message Index record that does not follow a chunk");
    const std::uint16_t channel = c.u16("channel_id");
    Cursor entries(c.str("records"), file, pos, "Message Index record, records");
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
  }
  void attachment(Cursor& c, const std::string& content) {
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
  }
};

// The summary section against what the pass over the data section found.
void check_summary(const fs::path& file, std::uint64_t summary_start,
                   const Reader::Summary& summary, const ScanSummary& out,
                   const std::map<std::uint64_t, FoundChunk>& chunks) {
  auto mismatch = [&](const std::string& what) {
    throw McapError(file, summary_start, "the summary disagrees with the data section: " + what);
  };
  for (const auto& [id, sc] : summary.schemas) {
    const auto it = out.schemas.find(id);
    if (it == out.schemas.end() || it->second.name != sc.name || it->second.data != sc.data)
      mismatch("schema " + std::to_string(id));
  }
  for (const auto& [id, ch] : summary.channels) {
    const auto it = out.channels.find(id);
    if (it == out.channels.end() || it->second.topic != ch.topic ||
        it->second.schema_id != ch.schema_id)
      mismatch("channel " + std::to_string(id) + " (" + ch.topic + ")");
  }
  if (const auto& st = summary.statistics) {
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
  if (!summary.chunk_indexes.empty() && summary.chunk_indexes.size() != chunks.size())
    mismatch(std::to_string(summary.chunk_indexes.size()) + " Chunk Index records for " +
             std::to_string(chunks.size()) + " chunks");
  for (const ChunkIndex& i : summary.chunk_indexes) {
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

}  // namespace

ScanSummary Reader::scan(const Visitor& visitor) {
  ScanSummary out;
  out.header = header_;
  Pass pass(file_, visitor, out);
  bool data_end = false;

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
    if (op != kMessageIndex) pass.after_chunk = false;
    switch (op) {
      case kHeader:
        c.fail("a second Header record");
      case kFooter:
        c.fail("a Footer record before the end of the file");
      case kSchema:
        pass.add_schema(parse<Schema>(c), c);
        break;
      case kChannel:
        pass.add_channel(parse<Channel>(c), c);
        break;
      case kMessage:
        pass.on_message(c, pos);
        break;
      case kChunk:
        pass.chunk(c, pos, length);
        break;
      case kMessageIndex:
        pass.message_index(c, pos, length);
        break;
      case kAttachment:
        pass.attachment(c, content);
        break;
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
    check_summary(file_, summary_start_, *summary, out, pass.chunks);
  }
  return out;
}

}  // namespace ugvreg::mcap
