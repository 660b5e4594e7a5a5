#include "localizer/velodyne_pcap.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <string>

namespace localizer {
namespace fs = std::filesystem;

namespace {

// HDL-32E packet constants (HDL-32E user manual, "Data packet format").
constexpr int kLasers = 32;
constexpr int kBlocks = 12;
constexpr std::size_t kBlockBytes = 4 + 3 * kLasers;  // flag, azimuth, 32 x (distance, intensity)
constexpr std::size_t kPayloadBytes = kBlocks * kBlockBytes + 6;  // + timestamp + 2 factory bytes
constexpr double kDistanceUnit_m = 0.002;
constexpr double kFiringCycle_s = 46.080e-6;
constexpr double kLaserSlot_s = 1.152e-6;
constexpr double kPi = 3.14159265358979323846;

// Vertical corrections in laser id order, degrees: the HDL-32E manual's table, equal to the ROS
// driver's 32db.yaml (and to the simulator's sim::hdl32e_elevations_deg(), which we may not use).
constexpr std::array<float, kLasers> kElevationsDeg{
    -30.67f, -9.33f, -29.33f, -8.00f, -28.00f, -6.67f, -26.67f, -5.33f,
    -25.33f, -4.00f, -24.00f, -2.67f, -22.67f, -1.33f, -21.33f, 0.00f,
    -20.00f, 1.33f,  -18.67f, 2.67f,  -17.33f, 4.00f,  -16.00f, 5.33f,
    -14.67f, 6.67f,  -13.33f, 8.00f,  -12.00f, 9.33f,  -10.67f, 10.67f};

struct Beam {
  float cos_el, sin_el;
  std::uint16_t ring;
};

std::array<Beam, kLasers> make_beams() {
  std::array<Beam, kLasers> beams{};
  for (int l = 0; l < kLasers; ++l) {
    const double el = static_cast<double>(kElevationsDeg[static_cast<std::size_t>(l)]) * kPi / 180.0;
    const auto ring = std::count_if(kElevationsDeg.begin(), kElevationsDeg.end(),
                                    [&](float e) { return e < kElevationsDeg[static_cast<std::size_t>(l)]; });
    beams[static_cast<std::size_t>(l)] = {static_cast<float>(std::cos(el)), static_cast<float>(std::sin(el)),
                                          static_cast<std::uint16_t>(ring)};
  }
  return beams;
}

// The pcap file's byte order and timestamp unit, from its magic number.
struct PcapFormat {
  bool swapped = false;
  double fraction_unit_s = 1e-6;  // 1e-9 for nanosecond captures
};

std::uint32_t read_u32(const unsigned char* p, bool swapped) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return swapped ? __builtin_bswap32(v) : v;
}
std::uint16_t le16(const unsigned char* p) { return static_cast<std::uint16_t>(p[0] | p[1] << 8); }
std::uint16_t be16(const unsigned char* p) { return static_cast<std::uint16_t>(p[0] << 8 | p[1]); }

PcapFormat read_global_header(std::istream& in, const fs::path& file) {
  unsigned char h[24];
  in.read(reinterpret_cast<char*>(h), sizeof h);
  if (in.gcount() != 24) throw DatasetError(file, "truncated pcap global header (" + std::to_string(in.gcount()) + " of 24 bytes)");
  std::uint32_t magic;
  std::memcpy(&magic, h, 4);
  PcapFormat f;
  switch (magic) {
    case 0xA1B2C3D4u: break;
    case 0xD4C3B2A1u: f.swapped = true; break;
    case 0xA1B23C4Du: f.fraction_unit_s = 1e-9; break;
    case 0x4D3CB2A1u: f.swapped = true; f.fraction_unit_s = 1e-9; break;
    case 0x0A0D0D0Au: throw DatasetError(file, "byte offset 0: pcapng is not supported (convert: editcap -F pcap in out)");
    default: {
      char hex[16];
      std::snprintf(hex, sizeof hex, "0x%08x", magic);
      throw DatasetError(file, std::string("byte offset 0: bad pcap magic ") + hex);
    }
  }
  const std::uint32_t linktype = read_u32(h + 20, f.swapped) & 0x0FFFFFFFu;
  if (linktype != 1) throw DatasetError(file, "byte offset 20: link type " + std::to_string(linktype) + " is not Ethernet (1)");
  return f;
}

// The UDP payload of a packet to `port`, or nullptr (size 0) for any other packet.
const unsigned char* data_payload(const std::vector<unsigned char>& frame, std::uint32_t original_length,
                                  std::uint16_t port, std::size_t& size, const std::string& where,
                                  const fs::path& file) {
  size = 0;
  std::size_t eth = 14;
  if (frame.size() < eth) return nullptr;
  std::uint16_t ethertype = be16(&frame[12]);
  if (ethertype == 0x8100 && frame.size() >= 18) {  // 802.1Q VLAN tag
    ethertype = be16(&frame[16]);
    eth = 18;
  }
  if (ethertype != 0x0800 || frame.size() < eth + 20) return nullptr;
  const unsigned char* ip = &frame[eth];
  const std::size_t ihl = static_cast<std::size_t>(ip[0] & 0x0F) * 4;
  if ((ip[0] >> 4) != 4 || ihl < 20 || ip[9] != 17) return nullptr;
  if ((be16(ip + 6) & 0x3FFF) != 0) return nullptr;  // a fragment: never a whole data packet
  if (frame.size() < eth + ihl + 8) return nullptr;
  const unsigned char* udp = ip + ihl;
  if (be16(udp + 2) != port) return nullptr;
  const std::size_t udp_payload = be16(udp + 4) >= 8 ? be16(udp + 4) - 8u : 0u;
  const std::size_t captured = frame.size() - eth - ihl - 8;
  if (captured < udp_payload || original_length > frame.size())
    throw DatasetError(file, where + ": data packet truncated in the capture (" + std::to_string(captured) +
                                 " of " + std::to_string(udp_payload) + " payload bytes; snaplen too small?)");
  if (udp_payload != kPayloadBytes)
    throw DatasetError(file, where + ": data payload is " + std::to_string(udp_payload) + " bytes, not 1206 (not an HDL-32E?)");
  size = udp_payload;
  return udp + 8;
}

// Appends the returns of one data packet recorded at `t_record_s` to the revolutions.
class RevolutionAssembler {
 public:
  RevolutionAssembler(const VelodynePcapOptions& options, std::vector<VelodyneRevolution>& out)
      : options_(options), out_(out), beams_(make_beams()) {}

