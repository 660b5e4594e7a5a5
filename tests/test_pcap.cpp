// HDL-32E packets: the simulator's pcap writer against the localizer's reader, an independent
// byte-level parse of the capture, a hand decode following the ROS driver's rawdata.cc, tcpdump's
// dissection, the same packets in pcapng, and malformed captures.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "command.hpp"
#include "flat_scene.hpp"
#include "localizer/velodyne_pcap.hpp"
#include "sim/dataset_writer.hpp"
#include "sim/hdl32e.hpp"
#include "sim/simulate.hpp"
#include "sim/velodyne_pcap.hpp"
#include "temp_dir.hpp"
#include "ugvreg/constants.hpp"

namespace fs = std::filesystem;

namespace {

using ugvreg::kPi;
constexpr std::size_t kGlobalHeader = 24, kRecordHeader = 16, kFrame = 1248, kPayloadAt = 42;

// A closed box room [lo, hi]: every ray returns, except those the drop-out model removes.
sim::FlatScene box_room(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  sim::FlatScene s;
  auto c = [&](int i) {
    return Eigen::Vector3f(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(),
                           i & 4 ? hi.z() : lo.z());
  };
  add_quad(s, c(0), c(2), c(6), c(4), sim::SemanticClass::kBuilding);
  add_quad(s, c(1), c(3), c(7), c(5), sim::SemanticClass::kBuilding);
  add_quad(s, c(0), c(1), c(5), c(4), sim::SemanticClass::kBuilding);
  add_quad(s, c(2), c(3), c(7), c(6), sim::SemanticClass::kBuilding);
  add_quad(s, c(0), c(1), c(3), c(2), sim::SemanticClass::kBuilding);
  add_quad(s, c(4), c(5), c(7), c(6), sim::SemanticClass::kBuilding);
  return s;
}

// Two consecutive revolutions at 10 Hz in an off-centre room, 20 % drop-outs so that the
// writer must rebuild the firing grid around missing rays.
std::vector<sim::LidarScan> simulate_two_revolutions() {
  const sim::Raycaster rc(box_room({-7, -4, -1.5f}, {12, 9, 3.5f}));
  sim::Hdl32eConfig config;
  config.dropout_probability = 0.2f;
  config.min_intensity = 0.0f;
  const auto pose = [](double) { return Eigen::Isometry3f::Identity(); };
  std::vector<sim::LidarScan> scans;
  for (int k = 0; k < 2; ++k) {
    const double t0 = 3.25 + k * sim::hdl32e_revolution_duration_s(config.rotation_hz);
    scans.push_back(
        sim::simulate_revolution(rc, pose, t0, config, 7, static_cast<std::uint64_t>(k)));
  }
  return scans;
}

std::vector<unsigned char> read_bytes(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  return std::vector<unsigned char>(std::istreambuf_iterator<char>(in), {});
}
void write_bytes(const fs::path& f, const std::vector<unsigned char>& b) {
  std::ofstream out(f, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}
// `bytes` written to `f` do not read: a DatasetError naming `f` and saying `what`.
void check_read_error(const fs::path& f, const std::vector<unsigned char>& bytes,
                      const std::string& what) {
  write_bytes(f, bytes);
  try {
    (void)localizer::read_velodyne_pcap(f);
    FAIL("no error for " << f.filename().string());
  } catch (const localizer::DatasetError& e) {
    const std::string m = e.what();
    INFO(m);
    CHECK(m.find(f.string()) != std::string::npos);
    CHECK(m.find(what) != std::string::npos);
  }
}
std::uint32_t le32(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0] | p[1] << 8 | p[2] << 16) |
         static_cast<std::uint32_t>(p[3]) << 24;
}
std::uint16_t le16(const unsigned char* p) { return static_cast<std::uint16_t>(p[0] | p[1] << 8); }
std::uint16_t be16(const unsigned char* p) { return static_cast<std::uint16_t>(p[0] << 8 | p[1]); }

struct Capture {
  fs::path dir, pcap;
  std::vector<sim::LidarScan> scans;
};

const Capture& capture() {
  static const Capture shared = [] {
    Capture c;
    c.dir = empty_temp_dir("test_pcap");
    c.pcap = c.dir / "hdl32e.pcap";
    c.scans = simulate_two_revolutions();
    sim::VelodynePcapWriter writer(c.pcap);
    for (const sim::LidarScan& s : c.scans) writer.write(s, 10.0);
    writer.close();
    return c;
  }();
  return shared;
}

// stdout of a shell command line.
std::string run(const std::string& command) { return cli::run_command(command).out; }

}  // namespace

TEST_CASE("pcap round trip: every point's ring, azimuth, range, intensity and time survive") {
  const Capture& c = capture();
  const auto revs = localizer::read_velodyne_pcap(c.pcap);
  // The padding of the last packet wraps into a third revolution without returns: dropped.
  REQUIRE(revs.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) {
    const sim::LidarScan& s = c.scans[k];
    const localizer::VelodyneRevolution& r = revs[k];
    CHECK(r.num_firings == 2170);
    CHECK(r.t_start_s == Approx(sim::kVelodynePcapEpochUnix_s + s.t_start_s).margin(1e-6));
    REQUIRE(r.cloud.points.size() == s.points.size());
    REQUIRE(s.points.size() < 69440 * 9 / 10);  // drop-outs really removed rays
    std::size_t bad = 0;
    for (std::size_t i = 0; i < s.points.size(); ++i) {
      const sim::LidarPoint& p = s.points[i];
      // Times carry the capture's 1 us record resolution (two roundings: this packet and the
      // first).
      const bool ok = r.cloud.ring[i] == p.ring && r.azimuth_centideg[i] == p.azimuth_centideg &&
                      std::abs(r.range_m[i] - p.range_m) <= 0.002f &&
                      r.cloud.intensity[i] == p.intensity &&
                      std::abs(r.time_s[i] - p.time_s) <= 1.5e-6f &&
                      (r.cloud.points[i] - Eigen::Vector3f(p.x, p.y, p.z)).norm() < 0.002f;
      if (!ok && bad < 3) {
        UNSCOPED_INFO("point " << i << ": ring " << r.cloud.ring[i] << "/" << p.ring << " az "
                               << r.azimuth_centideg[i] << "/" << p.azimuth_centideg << " range "
                               << r.range_m[i] << "/" << p.range_m << " I " << r.cloud.intensity[i]
                               << "/" << p.intensity << " dt " << (r.time_s[i] - p.time_s)
                               << " dxyz "
                               << (r.cloud.points[i] - Eigen::Vector3f(p.x, p.y, p.z)).norm());
      }
      bad += ok ? 0 : 1;
    }
    CHECK(bad == 0);
  }
}

