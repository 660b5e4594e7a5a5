// Velodyne HDL-32E captures into revolutions: the pcap and pcapng containers, the Ethernet/IPv4/UDP
// frames, the data packets and their firings, and a revolution written as PCD. Over 500 lines
// because the two containers' readers, with their error messages, and the decoding they feed are
// one reader of one kind of file.
#include "localizer/velodyne_pcap.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <new>
#include <stdexcept>
#include <string>
#include <system_error>

#include "ugvreg/constants.hpp"
#include "ugvreg/hdl32e.hpp"

namespace localizer {
namespace fs = std::filesystem;

namespace {

// HDL-32E packet constants (HDL-32E user manual, "Data packet format"). The beam table and the
// firing timing are the sensor's (ugvreg/hdl32e.hpp); the packet layout is this reader's own.
using ugvreg::hdl32e::kElevationsDeg;
using ugvreg::hdl32e::kFiringCycle_s;
using ugvreg::hdl32e::kLaserSlot_s;
constexpr int kLasers = ugvreg::hdl32e::kNumLasers;
constexpr int kBlocks = 12;
constexpr std::size_t kBlockBytes = 4 + 3 * kLasers;  // flag, azimuth, 32 x (distance, intensity)
constexpr std::size_t kPayloadBytes = kBlocks * kBlockBytes + 6;  // + timestamp + 2 factory bytes
constexpr double kDistanceUnit_m = 0.002;
constexpr std::uint8_t kReturnModeLast = 0x38, kReturnModeDual = 0x39;  // the payload's byte 1204

struct Beam {
  float cos_el, sin_el;
  std::uint16_t ring;
};

std::array<Beam, kLasers> make_beams() {
  std::array<Beam, kLasers> beams{};
  for (std::size_t l = 0; l < beams.size(); ++l) {
    const double el = ugvreg::deg_to_rad(static_cast<double>(kElevationsDeg[l]));
    beams[l] = {static_cast<float>(std::cos(el)), static_cast<float>(std::sin(el)),
                ugvreg::hdl32e::kRingOfLaser[l]};
  }
  return beams;
}

std::uint32_t read_u32(const unsigned char* p, bool swapped) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return swapped ? __builtin_bswap32(v) : v;
}
std::uint16_t read_u16(const unsigned char* p, bool swapped) {
  std::uint16_t v;
  std::memcpy(&v, p, 2);
  return swapped ? __builtin_bswap16(v) : v;
}
std::uint16_t le16(const unsigned char* p) { return static_cast<std::uint16_t>(p[0] | p[1] << 8); }
std::uint16_t be16(const unsigned char* p) { return static_cast<std::uint16_t>(p[0] << 8 | p[1]); }

constexpr std::uint32_t kPcapngSectionHeader = 0x0A0D0D0Au;
constexpr std::uint32_t kPcapngByteOrderMagic = 0x1A2B3C4Du;
constexpr std::uint32_t kMaxRecordBytes = 262144;  // libpcap's largest snapshot length
constexpr std::uint32_t kMaxPcapngBlockBytes =
    1u << 24;  // a packet block of the largest record plus generous options

std::string hex32(std::uint32_t v) {
  char hex[16];
  std::snprintf(hex, sizeof hex, "0x%08x", v);
  return hex;
}

// One captured frame, however the file stored it.
struct CapturedPacket {
  std::vector<unsigned char> frame;
  std::uint32_t original_length = 0;
  std::uint32_t link_type = 1;
  double t_s = 0.0;   // capture clock, s since the Unix epoch
  std::string where;  // "packet N (byte offset X)"
};

// Capture time from an integer count of 1/units_per_s seconds, computed the same way for pcap
// and pcapng so that the same packets give bit-identical times.
double capture_time_s(std::uint64_t seconds, std::uint64_t fraction, std::uint64_t units_per_s) {
  return static_cast<double>(seconds) +
         static_cast<double>(fraction) * (1.0 / static_cast<double>(units_per_s));
}

std::vector<unsigned char> read_block(std::istream& in, std::size_t n) {
  std::vector<unsigned char> b(n);
  in.read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(n));
  b.resize(static_cast<std::size_t>(in.gcount()));
  return b;
}

