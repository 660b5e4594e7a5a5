#include "ros_cdr.hpp"

#include <cstdio>
#include <cstring>

namespace ugvreg::ros {

CdrWriter::CdrWriter() { buf_.assign("\x00\x01\x00\x00", 4); }

void CdrWriter::align(std::size_t n) {
  while ((buf_.size() - 4) % n != 0) buf_.push_back('\0');
}
void CdrWriter::string(std::string_view s) {
  u32(static_cast<std::uint32_t>(s.size() + 1));
  buf_.append(s);
  buf_.push_back('\0');
}
void CdrWriter::bytes(std::string_view data) {
  u32(static_cast<std::uint32_t>(data.size()));
  buf_.append(data);
}
void CdrWriter::f64_array(const double* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) f64(v[i]);
}
void CdrWriter::f64_sequence(const std::vector<double>& v) {
  u32(static_cast<std::uint32_t>(v.size()));
  f64_array(v.data(), v.size());
}

CdrReader::CdrReader(std::string_view message) : data_(message) {
  if (message.size() < 4)
    throw CdrError("shorter than the 4-byte CDR encapsulation header (" +
                   std::to_string(message.size()) + " bytes)");
  const unsigned id = static_cast<unsigned>(static_cast<unsigned char>(message[0])) << 8 |
                      static_cast<unsigned char>(message[1]);
  if (id == 0x0001)
    little_ = true;
  else if (id == 0x0000)
    little_ = false;
  else {
    char buf[96];
    std::snprintf(
        buf, sizeof buf,
        "CDR encapsulation 0x%04X is not plain XCDR1 (0x0001 little-endian or 0x0000 big-endian)",
        id);
    throw CdrError(buf);
  }
}

void CdrReader::fail(const char* field, const std::string& problem) const {
  throw CdrError(std::string("field '") + field + "' at byte " + std::to_string(pos_) + ": " +
                 problem);
}
void CdrReader::align(std::size_t n, const char* field) {
  const std::size_t pad = (n - (pos_ - 4) % n) % n;
  if (pad > remaining())
    fail(field, "the message ends (" + std::to_string(data_.size()) + " bytes)");
  pos_ += pad;
}
std::string_view CdrReader::take(std::size_t n, const char* field) {
  if (n > remaining())
    fail(field, "needs " + std::to_string(n) + " bytes, the message has " +
                    std::to_string(remaining()) + " left");
  const std::string_view v = data_.substr(pos_, n);
  pos_ += n;
  return v;
}
std::uint8_t CdrReader::u8(const char* field) {
  return static_cast<std::uint8_t>(take(1, field)[0]);
}
bool CdrReader::boolean(const char* field) {
  const std::uint8_t v = u8(field);
  if (v > 1) fail(field, "a bool of value " + std::to_string(v));
  return v == 1;
}
std::string CdrReader::string(const char* field) {
  const std::uint32_t n = u32(field);
  if (n == 0) return {};  // some writers send an empty string without its NUL
  const std::string_view s = take(n, field);
  if (s.back() != '\0') fail(field, "a string without its terminating NUL");
  return std::string(s.substr(0, s.size() - 1));
}
std::string_view CdrReader::bytes(const char* field) { return take(u32(field), field); }
void CdrReader::f64_array(double* v, std::size_t n, const char* field) {
  for (std::size_t i = 0; i < n; ++i) v[i] = f64(field);
}
std::vector<double> CdrReader::f64_sequence(const char* field) {
  const std::uint32_t n = sequence_length(field, 8);
  std::vector<double> v(n);
  f64_array(v.data(), n, field);
  return v;
}
std::uint32_t CdrReader::sequence_length(const char* field, std::size_t min_bytes) {
  const std::uint32_t n = u32(field);
  if (min_bytes > 0 && n > remaining() / min_bytes)
    fail(field, "a sequence of " + std::to_string(n) + " elements in " +
                    std::to_string(remaining()) + " bytes");
  return n;
}

}  // namespace ugvreg::ros
