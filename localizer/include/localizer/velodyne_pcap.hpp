#pragma once
// Reads Velodyne HDL-32E captures (pcap or pcapng files of the sensor's UDP data packets) into
// LiDAR revolutions, the first step of converting a real robot's log to a dataset (docs/INTEROP.md,
// docs/DATASET.md "Converting real logs"). Independent of the simulator: the beam table and the
// firing timing are the sensor's published ones (ugvreg/hdl32e.hpp, shared with the simulator as
// a fact about the sensor, not as simulator code); the packet decoding is this reader's own.
//
// Decoding follows the ROS velodyne_pointcloud driver (rawdata.cc) for the HDL-32E, all of whose
// calibration corrections are 0: a return of distance r (2 mm units) from laser l with
// elevation w_l, in a block of azimuth a (0.01 deg, clockwise seen from above), lies at
//     x = r cos(w_l) cos(a),   y = -r cos(w_l) sin(a),   z = r sin(w_l)
// in the LiDAR frame (x forward, y left, z up); ring = rank of w_l, 0 = lowest beam.

#include <cstdint>
#include <filesystem>
#include <vector>

#include "localizer/dataset.hpp"

namespace localizer {

struct VelodynePcapOptions {
  std::uint16_t data_port = 2368;  // UDP destination port of data packets; others are skipped
  double min_range_m = 0.0;        // returns closer than this are dropped (the ROS driver: 0.4)
};

// One revolution: the blocks between two azimuth wrap-arounds (the first and last revolution of
// a capture are usually partial: compare num_firings with 1 / (rotation_hz * 46.08 us)).
struct VelodyneRevolution {
  double t_start_s = 0.0;     // capture clock (s since the Unix epoch) of the first firing
  int num_firings = 0;        // blocks in this revolution, with or without returns
  PointCloud cloud;           // LiDAR frame; ring and intensity filled (one per point)
  std::vector<float> time_s;  // per point, since t_start_s (firing + laser slot)
  std::vector<std::uint16_t> azimuth_centideg;  // per point, the block azimuth
  std::vector<float> range_m;                   // per point
  // Per point, which return of its beam it is: kStrongest, kLast or both. The return-mode byte
  // of its packet decides: 0x38 (last) gives kLast, 0x39 (dual) kStrongest for the odd block,
  // kLast for the even one and both where the two blocks agree, anything else kStrongest.
  std::vector<std::uint8_t> returns;
  static constexpr std::uint8_t kStrongest = 1, kLast = 2;
  bool dual = false;  // some packet of this revolution was in dual-return mode
};

// All revolutions with at least one return, in capture order, from a classic libpcap file
// (microsecond or nanosecond, either byte order) or a pcapng file (what current tcpdump and
// Wireshark write: any number of sections and interfaces, if_tsresol and if_tsoffset honoured).
// A packet's record time is taken as its last firing's time (block k fired 46.08 us * (11 - k)
// earlier); the 1.152 us laser slots are added per point. Dual-return packets (return mode 0x39)
// hold 6 firings of two blocks each (the even one the last return, the odd one the strongest, both
// with the firing's azimuth; block pair j fired 46.08 us * (5 - j) before the record time): a
// beam whose two blocks agree gives one point, else one per non-empty block, the strongest first.
// Throws DatasetError naming the file, the byte offset or packet number and the problem for: a
// missing file, a bad magic, a link type other than Ethernet, a truncated header, record or block,
// a pcapng block whose lengths are malformed or disagree, a packet on an undescribed interface, a
// data packet whose payload is not 1206 bytes, a block flag other than FF EE, or a dual-return
// block pair whose azimuths differ. Non-IPv4, non-UDP and other-port packets and pcapng blocks
// other than packets are skipped.
std::vector<VelodyneRevolution> read_velodyne_pcap(const std::filesystem::path& pcap,
                                                   const VelodynePcapOptions& options = {});

// Writes a revolution as a binary PCD with the dataset's scan fields (x y z intensity ring
// time; docs/DATASET.md): of a dual-return revolution only the strongest returns. Throws
// DatasetError if the file cannot be written or the revolution's per-point arrays differ in size.
void write_revolution_pcd(const std::filesystem::path& pcd, const VelodyneRevolution& revolution);

}  // namespace localizer