TEST_CASE(
    "pcap layout: 1248-byte Ethernet/IPv4/UDP frames of 1206-byte payloads at 1808 packets/s") {
  const std::vector<unsigned char> b = read_bytes(capture().pcap);
  REQUIRE(b.size() > kGlobalHeader);
  CHECK(le32(&b[0]) == 0xA1B2C3D4u);
  CHECK(le16(&b[4]) == 2);
  CHECK(le16(&b[6]) == 4);
  CHECK(le32(&b[16]) == 65535);
  CHECK(le32(&b[20]) == 1);
  const std::size_t packets = (b.size() - kGlobalHeader) / (kRecordHeader + kFrame);
  REQUIRE(b.size() == kGlobalHeader + packets * (kRecordHeader + kFrame));
  CHECK(packets ==
        (2 * 2170 + 11) / 12);  // 362: firings 12 per packet across the revolution boundary

  double t_first = 0.0, t_last = 0.0;
  for (std::size_t k = 0; k < packets; ++k) {
    const unsigned char* rec = &b[kGlobalHeader + k * (kRecordHeader + kFrame)];
    const unsigned char* f = rec + kRecordHeader;
    REQUIRE(le32(rec + 8) == kFrame);
    REQUIRE(le32(rec + 12) == kFrame);
    const double t = le32(rec) + le32(rec + 4) * 1e-6;
    (k == 0 ? t_first : t_last) = t;
    CHECK(be16(f + 12) == 0x0800);
    const unsigned char* ip = f + 14;
    CHECK(ip[9] == 17);
    CHECK(std::memcmp(ip + 12, "\xC0\xA8\x01\xC9", 4) == 0);  // 192.168.1.201
    CHECK(std::memcmp(ip + 16, "\xFF\xFF\xFF\xFF", 4) == 0);
    std::uint32_t sum = 0;  // a correct IPv4 header sums to 0xFFFF
    for (int i = 0; i < 20; i += 2) sum += be16(ip + i);
    while (sum >> 16) sum = (sum & 0xFFFF) + (sum >> 16);
    CHECK(sum == 0xFFFF);
    CHECK(be16(ip + 20) == 2368);
    CHECK(be16(ip + 22) == 2368);
    CHECK(be16(ip + 24) == 8 + 1206);
    const unsigned char* payload = f + kPayloadAt;
    for (int blk = 0; blk < 12; ++blk) CHECK(be16(payload + 100 * blk) == 0xFFEE);
    CHECK(payload[1204] == 0x37);
    CHECK(payload[1205] == 0x21);
    // Payload time = the first firing, us past the hour; the record time = the last firing.
    const double first_firing_s = t - 11 * 46.08e-6;
    const double past_hour_us =
        std::fmod(first_firing_s - sim::kVelodynePcapEpochUnix_s, 3600.0) * 1e6;
    CHECK(std::abs(static_cast<double>(le32(payload + 1200)) - past_hour_us) <= 1.5);
  }
  const double rate = static_cast<double>(packets - 1) / (t_last - t_first);
  CHECK(rate == Approx(1.0 / 552.96e-6).margin(0.5));  // 1808.45 packets/s
  CHECK(t_first == Approx(sim::kVelodynePcapEpochUnix_s + 3.25 + 11 * 46.08e-6).margin(1e-6));
}

TEST_CASE("a hand decode following rawdata.cc reproduces the simulator's points") {
  // velodyne_pointcloud rawdata.cc (HDL-32E, all corrections 0): xy = d cos(vert);
  // x = xy sin(rot), y = xy cos(rot), z = d sin(vert); then x_ros = y, y_ros = -x.
  const Capture& c = capture();
  const std::vector<unsigned char> b = read_bytes(c.pcap);
  const unsigned char* payload = &b[kGlobalHeader + kRecordHeader + kPayloadAt];
  std::size_t next = 0, compared = 0;
  const auto& points = c.scans[0].points;
  for (int blk = 0; blk < 12; ++blk) {
    const double rot = le16(payload + 100 * blk + 2) / 100.0 * kPi / 180.0;
    for (int l = 0; l < 32; ++l) {
      const unsigned char* m = payload + 100 * blk + 4 + 3 * l;
      const double d = le16(m) * 0.002;
      if (d == 0.0) continue;
      const double vert = sim::hdl32e_elevations_deg()[static_cast<std::size_t>(l)] * kPi / 180.0;
      const double xy = d * std::cos(vert);
      const double x = xy * std::sin(rot), y = xy * std::cos(rot), z = d * std::sin(vert);
      REQUIRE(next < points.size());
      const sim::LidarPoint& p = points[next++];
      CHECK(sim::hdl32e_laser(p.ring) == l);
      CHECK(std::abs(y - p.x) < 0.002);
      CHECK(std::abs(-x - p.y) < 0.002);
      CHECK(std::abs(z - p.z) < 0.002);
      CHECK(m[2] == p.intensity);
      ++compared;
    }
  }
  CHECK(compared > 200);
}

