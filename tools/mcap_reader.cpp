// mcap::Reader: opening a file (its Header, Footer and magic) and reading its summary section
// alone; the pass over every record is mcap_scan.cpp.
#include <algorithm>
#include <set>
#include <tuple>

#include "mcap_records.hpp"

namespace ugvreg::mcap {

using namespace detail;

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
        Schema sc = parse<Schema>(c);
        if (sc.id == 0) break;
        s.schemas[sc.id] = std::move(sc);
        break;
      }
      case kChannel: {
        Channel ch = parse<Channel>(c);
        s.channels[ch.id] = std::move(ch);
        break;
      }
      case kStatistics:
        if (s.statistics) c.fail("a second Statistics record");
        s.statistics = parse<Statistics>(c);
        break;
      case kChunkIndex:
        s.chunk_indexes.push_back(parse<ChunkIndex>(c));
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

}  // namespace ugvreg::mcap
