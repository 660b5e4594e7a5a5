// Live mode (docs/DATASET.md, "Live mode"): Dataset::open_growing/refresh on a growing
// frames.csv and slam.txt, the skip rule, the stop on a signal, and through the program:
// `ugvreg replay` into a folder while `ugvreg localize --follow` reads it gives the batch
// command's estimates; SIGTERM to either leaves complete files; a consumer that is behind skips
// to the newest frame and says so. Nothing here asserts how fast anything is.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli.hpp"
#include "flat_map.hpp"
#include "live.hpp"
#include "localizer/dataset.hpp"
#include "temp_dir.hpp"

extern char** environ;

namespace fs = std::filesystem;
using cli::read_text;
using cli::write;
using json = nlohmann::json;

namespace {

const fs::path kRoot = temp_path("test_live");

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

fs::path scratch(const std::string& name) {
  const fs::path p = kRoot / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// --- Growing files by hand ---------------------------------------------------------------
void append(const fs::path& file, const std::string& text) {
  std::ofstream(file, std::ios::binary | std::ios::app) << text;
}

// --- The program, in the background ------------------------------------------------------
// `ugvreg ARGS` as a child process, stdout and stderr into files; killed at the end of the scope
// if it is still running (a failed check never leaves a process behind).
class Child {
 public:
  Child(const std::vector<std::string>& args, const fs::path& log_stem)
      : out_(log_stem.string() + ".out"), err_(log_stem.string() + ".err") {
    std::vector<std::string> copy = args;
    std::string exe = UGVREG_EXE;
    std::vector<char*> argv{exe.data()};
    for (std::string& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, out_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, 2, err_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int rc = posix_spawn(&pid_, exe.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    REQUIRE(rc == 0);
  }
  ~Child() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  void signal(int sig) const { REQUIRE(::kill(pid_, sig) == 0); }
  // Waits for the end (fails the test after a generous while instead of hanging); the exit code,
  // -1 if a signal ended it.
  int finish() {
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::minutes(3);
    int status = 0;
    while (::waitpid(pid_, &status, WNOHANG) == 0) {
      INFO("waiting for ugvreg to end: " << err());
      REQUIRE(std::chrono::steady_clock::now() < give_up);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string out() const { return read_text(out_); }
  std::string err() const { return read_text(err_); }

 private:
  pid_t pid_ = -1;
  fs::path out_, err_;
};

// Waits until `ready()` holds; fails the test (instead of hanging) after a generous while.
template <class Ready>
void wait_for(Ready ready, const std::string& what) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::minutes(3);
  while (!ready()) {
    INFO("waiting for " << what);
    REQUIRE(std::chrono::steady_clock::now() < give_up);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

// The complete lines of a file (its last line counts only with its newline).
std::vector<std::string> complete_lines(const fs::path& file) {
  std::vector<std::string> lines;
  const std::string text = read_text(file);
  std::size_t start = 0;
  for (std::size_t end; (end = text.find('\n', start)) != std::string::npos; start = end + 1)
    lines.push_back(text.substr(start, end - start));
  return lines;
}

std::size_t rows(const fs::path& csv) {
  const std::size_t n = complete_lines(csv).size();
  return n == 0 ? 0 : n - 1;  // the header
}

// Hidden files (temporaries) anywhere below `dir`.
std::vector<std::string> hidden_files(const fs::path& dir) {
  std::vector<std::string> found;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().front() == '.')
      found.push_back(fs::relative(e.path(), dir).string());
  return found;
}

// A tiny simulated mission (60 m site, 26 m route, 14 frames at 1 s) and its batch RANGE estimates.
struct Fixture {
  fs::path dataset, batch, cache;
  std::size_t frames = 0;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    const fs::path dir = scratch("fixture");
    const fs::path scenario =
        write(dir / "tiny.yaml",
              "format: ugvreg-scenario-1\nname: tiny\nseed: 1\n"
              "scene:\n  generate: {seed: 7, size_m: 60, num_vehicles: 4, num_containers: 1}\n"
              "route:\n  waypoints_m: [[14, 30], [30, 30], [30, 42]]\n  speed_mps: 2.0\n"
              "frames: {period_s: 1.0}\ncamera: {width_px: 160, height_px: 120, hfov_deg: 90}\n");
    x.dataset = dir / "ds";
    x.batch = dir / "batch";
    x.cache = dir / "cache";
    const cli::Streams s =
        cli::run("simulate --scenario " + q(scenario) + " --out " + q(x.dataset));
    INFO(s.err);
    REQUIRE(s.exit_code == 0);
    const cli::Streams l = cli::run("localize --method range --cache " + q(x.cache) +
                                    " --dataset " + q(x.dataset) + " --out " + q(x.batch));
    INFO(l.err);
    REQUIRE(l.exit_code == 0);
    x.frames = localizer::Dataset::open(x.dataset).frames().size();
    REQUIRE(x.frames >= 8);
    return x;
  }();
  return f;
}

std::vector<std::string> follow_args(const fs::path& dataset, const fs::path& out,
                                     const std::vector<std::string>& more) {
  std::vector<std::string> args{
      "localize",  "--follow",       "--method", "range",     "--cache", fixture().cache.string(),
      "--dataset", dataset.string(), "--out",    out.string()};
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

json summary(const fs::path& out) { return json::parse(read_text(out / "summary.json")); }

// The output of localize --follow is complete: every file is there and reads back, and they agree
// on the number of frames.
void check_complete_output(const fs::path& out, std::size_t frames) {
  for (const char* name : {"estimates.csv", "online.txt", "full.txt", "frames.csv", "summary.json",
                           "ugvreg-output.json"}) {
    INFO(name);
    CHECK(fs::exists(out / name));
  }
  CHECK(hidden_files(out).empty());
  const json s = summary(out);
  CHECK(s.at("frames").get<std::size_t>() == frames);
  CHECK(rows(out / "estimates.csv") == frames);
  CHECK(rows(out / "frames.csv") == frames);
  CHECK(localizer::read_tum(out / "online.txt").size() == frames);
  CHECK(read_text(out / "estimates.csv").back() == '\n');
}

}  // namespace

// --- Unit level ----------------------------------------------------------------------------

TEST_CASE(
    "next_frame: one waiting is processed, more than one skips to the newest unless told not to") {
  using ugvreg::next_frame;
  CHECK_FALSE(next_frame(0, 0, true));
  CHECK_FALSE(next_frame(5, 5, true));
  CHECK_FALSE(next_frame(5, 5, false));
  const auto one = next_frame(4, 5, true);
  REQUIRE(one);
  CHECK(one->frame == 4);
  CHECK(one->skipped() == 0);
  const auto behind = next_frame(4, 8, true);
  REQUIRE(behind);
  CHECK(behind->frame == 7);
  CHECK(behind->first_skipped == 4);
  CHECK(behind->skipped() == 3);
  const auto queued = next_frame(4, 8, false);
  REQUIRE(queued);
  CHECK(queued->frame == 4);
  CHECK(queued->skipped() == 0);
}

TEST_CASE("Dataset::refresh: a frame counts once its row and its pose are written whole") {
  const fs::path d = write_flat_map_side(scratch("growing"));
  const fs::path csv = d / "sensor/frames.csv", slam = d / "sensor/slam.txt";
  // No frames.csv, no slam.txt yet: the map side opens, with no frame.
  localizer::Dataset ds = localizer::Dataset::open_growing(d);
  CHECK(ds.frames().empty());
  CHECK(ds.aerial().grid.width_px == 40);
  CHECK(ds.refresh() == 0);
  // Half a header, then the header alone.
  append(csv, "index,t_s,sc");
  CHECK(ds.refresh() == 0);
  append(csv, "an,image\n");
  CHECK(ds.refresh() == 0);
  // A row still without its newline is not there yet; with it, but without its pose, neither.
  append(csv, "0,0.0,scans/000000.pcd,");
  CHECK(ds.refresh() == 0);
  append(csv, "\n");
  CHECK(ds.refresh() == 0);
  CHECK(ds.frames().empty());
  append(slam, "# t x y z qx qy qz qw\n0 1 2 0 0 0 0");
  CHECK(ds.refresh() == 0);  // half a pose
  append(slam, " 1\n");
  CHECK(ds.refresh() == 1);
  REQUIRE(ds.frames().size() == 1);
  CHECK(ds.frames()[0].scan == d / "sensor/scans/000000.pcd");
  CHECK(ds.slam()[0].T.translation().x() == 1.0);
  CHECK(ds.refresh() == 0);  // nothing changed
  // Poses may come first (a writer appends the pose, then the row); two rows at once.
  append(slam, "1 1.5 2 0 0 0 0 1\n2 2 2 0 0 0 0 1\n");
  CHECK(ds.refresh() == 0);
  append(csv, "1,1.0,scans/000001.pcd,\n2,2.0,,\n");
  CHECK(ds.refresh() == 2);
  REQUIRE(ds.frames().size() == 3);
  CHECK(ds.frames()[2].scan.empty());
  CHECK(ds.frames()[2].csv_line == 4);
  // A complete dataset from the same files opens as before.
  CHECK(localizer::Dataset::open(d).frames().size() == 3);

  SECTION("a bad new row is an error naming frames.csv and its line; the frames read stay") {
    append(slam, "3 2 2 0 0 0 0 1\n");
    append(csv, "2,3.0,scans/000003.pcd,\n");
    try {
      ds.refresh();
      FAIL("no error");
    } catch (const localizer::DatasetError& e) {
      CHECK(std::string(e.what()).find("frames.csv: line 5: index 2 does not increase") !=
            std::string::npos);
    }
    CHECK(ds.frames().size() == 3);
  }
  SECTION("a pose at another time than its row is an error naming slam.txt") {
    append(slam, "3.5 2 2 0 0 0 0 1\n");
    append(csv, "3,3.0,scans/000003.pcd,\n");
    CHECK_THROWS_WITH(ds.refresh(), Catch::Contains("slam.txt") &&
                                        Catch::Contains("pose 3 is not at its frame's time"));
  }
  SECTION(
      "a frames.csv rewritten at its end, shortened or replaced is an error, not other frames") {
    write(csv,
          "index,t_s,scan,image\n0,0.0,scans/000000.pcd,\n1,1.0,scans/"
          "000001.pcd,\n2,2.5,,\n3,3.0,,\n");
    CHECK_THROWS_WITH(ds.refresh(),
                      Catch::Contains("frames.csv: line 4 changed after it was read"));
    write(csv, "index,t_s,scan,image\n0,0.0,scans/000000.pcd,\n");
    CHECK_THROWS_WITH(ds.refresh(),
                      Catch::Contains("frames.csv: is 45 bytes, shorter than the 77 read before"));
    const fs::path other =
        write(d / "other.csv", read_text(csv) + "1,1.0,scans/000001.pcd,\n2,2.0,,\n3,3.0,,\n");
    fs::rename(other, csv);
    CHECK_THROWS_WITH(ds.refresh(), Catch::Contains("frames.csv: was replaced by another file"));
    CHECK(ds.frames().size() == 3);
  }
  SECTION("a slam.txt rewritten at its end is an error") {
    write(slam, "# t x y z qx qy qz qw\n0 1 2 0 0 0 0 1\n1 1.5 2 0 0 0 0 1\n2 2 2.5 0 0 0 0 1\n");
    CHECK_THROWS_WITH(ds.refresh(), Catch::Contains("slam.txt: line 4 changed after it was read"));
  }
  SECTION("a removed frames.csv is an error") {
    fs::remove(csv);
    CHECK_THROWS_WITH(ds.refresh(), Catch::Contains("frames.csv: disappeared"));
  }
  SECTION("refresh() is for a live dataset only") {
    localizer::Dataset batch = localizer::Dataset::open(d);
    CHECK_THROWS_AS(batch.refresh(), std::logic_error);
  }
  SECTION("a header that is not frames.csv's is an error") {
    const fs::path e = write_flat_map_side(scratch("growing_bad_header"));
    write(e / "sensor/frames.csv", "idx,t\n");
    CHECK_THROWS_WITH(localizer::Dataset::open_growing(e),
                      Catch::Contains("frames.csv") && Catch::Contains("header"));
  }
}

TEST_CASE("Dataset::open is unchanged: a frames.csv without frames is still an error") {
  const fs::path d = write_flat_map_side(scratch("batch_no_frames"));
  write(d / "sensor/frames.csv", "index,t_s,scan,image\n");
  write(d / "sensor/slam.txt", "");
  CHECK_THROWS_WITH(localizer::Dataset::open(d),
                    Catch::Contains("frames.csv") && Catch::Contains("no frames"));
  CHECK(localizer::Dataset::open_growing(d).frames().empty());
  // A last line without its newline is a frame for open() (a finished file), not for
  // open_growing().
  write(d / "sensor/frames.csv", "index,t_s,scan,image\n0,0.0,scans/000000.pcd,");
  write(d / "sensor/slam.txt", "0 0 0 0 0 0 0 1");
  CHECK(localizer::Dataset::open(d).frames().size() == 1);
  CHECK(localizer::Dataset::open_growing(d).frames().empty());
}

TEST_CASE(
    "StopOnSignal: SIGTERM and SIGINT set the flag, cut a sleep short, and the old handler comes "
    "back") {
  struct sigaction before {};
  ::sigaction(SIGTERM, nullptr, &before);
  {
    ugvreg::StopOnSignal stop;
    CHECK_FALSE(stop.requested());
    CHECK(stop.signal_name().empty());
    CHECK(stop.sleep_until(std::chrono::steady_clock::now() + std::chrono::milliseconds(1)));
    ::raise(SIGTERM);  // the process lives on
    CHECK(stop.requested());
    CHECK(stop.signal_name() == "SIGTERM");
    CHECK_FALSE(stop.sleep_until(std::chrono::steady_clock::now() + std::chrono::hours(1)));
  }
  struct sigaction after {};
  ::sigaction(SIGTERM, nullptr, &after);
  CHECK(after.sa_handler == before.sa_handler);
  {
    ugvreg::StopOnSignal stop;
    CHECK_FALSE(stop.requested());  // a new one starts afresh
    ::raise(SIGINT);
    CHECK(stop.signal_name() == "SIGINT");
  }
}

TEST_CASE("AppendFile appends whole lines to an existing file, and names a file it cannot open") {
  const fs::path d = scratch("append");
  const fs::path file = write(d / "rows.csv", "header\n");
  {
    ugvreg::AppendFile rows(file);
    rows.append("1\n");
    CHECK(read_text(file) == "header\n1\n");  // visible at once, before the file is closed
    rows.append("2\n3\n");
  }
  CHECK(read_text(file) == "header\n1\n2\n3\n");
  CHECK_THROWS_WITH(ugvreg::AppendFile(d / "missing.csv"), Catch::Contains("missing.csv"));
}

// --- Through the program -------------------------------------------------------------------

TEST_CASE("replay while localize --follow runs: the same estimates as the batch command") {
  const Fixture& f = fixture();
  const fs::path d = scratch("concurrent");
  const fs::path live = d / "live", out = d / "follow";
  Child replay({"replay", "--dataset", f.dataset.string(), "--out", live.string(), "--rate", "4"},
               d / "replay");
  wait_for([&] { return fs::exists(live / "ugvreg-output.json"); }, "the live folder");
  // From the moment it exists, the live folder is a valid dataset.
  CHECK(localizer::Dataset::open(live).frames().size() >= 1);
  Child follow(follow_args(live, out, {"--no-skip", "--idle-timeout", "3"}), d / "follow");
  const int follow_rc = follow.finish(), replay_rc = replay.finish();
  INFO("replay: " << replay.out() << replay.err() << "\nfollow: " << follow.out() << follow.err());
  REQUIRE(replay_rc == 0);
  REQUIRE(follow_rc == 0);
  CHECK(replay.out().find(std::to_string(f.frames) + " of " + std::to_string(f.frames) +
                          " frames") != std::string::npos);
  // What replay wrote is the dataset's sensor side, file for file (truth/ is not replayed).
  const localizer::Dataset a = localizer::Dataset::open(f.dataset),
                           b = localizer::Dataset::open(live);
  REQUIRE(b.frames().size() == f.frames);
  for (std::size_t k = 0; k < f.frames; ++k) {
    CHECK(read_text(b.frames()[k].scan) == read_text(a.frames()[k].scan));
    CHECK(read_text(b.frames()[k].image) == read_text(a.frames()[k].image));
    CHECK(b.slam()[k].T.matrix() == a.slam()[k].T.matrix());
  }
  CHECK_FALSE(fs::exists(live / "truth"));
  CHECK(read_text(live / "ugvreg-output.json").find("\"replay\"") != std::string::npos);
  CHECK(hidden_files(live).empty());
  // The estimates, byte for byte.
  check_complete_output(out, f.frames);
  CHECK(read_text(out / "estimates.csv") == read_text(f.batch / "estimates.csv"));
  CHECK(read_text(out / "online.txt") == read_text(f.batch / "online.txt"));
  CHECK(read_text(out / "full.txt") == read_text(f.batch / "full.txt"));
  const json s = summary(out);
  CHECK(s.at("frames_skipped") == 0);
  CHECK(s.at("stopped_by") == "idle-timeout");
  CHECK(s.at("latency_ms_median").get<double>() > 0.0);
  CHECK(s.at("latency_ms_p95").get<double>() >= s.at("latency_ms_median").get<double>());
}

TEST_CASE(
    "replay while localize --follow skips when behind: what it processed before a skip is the "
    "batch's, the rest adds up") {
  // Whether this consumer falls behind depends on the machine; what must hold either way: every
  // frame is processed or reported skipped, never both, in order, and the estimates up to the
  // first skip are the batch command's (the localizer is causal).
  const Fixture& f = fixture();
  const fs::path d = scratch("concurrent_skip");
  const fs::path live = d / "live", out = d / "follow";
  Child replay({"replay", "--dataset", f.dataset.string(), "--out", live.string(), "--rate", "8"},
               d / "replay");
  wait_for([&] { return fs::exists(live / "ugvreg-output.json"); }, "the live folder");
  Child follow(follow_args(live, out, {"--idle-timeout", "3"}), d / "follow");
  const int follow_rc = follow.finish(), replay_rc = replay.finish();
  INFO("follow: " << follow.out() << follow.err());
  REQUIRE(replay_rc == 0);
  REQUIRE(follow_rc == 0);
  const json s = summary(out);
  const std::vector<int> skipped = s.at("skipped").get<std::vector<int>>();
  CHECK(s.at("frames_skipped").get<std::size_t>() == skipped.size());
  const std::vector<std::string> batch = complete_lines(f.batch / "estimates.csv"),
                                 mine = complete_lines(out / "estimates.csv");
  REQUIRE(mine.size() >= 2);
  CHECK(mine.size() - 1 + skipped.size() == f.frames);
  check_complete_output(out, mine.size() - 1);
  std::vector<int> processed;
  for (std::size_t k = 1; k < mine.size(); ++k) processed.push_back(std::stoi(mine[k]));
  std::vector<int> all(processed);
  all.insert(all.end(), skipped.begin(), skipped.end());
  std::sort(all.begin(), all.end());
  for (std::size_t k = 0; k < all.size(); ++k) CHECK(all[k] == static_cast<int>(k));
  CHECK(std::is_sorted(processed.begin(), processed.end()));
  const int first_skip = skipped.empty() ? static_cast<int>(f.frames) : skipped.front();
  for (std::size_t k = 1; k < mine.size() && processed[k - 1] < first_skip; ++k)
    CHECK(mine[k] == batch[k]);
  if (skipped.empty())
    CHECK(read_text(out / "estimates.csv") == read_text(f.batch / "estimates.csv"));
  else
    CHECK(follow.err().find("skipped") != std::string::npos);
}

TEST_CASE(
    "localize --follow on a complete dataset: all frames wait at once, so it skips to the newest "
    "and says so") {
  const Fixture& f = fixture();
  const fs::path d = scratch("complete_skip");
  const fs::path out = d / "follow";
  Child follow(follow_args(f.dataset, out, {"--idle-timeout", "1"}), d / "follow");
  REQUIRE(follow.finish() == 0);
  INFO(follow.out() << follow.err());
  const int last = static_cast<int>(f.frames) - 1;
  CHECK(follow.err().find("skipped " + std::to_string(last) + " (frame 0.." +
                          std::to_string(last - 1) + "), processing frame " +
                          std::to_string(last)) != std::string::npos);
  check_complete_output(out, 1);
  const json s = summary(out);
  std::vector<int> expected(static_cast<std::size_t>(last));
  for (int k = 0; k < last; ++k) expected[static_cast<std::size_t>(k)] = k;
  CHECK(s.at("skipped").get<std::vector<int>>() == expected);
  CHECK(s.at("frames_skipped") == last);
  CHECK(s.at("frames_arrived") == f.frames);
  CHECK(s.at("skip_when_behind") == true);
  const std::vector<std::string> rows_written = complete_lines(out / "estimates.csv");
  REQUIRE(rows_written.size() == 2);
  CHECK(std::stoi(rows_written[1]) == last);
  // With --no-skip the same dataset gives the batch command's estimates.
  const fs::path all = d / "follow_all";
  Child queue(follow_args(f.dataset, all, {"--no-skip", "--idle-timeout", "1"}), d / "follow_all");
  REQUIRE(queue.finish() == 0);
  CHECK(read_text(all / "estimates.csv") == read_text(f.batch / "estimates.csv"));
  CHECK(summary(all).at("frames_skipped") == 0);
}

TEST_CASE("SIGTERM to replay mid-way leaves a valid dataset of the frames written so far") {
  const Fixture& f = fixture();
  const fs::path d = scratch("replay_sigterm");
  const fs::path live = d / "live";
  // Half real time: a frame every 2 s, so the signal comes long before the end.
  Child replay({"replay", "--dataset", f.dataset.string(), "--out", live.string(), "--rate", "0.5"},
               d / "replay");
  wait_for(
      [&] {
        return fs::exists(live / "sensor/frames.csv") && rows(live / "sensor/frames.csv") >= 2;
      },
      "two frames");
  replay.signal(SIGTERM);
  REQUIRE(replay.finish() == 0);
  INFO(replay.out() << replay.err());
  CHECK(replay.out().find("stopped by SIGTERM") != std::string::npos);
  const std::string csv = read_text(live / "sensor/frames.csv");
  CHECK(csv.back() == '\n');
  const localizer::Dataset ds = localizer::Dataset::open(live);
  const std::size_t n = ds.frames().size();
  CHECK(n >= 2);
  CHECK(n < f.frames);
  CHECK(replay.out().find(std::to_string(n) + " of " + std::to_string(f.frames) + " frames") !=
        std::string::npos);
  const localizer::Dataset source = localizer::Dataset::open(f.dataset);
  for (std::size_t k = 0; k < n; ++k) {
    CHECK(read_text(ds.frames()[k].scan) == read_text(source.frames()[k].scan));
    CHECK(ds.load_frame(k).scan->points.size() == source.load_frame(k).scan->points.size());
  }
  CHECK(hidden_files(live).empty());
  // It stays an output of replay: replaying into it again needs no --overwrite.
  const cli::Streams again =
      cli::run("replay --rate 1000 --dataset " + q(f.dataset) + " --out " + q(live));
  INFO(again.err);
  CHECK(again.exit_code == 0);
  CHECK(localizer::Dataset::open(live).frames().size() == f.frames);
}

TEST_CASE("SIGTERM to localize --follow mid-way leaves complete output files") {
  const Fixture& f = fixture();
  const fs::path d = scratch("follow_sigterm");
  const fs::path live = d / "live", out = d / "follow";
  Child replay({"replay", "--dataset", f.dataset.string(), "--out", live.string(), "--rate", "0.5"},
               d / "replay");
  wait_for([&] { return fs::exists(live / "ugvreg-output.json"); }, "the live folder");
  Child follow(follow_args(live, out, {"--no-skip", "--idle-timeout", "0"}), d / "follow");
  wait_for([&] { return fs::exists(out / "estimates.csv") && rows(out / "estimates.csv") >= 2; },
           "two estimates");
  CHECK_FALSE(fs::exists(out / "summary.json"));  // still running: summary.json comes last
  follow.signal(SIGTERM);
  REQUIRE(follow.finish() == 0);
  INFO(follow.out() << follow.err());
  const json s = summary(out);
  CHECK(s.at("stopped_by") == "SIGTERM");
  const std::size_t n = s.at("frames").get<std::size_t>();
  CHECK(n >= 2);
  CHECK(n < f.frames);
  check_complete_output(out, n);
  // The estimates so far are the batch command's first n.
  const std::vector<std::string> batch = complete_lines(f.batch / "estimates.csv"),
                                 mine = complete_lines(out / "estimates.csv");
  REQUIRE(mine.size() == n + 1);
  for (std::size_t k = 0; k <= n; ++k) CHECK(mine[k] == batch[k]);
  replay.signal(SIGTERM);
  CHECK(replay.finish() == 0);
}

TEST_CASE(
    "localize --follow: a bad row mid-way ends it with the error, and complete files for the "
    "frames before") {
  const Fixture& f = fixture();
  const fs::path d = scratch("follow_bad_row");
  const fs::path live = d / "live", out = d / "follow";
  REQUIRE(
      cli::run("replay --rate 1000 --dataset " + q(f.dataset) + " --out " + q(live)).exit_code ==
      0);
  // Keep the first three frames, then append a row whose index does not increase.
  const std::vector<std::string> csv = complete_lines(live / "sensor/frames.csv");
  write(live / "sensor/frames.csv", csv[0] + "\n" + csv[1] + "\n" + csv[2] + "\n" + csv[3] + "\n");
  Child follow(follow_args(live, out, {"--no-skip", "--idle-timeout", "0"}), d / "follow");
  wait_for([&] { return fs::exists(out / "estimates.csv") && rows(out / "estimates.csv") == 3; },
           "three estimates");
  append(live / "sensor/frames.csv", "1,3.5,scans/000003.pcd,\n");
  const int rc = follow.finish();
  INFO(follow.out() << follow.err());
  CHECK(rc == 1);
  CHECK(follow.err().find("ugvreg: error:") != std::string::npos);
  CHECK(follow.err().find("frames.csv: line 5: index 1 does not increase") != std::string::npos);
  check_complete_output(out, 3);
  CHECK(summary(out).at("stopped_by") == "error");
  CHECK(summary(out).at("error").get<std::string>().find("line 5") != std::string::npos);
}

TEST_CASE("replay and localize --follow refuse bad input up front and write nothing") {
  const Fixture& f = fixture();
  const fs::path d = scratch("refused");
  const fs::path live = d / "live";
  // A rate that is not positive: a command-line error.
  cli::Streams r = cli::run("replay --rate 0 --dataset " + q(f.dataset) + " --out " + q(live));
  CHECK(r.exit_code == 2);
  CHECK(r.err.find("--rate") != std::string::npos);
  // Into the dataset itself, or an unrelated non-empty folder.
  r = cli::run("replay --dataset " + q(f.dataset) + " --out " + q(f.dataset / "sensor"));
  CHECK(r.exit_code == 1);
  CHECK(r.err.find("inside the input") != std::string::npos);
  write(d / "notes/readme.txt", "mine");
  r = cli::run("replay --dataset " + q(f.dataset) + " --out " + q(d / "notes"));
  CHECK(r.exit_code == 1);
  CHECK(r.err.find("was not written by ugvreg") != std::string::npos);
  CHECK(read_text(d / "notes/readme.txt") == "mine");
  // A dataset whose frames.csv names a missing scan, or a path outside sensor/: the file and
  // line are named before anything is written.
  const fs::path broken = d / "broken";
  fs::create_directories(broken);
  fs::copy(f.dataset / "sensor", broken / "sensor", fs::copy_options::recursive);
  fs::remove(broken / "sensor/scans/000005.pcd");
  r = cli::run("replay --rate 1000 --dataset " + q(broken) + " --out " + q(live));
  CHECK(r.exit_code == 1);
  CHECK(r.err.find("000005.pcd: file not found (named on frames.csv line 7)") != std::string::npos);
  CHECK_FALSE(fs::exists(live));
  std::string text = read_text(broken / "sensor/frames.csv");
  text.replace(text.find("scans/000005.pcd"), 16, "../000005.pcd");
  write(broken / "sensor/frames.csv", text);
  r = cli::run("replay --rate 1000 --dataset " + q(broken) + " --out " + q(live));
  CHECK(r.exit_code == 1);
  CHECK(r.err.find("line 7: path '../000005.pcd' lies outside sensor/") != std::string::npos);
  CHECK_FALSE(fs::exists(live));
  // --follow where no frame ever comes: an error after the idle time, and no output.
  const fs::path empty = write_flat_map_side(d / "empty");
  write(empty / "sensor/frames.csv", "index,t_s,scan,image\n");
  r = cli::run("localize --follow --method range --cache '' --idle-timeout 0.5 --dataset " +
               q(empty) + " --out " + q(d / "est"));
  CHECK(r.exit_code == 1);
  CHECK(r.err.find("frames.csv: no frame arrived within --idle-timeout") != std::string::npos);
  CHECK_FALSE(fs::exists(d / "est"));
  // Options that belong to --follow, or do not go with it.
  r = cli::run("localize --method range --no-skip --dataset " + q(f.dataset) + " --out " +
               q(d / "est"));
  CHECK(r.exit_code == 2);
  r = cli::run("localize --follow --heatmaps 1 --method range --dataset " + q(f.dataset) +
               " --out " + q(d / "est"));
  CHECK(r.exit_code == 2);
  CHECK_FALSE(fs::exists(d / "est"));
  CHECK(hidden_files(d).empty());
}