  void add_packet(const unsigned char* payload, double t_record_s, const std::string& where, const fs::path& file) {
    for (int k = 0; k < kBlocks; ++k) {
      const unsigned char* block = payload + kBlockBytes * static_cast<std::size_t>(k);
      if (block[0] != 0xFF || block[1] != 0xEE) {
        char flag[16];
        std::snprintf(flag, sizeof flag, "%02X %02X", block[0], block[1]);
        throw DatasetError(file, where + ", block " + std::to_string(k) + ": bad block flag " + flag + " (expected FF EE)");
      }
      const std::uint16_t azimuth = le16(block + 2);
      if (azimuth >= 36000) throw DatasetError(file, where + ", block " + std::to_string(k) + ": azimuth " + std::to_string(azimuth) + " >= 36000");
      add_block(block, azimuth, t_record_s - kFiringCycle_s * (kBlocks - 1 - k));
    }
  }

  void finish() {
    if (!current_.cloud.points.empty()) out_.push_back(std::move(current_));
    current_ = {};
  }

 private:
  void add_block(const unsigned char* block, std::uint16_t azimuth, double t_firing_s) {
    if (previous_azimuth_ >= 0 && azimuth < previous_azimuth_) finish();  // wrap-around: a new revolution
    previous_azimuth_ = azimuth;
    if (current_.num_firings++ == 0) current_.t_start_s = t_firing_s;
    const double a = azimuth * (kPi / 18000.0);
    const float cos_a = static_cast<float>(std::cos(a)), sin_a = static_cast<float>(std::sin(a));
    for (int l = 0; l < kLasers; ++l) {
      const unsigned char* m = block + 4 + 3 * l;
      const std::uint16_t d = le16(m);
      if (d == 0) continue;  // no return
      const float r = static_cast<float>(d * kDistanceUnit_m);
      if (r < options_.min_range_m) continue;
      const Beam& beam = beams_[static_cast<std::size_t>(l)];
      current_.cloud.points.emplace_back(r * beam.cos_el * cos_a, -r * beam.cos_el * sin_a, r * beam.sin_el);
      current_.cloud.intensity.push_back(static_cast<float>(m[2]));
      current_.cloud.ring.push_back(beam.ring);
      current_.time_s.push_back(static_cast<float>(t_firing_s - current_.t_start_s + kLaserSlot_s * (l / 2)));
      current_.azimuth_centideg.push_back(azimuth);
      current_.range_m.push_back(r);
    }
  }