TEST_CASE("tcpdump dissects the capture as UDP from 192.168.1.201:2368 to port 2368") {
  if (run("command -v tcpdump").empty()) {
    WARN("tcpdump not installed: skipped (Debian package tcpdump)");
    return;
  }
  const std::string out = run("tcpdump -nn -vv -r '" + capture().pcap.string() + "' -c 3 2>&1");
  INFO(out);
  CHECK(out.find("192.168.1.201.2368 > 255.255.255.255.2368: [udp sum ok] UDP, length 1206") !=
        std::string::npos);
  CHECK(out.find("bad") == std::string::npos);
  const std::string count = run("tcpdump -nn -r '" + capture().pcap.string() +
                                "' 'udp dst port 2368' 2>/dev/null | wc -l");
  CHECK(std::stoi(count) == 362);
}

TEST_CASE("revolutions with a time gap between them start a new packet") {
  const Capture& c = capture();
  sim::LidarScan later = c.scans[1];
  later.t_start_s =
      c.scans[0].t_start_s + 1.0;  // one revolution per 1 s frame, as a dataset samples them
  const fs::path f = c.dir / "gapped.pcap";
  {
    sim::VelodynePcapWriter writer(f);
    writer.write(c.scans[0], 10.0);
    writer.write(later, 10.0);
    writer.close();
    CHECK(writer.packets_written() == 2 * 181);  // ceil(2170 / 12) each
  }
  const auto revs = localizer::read_velodyne_pcap(f);
  REQUIRE(revs.size() == 2);
  CHECK(revs[1].t_start_s == Approx(sim::kVelodynePcapEpochUnix_s + later.t_start_s).margin(1e-6));
  REQUIRE(revs[1].time_s.size() == later.points.size());
  for (std::size_t i = 0; i < later.points.size(); i += 97)
    CHECK(std::abs(revs[1].time_s[i] - later.points[i].time_s) <= 1.5e-6f);
}

TEST_CASE("packets to other ports are skipped") {
  const Capture& c = capture();
  std::vector<unsigned char> b = read_bytes(c.pcap);
  // Insert a copy of packet 0 re-addressed to the position port 8308 with a 512-byte payload.
  std::vector<unsigned char> rec(b.begin() + kGlobalHeader,
                                 b.begin() + kGlobalHeader + kRecordHeader + 42 + 512);
  rec[8] = rec[12] = static_cast<unsigned char>((42 + 512) & 0xFF);
  rec[9] = rec[13] = static_cast<unsigned char>((42 + 512) >> 8);
  unsigned char* udp = &rec[kRecordHeader + 34];
  udp[2] = 8308 >> 8;
  udp[3] = 8308 & 0xFF;
  udp[4] = (8 + 512) >> 8;
  udp[5] = (8 + 512) & 0xFF;
  b.insert(b.begin() + kGlobalHeader, rec.begin(), rec.end());
  const fs::path f = c.dir / "with_position_packet.pcap";
  write_bytes(f, b);
  const auto revs = localizer::read_velodyne_pcap(f);
  REQUIRE(revs.size() == 2);
  CHECK(revs[0].cloud.points.size() == c.scans[0].points.size());
}

TEST_CASE("malformed captures are rejected with the file, the place and the problem") {
  const Capture& c = capture();
  const std::vector<unsigned char> good = read_bytes(c.pcap);
  auto expect_error = [&](std::vector<unsigned char> bytes, const std::string& name,
                          const std::string& what) { check_read_error(c.dir / name, bytes, what); };
  {
    auto b = good;
    b[0] = 0x00;
    expect_error(b, "bad_magic.pcap", "byte offset 0: bad pcap magic");
  }
  expect_error({good.begin(), good.begin() + 10}, "short_header.pcap",
               "truncated pcap global header");
  {
    const std::size_t packet5 = kGlobalHeader + 5 * (kRecordHeader + kFrame);
    expect_error({good.begin(), good.begin() + static_cast<long>(packet5 + kRecordHeader + 700)},
                 "truncated.pcap",
                 "packet 5 (byte offset " + std::to_string(packet5) +
                     "): truncated packet (700 of 1248 bytes)");
    expect_error({good.begin(), good.begin() + static_cast<long>(packet5 + 9)},
                 "truncated_record.pcap",
                 "packet 5 (byte offset " + std::to_string(packet5) + "): truncated record header");
  }
  {
    // Packet 0 shortened to a 1200-byte payload (lengths consistent, so only the size is wrong).
    auto b = good;
    const std::size_t rec = kGlobalHeader;
    b.erase(b.begin() + static_cast<long>(rec + kRecordHeader + 1242),
            b.begin() + static_cast<long>(rec + kRecordHeader + kFrame));
    b[rec + 8] = b[rec + 12] = 1242 & 0xFF;
    b[rec + 9] = b[rec + 13] = 1242 >> 8;
    b[rec + kRecordHeader + 38] = (8 + 1200) >> 8;
    b[rec + kRecordHeader + 39] = (8 + 1200) & 0xFF;
    expect_error(b, "short_payload.pcap",
                 "packet 0 (byte offset 24): data payload is 1200 bytes, not 1206");
  }
  {
    auto b = good;
    b[kGlobalHeader + 2 * (kRecordHeader + kFrame) + kRecordHeader + kPayloadAt + 100 * 3 + 1] =
        0xDD;
    expect_error(b, "bad_flag.pcap", "packet 2 (byte offset 2552), block 3: bad block flag FF DD");
  }
  {
    auto b = good;
    b[20] = 113;  // Linux cooked capture
    expect_error(b, "linktype.pcap", "link type 113 is not Ethernet");
  }
  CHECK_THROWS_AS(localizer::read_velodyne_pcap(c.dir / "missing.pcap"), localizer::DatasetError);
}

