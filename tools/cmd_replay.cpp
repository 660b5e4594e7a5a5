// `ugvreg replay --dataset D --out LIVE [--rate R]`: LIVE is a dataset that grows as a robot's
// logger would write it (docs/DATASET.md, "Live mode"):
//   1. the map side and everything static (sensor/aerial/, sensor/calibration.yaml) and the first
//      frame are written into a staging folder that becomes LIVE in one rename (output.hpp), so
//      LIVE is a valid dataset from the moment it exists;
//   2. frame k at (t_k - t_0) / R seconds after that: its scan and image (each through a
//      temporary name and a rename), its slam.txt line, and last its frames.csv row, each line
//      appended with a single write, so a row appears only once everything it names is complete.
// truth/ and sensor/lidar.pcap are not replayed. SIGINT/SIGTERM stop it after the current frame:
// LIVE stays a valid dataset of the frames written so far.

#include "cmd_replay.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>

#include "cmd_segment.hpp"
#include "live.hpp"
#include "localizer/dataset.hpp"
#include "output.hpp"

namespace ugvreg {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

struct ReplayArgs {
  fs::path dataset, out;
  double rate = 1.0;
  bool overwrite = false;
};

std::vector<std::string> read_lines(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw localizer::DatasetError(file, "cannot be opened");
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  if (in.bad()) throw localizer::DatasetError(file, "read failed");
  return lines;
}

// What replay writes of one frame: its row and SLAM line as the dataset has them (so that they
// read back to the same values), and the files the row names, relative to sensor/.
struct ReplayFrame {
  std::string row, slam_line;
  std::vector<fs::path> files;  // relative to sensor/
};

std::vector<ReplayFrame> replay_frames(const localizer::Dataset& dataset) {
  const fs::path sensor = dataset.dir() / "sensor", csv = sensor / "frames.csv",
                 slam_file = sensor / "slam.txt";
  const std::vector<std::string> rows = read_lines(csv);
  std::vector<std::string> poses;  // the data lines of slam.txt, as read_tum counts them
  for (const std::string& line : read_lines(slam_file)) {
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first != std::string::npos && line[first] != '#') poses.push_back(line);
  }
  const std::size_t n = dataset.frames().size();
  if (poses.size() != n)  // Dataset::open has checked this; the files changed since
    throw localizer::DatasetError(slam_file, "changed while it was read");
  std::vector<ReplayFrame> frames(n);
  for (std::size_t k = 0; k < n; ++k) {
    const localizer::Frame& f = dataset.frames()[k];
    if (f.csv_line == 0 || f.csv_line > rows.size())
      throw localizer::DatasetError(csv, "changed while it was read");
    ReplayFrame& r = frames[k];
    r.row = rows[f.csv_line - 1];
    r.slam_line = poses[k];
    std::vector<std::string> cols;
    std::stringstream split(r.row);
    for (std::string col; std::getline(split, col, ',');) cols.push_back(col);
    const std::string at = "line " + std::to_string(f.csv_line) + ": ";
    if (cols.size() < 3) throw localizer::DatasetError(csv, at + "changed while it was read");
    for (std::size_t c = 2; c < cols.size(); ++c) {
      std::string p = cols[c];
      p.erase(0, p.find_first_not_of(" \t"));
      p.erase(p.find_last_not_of(" \t") + 1);
      if (p.empty()) continue;
      const fs::path rel = fs::path(p).lexically_normal();
      const std::string first = rel.begin() == rel.end() ? std::string() : rel.begin()->string();
      if (rel.empty() || first == ".." || first == "." || rel.is_absolute())
        throw localizer::DatasetError(
            csv, at + "path '" + p +
                     "' lies outside sensor/; replay writes only inside --out's sensor/");
      if (first == "aerial" || rel == "frames.csv" || rel == "slam.txt" ||
          rel == "calibration.yaml")
        throw localizer::DatasetError(
            csv, at + "path '" + p + "' names a file that replay writes itself");
      const fs::path source = sensor / rel;
      std::error_code ec;
      if (!fs::is_regular_file(source, ec))
        throw localizer::DatasetError(
            source, "file not found (named on frames.csv line " + std::to_string(f.csv_line) + ")");
      r.files.push_back(rel);
    }
  }
  return frames;
}

