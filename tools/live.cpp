#include "live.hpp"

#include <fcntl.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace ugvreg {
namespace fs = std::filesystem;

namespace {

volatile sig_atomic_t g_stop_signal = 0;  // the signal that asked to stop, 0 if none
std::atomic<bool> g_installed{false};
struct sigaction g_previous_int, g_previous_term;

extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }

std::string errno_text() { return std::strerror(errno); }

}  // namespace

StopOnSignal::StopOnSignal() {
  if (g_installed.exchange(true)) throw std::logic_error("StopOnSignal: one at a time");
  g_stop_signal = 0;
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: a sleep is cut short by the signal
  ::sigaction(SIGINT, &action, &g_previous_int);
  ::sigaction(SIGTERM, &action, &g_previous_term);
}

StopOnSignal::~StopOnSignal() {
  ::sigaction(SIGINT, &g_previous_int, nullptr);
  ::sigaction(SIGTERM, &g_previous_term, nullptr);
  g_installed = false;
}

bool StopOnSignal::requested() const { return g_stop_signal != 0; }

std::string StopOnSignal::signal_name() const {
  switch (g_stop_signal) {
    case 0:
      return "";
    case SIGINT:
      return "SIGINT";
    case SIGTERM:
      return "SIGTERM";
    default:
      return "signal " + std::to_string(static_cast<int>(g_stop_signal));
  }
}

bool StopOnSignal::sleep_until(std::chrono::steady_clock::time_point deadline) const {
  // In slices: a signal that another thread receives, or one that comes between the check and
  // the sleep, delays the stop by one slice at most.
  constexpr auto kSlice = std::chrono::milliseconds(20);
  while (!requested()) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return true;
    const auto wait = std::min<std::chrono::steady_clock::duration>(deadline - now, kSlice);
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(wait).count();
    struct timespec ts {};
    ts.tv_sec = static_cast<time_t>(ns / 1000000000);
    ts.tv_nsec = static_cast<long>(ns % 1000000000);
    ::nanosleep(&ts, nullptr);  // EINTR: the loop checks the flag
  }
  return false;
}

AppendFile::AppendFile(const fs::path& file) : file_(file) {
  fd_ = ::open(file.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd_ < 0)
    throw std::runtime_error(file.string() + ": cannot be opened for appending (" + errno_text() +
                             ")");
}

AppendFile::~AppendFile() {
  if (fd_ >= 0) ::close(fd_);
}

void AppendFile::append(const std::string& lines) {
  std::size_t done = 0;
  while (done < lines.size()) {
    const ssize_t n = ::write(fd_, lines.data() + done, lines.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw std::runtime_error(file_.string() + ": write failed (" + errno_text() + ")");
    done += static_cast<std::size_t>(n);
  }
}

void copy_file_atomically(const fs::path& from, const fs::path& to) {
  const fs::path tmp =
      to.parent_path() / ("." + to.filename().string() + ".tmp-" + std::to_string(::getpid()));
  std::error_code ec;
  fs::create_directories(to.parent_path(), ec);
  if (ec)
    throw std::runtime_error(to.parent_path().string() + ": cannot be created (" + ec.message() +
                             ")");
  fs::copy_file(from, tmp, fs::copy_options::overwrite_existing, ec);
  if (!ec) fs::rename(tmp, to, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw std::runtime_error(to.string() + ": cannot be written from " + from.string() + " (" +
                             ec.message() + ")");
  }
}

std::optional<NextFrame> next_frame(std::size_t next, std::size_t available,
                                    bool skip_when_behind) {
  if (next >= available) return std::nullopt;
  NextFrame n;
  n.first_skipped = next;
  n.frame = skip_when_behind ? available - 1 : next;
  if (!skip_when_behind) n.first_skipped = n.frame;
  return n;
}

}  // namespace ugvreg