TEST_CASE("the writer rejects scans that are not on the firing grid") {
  const Capture& c = capture();
  sim::VelodynePcapWriter writer(c.dir / "rejected.pcap");
  CHECK_THROWS_AS(writer.write(c.scans[0], 5.0), std::invalid_argument);  // simulated at 10 Hz
  sim::LidarScan duplicate;
  duplicate.points = {c.scans[0].points[0], c.scans[0].points[0]};
  CHECK_THROWS_AS(writer.write(duplicate, 10.0), std::invalid_argument);
  sim::LidarScan far;
  far.points = {c.scans[0].points[0]};
  far.points[0].range_m = 140.0f;
  CHECK_THROWS_AS(writer.write(far, 10.0), std::invalid_argument);
  writer.close();
  CHECK_THROWS_AS(writer.write(c.scans[0], 10.0), std::invalid_argument);
  CHECK_THROWS_AS(sim::VelodynePcapWriter(c.dir / "no_such_dir" / "x.pcap"), std::runtime_error);
}

TEST_CASE("a revolution written as PCD reads back with the dataset reader") {
  const Capture& c = capture();
  const auto revs = localizer::read_velodyne_pcap(c.pcap);
  REQUIRE(!revs.empty());
  const fs::path pcd = c.dir / "000000.pcd";
  localizer::write_revolution_pcd(pcd, revs[0]);
  const localizer::PointCloud back = localizer::read_pcd(pcd);
  REQUIRE(back.points.size() == revs[0].cloud.points.size());
  CHECK(back.points == revs[0].cloud.points);
  CHECK(back.ring == revs[0].cloud.ring);
  CHECK(back.intensity == revs[0].cloud.intensity);
}

// --- pcapng ---------------------------------------------------------------------------------
// The same packets as the pcap above, in pcapng blocks written here by hand from the pcapng
// specification (IETF draft-ietf-opsawg-pcapng): Section Header, Interface Description and
// Enhanced (or obsolete) Packet Blocks, in either byte order.

namespace {

struct PcapRecord {
  std::uint32_t sec, usec;
  std::vector<unsigned char> frame;
  std::uint32_t original_length;
};

std::vector<PcapRecord> pcap_records(const std::vector<unsigned char>& b) {
  std::vector<PcapRecord> records;
  for (std::size_t at = kGlobalHeader; at + kRecordHeader <= b.size();) {
    const std::uint32_t incl = le32(&b[at + 8]);
    records.push_back(
        {le32(&b[at]), le32(&b[at + 4]),
         std::vector<unsigned char>(b.begin() + static_cast<long>(at + kRecordHeader),
                                    b.begin() + static_cast<long>(at + kRecordHeader + incl)),
         le32(&b[at + 12])});
    at += kRecordHeader + incl;
  }
  return records;
}

// Bytes in one byte order.
struct Bytes {
  bool big = false;
  std::vector<unsigned char> b;
  Bytes& u8(unsigned v) {
    b.push_back(static_cast<unsigned char>(v));
    return *this;
  }
  Bytes& u16(unsigned v) { return big ? u8(v >> 8).u8(v & 0xFF) : u8(v & 0xFF).u8(v >> 8); }
  Bytes& u32(std::uint32_t v) {
    return big ? u16(v >> 16).u16(v & 0xFFFF) : u16(v & 0xFFFF).u16(v >> 16);
  }
  Bytes& u64(std::uint64_t v) {
    return big ? u32(static_cast<std::uint32_t>(v >> 32)).u32(static_cast<std::uint32_t>(v))
               : u32(static_cast<std::uint32_t>(v)).u32(static_cast<std::uint32_t>(v >> 32));
  }
  Bytes& raw(const std::vector<unsigned char>& v) {
    b.insert(b.end(), v.begin(), v.end());
    return pad();
  }
  Bytes& pad() {
    while (b.size() % 4 != 0) b.push_back(0);
    return *this;
  }
  Bytes& option(unsigned code, const std::vector<unsigned char>& value) {
    u16(code).u16(static_cast<unsigned>(value.size()));
    return raw(value);
  }
  Bytes& end_of_options() { return u16(0).u16(0); }
};

std::vector<unsigned char> text(const std::string& s) { return {s.begin(), s.end()}; }

struct Pcapng {
  std::vector<unsigned char> bytes;
  std::vector<std::size_t> packet_blocks;  // byte offset of each packet block
  std::size_t first_idb = 0;