// Classic libpcap files (https://www.tcpdump.org/manpages/pcap-savefile.5.html): a 24-byte
// global header, then 16-byte record headers each followed by its frame.
class PcapReader {
 public:
  PcapReader(std::istream& in, const fs::path& file, const unsigned char* h)
      : in_(in), file_(file) {
    std::uint32_t magic;
    std::memcpy(&magic, h, 4);
    switch (magic) {
      case 0xA1B2C3D4u:
        break;
      case 0xD4C3B2A1u:
        swapped_ = true;
        break;
      case 0xA1B23C4Du:
        units_per_s_ = 1000000000;
        break;
      case 0x4D3CB2A1u:
        swapped_ = true;
        units_per_s_ = 1000000000;
        break;
      default:
        throw DatasetError(file, "byte offset 0: bad pcap magic " + hex32(magic));
    }
    link_type_ = read_u32(h + 20, swapped_) & 0x0FFFFFFFu;
    if (link_type_ != 1)
      throw DatasetError(
          file, "byte offset 20: link type " + std::to_string(link_type_) + " is not Ethernet (1)");
  }

  bool next(CapturedPacket& p) {
    unsigned char record[16];
    in_.read(reinterpret_cast<char*>(record), sizeof record);
    if (in_.gcount() == 0) return false;
    p.where =
        "packet " + std::to_string(packet_) + " (byte offset " + std::to_string(offset_) + ")";
    if (in_.gcount() != 16) throw DatasetError(file_, p.where + ": truncated record header");
    const std::uint32_t sec = read_u32(record, swapped_), frac = read_u32(record + 4, swapped_);
    const std::uint32_t incl = read_u32(record + 8, swapped_);
    p.original_length = read_u32(record + 12, swapped_);
    if (incl > kMaxRecordBytes)
      throw DatasetError(file_,
                         p.where + ": record length " + std::to_string(incl) + " is implausible");
    if (frac >= units_per_s_)
      throw DatasetError(
          file_, p.where + ": time stamp fraction " + std::to_string(frac) + " is not below 1 s");
    p.frame = read_block(in_, incl);
    if (p.frame.size() != incl)
      throw DatasetError(file_, p.where + ": truncated packet (" + std::to_string(p.frame.size()) +
                                    " of " + std::to_string(incl) + " bytes)");
    p.link_type = link_type_;
    p.t_s = capture_time_s(sec, frac, units_per_s_);
    offset_ += 16 + incl;
    ++packet_;
    return true;
  }

 private:
  std::istream& in_;
  const fs::path& file_;
  bool swapped_ = false;
  std::uint64_t units_per_s_ = 1000000;
  std::uint32_t link_type_ = 1;
  std::uint64_t offset_ = 24;
  std::size_t packet_ = 0;
};

// pcapng (IETF draft-ietf-opsawg-pcapng), what current tcpdump and Wireshark write: blocks of
// (type, total length, body, total length), each section opened by a Section Header Block that
// fixes its byte order, Interface Description Blocks giving each interface's link type and time
// stamp resolution (if_tsresol) and offset (if_tsoffset), and packets in Enhanced Packet Blocks
// (and the obsolete Packet Block). Other blocks (name resolution, statistics, decryption
// secrets, custom) are skipped. A Simple Packet Block has no time stamp, which the revolution
// assembly needs, and is an error.
//
// Decision: the blocks are parsed here rather than through libpcap's pcap_open_offline. The
// format is small and fully specified; parsing it here keeps the errors of this reader (the
// file, the packet number, the byte offset and the problem, identical for both formats, where
// libpcap gives one message string without the place), keeps the time arithmetic identical for
// pcap and pcapng (bit-identical scans from the same packets), bounds every allocation by the
// file's own block lengths, and adds no library to the localizer (libpcap also reads
// multi-interface captures only when all interfaces share one link type).
class PcapngReader {
 public:
  PcapngReader(std::istream& in, const fs::path& file, const unsigned char* first,
               std::size_t first_bytes, std::uint64_t file_size)
      : in_(in), file_(file), file_size_(file_size), pending_(first, first + first_bytes) {}

