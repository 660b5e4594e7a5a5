#pragma once
// HDL-32E raw data packets in a libpcap capture, as the real sensor puts them on the wire, so
// tools that consume Velodyne logs (ROS velodyne_driver's pcap input, VeloView, Wireshark) read
// the simulator's scans. Layout and conventions: docs/INTEROP.md.
//
// Per packet: Ethernet / IPv4 / UDP 192.168.1.201:2368 -> 255.255.255.255:2368 (the sensor's
// factory defaults), payload 1206 bytes = 12 blocks x (FF EE, azimuth uint16 in 0.01 deg,
// 32 x (distance uint16 in 2 mm, intensity uint8)), uint32 timestamp in us past the hour,
// return mode (0x37 strongest, 0x38 last, 0x39 dual: LidarScan::return_mode), product id 0x21
// (HDL-32E). All integers little-endian. One block = one firing, channels in laser id (firing)
// order; 0 distance = no return. Dual: two blocks per firing, both with the firing's azimuth, the
// even one the last return, the odd one the strongest (the second strongest where the strongest is
// the last; the last again where there is one return), so 6 firings per packet (3616.9 packets/s).
//
// Clock: mission time t (LidarScan::t_start_s + firing offsets) is written as the Unix time
// kVelodynePcapEpochUnix_s + t. The pcap record time is the packet's last firing time; the
// payload timestamp is the packet's first firing time, in us past the top of the hour.

#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <vector>

#include "sim/hdl32e.hpp"

namespace sim {

inline constexpr int kVelodyneBlocksPerPacket = 12;
inline constexpr std::size_t kVelodynePayloadBytes = 1206;
inline constexpr std::uint16_t kVelodyneDataPort = 2368;
inline constexpr double kVelodyneDistanceUnit_m = 0.002;
inline constexpr std::int64_t kVelodynePcapEpochUnix_s = 1767225600;  // 2026-01-01T00:00:00Z

// Writes revolutions as a continuous packet stream: firings are grouped 12 per packet across
// revolution boundaries (2170 firings at 10 Hz is not a multiple of 12), so the capture has
// 1808.45 packets/s at any rotation rate (552.96 us per packet). A revolution that does not
// start one firing after the previous one (e.g. one revolution per localisation frame) closes
// the pending packet first (padded with empty firings), so every packet holds 12 consecutive
// firings. Not thread-safe.
class VelodynePcapWriter {
 public:
  // Creates (truncates) the file and writes the pcap global header (magic 0xa1b2c3d4, v2.4,
  // snaplen 65535, linktype 1 = Ethernet). Throws std::runtime_error if it cannot be written.
  explicit VelodynePcapWriter(const std::filesystem::path& pcap);
  ~VelodynePcapWriter();  // close(), swallowing errors; call close() to see them
  VelodynePcapWriter(const VelodynePcapWriter&) = delete;
  VelodynePcapWriter& operator=(const VelodynePcapWriter&) = delete;

  // Appends one revolution simulated at `rotation_hz` (the firing grid: hdl32e.hpp). Each
  // point's firing is recovered from time_s and its laser from ring; its azimuth must match the
  // firing's. Throws std::invalid_argument for a point off the grid, a duplicate (firing, laser),
  // a range not encodable in 16 bits of 2 mm (>= 131.07 m), or after close();
  // std::runtime_error on a write failure.
  void write(const LidarScan& scan, double rotation_hz);

  // Emits the last, partial packet (padded with empty firings that continue the azimuth and
  // time steps) and closes the file. Idempotent.
  void close();

  std::size_t packets_written() const { return packets_; }
  // Firings per packet: 12, or 6 in dual-return mode.
  int firings_per_packet() const {
    return dual_ ? kVelodyneBlocksPerPacket / 2 : kVelodyneBlocksPerPacket;
  }

 private:
  struct Firing {
    double t_s = 0.0;  // mission time of the firing (laser 0)
    std::uint16_t azimuth_centideg = 0;
    std::array<std::uint16_t, kHdl32eNumLasers> distance{};  // 2 mm units, 0 = no return
    std::array<std::uint8_t, kHdl32eNumLasers> intensity{};
    // Dual-return mode: the last return (`distance`, `intensity` hold the strongest block's).
    std::array<std::uint16_t, kHdl32eNumLasers> last_distance{};
    std::array<std::uint8_t, kHdl32eNumLasers> last_intensity{};
  };
  void push(const Firing& firing);
  void emit_packet();
  void pad_and_emit();  // completes the pending packet with empty firings

  std::filesystem::path path_;
  std::vector<char> buffer_;  // the stream's buffer: 1 MiB, few write calls for a long capture
  std::ofstream out_;
  std::vector<Firing> pending_;  // < 12 firings waiting for their packet
  std::size_t packets_ = 0;
  std::uint16_t ip_id_ = 0;
  int last_azimuth_step_ = 0;  // centideg, to pad the final packet
  bool closed_ = false;
  bool mode_set_ = false, dual_ = false;
  std::uint8_t return_mode_byte_ = 0x37;
};

}  // namespace sim