  void block(bool big, std::uint32_t type, const Bytes& body) {
    Bytes b{big, {}};
    const auto length = static_cast<std::uint32_t>(12 + body.b.size());
    b.u32(type).u32(length).raw(body.b).u32(length);
    if (type == 2 || type == 6) packet_blocks.push_back(bytes.size());
    if (type == 1 && first_idb == 0) first_idb = bytes.size();
    bytes.insert(bytes.end(), b.b.begin(), b.b.end());
  }
  void section(bool big) {
    Bytes shb{big, {}};
    shb.u32(0x1A2B3C4D)
        .u16(1)
        .u16(0)
        .u64(~std::uint64_t{0})
        .option(4, text("ugvreg test_pcap"))
        .end_of_options();
    block(big, 0x0A0D0D0A, shb);
  }
  // tsresol: the if_tsresol byte (6 = us, 9 = ns); tsoffset_s: if_tsoffset, 0 = none.
  void interface(bool big, unsigned link_type, int tsresol, std::int64_t tsoffset_s = 0) {
    Bytes idb{big, {}};
    idb.u16(link_type).u16(0).u32(65535).option(2, text("eth0"));
    if (tsresol != 6) idb.option(9, {static_cast<unsigned char>(tsresol)});
    if (tsoffset_s != 0) {
      Bytes v{big, {}};
      v.u64(static_cast<std::uint64_t>(tsoffset_s));
      idb.option(14, v.b);
    }
    block(big, 1, idb.end_of_options());
  }
  void packet(bool big, std::uint32_t type, std::uint32_t interface_id, std::uint64_t ts,
              const PcapRecord& r) {
    Bytes p{big, {}};
    if (type == 6) {
      p.u32(interface_id);
    } else {
      p.u16(interface_id).u16(0);  // obsolete Packet Block: 16-bit interface id, drop count
    }
    p.u32(static_cast<std::uint32_t>(ts >> 32))
        .u32(static_cast<std::uint32_t>(ts))
        .u32(static_cast<std::uint32_t>(r.frame.size()));
    p.u32(r.original_length).raw(r.frame).option(1, text("a comment")).end_of_options();
    block(big, type, p);
  }
};

// Little-endian, microseconds, one interface: what tcpdump -w writes today. A name resolution
// block and an interface statistics block stand in for the blocks a reader must skip.
Pcapng simple_pcapng(const std::vector<PcapRecord>& records) {
  Pcapng g;
  g.section(false);
  g.interface(false, 1, 6);
  for (std::size_t k = 0; k < records.size(); ++k) {
    g.packet(false, 6, 0, std::uint64_t{records[k].sec} * 1000000 + records[k].usec, records[k]);
    if (k == 10) g.block(false, 4, Bytes{false, {}}.u16(0).u16(0));  // NRB with only nrb_record_end
  }
  g.block(false, 5, Bytes{false, {}}.u32(0).u32(0).u32(0).end_of_options());  // ISB
  return g;
}

void check_identical(const std::vector<localizer::VelodyneRevolution>& a,
                     const std::vector<localizer::VelodyneRevolution>& b, double time_tolerance_s) {
  REQUIRE(a.size() == b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    CHECK(a[k].num_firings == b[k].num_firings);
    CHECK(std::abs(a[k].t_start_s - b[k].t_start_s) <= time_tolerance_s);
    CHECK(a[k].cloud.points == b[k].cloud.points);
    CHECK(a[k].cloud.ring == b[k].cloud.ring);
    CHECK(a[k].cloud.intensity == b[k].cloud.intensity);
    CHECK(a[k].azimuth_centideg == b[k].azimuth_centideg);
    CHECK(a[k].range_m == b[k].range_m);
    REQUIRE(a[k].time_s.size() == b[k].time_s.size());
    std::size_t off = 0;
    for (std::size_t i = 0; i < a[k].time_s.size(); ++i)
      off += std::abs(a[k].time_s[i] - b[k].time_s[i]) > time_tolerance_s;
    CHECK(off == 0);
  }
}

}  // namespace

TEST_CASE("a pcapng capture of the same packets gives identical revolutions") {
  const Capture& c = capture();
  const std::vector<PcapRecord> records = pcap_records(read_bytes(c.pcap));
  REQUIRE(records.size() == 362);
  const auto from_pcap = localizer::read_velodyne_pcap(c.pcap);
  REQUIRE(from_pcap.size() == 2);
  const fs::path f = c.dir / "hdl32e.pcapng";
  write_bytes(f, simple_pcapng(records).bytes);
  check_identical(localizer::read_velodyne_pcap(f), from_pcap, 0.0);  // bit-identical
  if (!run("command -v tcpdump").empty()) {  // tcpdump agrees that it is a pcapng of those packets
    const std::string count =
        run("tcpdump -nn -r '" + f.string() + "' 'udp dst port 2368' 2>/dev/null | wc -l");
    CHECK(std::stoi(count) == 362);
  }
}

TEST_CASE(
    "pcapng: big-endian sections, nanosecond and offset time stamps, several interfaces and "
    "sections") {
  const Capture& c = capture();
  const std::vector<PcapRecord> records = pcap_records(read_bytes(c.pcap));
  Pcapng g;
  // Section 1, big-endian: interface 0 is a Linux cooked capture with no packets, interface 1 the
  // LiDAR's Ethernet port in nanoseconds.
  g.section(true);
  g.interface(true, 113, 6);
  g.interface(true, 1, 9);
  const std::size_t half = records.size() / 2;
  for (std::size_t k = 0; k < half; ++k)
    g.packet(true, 6, 1, (std::uint64_t{records[k].sec} * 1000000 + records[k].usec) * 1000,
             records[k]);
  // Section 2, little-endian, interface ids start again: microseconds relative to an if_tsoffset
  // epoch, in obsolete Packet Blocks.
  const std::int64_t epoch = 1600000000;
  g.section(false);
  g.interface(false, 1, 6, epoch);
  for (std::size_t k = half; k < records.size(); ++k)
    g.packet(false, 2, 0, (std::uint64_t{records[k].sec} - epoch) * 1000000 + records[k].usec,
             records[k]);
  const fs::path f = c.dir / "mixed.pcapng";
  write_bytes(f, g.bytes);
  check_identical(localizer::read_velodyne_pcap(f), localizer::read_velodyne_pcap(c.pcap), 1e-9);
}