  bool next(CapturedPacket& p) {
    for (;;) {
      const std::uint64_t at = offset_;
      std::vector<unsigned char> head = take(8);
      if (head.empty()) return false;
      const std::string where = "block at byte offset " + std::to_string(at);
      if (head.size() != 8) throw DatasetError(file_, where + ": truncated block header");
      const std::uint32_t type = read_u32(head.data(), swapped_);
      if (type == kPcapngSectionHeader) {
        const std::vector<unsigned char> magic = take(4);
        if (magic.size() != 4) throw DatasetError(file_, where + ": truncated section header");
        std::uint32_t m;
        std::memcpy(&m, magic.data(), 4);
        if (m == kPcapngByteOrderMagic) {
          swapped_ = false;
        } else if (m == __builtin_bswap32(kPcapngByteOrderMagic)) {
          swapped_ = true;
        } else {
          throw DatasetError(file_, "byte offset " + std::to_string(at + 8) +
                                        ": bad pcapng byte-order magic " + hex32(m));
        }
        head.insert(head.end(), magic.begin(), magic.end());
      } else if (!in_section_) {
        throw DatasetError(file_, where + ": pcapng must start with a section header block");
      }
      const std::uint32_t length = read_u32(head.data() + 4, swapped_);
      if (length < 12 || length % 4 != 0 || length < head.size() + 4)
        throw DatasetError(file_, where + ": block total length " + std::to_string(length) +
                                      " is not a multiple of 4 of at least 12");
      if (length > kMaxPcapngBlockBytes || length > file_size_ - at)
        throw DatasetError(file_, where + ": block total length " + std::to_string(length) +
                                      " runs past the end of the file (" +
                                      std::to_string(file_size_ - at) + " bytes left)");
      const std::vector<unsigned char> rest = take(length - head.size());
      if (rest.size() != length - head.size())
        throw DatasetError(file_, where + ": truncated block (" +
                                      std::to_string(head.size() + rest.size()) + " of " +
                                      std::to_string(length) + " bytes)");
      std::vector<unsigned char> block = std::move(head);
      block.insert(block.end(), rest.begin(), rest.end());
      if (read_u32(&block[length - 4], swapped_) != length)
        throw DatasetError(file_, where + ": trailing block total length " +
                                      std::to_string(read_u32(&block[length - 4], swapped_)) +
                                      " differs from the leading " + std::to_string(length));
      const unsigned char* body = block.data() + 8;
      const std::size_t body_bytes = length - 12;
      switch (type) {
        case kPcapngSectionHeader:
          section(body, body_bytes, where);
          break;
        case 1:
          interface(body, body_bytes, where);
          break;
        case 6:  // Enhanced Packet Block
        case 2:  // Packet Block (obsolete): a 16-bit interface id and a 16-bit drop count
          packet(type, body, body_bytes, at, p);
          return true;
        case 3:
          throw DatasetError(
              file_, "packet " + std::to_string(packet_) + " (byte offset " + std::to_string(at) +
                         "): a simple packet block has no time stamp (not supported)");
        default:
          break;  // NRB, ISB, DSB, custom, ...: nothing the LiDAR needs
      }
    }
  }

 private:
  struct Interface {
    std::uint32_t link_type = 1;
    std::uint64_t units_per_s = 1000000;  // if_tsresol, default 10^-6
    std::int64_t offset_s = 0;            // if_tsoffset
  };

  std::vector<unsigned char> take(std::size_t n) {
    std::vector<unsigned char> b;
    const std::size_t from_pending = std::min(n, pending_.size() - pending_used_);
    b.assign(pending_.begin() + static_cast<long>(pending_used_),
             pending_.begin() + static_cast<long>(pending_used_ + from_pending));
    pending_used_ += from_pending;
    if (b.size() < n) {
      const std::vector<unsigned char> more = read_block(in_, n - b.size());
      b.insert(b.end(), more.begin(), more.end());
    }
    offset_ += b.size();
    return b;
  }

  void section(const unsigned char* body, std::size_t n, const std::string& where) {
    if (n < 16) throw DatasetError(file_, where + ": section header block too short");
    const std::uint16_t major = read_u16(body + 4, swapped_);
    if (major != 1)
      throw DatasetError(file_,
                         where + ": pcapng major version " + std::to_string(major) + " is not 1");
    interfaces_.clear();  // interface ids are per section
    in_section_ = true;
  }

