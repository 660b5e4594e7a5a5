#include "sim/velodyne_pcap.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "ugvreg/hdl32e.hpp"

namespace sim {
namespace {

constexpr std::size_t kEthernetBytes = 14, kIpv4Bytes = 20, kUdpBytes = 8;
constexpr std::size_t kFrameBytes =
    kEthernetBytes + kIpv4Bytes + kUdpBytes + kVelodynePayloadBytes;  // 1248
constexpr std::uint8_t kSourceIp[4] = {192, 168, 1, 201};
constexpr std::uint8_t kBroadcastIp[4] = {255, 255, 255, 255};
constexpr std::uint8_t kSourceMac[6] = {0x60, 0x76, 0x88,
                                        0x00, 0x00, 0x01};  // Velodyne's OUI 60:76:88
constexpr std::uint8_t kReturnModeStrongest = 0x37, kReturnModeLast = 0x38, kReturnModeDual = 0x39,
                       kProductHdl32e = 0x21;

void put_le16(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put_le32(std::uint8_t* p, std::uint32_t v) {
  put_le16(p, v & 0xFFFFu);
  put_le16(p + 2, v >> 16);
}
void put_be16(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 8);
  p[1] = static_cast<std::uint8_t>(v);
}

// RFC 1071 ones' complement sum of big-endian 16-bit words (odd length padded with zero).
std::uint32_t ones_sum(const std::uint8_t* p, std::size_t n, std::uint32_t sum = 0) {
  for (std::size_t i = 0; i + 1 < n; i += 2)
    sum += static_cast<std::uint32_t>(p[i] << 8 | p[i + 1]);
  if (n % 2 == 1) sum += static_cast<std::uint32_t>(p[n - 1] << 8);
  return sum;
}
std::uint16_t fold(std::uint32_t sum) {
  while (sum >> 16) sum = (sum & 0xFFFFu) + (sum >> 16);
  return static_cast<std::uint16_t>(~sum & 0xFFFFu);
}

// Mission time -> (Unix seconds, microseconds), rounded to the microsecond.
void unix_time(double t_s, std::uint32_t& sec, std::uint32_t& usec) {
  const auto us =
      static_cast<std::int64_t>(std::llround(t_s * 1e6)) + kVelodynePcapEpochUnix_s * 1000000;
  sec = static_cast<std::uint32_t>(us / 1000000);
  usec = static_cast<std::uint32_t>(us % 1000000);
}

// Microseconds past the top of the hour (the epoch is on the hour), in [0, 3600e6).
std::uint32_t us_past_hour(double t_s) {
  constexpr std::int64_t kHour_us = 3600LL * 1000000LL;
  const auto us = static_cast<std::int64_t>(std::llround(t_s * 1e6));
  return static_cast<std::uint32_t>(((us % kHour_us) + kHour_us) % kHour_us);
}

// Ethernet + IPv4 + UDP headers for a 1206-byte payload already at frame[42..].
void write_headers(std::uint8_t* frame, std::uint16_t ip_id) {
  std::uint8_t* eth = frame;
  for (int i = 0; i < 6; ++i) eth[i] = 0xFF;  // broadcast
  for (int i = 0; i < 6; ++i) eth[6 + i] = kSourceMac[i];
  put_be16(eth + 12, 0x0800);  // IPv4

  std::uint8_t* ip = frame + kEthernetBytes;
  ip[0] = 0x45;  // version 4, 5 words
  ip[1] = 0;
  put_be16(ip + 2, static_cast<std::uint32_t>(kIpv4Bytes + kUdpBytes + kVelodynePayloadBytes));
  put_be16(ip + 4, ip_id);
  put_be16(ip + 6, 0x4000);  // don't fragment
  ip[8] = 64;                // TTL
  ip[9] = 17;                // UDP
  put_be16(ip + 10, 0);
  for (int i = 0; i < 4; ++i) ip[12 + i] = kSourceIp[i];
  for (int i = 0; i < 4; ++i) ip[16 + i] = kBroadcastIp[i];
  put_be16(ip + 10, fold(ones_sum(ip, kIpv4Bytes)));

  std::uint8_t* udp = ip + kIpv4Bytes;
  const std::uint32_t udp_length = kUdpBytes + kVelodynePayloadBytes;
  put_be16(udp, kVelodyneDataPort);
  put_be16(udp + 2, kVelodyneDataPort);
  put_be16(udp + 4, udp_length);
  put_be16(udp + 6, 0);
  // RFC 768 checksum over the pseudo-header (addresses, protocol, length) and the datagram.
  std::uint32_t sum = ones_sum(ip + 12, 8);
  sum += 17 + udp_length;
  const std::uint16_t checksum = fold(ones_sum(udp, udp_length, sum));
  put_be16(udp + 6, checksum == 0 ? 0xFFFF : checksum);
}

std::uint8_t encode_intensity(float intensity) {
  // Round half up (= lround for the non-negative values kept), without a libm call per point.
  const double v = static_cast<double>(intensity);
  return static_cast<std::uint8_t>(!(v > 0.0) ? 0 : v >= 254.5 ? 255 : static_cast<int>(v + 0.5));
}

}  // namespace

VelodynePcapWriter::VelodynePcapWriter(const std::filesystem::path& pcap) : path_(pcap) {
  buffer_.resize(1 << 20);
  out_.rdbuf()->pubsetbuf(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
  out_.open(pcap, std::ios::binary | std::ios::trunc);
  if (!out_) throw std::runtime_error(pcap.string() + ": cannot be created");
  std::uint8_t header[24];
  put_le32(header, 0xA1B2C3D4u);  // microsecond timestamps, written little-endian
  put_le16(header + 4, 2);
  put_le16(header + 6, 4);
  put_le32(header + 8, 0);       // thiszone: UTC
  put_le32(header + 12, 0);      // sigfigs
  put_le32(header + 16, 65535);  // snaplen
  put_le32(header + 20, 1);      // LINKTYPE_ETHERNET
  out_.write(reinterpret_cast<const char*>(header), sizeof header);
  if (!out_) throw std::runtime_error(pcap.string() + ": write failed");
  pending_.reserve(kVelodyneBlocksPerPacket);
}

VelodynePcapWriter::~VelodynePcapWriter() {
  try {
    close();
  } catch (...) {  // destructors must not throw; close() reports errors to those who call it
  }
}

void VelodynePcapWriter::write(const LidarScan& scan, double rotation_hz) {
  if (closed_) throw std::invalid_argument(path_.string() + ": write() after close()");
  if (!(rotation_hz >= 5.0 && rotation_hz <= 20.0))
    throw std::invalid_argument("rotation_hz must be in [5, 20]");
  const int num_firings = hdl32e_firings_per_revolution(rotation_hz);
  const bool dual = scan.return_mode == Hdl32eReturnMode::kDual;
  if (mode_set_ && dual != dual_)
    throw std::invalid_argument(path_.string() +
                                ": a scan of another return mode than the capture's");
  if (!mode_set_) {
    mode_set_ = true;
    dual_ = dual;
    return_mode_byte_ = dual                                          ? kReturnModeDual
                        : scan.return_mode == Hdl32eReturnMode::kLast ? kReturnModeLast
                                                                      : kReturnModeStrongest;
    pending_.reserve(static_cast<std::size_t>(firings_per_packet()));
  }

  // The full firing grid, no-returns included (the scan omits them).
  std::vector<Firing> grid(static_cast<std::size_t>(num_firings));
  for (int b = 0; b < num_firings; ++b) {
    grid[static_cast<std::size_t>(b)].t_s = scan.t_start_s + hdl32e_laser_time_s(b, 0);
    grid[static_cast<std::size_t>(b)].azimuth_centideg = hdl32e_azimuth_centideg(b, num_firings);
  }
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    const LidarPoint& p = scan.points[i];
    auto where = [i] { return "point " + std::to_string(i) + ": "; };  // only for an error
    if (p.ring >= kHdl32eNumLasers) throw std::invalid_argument(where() + "ring out of 0..31");
    const int laser = ugvreg::hdl32e::kLaserOfRing[p.ring];
    const double b_real =
        (static_cast<double>(p.time_s) - hdl32e_laser_time_s(0, laser)) / kHdl32eFiringCycle_s;
    const long b =
        std::abs(b_real) < 1e9 ? static_cast<long>(std::floor(b_real + 0.5)) : -1;  // NaN: -1
    if (!std::isfinite(b_real) || b < 0 || b >= num_firings ||
        std::abs(b_real - static_cast<double>(b)) > 0.25)
      throw std::invalid_argument(where() + "time_s is not on the firing grid of " +
                                  std::to_string(rotation_hz) + " Hz");
    Firing& f = grid[static_cast<std::size_t>(b)];
    if (p.azimuth_centideg != f.azimuth_centideg)
      throw std::invalid_argument(where() +
                                  "azimuth disagrees with its firing's (wrong rotation_hz?)");
    const double units = static_cast<double>(p.range_m) / kVelodyneDistanceUnit_m;
    if (!(units >= 0.5 && units < 65535.5))
      throw std::invalid_argument(where() + "range not encodable in 2 mm units");
    const auto l = static_cast<std::size_t>(laser);
    const auto d = static_cast<std::uint16_t>(units + 0.5);  // in [0.5, 65535.5): round half up
    if (!dual) {
      if (f.distance[l] != 0) throw std::invalid_argument(where() + "duplicate (firing, laser)");
      f.distance[l] = d;
      f.intensity[l] = encode_intensity(p.intensity);
    } else if ((p.returns & LidarPoint::kReturnLast) != 0) {
      if (f.last_distance[l] != 0)
        throw std::invalid_argument(where() + "two last returns of one (firing, laser)");
      f.last_distance[l] = d;
      f.last_intensity[l] = encode_intensity(p.intensity);
    } else {
      if (f.distance[l] != 0)
        throw std::invalid_argument(where() + "two strongest returns of one (firing, laser)");
      f.distance[l] = d;
      f.intensity[l] = encode_intensity(p.intensity);
    }
  }
  if (dual) {  // one return: both blocks carry it
    for (Firing& f : grid) {
      for (std::size_t l = 0; l < kHdl32eNumLasers; ++l) {
        if (f.distance[l] == 0) {
          f.distance[l] = f.last_distance[l];
          f.intensity[l] = f.last_intensity[l];
        } else if (f.last_distance[l] == 0) {
          f.last_distance[l] = f.distance[l];
          f.last_intensity[l] = f.intensity[l];
        }
      }
    }
  }
  // A revolution that does not follow the last one in time (frames sampled from a longer run)
  // starts a new packet, so that every packet's firings are consecutive.
  if (!pending_.empty() &&
      std::abs(grid[0].t_s - (pending_.back().t_s + kHdl32eFiringCycle_s)) > 0.5e-6) {
    pad_and_emit();
  }
  if (num_firings > 1) {
    last_azimuth_step_ = (grid[1].azimuth_centideg - grid[0].azimuth_centideg + 36000) % 36000;
  }
  for (const Firing& f : grid) push(f);
}

void VelodynePcapWriter::push(const Firing& firing) {
  pending_.push_back(firing);
  if (static_cast<int>(pending_.size()) == firings_per_packet()) emit_packet();
}

void VelodynePcapWriter::emit_packet() {
  std::array<std::uint8_t, kFrameBytes> frame{};
  std::uint8_t* payload = frame.data() + kEthernetBytes + kIpv4Bytes + kUdpBytes;
  for (int k = 0; k < kVelodyneBlocksPerPacket; ++k) {
    const Firing& f = pending_[static_cast<std::size_t>(dual_ ? k / 2 : k)];
    const bool last_block = dual_ && k % 2 == 0;
    std::uint8_t* block = payload + 100 * k;  // 2 + 2 + 32 * 3 bytes
    block[0] = 0xFF;
    block[1] = 0xEE;
    put_le16(block + 2, f.azimuth_centideg);
    for (int l = 0; l < kHdl32eNumLasers; ++l) {
      put_le16(block + 4 + 3 * l,
               (last_block ? f.last_distance : f.distance)[static_cast<std::size_t>(l)]);
      block[4 + 3 * l + 2] =
          (last_block ? f.last_intensity : f.intensity)[static_cast<std::size_t>(l)];
    }
  }
  put_le32(payload + 1200, us_past_hour(pending_.front().t_s));
  payload[1204] = return_mode_byte_;
  payload[1205] = kProductHdl32e;
  write_headers(frame.data(), ip_id_++);

  std::uint8_t record[16];
  std::uint32_t sec = 0, usec = 0;
  unix_time(pending_.back().t_s, sec, usec);
  put_le32(record, sec);
  put_le32(record + 4, usec);
  put_le32(record + 8, static_cast<std::uint32_t>(kFrameBytes));
  put_le32(record + 12, static_cast<std::uint32_t>(kFrameBytes));
  out_.write(reinterpret_cast<const char*>(record), sizeof record);
  out_.write(reinterpret_cast<const char*>(frame.data()),
             static_cast<std::streamsize>(frame.size()));
  if (!out_)
    throw std::runtime_error(path_.string() + ": write failed at packet " +
                             std::to_string(packets_));
  pending_.clear();
  ++packets_;
}

void VelodynePcapWriter::pad_and_emit() {
  // Empty firings continuing the spin, as if the sensor had kept turning.
  while (static_cast<int>(pending_.size()) < firings_per_packet()) {
    Firing pad;
    pad.t_s = pending_.back().t_s + kHdl32eFiringCycle_s;
    pad.azimuth_centideg =
        static_cast<std::uint16_t>((pending_.back().azimuth_centideg + last_azimuth_step_) % 36000);
    pending_.push_back(pad);
  }
  emit_packet();
}

void VelodynePcapWriter::close() {
  if (closed_) return;
  closed_ = true;
  if (!pending_.empty()) pad_and_emit();
  out_.close();
  if (!out_) throw std::runtime_error(path_.string() + ": close failed");
}

}  // namespace sim
