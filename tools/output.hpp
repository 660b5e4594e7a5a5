#pragma once
// The output policy of every ugvreg command (docs/RELIABILITY.md): ugvreg never deletes or
// replaces what it did not write.
//   - `--out` must be a new folder, an empty one, or an earlier output of the same command
//     (marked by the ugvreg-output.json manifest that every command writes); anything else
//     needs --overwrite.
//   - Never the current folder or one of its parents, never a regular file, never an input of
//     the command or a folder inside or around one, whatever --overwrite says.
//   - Everything is written into a hidden sibling staging folder (.NAME.partial-PID) that is
//     renamed onto `--out` only when the command has succeeded; an earlier output is moved
//     aside (.NAME.old-PID) and removed only after the new one is in place.
//   - Staging folders of dead processes (a kill -9, a power cut) are removed by the next
//     command writing the same output; an output moved aside by a process that died before
//     putting the new one in place is put back.

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace ugvreg {

// A request that the policy refuses; the message names the folder and the reason.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr const char* kManifestName = "ugvreg-output.json";

// Throws OutputError if `command` may not write `out` (see above). `inputs` are the files and
// folders the command reads.
void check_output(const std::filesystem::path& out, const std::string& command,
                  const std::vector<std::filesystem::path>& inputs, bool overwrite);

// The same for a command whose output is one file: never empty, a folder or an input (or inside
// one); an existing file is replaced only with `overwrite`.
void check_output_file(const std::filesystem::path& file,
                       const std::vector<std::filesystem::path>& inputs, bool overwrite);

// The command that wrote `dir` according to its manifest, or "" (no manifest, or unreadable).
std::string manifest_command(const std::filesystem::path& dir);

// Removes the staging folders of dead processes next to `out` and puts back an output that a
// dead process had moved aside. Returns the number of folders removed or restored.
int recover_stale(const std::filesystem::path& out);

class OutputFolder {
 public:
  // Checks the policy, recovers stale folders, and reserves the staging folder (created on
  // the first path() call, or by a writer that creates it itself, such as sim::simulate).
  OutputFolder(std::filesystem::path out, std::string command,
               const std::vector<std::filesystem::path>& inputs, bool overwrite);
  ~OutputFolder();  // removes the staging folder unless committed
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  const std::filesystem::path& staging() const { return staging_; }
  const std::filesystem::path& out() const { return out_; }
  // `relative` inside the staging folder; parent folders are created.
  std::filesystem::path path(const std::filesystem::path& relative) const;
  // Writes the manifest and puts the staging folder in place of `out`.
  void commit();

 private:
  std::filesystem::path out_, staging_;
  std::string command_;
  bool committed_ = false;
};

// Writes `text` to `file` through a temporary sibling and a rename: the file is either its old
// self or complete. Throws std::runtime_error naming the file.
void write_file_atomically(const std::filesystem::path& file, const std::string& text);

}  // namespace ugvreg