  const VelodynePcapOptions& options_;
  std::vector<VelodyneRevolution>& out_;
  std::array<Beam, kLasers> beams_;
  VelodyneRevolution current_;
  int previous_azimuth_ = -1;
};

}  // namespace

const std::array<float, 32>& hdl32e_elevations_deg() { return kElevationsDeg; }

std::vector<VelodyneRevolution> read_velodyne_pcap(const fs::path& pcap, const VelodynePcapOptions& options) {
  if (!fs::exists(pcap)) throw DatasetError(pcap, "file not found");
  std::ifstream in(pcap, std::ios::binary);
  if (!in) throw DatasetError(pcap, "cannot be opened");
  const PcapFormat format = read_global_header(in, pcap);

  std::vector<VelodyneRevolution> revolutions;
  RevolutionAssembler assembler(options, revolutions);
  std::vector<unsigned char> frame;
  std::uint64_t offset = 24;
  for (std::size_t packet = 0;; ++packet) {
    unsigned char record[16];
    in.read(reinterpret_cast<char*>(record), sizeof record);
    if (in.gcount() == 0) break;
    const std::string where = "packet " + std::to_string(packet) + " (byte offset " + std::to_string(offset) + ")";
    if (in.gcount() != 16) throw DatasetError(pcap, where + ": truncated record header");
    const std::uint32_t sec = read_u32(record, format.swapped), frac = read_u32(record + 4, format.swapped);
    const std::uint32_t incl = read_u32(record + 8, format.swapped), orig = read_u32(record + 12, format.swapped);
    if (incl > 262144) throw DatasetError(pcap, where + ": record length " + std::to_string(incl) + " is implausible");
    frame.resize(incl);
    in.read(reinterpret_cast<char*>(frame.data()), static_cast<std::streamsize>(incl));
    if (static_cast<std::uint32_t>(in.gcount()) != incl)
      throw DatasetError(pcap, where + ": truncated packet (" + std::to_string(in.gcount()) + " of " + std::to_string(incl) + " bytes)");
    offset += 16 + incl;
    std::size_t size = 0;
    const unsigned char* payload = data_payload(frame, orig, options.data_port, size, where, pcap);
    if (payload == nullptr) continue;
    assembler.add_packet(payload, static_cast<double>(sec) + frac * format.fraction_unit_s, where, pcap);
  }
  assembler.finish();
  return revolutions;
}

void write_revolution_pcd(const fs::path& pcd, const VelodyneRevolution& revolution) {
  const std::size_t n = revolution.cloud.points.size();
  if (revolution.cloud.intensity.size() != n || revolution.cloud.ring.size() != n || revolution.time_s.size() != n)
    throw DatasetError(pcd, "revolution's per-point arrays differ in size");
  std::ofstream out(pcd, std::ios::binary | std::ios::trunc);
  if (!out) throw DatasetError(pcd, "cannot be written");
  out << "# .PCD v0.7 - one HDL-32E revolution (ugvreg read_velodyne_pcap)\n"
      << "VERSION 0.7\nFIELDS x y z intensity ring time\nSIZE 4 4 4 4 2 4\nTYPE F F F F U F\nCOUNT 1 1 1 1 1 1\n"
      << "WIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
  std::vector<char> buffer(n * 22);
  for (std::size_t i = 0; i < n; ++i) {
    char* p = buffer.data() + 22 * i;
    const Eigen::Vector3f& q = revolution.cloud.points[i];
    std::memcpy(p, q.data(), 12);
    std::memcpy(p + 12, &revolution.cloud.intensity[i], 4);
    std::memcpy(p + 16, &revolution.cloud.ring[i], 2);
    std::memcpy(p + 18, &revolution.time_s[i], 4);
  }
  out.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  if (!out) throw DatasetError(pcd, "write failed");
}

}  // namespace localizer
