// `ugvreg pcap-to-scans` (cmd_pcap.hpp).
#include "cmd_pcap.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "command.hpp"
#include "localizer/dataset.hpp"
#include "localizer/velodyne_pcap.hpp"
#include "output.hpp"

namespace ugvreg {
namespace {

namespace fs = std::filesystem;

struct PcapToScansArgs {
  fs::path pcap, out;
  int every = 1;
  bool overwrite = false;
};

// A real robot's Velodyne capture -> the dataset's scans/ and frames.csv (docs/INTEROP.md).
// --out may be an existing folder such as a dataset's sensor/: only scans/ and frames.csv are
// written there (scans/ staged and put in place whole, then frames.csv), nothing else touched.
int cmd_pcap_to_scans(const PcapToScansArgs& a) {
  const fs::path &pcap = a.pcap, &out_dir = a.out;
  const int every = a.every;
  const bool overwrite = a.overwrite;
  if (every < 1) throw std::invalid_argument("--every must be >= 1");
  if (out_dir.empty())
    throw OutputError("--out is empty: name the folder to write scans/ and frames.csv into");
  if (fs::exists(out_dir) && !fs::is_directory(out_dir))
    throw OutputError("--out '" + out_dir.string() + "': exists and is not a folder");
  const fs::path frames_file = out_dir / "frames.csv";
  const bool ours = manifest_command(out_dir / "scans") == "pcap-to-scans";
  if (fs::exists(fs::symlink_status(frames_file)) && !ours && !overwrite)
    throw OutputError("--out '" + out_dir.string() +
                      "': frames.csv exists and was not written by `ugvreg pcap-to-scans`; "
                      "pass --overwrite to replace it");
  OutputFolder scans(out_dir / "scans", "pcap-to-scans", {pcap}, overwrite);
  const std::vector<localizer::VelodyneRevolution> revolutions =
      localizer::read_velodyne_pcap(pcap);
  if (revolutions.empty()) throw localizer::DatasetError(pcap, "no complete revolution");
  // A capture starts and ends mid-revolution: partial revolutions (fewer firings than 95 % of
  // the fullest one) are not scans.
  int full_firings = 0;
  for (const auto& r : revolutions) full_firings = std::max(full_firings, r.num_firings);
  std::vector<const localizer::VelodyneRevolution*> complete;
  for (const auto& r : revolutions)
    if (r.num_firings >= 0.95 * full_firings) complete.push_back(&r);
  std::string frames = "index,t_s,scan,image\n";
  int index = 0;
  for (std::size_t k = 0; k < complete.size(); k += static_cast<std::size_t>(every), ++index) {
    char name[64], row[128];
    std::snprintf(name, sizeof name, "%06d.pcd", index);
    localizer::write_revolution_pcd(scans.path(name), *complete[k]);
    std::snprintf(row, sizeof row, "%d,%.6f,scans/%s,\n", index,
                  complete[k]->t_start_s - complete.front()->t_start_s, name);
    frames += row;
  }
  scans.commit();
  write_file_atomically(frames_file, frames);
  std::printf(
      "scans: %s (%d of %zu complete revolutions, %zu partial ones skipped; t_s counts from the "
      "first, at "
      "capture time %.6f s since the Unix epoch)\n",
      out_dir.c_str(), index, complete.size(), revolutions.size() - complete.size(),
      complete.front()->t_start_s);
  return 0;
}

}  // namespace

void add_pcap_command(CLI::App& app) {
  auto pa = std::make_shared<PcapToScansArgs>();
  auto* pcap = app.add_subcommand(
      "pcap-to-scans", "Split an HDL-32E capture into revolutions: scans/*.pcd + frames.csv");
  pcap->add_option("--pcap", pa->pcap, "Capture (classic pcap, UDP port 2368)")
      ->required()
      ->check(CLI::ExistingFile);
  pcap->add_option("--out", pa->out, "Output folder (merge into a dataset's sensor/)")->required();
  pcap->add_option("--every", pa->every, "Keep every n-th revolution (10 Hz -> 1 Hz: 10)");
  pcap->add_flag("--overwrite", pa->overwrite,
                 "Replace scans/ and frames.csv that ugvreg pcap-to-scans did not write");
  pcap->callback([pa] { run_command([&] { return cmd_pcap_to_scans(*pa); }); });
}

}  // namespace ugvreg
