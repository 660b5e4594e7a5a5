#pragma once
// CDR (XCDR1), the encoding of ROS 2 messages in a bag, as rosbag2 records them: a 4-byte
// encapsulation header, 00 01 for little-endian, 00 00 for big-endian, then every primitive
// aligned to its size counted from the end of that header. CdrWriter writes little-endian;
// CdrReader reads either and checks every length against the message before it allocates,
// throwing CdrError naming the field and the byte. The messages themselves: ros_msgs.hpp.

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ugvreg::ros {

class CdrError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class CdrWriter {
 public:
  CdrWriter();  // writes the CDR_LE encapsulation header
  void u8(std::uint8_t v) { buf_.push_back(static_cast<char>(v)); }
  void i8(std::int8_t v) { u8(static_cast<std::uint8_t>(v)); }
  void boolean(bool v) { u8(v ? 1 : 0); }
  void u16(std::uint16_t v) { put(v); }
  void u32(std::uint32_t v) { put(v); }
  void i32(std::int32_t v) { put(v); }
  void u64(std::uint64_t v) { put(v); }
  void f32(float v) { put(v); }
  void f64(double v) { put(v); }
  void string(std::string_view s);                  // uint32 length with the NUL, bytes, NUL
  void bytes(std::string_view data);                // uint8[]: uint32 count, bytes
  void f64_array(const double* v, std::size_t n);   // fixed array: no count
  void f64_sequence(const std::vector<double>& v);  // float64[]: uint32 count, values
  void sequence_length(std::size_t n) { u32(static_cast<std::uint32_t>(n)); }
  std::string take() { return std::move(buf_); }

 private:
  void align(std::size_t n);
  template <class T>
  void put(T v);
  std::string buf_;
};

class CdrReader {
 public:
  explicit CdrReader(std::string_view message);  // checks the encapsulation header
  std::uint8_t u8(const char* field);
  std::int8_t i8(const char* field) { return static_cast<std::int8_t>(u8(field)); }
  bool boolean(const char* field);
  std::uint16_t u16(const char* field) { return get<std::uint16_t>(field); }
  std::uint32_t u32(const char* field) { return get<std::uint32_t>(field); }
  std::int32_t i32(const char* field) { return get<std::int32_t>(field); }
  std::uint64_t u64(const char* field) { return get<std::uint64_t>(field); }
  float f32(const char* field) { return get<float>(field); }
  double f64(const char* field) { return get<double>(field); }
  std::string string(const char* field);
  std::string_view bytes(const char* field);  // uint8[]; a view into the message
  void f64_array(double* v, std::size_t n, const char* field);
  std::vector<double> f64_sequence(const char* field);
  // A sequence's element count, checked against the bytes left (each element >= min_bytes).
  std::uint32_t sequence_length(const char* field, std::size_t min_bytes);
  bool little_endian() const { return little_; }
  std::size_t remaining() const { return data_.size() - pos_; }

 private:
  void align(std::size_t n, const char* field);
  std::string_view take(std::size_t n, const char* field);
  template <class T>
  T get(const char* field);
  [[noreturn]] void fail(const char* field, const std::string& problem) const;
  std::string_view data_;
  std::size_t pos_ = 4;
  bool little_ = true;
};

namespace cdr_detail {

template <class T>
T byteswap(T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  std::memcpy(&v, b, sizeof(T));
  return v;
}

}  // namespace cdr_detail

template <class T>
void CdrWriter::put(T v) {
  align(sizeof(T));
  char b[sizeof(T)];
  std::memcpy(b, &v,
              sizeof(T));  // this project builds for little-endian machines only (x86-64, arm64)
  buf_.append(b, sizeof(T));
}
template <class T>
T CdrReader::get(const char* field) {
  align(sizeof(T), field);
  T v;
  std::memcpy(&v, take(sizeof(T), field).data(), sizeof(T));
  return little_ ? v : cdr_detail::byteswap(v);
}

}  // namespace ugvreg::ros