  void interface(const unsigned char* body, std::size_t n, const std::string& where) {
    if (n < 8) throw DatasetError(file_, where + ": interface description block too short");
    Interface i;
    i.link_type = read_u16(body, swapped_);
    for (std::size_t at = 8; at + 4 <= n;) {  // options: code, length, value padded to 4
      const std::uint16_t code = read_u16(body + at, swapped_),
                          len = read_u16(body + at + 2, swapped_);
      if (code == 0) break;  // opt_endofopt
      const std::size_t padded = (static_cast<std::size_t>(len) + 3) / 4 * 4;
      if (at + 4 + padded > n)
        throw DatasetError(
            file_, where + ": interface option " + std::to_string(code) + " runs past its block");
      const unsigned char* v = body + at + 4;
      if (code == 9 && len == 1) {  // if_tsresol: 10^-v, or 2^-v with the high bit set
        const unsigned e = v[0] & 0x7Fu;
        if ((v[0] & 0x80u) ? e > 63 : e > 19)
          throw DatasetError(file_,
                             where + ": if_tsresol " + std::to_string(v[0]) + " is out of range");
        i.units_per_s = 1;
        for (unsigned k = 0; k < e; ++k) i.units_per_s *= (v[0] & 0x80u) ? 2 : 10;
      } else if (code == 14 && len == 8) {  // if_tsoffset, s
        std::uint64_t raw;
        std::memcpy(&raw, v, 8);
        if (swapped_) raw = __builtin_bswap64(raw);
        std::memcpy(&i.offset_s, &raw, 8);
        if (i.offset_s < -(std::int64_t{1} << 40) || i.offset_s > (std::int64_t{1} << 40))
          throw DatasetError(
              file_, where + ": if_tsoffset " + std::to_string(i.offset_s) + " s is implausible");
      }
      at += 4 + padded;
    }
    interfaces_.push_back(i);
  }

  void packet(std::uint32_t type, const unsigned char* body, std::size_t n, std::uint64_t at,
              CapturedPacket& p) {
    p.where = "packet " + std::to_string(packet_) + " (byte offset " + std::to_string(at) + ")";
    ++packet_;
    if (n < 20) throw DatasetError(file_, p.where + ": packet block too short");
    const std::uint32_t id = type == 6 ? read_u32(body, swapped_) : read_u16(body, swapped_);
    if (id >= interfaces_.size())
      throw DatasetError(file_, p.where + ": interface " + std::to_string(id) +
                                    " is not described (" + std::to_string(interfaces_.size()) +
                                    " interface description blocks in this section)");
    const Interface& i = interfaces_[id];
    const std::uint64_t ts =
        std::uint64_t{read_u32(body + 4, swapped_)} << 32 | read_u32(body + 8, swapped_);
    const std::uint32_t captured = read_u32(body + 12, swapped_);
    p.original_length = read_u32(body + 16, swapped_);
    if (captured > kMaxRecordBytes || captured > n - 20)
      throw DatasetError(file_, p.where + ": captured length " + std::to_string(captured) +
                                    " exceeds its block (" + std::to_string(n - 20) +
                                    " bytes of packet data)");
    p.frame.assign(body + 20, body + 20 + captured);
    p.link_type = i.link_type;
    const std::uint64_t whole_s = ts / i.units_per_s;
    if (whole_s > (std::uint64_t{1} << 40))
      throw DatasetError(file_,
                         p.where + ": time stamp " + std::to_string(whole_s) + " s is implausible");
    const std::int64_t seconds = static_cast<std::int64_t>(whole_s) + i.offset_s;
    if (seconds < 0) throw DatasetError(file_, p.where + ": time stamp before 1970");
    p.t_s = capture_time_s(static_cast<std::uint64_t>(seconds), ts % i.units_per_s, i.units_per_s);
  }

  std::istream& in_;
  const fs::path& file_;
  std::uint64_t file_size_;
  std::vector<unsigned char> pending_;  // bytes read while detecting the format
  std::size_t pending_used_ = 0;
  std::uint64_t offset_ = 0;
  bool swapped_ = false, in_section_ = false;
  std::vector<Interface> interfaces_;
  std::size_t packet_ = 0;
};

// The UDP payload of a packet to `port`, or nullptr (size 0) for any other packet.
const unsigned char* data_payload(const std::vector<unsigned char>& frame,
                                  std::uint32_t original_length, std::uint16_t port,
                                  std::size_t& size, const std::string& where,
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
    throw DatasetError(file, where + ": data packet truncated in the capture (" +
                                 std::to_string(captured) + " of " + std::to_string(udp_payload) +
                                 " payload bytes; snaplen too small?)");
  if (udp_payload != kPayloadBytes)
    throw DatasetError(file, where + ": data payload is " + std::to_string(udp_payload) +
                                 " bytes, not 1206 (not an HDL-32E?)");
  size = udp_payload;
  return udp + 8;
}

// Appends the returns of one data packet recorded at `t_record_s` to the revolutions.
class RevolutionAssembler {
 public:
  RevolutionAssembler(const VelodynePcapOptions& options, std::vector<VelodyneRevolution>& out)
      : options_(options), out_(out), beams_(make_beams()) {}

