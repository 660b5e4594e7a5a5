#pragma once
// `ugvreg pcap-to-scans`: a real robot's HDL-32E capture split into revolutions, the dataset's
// scans/*.pcd and frames.csv (docs/INTEROP.md).

#include <CLI/CLI.hpp>

namespace ugvreg {

void add_pcap_command(CLI::App& app);

}  // namespace ugvreg