TEST_CASE("malformed pcapng captures are rejected with the file, the place and the problem") {
  const Capture& c = capture();
  const std::vector<PcapRecord> records = pcap_records(read_bytes(c.pcap));
  const Pcapng good = simple_pcapng(records);
  const std::size_t epb = good.packet_blocks[0], epb1 = good.packet_blocks[1], idb = good.first_idb;
  auto expect_error = [&](const std::vector<unsigned char>& bytes, const std::string& name,
                          const std::string& what) { check_read_error(c.dir / name, bytes, what); };
  auto put32 = [](std::vector<unsigned char>& b, std::size_t at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i)
      b[at + static_cast<std::size_t>(i)] = static_cast<unsigned char>(v >> (8 * i));
  };
  {
    auto b = good.bytes;
    put32(b, 8, 0x12345678);
    expect_error(b, "ng_magic.pcapng", "byte offset 8: bad pcapng byte-order magic 0x12345678");
  }
  {
    auto b = good.bytes;
    b[12] = 2;
    expect_error(b, "ng_version.pcapng", "block at byte offset 0: pcapng major version 2 is not 1");
  }
  {
    auto b = good.bytes;
    put32(b, epb + 4, le32(&b[epb + 4]) + 2);
    expect_error(b, "ng_length.pcapng",
                 "block at byte offset " + std::to_string(epb) + ": block total length");
  }
  {
    auto b = good.bytes;
    put32(b, epb1 - 4, 1234);
    expect_error(b, "ng_trailer.pcapng",
                 "block at byte offset " + std::to_string(epb) +
                     ": trailing block total length 1234 differs from the leading " +
                     std::to_string(epb1 - epb));
  }
  expect_error({good.bytes.begin(), good.bytes.begin() + static_cast<long>(epb1 + 100)},
               "ng_cut.pcapng",
               "block at byte offset " + std::to_string(epb1) + ": block total length " +
                   std::to_string(epb1 - epb) + " runs past the end of the file (100 bytes left)");
  expect_error({good.bytes.begin(), good.bytes.begin() + static_cast<long>(epb1 + 5)},
               "ng_cut_header.pcapng",
               "block at byte offset " + std::to_string(epb1) + ": truncated block header");
  {
    auto b = good.bytes;
    put32(b, epb + 8, 7);
    expect_error(
        b, "ng_interface.pcapng",
        "packet 0 (byte offset " + std::to_string(epb) +
            "): interface 7 is not described (1 interface description blocks in this section)");
  }
  {
    auto b = good.bytes;
    b[idb + 8] = 113;
    expect_error(
        b, "ng_linktype.pcapng",
        "packet 0 (byte offset " + std::to_string(epb) + "): link type 113 is not Ethernet (1)");
  }
  {
    auto b = good.bytes;
    put32(b, epb + 20, 5000);
    expect_error(b, "ng_caplen.pcapng",
                 "packet 0 (byte offset " + std::to_string(epb) +
                     "): captured length 5000 exceeds its block");
  }
  {
    Pcapng g;
    g.section(false);
    g.interface(false, 1, 30);
    expect_error(
        g.bytes, "ng_tsresol.pcapng",
        "block at byte offset " + std::to_string(g.first_idb) + ": if_tsresol 30 is out of range");
  }
  {
    Pcapng g;
    g.section(false);
    g.interface(false, 1, 6);
    g.block(false, 3,
            Bytes{false, {}}
                .u32(static_cast<std::uint32_t>(records[0].frame.size()))
                .raw(records[0].frame));
    expect_error(g.bytes, "ng_simple.pcapng", "a simple packet block has no time stamp");
  }
  {
    auto b = good.bytes;  // a section header block without its byte-order magic
    b.erase(b.begin(), b.begin() + static_cast<long>(idb));
    put32(b, 0, 0x0A0D0D0A);
    expect_error(b, "ng_no_section.pcapng", "bad pcapng byte-order magic");
  }
}

namespace {

// A 10 s mission with lidar.continuous and scans_all, and moving actors.
const fs::path& stream_dataset() {
  static const fs::path out = [] {
    sim::SimulationConfig config;
    config.name = "stream";
    config.generator.size_m = 80.0f;
    config.generator.num_vehicles = 2;
    config.generator.num_containers = 0;
    config.street_route_length_m = 15.0;
    config.robot.render_camera = false;
    config.lidar_continuous = true;
    config.write_scans_all = true;
    config.actors.vehicles = 3;
    config.actors.pedestrians = 4;
    const fs::path dir = capture().dir / "stream";
    sim::simulate(config, dir);
    return dir;
  }();
  return out;
}

std::size_t pcd_points(const fs::path& pcd) {
  std::ifstream in(pcd);
  std::string line;
  while (std::getline(in, line) && line.rfind("DATA", 0) != 0) {
    if (line.rfind("POINTS ", 0) == 0) return std::stoul(line.substr(7));
  }
  return 0;
}

}  // namespace