  void add_packet(const unsigned char* payload, double t_record_s, const std::string& where,
                  const fs::path& file) {
    std::uint16_t azimuth[kBlocks];
    for (int k = 0; k < kBlocks; ++k) {
      const unsigned char* block = payload + kBlockBytes * static_cast<std::size_t>(k);
      if (block[0] != 0xFF || block[1] != 0xEE) {
        char flag[16];
        std::snprintf(flag, sizeof flag, "%02X %02X", block[0], block[1]);
        throw DatasetError(file, where + ", block " + std::to_string(k) + ": bad block flag " +
                                     flag + " (expected FF EE)");
      }
      azimuth[k] = le16(block + 2);
      if (azimuth[k] >= 36000)
        throw DatasetError(file, where + ", block " + std::to_string(k) + ": azimuth " +
                                     std::to_string(azimuth[k]) + " >= 36000");
    }
    const std::uint8_t mode = payload[kBlocks * kBlockBytes + 4];
    if (mode == kReturnModeDual) {
      for (int j = 0; j < kBlocks / 2; ++j) {
        if (azimuth[2 * j] != azimuth[2 * j + 1])
          throw DatasetError(file, where + ", blocks " + std::to_string(2 * j) + " and " +
                                       std::to_string(2 * j + 1) +
                                       ": a dual-return pair with azimuths " +
                                       std::to_string(azimuth[2 * j]) + " and " +
                                       std::to_string(azimuth[2 * j + 1]));
        const unsigned char* last = payload + kBlockBytes * static_cast<std::size_t>(2 * j);
        add_firing(last + kBlockBytes, last, azimuth[2 * j],
                   t_record_s - kFiringCycle_s * (kBlocks / 2 - 1 - j));
      }
      return;
    }
    const std::uint8_t flags =
        mode == kReturnModeLast ? VelodyneRevolution::kLast : VelodyneRevolution::kStrongest;
    for (int k = 0; k < kBlocks; ++k) {
      const unsigned char* block = payload + kBlockBytes * static_cast<std::size_t>(k);
      add_firing(block, nullptr, azimuth[k], t_record_s - kFiringCycle_s * (kBlocks - 1 - k),
                 flags);
    }
  }

  void finish() {
    if (!current_.cloud.points.empty()) out_.push_back(std::move(current_));
    current_ = {};
  }

 private:
  // One firing: `block` (the strongest in dual mode, with `flags`) and, in dual mode, the
  // `last` block; a beam whose two blocks agree gives one point flagged as both.
  void add_firing(const unsigned char* block, const unsigned char* last, std::uint16_t azimuth,
                  double t_firing_s, std::uint8_t flags = VelodyneRevolution::kStrongest) {
    if (previous_azimuth_ >= 0 && azimuth < previous_azimuth_)
      finish();  // wrap-around: a new revolution
    previous_azimuth_ = azimuth;
    if (current_.num_firings++ == 0) current_.t_start_s = t_firing_s;
    if (last != nullptr) current_.dual = true;
    const double a = azimuth * ugvreg::kRadPerCentidegree;
    const float cos_a = static_cast<float>(std::cos(a)), sin_a = static_cast<float>(std::sin(a));
    for (int l = 0; l < kLasers; ++l) {
      const unsigned char* m = block + 4 + 3 * l;
      if (last == nullptr) {
        add_point(m, l, cos_a, sin_a, azimuth, t_firing_s, flags);
        continue;
      }
      const unsigned char* n = last + 4 + 3 * l;
      if (std::memcmp(m, n, 3) == 0) {
        add_point(m, l, cos_a, sin_a, azimuth, t_firing_s,
                  VelodyneRevolution::kStrongest | VelodyneRevolution::kLast);
      } else {
        add_point(m, l, cos_a, sin_a, azimuth, t_firing_s, VelodyneRevolution::kStrongest);
        add_point(n, l, cos_a, sin_a, azimuth, t_firing_s, VelodyneRevolution::kLast);
      }
    }
  }

