#include "output.hpp"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <ctime>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "provenance.hpp"

namespace ugvreg {
namespace fs = std::filesystem;

namespace {

fs::path normal(const fs::path& p) { return fs::weakly_canonical(fs::absolute(p)); }

// `inner` is `outer` or lies inside it (both normalised).
bool within(const fs::path& inner, const fs::path& outer) {
  auto i = inner.begin();
  for (auto o = outer.begin(); o != outer.end(); ++o, ++i) {
    if (o->empty()) continue;  // a trailing separator
    if (i == inner.end() || *i != *o) return false;
  }
  return true;
}

// The folder's own path without a trailing separator.
fs::path folder_path(const fs::path& out) {
  fs::path p = fs::absolute(out).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p;
}

bool process_alive(long pid) {
  if (pid <= 0) return false;
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

}  // namespace

std::string manifest_command(const fs::path& dir) {
  std::ifstream in(dir / kManifestName);
  if (!in) return "";
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || !j.contains("command") || !j["command"].is_string()) return "";
  return j["command"].get<std::string>();
}

void check_output(const fs::path& out, const std::string& command,
                  const std::vector<fs::path>& inputs, bool overwrite) {
  if (out.empty()) throw OutputError("--out is empty: name the folder to write");
  const fs::path abs = normal(out);
  const std::string where = "--out " + quoted(out) + ": ";
  if (within(normal(fs::current_path()), abs))
    throw OutputError(where +
                      "is the current folder or one of its parents; name a folder to write");
  for (const fs::path& input : inputs) {
    if (input.empty()) continue;
    const fs::path in = normal(input);
    if (in == abs)
      throw OutputError(where + "is the input " + quoted(input) + "; name another folder");
    if (within(abs, in))
      throw OutputError(where + "is inside the input " + quoted(input) +
                        "; name a folder outside it");
    if (within(in, abs))
      throw OutputError(where + "contains the input " + quoted(input) + "; name another folder");
  }
  std::error_code ec;
  const fs::file_status status = fs::status(abs, ec);
  if (!fs::exists(status)) return;
  if (!fs::is_directory(status))
    throw OutputError(where + "exists and is not a folder; ugvreg does not replace files");
  if (fs::is_empty(abs, ec) || overwrite) return;
  const std::string writer = manifest_command(abs);
  if (writer == command) return;
  throw OutputError(where + "is not empty and " +
                    (writer.empty()
                         ? std::string("was not written by ugvreg (no ") + kManifestName + ")"
                         : "holds the output of `ugvreg " + writer + "`") +
                    "; name a new folder, or pass --overwrite to replace it");
}

void check_output_file(const fs::path& file, const std::vector<fs::path>& inputs, bool overwrite) {
  if (file.empty()) throw OutputError("--out is empty: name the file to write");
  const std::string where = "--out " + quoted(file) + ": ";
  const fs::path abs = normal(file);
  for (const fs::path& input : inputs) {
    if (!input.empty() && within(abs, normal(input)))
      throw OutputError(where + "is or lies inside the input " + quoted(input) +
                        "; name a file outside it");
  }
  std::error_code ec;
  const fs::file_status status = fs::status(abs, ec);
  if (fs::is_directory(status)) throw OutputError(where + "is a folder; name the file to write");
  if (fs::exists(status) && !overwrite)
    throw OutputError(where + "exists; pass --overwrite to replace it");
}

int recover_stale(const fs::path& out) {
  const fs::path dir = folder_path(out);
  const fs::path parent = dir.parent_path();
  const std::string name = dir.filename().string();
  std::error_code ec;
  if (name.empty() || !fs::is_directory(parent, ec)) return 0;
  int recovered = 0;
  std::vector<fs::path> stale;
  for (const fs::directory_entry& e : fs::directory_iterator(parent, ec)) stale.push_back(e.path());
  for (const fs::path& p : stale) {
    // .NAME.partial-PID[...] and .NAME.old-PID, also nested stagings
    // (..NAME.partial-PID.partial-PID).
    std::string s = p.filename().string();
    const std::size_t dots = s.find_first_not_of('.');
    if (dots == 0 || dots == std::string::npos || s.compare(dots, name.size() + 1, name + ".") != 0)
      continue;
    s = s.substr(dots + name.size() + 1);
    const bool partial = s.rfind("partial-", 0) == 0, old = s.rfind("old-", 0) == 0;
    if (!partial && !old) continue;
    const std::string digits = s.substr(partial ? 8 : 4);
    std::size_t used = 0;
    long pid = 0;
    try {
      pid = std::stol(digits, &used);
    } catch (const std::exception&) {
      continue;
    }
    if (used == 0 || (old && used != digits.size()) || pid == ::getpid() || process_alive(pid))
      continue;
    if (old && !fs::exists(fs::symlink_status(dir, ec))) {
      fs::rename(p, dir, ec);  // the output a dead process had moved aside: put it back
    } else {
      fs::remove_all(p, ec);
    }
    recovered += ec ? 0 : 1;
  }
  return recovered;
}

OutputFolder::OutputFolder(fs::path out, std::string command, const std::vector<fs::path>& inputs,
                           bool overwrite)
    : command_(std::move(command)) {
  check_output(out, command_, inputs, overwrite);
  out_ = folder_path(out);
  recover_stale(out_);
  staging_ = out_.parent_path() /
             ("." + out_.filename().string() + ".partial-" + std::to_string(::getpid()));
  fs::remove_all(staging_);
}

OutputFolder::~OutputFolder() {
  if (committed_) return;
  std::error_code ignored;
  fs::remove_all(staging_, ignored);
}

fs::path OutputFolder::path(const fs::path& relative) const {
  const fs::path p =
      staging_ / relative;  // the parents of --out too: nothing is created before output exists
  fs::create_directories(p.parent_path());
  return p;
}

void OutputFolder::commit() {
  if (!fs::is_directory(staging_))
    throw std::runtime_error(out_.string() + ": the command wrote nothing");
  char stamp[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  nlohmann::json manifest = provenance_json();  // ugvreg_version, git_commit, git_modified
  manifest["command"] = command_;
  manifest["written_utc"] = stamp;
  write_file_atomically(staging_ / kManifestName, manifest.dump(2) + "\n");
  // Two renames: `out` is always either the old output or the new one, never half of either.
  const fs::path old =
      out_.parent_path() / ("." + out_.filename().string() + ".old-" + std::to_string(::getpid()));
  std::error_code ec;
  const bool had_old = fs::exists(fs::symlink_status(out_, ec));
  if (had_old) fs::rename(out_, old);
  try {
    fs::rename(staging_, out_);
  } catch (...) {
    if (had_old) fs::rename(old, out_, ec);
    throw;
  }
  committed_ = true;
  if (had_old) fs::remove_all(old, ec);
}

void write_file_atomically(const fs::path& file, const std::string& text) {
  const fs::path tmp =
      file.parent_path() / ("." + file.filename().string() + ".tmp-" + std::to_string(::getpid()));
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw std::runtime_error(file.string() + ": cannot be written");
    out << text;
    out.close();
    if (!out) {
      std::error_code ignored;
      fs::remove(tmp, ignored);
      throw std::runtime_error(file.string() + ": write failed (disk full?)");
    }
  }
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(file.string() + ": cannot be replaced: " + ec.message());
  }
}

}  // namespace ugvreg