TEST_CASE(
    "the continuous stream of a simulated mission decodes to one revolution per 0.1 s with no "
    "gap") {
  // Every revolution in lidar.pcap, the frames among them.
  const fs::path& out = stream_dataset();
  const double revolution_s = sim::hdl32e_revolution_duration_s(10.0);

  // Frames: revolution starts, one per period.
  std::ifstream frames(out / "sensor/frames.csv");
  std::string line;
  std::getline(frames, line);
  std::vector<double> frame_t;
  std::vector<std::string> frame_scan;
  while (std::getline(frames, line)) {
    const std::size_t a = line.find(','), b = line.find(',', a + 1), c = line.find(',', b + 1);
    frame_t.push_back(std::stod(line.substr(a + 1, b - a - 1)));
    frame_scan.push_back(line.substr(b + 1, c - b - 1));
  }
  REQUIRE(frame_t.size() >= 8);
  const long last = std::lround(frame_t.back() / revolution_s);
  for (const double t : frame_t)
    CHECK(std::abs(t / revolution_s - std::round(t / revolution_s)) < 1e-4);

  // The project's reader: every revolution from 0 to the last frame's, complete, back to back.
  const auto revs = localizer::read_velodyne_pcap(out / "sensor/lidar.pcap");
  REQUIRE(static_cast<long>(revs.size()) == last + 1);
  for (std::size_t r = 0; r < revs.size(); ++r) {
    CHECK(revs[r].num_firings == 2170);
    CHECK(revs[r].t_start_s - sim::kVelodynePcapEpochUnix_s ==
          Approx(static_cast<double>(r) * revolution_s).margin(1.5e-6));
  }
  // Each frame's PCD is its revolution of the stream; scans_all/ holds every revolution.
  for (std::size_t k = 0; k < frame_t.size(); ++k) {
    CHECK(
        pcd_points(out / "sensor" / frame_scan[k]) ==
        revs[static_cast<std::size_t>(std::lround(frame_t[k] / revolution_s))].cloud.points.size());
  }
  std::ifstream all(out / "sensor/scans_all.csv");
  std::getline(all, line);
  CHECK(line == "index,t_s,scan");
  std::size_t rows = 0;
  while (std::getline(all, line)) {
    const std::size_t a = line.find(','), b = line.find(',', a + 1);
    const std::size_t r = std::stoul(line.substr(0, a));
    REQUIRE(r == rows);
    CHECK(std::stod(line.substr(a + 1, b - a - 1)) ==
          Approx(static_cast<double>(r) * revolution_s).margin(1e-6));
    CHECK(pcd_points(out / "sensor" / line.substr(b + 1)) == revs[r].cloud.points.size());
    ++rows;
  }
  CHECK(rows == revs.size());
  // The packets: ceil(revolutions * 2170 / 12), every record 552.96 us after the previous.
  const std::vector<unsigned char> b = read_bytes(out / "sensor/lidar.pcap");
  std::vector<std::int64_t> t;  // record times, us
  for (std::size_t at = kGlobalHeader; at + kRecordHeader <= b.size();
       at += kRecordHeader + le32(&b[at + 8])) {
    t.push_back(std::int64_t{le32(&b[at])} * 1000000 + le32(&b[at + 4]));
  }
  CHECK(t.size() == static_cast<std::size_t>((revs.size() * 2170 + 11) / 12));
  std::size_t off_grid = 0;  // 552.96 us apart, rounded to the us
  for (std::size_t i = 1; i < t.size(); ++i)
    off_grid += t[i] - t[i - 1] == 552 || t[i] - t[i - 1] == 553 ? 0 : 1;
  CHECK(off_grid == 0);
  CHECK(std::abs(t.back() - t.front() -
                 std::llround(1e6 * static_cast<double>(t.size() - 1) * 12 *
                              sim::kHdl32eFiringCycle_s)) <= 1);
  // tcpdump's reading of the same capture: 1808 packets/s.
  if (run("command -v tcpdump").empty()) {
    FAIL("tcpdump is not installed (scripts/setup.sh installs it)");
  }
  const std::string rate = run("tcpdump -tt -nn -r '" + (out / "sensor/lidar.pcap").string() +
                               "' 'udp dst port 2368' 2>/dev/null | awk 'NR == 1 {a = $1} {b = $1; "
                               "n++} END {printf \"%d %.3f\", n, (n - 1) / (b - a)}'");
  INFO(rate);
  const std::size_t space = rate.find(' ');
  REQUIRE(space != std::string::npos);
  CHECK(std::stoul(rate.substr(0, space)) == t.size());
  CHECK(std::stod(rate.substr(space + 1)) == Approx(1808.45).margin(0.3));
}

namespace {

// A wall of class building at x = 20 and in front of it, at x = 10, a panel of tree canopy over
// y <= 0 (its edge at y = 0, where the beams of azimuth 0 point): their footprints straddle it.
sim::FlatScene panel_before_wall() {
  sim::FlatScene s;
  add_quad(s, {20, -30, -15}, {20, 30, -15}, {20, 30, 15}, {20, -30, 15},
           sim::SemanticClass::kBuilding);
  add_quad(s, {10, -10, -8}, {10, 0, -8}, {10, 0, 8}, {10, -10, 8},
           sim::SemanticClass::kTreeCanopy);
  return s;
}

}  // namespace