  void add_point(const unsigned char* m, int l, float cos_a, float sin_a, std::uint16_t azimuth,
                 double t_firing_s, std::uint8_t flags) {
    const std::uint16_t d = le16(m);
    if (d == 0) return;  // no return
    const float r = static_cast<float>(d * kDistanceUnit_m);
    if (r < options_.min_range_m) return;
    const Beam& beam = beams_[static_cast<std::size_t>(l)];
    current_.cloud.points.emplace_back(r * beam.cos_el * cos_a, -r * beam.cos_el * sin_a,
                                       r * beam.sin_el);
    current_.cloud.intensity.push_back(static_cast<float>(m[2]));
    current_.cloud.ring.push_back(beam.ring);
    current_.time_s.push_back(
        static_cast<float>(t_firing_s - current_.t_start_s + kLaserSlot_s * (l / 2)));
    current_.azimuth_centideg.push_back(azimuth);
    current_.range_m.push_back(r);
    current_.returns.push_back(flags);
  }

  const VelodynePcapOptions& options_;
  std::vector<VelodyneRevolution>& out_;
  std::array<Beam, kLasers> beams_;
  VelodyneRevolution current_;
  int previous_azimuth_ = -1;
};

}  // namespace

std::vector<VelodyneRevolution> read_velodyne_pcap(const fs::path& pcap,
                                                   const VelodynePcapOptions& options) {
  std::error_code ec;
  const fs::file_status status = fs::status(pcap, ec);
  if (!fs::exists(status)) throw DatasetError(pcap, "file not found");
  if (!fs::is_regular_file(status)) throw DatasetError(pcap, "is not a regular file");
  const std::uintmax_t file_size = fs::file_size(pcap, ec);
  if (ec) throw DatasetError(pcap, "cannot be read (" + ec.message() + ")");
  std::ifstream in(pcap, std::ios::binary);
  if (!in) throw DatasetError(pcap, "cannot be opened");
  unsigned char h[24];
  in.read(reinterpret_cast<char*>(h), sizeof h);
  const auto got = static_cast<std::size_t>(in.gcount());
  std::uint32_t magic = 0;
  if (got >= 4) std::memcpy(&magic, h, 4);

  try {
    std::vector<VelodyneRevolution> revolutions;
    RevolutionAssembler assembler(options, revolutions);
    auto use = [&](CapturedPacket& p) {
      if (p.link_type != 1)
        throw DatasetError(
            pcap, p.where + ": link type " + std::to_string(p.link_type) + " is not Ethernet (1)");
      std::size_t size = 0;
      const unsigned char* payload =
          data_payload(p.frame, p.original_length, options.data_port, size, p.where, pcap);
      if (payload != nullptr) assembler.add_packet(payload, p.t_s, p.where, pcap);
    };
    CapturedPacket packet;
    if (magic == kPcapngSectionHeader) {
      in.clear();
      PcapngReader reader(in, pcap, h, got, file_size);
      while (reader.next(packet)) use(packet);
    } else {
      if (got != 24)
        throw DatasetError(
            pcap, "truncated pcap global header (" + std::to_string(got) + " of 24 bytes)");
      PcapReader reader(in, pcap, h);
      while (reader.next(packet)) use(packet);
    }
    assembler.finish();
    return revolutions;
  } catch (const std::bad_alloc&) {
    throw DatasetError(pcap, "too large to load (out of memory)");
  } catch (const std::length_error&) {
    throw DatasetError(pcap, "too large to load (size out of range)");
  }
}

void write_revolution_pcd(const fs::path& pcd, const VelodyneRevolution& revolution) {
  const std::size_t all = revolution.cloud.points.size();
  if (revolution.cloud.intensity.size() != all || revolution.cloud.ring.size() != all ||
      revolution.time_s.size() != all ||
      (!revolution.returns.empty() && revolution.returns.size() != all))
    throw DatasetError(pcd, "revolution's per-point arrays differ in size");
  // A dual-return revolution: its strongest returns (one per beam), as the simulator's scans.
  std::vector<std::size_t> keep;
  keep.reserve(all);
  for (std::size_t i = 0; i < all; ++i) {
    if (!revolution.dual || revolution.returns.empty() ||
        (revolution.returns[i] & VelodyneRevolution::kStrongest) != 0)
      keep.push_back(i);
  }
  const std::size_t n = keep.size();
  std::ofstream out(pcd, std::ios::binary | std::ios::trunc);
  if (!out) throw DatasetError(pcd, "cannot be written");
  out << "# .PCD v0.7 - one HDL-32E revolution (ugvreg read_velodyne_pcap)\n"
      << "VERSION 0.7\nFIELDS x y z intensity ring time\nSIZE 4 4 4 4 2 4\nTYPE F F F F U F\nCOUNT "
         "1 1 1 1 1 1\n"
      << "WIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
  std::vector<char> buffer(n * 22);
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t i = keep[j];
    char* p = buffer.data() + 22 * j;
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