int cmd_replay(const ReplayArgs& a) {
  if (!(a.rate > 0.0) || !std::isfinite(a.rate))
    throw std::invalid_argument("--rate must be a positive number");
  OutputFolder out(a.out, "replay", {a.dataset}, a.overwrite);
  const localizer::Dataset dataset = localizer::Dataset::open(a.dataset);
  const std::vector<ReplayFrame> frames = replay_frames(dataset);
  const fs::path source = a.dataset / "sensor";
  StopOnSignal stop;  // from here on, Ctrl-C / SIGTERM stop after the current frame

  // 1. The static side and the first frame, staged and put in place whole.
  {
    std::error_code ec;
    fs::copy(source / "aerial", out.path("sensor/aerial"), fs::copy_options::recursive, ec);
    if (ec)
      throw std::runtime_error((source / "aerial").string() + ": cannot be copied (" +
                               ec.message() + ")");
    fs::copy_file(source / "calibration.yaml", out.path("sensor/calibration.yaml"), ec);
    if (ec)
      throw std::runtime_error((source / "calibration.yaml").string() + ": cannot be copied (" +
                               ec.message() + ")");
    for (const fs::path& rel : frames[0].files)
      copy_file_atomically(source / rel, out.path("sensor" / rel));
    write_file_atomically(out.path("sensor/slam.txt"),
                          "# t x y z qx qy qz qw\n" + frames[0].slam_line + "\n");
    write_file_atomically(out.path("sensor/frames.csv"),
                          "index,t_s,scan,image\n" + frames[0].row + "\n");
  }
  if (stop.requested()) {
    std::fprintf(stderr, "replay: stopped by %s before writing anything\n",
                 stop.signal_name().c_str());
    return 0;  // the staging folder goes with `out`
  }
  out.commit();
  const auto t_start = Clock::now();
  const fs::path live = out.out() / "sensor";

  // 2. Each further frame at its time.
  AppendFile slam(live / "slam.txt"), rows(live / "frames.csv");
  const bool tty = ::isatty(2) != 0;
  const std::size_t n = frames.size();
  const double t0 = dataset.frames()[0].t_s;
  std::size_t written = 1;
  for (std::size_t k = 1; k < n; ++k) {
    const double due_s =
        std::min((dataset.frames()[k].t_s - t0) / a.rate, 1e9);  // a tiny rate: no overflow
    const auto due =
        t_start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(due_s));
    if (!stop.sleep_until(due)) break;
    for (const fs::path& rel : frames[k].files) copy_file_atomically(source / rel, live / rel);
    slam.append(frames[k].slam_line + "\n");
    rows.append(frames[k].row + "\n");  // last: the frame is complete
    written = k + 1;
    if (tty)
      std::fprintf(stderr, "\rreplay %5zu/%zu frames", written, n);
    else if (written % std::max<std::size_t>(1, n / 10) == 0 || written == n)
      std::fprintf(stderr, "replay %zu/%zu frames\n", written, n);
  }
  if (tty) std::fprintf(stderr, "\n");
  const std::string stopped = stop.signal_name();
  std::printf("live dataset: %s (%zu of %zu frames at rate %g%s)\n", out.out().c_str(), written, n,
              a.rate, stopped.empty() ? "" : ("; stopped by " + stopped).c_str());
  return 0;
}

}  // namespace

void add_replay_command(CLI::App& app) {
  auto ra = std::make_shared<ReplayArgs>();
  auto* replay = app.add_subcommand(
      "replay", "Write a dataset's frames into a new folder at their real times (live mode)");
  replay
      ->add_option("--dataset", ra->dataset,
                   "Dataset folder to replay (sensor/ only; truth/ is not replayed)")
      ->required()
      ->check(CLI::ExistingDirectory);
  replay->add_option("--out", ra->out, "Live dataset folder to write")->required();
  replay->add_option("--rate", ra->rate, "Speed: 1 = real time, 2 = twice as fast")
      ->check(CLI::PositiveNumber);
  replay->add_flag("--overwrite", ra->overwrite,
                   "Replace a non-empty --out that ugvreg replay did not write");
  replay->callback([ra] { run_command([&] { return cmd_replay(*ra); }); });
}

}  // namespace ugvreg