TEST_CASE(
    "dual-return packets decode with the project's reader to the simulator's strongest and last "
    "returns") {
  const sim::Raycaster rc(panel_before_wall());
  sim::Hdl32eConfig config;
  config.sub_rays = 16;
  config.return_mode = sim::Hdl32eReturnMode::kDual;
  const sim::LidarScan scan = sim::simulate_revolution(
      rc, [](double) { return Eigen::Isometry3f::Identity(); }, 0.5, config, 3, 0);
  REQUIRE(scan.return_mode == sim::Hdl32eReturnMode::kDual);
  const fs::path f = capture().dir / "dual.pcap";
  {
    sim::VelodynePcapWriter writer(f);
    writer.write(scan, 10.0);
    writer.close();
    CHECK(writer.firings_per_packet() == 6);
    CHECK(writer.packets_written() == (2170 + 5) / 6);
  }
  const std::vector<unsigned char> b = read_bytes(f);
  CHECK(b[kGlobalHeader + kRecordHeader + kPayloadAt + 1204] == 0x39);
  const auto revs = localizer::read_velodyne_pcap(f);
  REQUIRE(revs.size() == 1);
  const localizer::VelodyneRevolution& r = revs[0];
  CHECK(r.dual);
  // (firing, ring) -> the simulator's point in each block: the last block holds the point
  // flagged last, the strongest block the other one (strongest, or second strongest where the
  // strongest is the last), or the last again where there is one.
  using Key = std::pair<long, int>;
  std::map<Key, const sim::LidarPoint*> sim_last, sim_strong;
  std::size_t two_returns = 0;
  for (const sim::LidarPoint& p : scan.points) {
    const Key key{std::lround((p.time_s - sim::hdl32e_laser_time_s(0, sim::hdl32e_laser(p.ring))) /
                              sim::kHdl32eFiringCycle_s),
                  p.ring};
    ((p.returns & sim::LidarPoint::kReturnLast) != 0 ? sim_last : sim_strong)[key] = &p;
  }
  for (const auto& [key, p] : sim_last) {
    if (sim_strong.count(key) != 0) {
      ++two_returns;
    } else {
      sim_strong[key] = p;
    }
  }
  CHECK(two_returns > 10);                                      // beams at the panel's edge
  std::map<Key, std::pair<float, float>> got_last, got_strong;  // (range, intensity)
  for (std::size_t i = 0; i < r.cloud.points.size(); ++i) {
    const long firing = std::lround(
        (r.time_s[i] - sim::hdl32e_laser_time_s(0, sim::hdl32e_laser(r.cloud.ring[i]))) /
        sim::kHdl32eFiringCycle_s);
    const Key key{firing, r.cloud.ring[i]};
    if ((r.returns[i] & localizer::VelodyneRevolution::kLast) != 0)
      got_last[key] = {r.range_m[i], r.cloud.intensity[i]};
    if ((r.returns[i] & localizer::VelodyneRevolution::kStrongest) != 0)
      got_strong[key] = {r.range_m[i], r.cloud.intensity[i]};
  }
  REQUIRE(got_last.size() == sim_last.size());
  REQUIRE(got_strong.size() == sim_strong.size());
  std::size_t bad = 0;
  for (const auto& [key, p] : sim_last) {
    const auto it = got_last.find(key);
    bad += it == got_last.end() || std::abs(it->second.first - p->range_m) > 1e-3f ||
                   it->second.second != p->intensity
               ? 1
               : 0;
  }
  for (const auto& [key, p] : sim_strong) {
    const auto it = got_strong.find(key);
    bad += it == got_strong.end() || std::abs(it->second.first - p->range_m) > 1e-3f ||
                   it->second.second != p->intensity
               ? 1
               : 0;
  }
  CHECK(bad == 0);
  // The frame's PCD holds the strongest return of each beam, as pcap-to-scans writes it.
  sim::write_pcd(capture().dir / "dual.pcd", scan);
  localizer::write_revolution_pcd(capture().dir / "dual_read.pcd", r);
  std::size_t strongest = 0;
  for (const sim::LidarPoint& p : scan.points)
    strongest += (p.returns & sim::LidarPoint::kReturnStrongest) != 0 ? 1 : 0;
  CHECK(strongest < scan.points.size());
  CHECK(pcd_points(capture().dir / "dual.pcd") == strongest);
  CHECK(pcd_points(capture().dir / "dual_read.pcd") == strongest);  // one per beam
}

TEST_CASE(
    "a simulated mission's moving actors are labelled in truth with SemanticKITTI's moving ids and "
    "their instances") {
  const fs::path& out = stream_dataset();
  // truth/actors.csv: every actor at every frame.
  std::ifstream csv(out / "truth/actors.csv");
  std::string line;
  std::getline(csv, line);
  CHECK(line == "frame,t_s,instance,kind,kitti_id,x_m,y_m,z_m,yaw_rad,speed_mps");
  std::map<std::uint32_t, std::uint32_t> kitti_of_instance;
  std::size_t rows = 0;
  while (std::getline(csv, line)) {
    std::vector<std::string> cell;
    for (std::size_t a = 0, b; a <= line.size(); a = b + 1) {
      b = line.find(',', a);
      if (b == std::string::npos) b = line.size();
      cell.push_back(line.substr(a, b - a));
    }
    REQUIRE(cell.size() == 10);
    kitti_of_instance[static_cast<std::uint32_t>(std::stoul(cell[2]))] =
        static_cast<std::uint32_t>(std::stoul(cell[4]));
    CHECK((cell[3] == "vehicle" ? cell[4] == "252" : cell[3] == "pedestrian" && cell[4] == "254"));
    ++rows;
  }
  CHECK(kitti_of_instance.size() == 7);
  CHECK(rows % 7 == 0);
  CHECK(rows >= 7 * 8);  // 7 actors at each of the mission's frames
  // The .label files: actors' points carry their moving id and their own instance.
  std::size_t actor_points = 0;
  for (const auto& entry : fs::directory_iterator(out / "truth/labels")) {
    const std::vector<unsigned char> b = read_bytes(entry.path());
    for (std::size_t i = 0; i + 4 <= b.size(); i += 4) {
      const std::uint32_t v = le32(&b[i]);
      const auto it = kitti_of_instance.find(v >> 16);
      if ((v & 0xFFFFu) >= 252) {
        REQUIRE(it != kitti_of_instance.end());
        REQUIRE((v & 0xFFFFu) == it->second);
        ++actor_points;
      } else {
        REQUIRE(it == kitti_of_instance.end());  // no actor instance with a static class
      }
    }
  }
  CHECK(actor_points > 100);
  std::ifstream yaml(out / "truth/labels.yaml");
  const std::string text((std::istreambuf_iterator<char>(yaml)), {});
  CHECK(text.find("252: moving-car") != std::string::npos);
  CHECK(text.find("254: moving-person") != std::string::npos);
}
