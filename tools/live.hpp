#pragma once
// Live mode (docs/DATASET.md, "Live mode"): what `ugvreg replay` and `ugvreg localize --follow`
// share — a stop requested by Ctrl-C or SIGTERM, appending whole lines to a file that another
// process reads while it grows, and the choice of the next frame when a consumer falls behind.

#include <chrono>
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>

namespace ugvreg {

// While one exists, SIGINT and SIGTERM do not end the process: they set a flag that the command
// checks between frames and while it waits, so it stops after the current frame and leaves
// complete files. The previous handlers are put back by the destructor. One at a time.
class StopOnSignal {
 public:
  StopOnSignal();
  ~StopOnSignal();
  StopOnSignal(const StopOnSignal&) = delete;
  StopOnSignal& operator=(const StopOnSignal&) = delete;

  bool requested() const;
  // The signal that asked to stop ("SIGINT", "SIGTERM"), or "" if none has.
  std::string signal_name() const;
  // Sleeps until `deadline` or until a stop is requested; false if a stop was requested.
  bool sleep_until(std::chrono::steady_clock::time_point deadline) const;
};

// A file opened for appending, each append one write(2) of whole lines: a reader never sees a
// line of it in part, except a last one still without its newline (which live readers ignore).
class AppendFile {
 public:
  explicit AppendFile(const std::filesystem::path& file);  // must exist
  ~AppendFile();
  AppendFile(const AppendFile&) = delete;
  AppendFile& operator=(const AppendFile&) = delete;
  // Throws std::runtime_error naming the file.
  void append(const std::string& lines);

 private:
  std::filesystem::path file_;
  int fd_ = -1;
};

// Copies `from` to `to` through a hidden temporary sibling and a rename, so `to` appears complete
// or not at all. Parent folders of `to` are created. Throws std::runtime_error naming the file.
void copy_file_atomically(const std::filesystem::path& from, const std::filesystem::path& to);

// Which frame a live consumer processes next. `next` is the first frame it has not dealt with,
// `available` how many have arrived. None waiting: nullopt. One waiting: that one. More than one
// waiting (it fell behind): the newest, unless `skip_when_behind` is false; the frames in
// [first_skipped, frame) are then skipped.
struct NextFrame {
  std::size_t frame = 0;
  std::size_t first_skipped = 0;  // == frame when none is skipped
  std::size_t skipped() const { return frame - first_skipped; }
};
std::optional<NextFrame> next_frame(std::size_t next, std::size_t available, bool skip_when_behind);

}  // namespace ugvreg
