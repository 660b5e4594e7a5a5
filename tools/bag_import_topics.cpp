#include <cstdio>

#include "bag_import.hpp"

namespace ugvreg::bags {

std::string where(const fs::path& bag, const mcap::MessageView& m) {
  return bag.string() + ": offset " + std::to_string(m.offset) + ": " + m.channel->topic +
         " message at log time " + std::to_string(m.log_time) + " ns";
}

void require_type(const fs::path& bag, const mcap::Channel& ch, const mcap::Schema* schema,
                  const std::set<std::string>& types) {
  if (ch.message_encoding != "cdr")
    throw std::runtime_error(bag.string() + ": topic " + ch.topic + ": message encoding '" +
                             ch.message_encoding +
                             "' is not cdr (ROS 2); this importer reads CDR only");
  const std::string type = schema ? schema->name : "";
  if (!types.count(type)) {
    std::string names;
    for (const auto& t : types) names += (names.empty() ? "" : " or ") + t;
    throw std::runtime_error(bag.string() + ": topic " + ch.topic + " is of type '" + type +
                             "', not " + names);
  }
}

int list_bag(mcap::Reader& reader) {
  std::map<std::uint16_t, mcap::Channel> channels;
  std::map<std::uint16_t, mcap::Schema> schemas;
  std::map<std::uint16_t, std::uint64_t> counts;
  std::uint64_t messages = 0, start = 0, end = 0, chunks = 0;
  std::string compression;
  std::optional<mcap::Reader::Summary> s = reader.read_summary();
  if (s && s->statistics &&
      (!s->statistics->channel_message_counts.empty() || s->statistics->message_count == 0)) {
    channels = s->channels;
    schemas = s->schemas;
    counts = s->statistics->channel_message_counts;
    messages = s->statistics->message_count;
    start = s->statistics->message_start_time;
    end = s->statistics->message_end_time;
    chunks = s->statistics->chunk_count;
    std::set<std::string> kinds;
    for (const auto& i : s->chunk_indexes)
      kinds.insert(i.compression.empty() ? "uncompressed" : i.compression);
    for (const auto& k : kinds) compression += (compression.empty() ? "" : "+") + k;
  } else {
    const mcap::ScanSummary scan = reader.scan();
    channels = scan.channels;
    schemas = scan.schemas;
    counts = scan.message_counts;
    messages = scan.message_count;
    start = scan.message_start_time;
    end = scan.message_end_time;
    chunks = scan.chunk_count;
    for (const auto& [k, n] : scan.chunk_compressions)
      compression += (compression.empty() ? "" : "+") + (k.empty() ? "uncompressed" : k);
  }
  std::printf("%s: profile '%s', library '%s'; %llu messages in %llu chunks%s%s%s, %.3f s\n",
              reader.file().c_str(), reader.header().profile.c_str(),
              reader.header().library.c_str(), static_cast<unsigned long long>(messages),
              static_cast<unsigned long long>(chunks), compression.empty() ? "" : " (",
              compression.c_str(), compression.empty() ? "" : ")",
              messages ? static_cast<double>(end - start) * 1e-9 : 0.0);
  std::printf("%-36s %-44s %s\n", "topic", "type", "messages");
  for (const auto& [id, ch] : channels) {
    const auto sc = schemas.find(ch.schema_id);
    const auto n = counts.find(id);
    std::printf(
        "%-36s %-44s %llu\n", ch.topic.c_str(),
        sc == schemas.end() ? ("(" + ch.message_encoding + ")").c_str() : sc->second.name.c_str(),
        static_cast<unsigned long long>(n == counts.end() ? 0 : n->second));
  }
  return 0;
}

}  // namespace ugvreg::bags
