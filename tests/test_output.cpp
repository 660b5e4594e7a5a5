// The output policy (tools/output.hpp): nothing a user had is deleted or replaced, outputs
// appear whole or not at all, and what a killed process left behind is cleaned up or put back.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "output.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using ugvreg::OutputError;
using ugvreg::OutputFolder;

namespace {

const fs::path kRoot = temp_path("test_output");

fs::path fresh(const std::string& name) {
  const fs::path p = kRoot / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

void write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

std::string read(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string refusal(const fs::path& out, const std::string& command,
                    const std::vector<fs::path>& inputs, bool overwrite = false) {
  try {
    ugvreg::check_output(out, command, inputs, overwrite);
  } catch (const OutputError& e) {
    return e.what();
  }
  return "";
}

// Everything below `dir`, as relative path -> contents ("<dir>" for folders).
std::map<std::string, std::string> tree(const fs::path& dir) {
  std::map<std::string, std::string> t;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    t[fs::relative(e.path(), dir).string()] = e.is_directory() ? "<dir>" : read(e.path());
  return t;
}

// A child process that stages an output and is killed with SIGKILL before it commits.
pid_t killed_while_staging(const fs::path& out, const std::string& command) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    OutputFolder folder(out, command, {}, false);
    write(folder.path("half.txt"), "half");
    ::raise(SIGKILL);
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return pid;
}

}  // namespace

TEST_CASE("--out must name a folder ugvreg may write", "[output]") {
  const fs::path root = fresh("policy");
  const fs::path dataset = root / "dataset";
  write(dataset / "sensor" / "frames.csv", "index,t_s,scan,image\n");
  write(root / "notes.txt", "a user's file");
  write(root / "theirs" / "thesis.tex", "a user's folder");

  CHECK_THAT(refusal("", "localize", {}), Catch::Contains("--out is empty"));
  CHECK_THAT(refusal(".", "localize", {}), Catch::Contains("current folder"));
  CHECK_THAT(refusal(fs::current_path().parent_path(), "localize", {}),
             Catch::Contains("current folder"));
  CHECK_THAT(refusal(root / "notes.txt", "localize", {}), Catch::Contains("not a folder"));
  CHECK_THAT(refusal(root / "theirs", "localize", {}),
             Catch::Contains("was not written by ugvreg"));
  CHECK_THAT(refusal(root / "theirs", "localize", {}), Catch::Contains("theirs"));
  CHECK_THAT(refusal(dataset, "localize", {dataset}), Catch::Contains("is the input"));
  CHECK_THAT(refusal(dataset / "sensor" / "est", "localize", {dataset}),
             Catch::Contains("inside the input"));
  CHECK_THAT(refusal(root, "localize", {dataset}), Catch::Contains("contains the input"));
  CHECK_THAT(refusal(root / "x" / ".." / "dataset", "localize", {dataset}),
             Catch::Contains("is the input"));
  // --overwrite replaces an unrelated folder, but never an input, a file or the current folder.
  CHECK(refusal(root / "theirs", "localize", {}, true).empty());
  CHECK_THAT(refusal(dataset, "localize", {dataset}, true), Catch::Contains("is the input"));
  CHECK_THAT(refusal(root / "notes.txt", "localize", {}, true), Catch::Contains("not a folder"));
  CHECK_THAT(refusal(".", "localize", {}, true), Catch::Contains("current folder"));
  // New and empty folders are fine; so is a sibling whose name starts like an input's.
  CHECK(refusal(root / "new", "localize", {dataset}).empty());
  fs::create_directories(root / "empty");
  CHECK(refusal(root / "empty", "localize", {}).empty());
  CHECK(refusal(root / "dataset2", "localize", {dataset}).empty());
  // The files above are untouched by all of it.
  CHECK(read(root / "notes.txt") == "a user's file");
  CHECK(read(root / "theirs" / "thesis.tex") == "a user's folder");
}

TEST_CASE("an output replaces only an earlier output of the same command, whole", "[output]") {
  const fs::path root = fresh("replace");
  const fs::path out = root / "estimates";
  {
    OutputFolder folder(out, "localize", {}, false);
    write(folder.path("online.txt"), "first");
    CHECK_FALSE(fs::exists(out));  // nothing appears before commit
    folder.commit();
  }
  CHECK(read(out / "online.txt") == "first");
  CHECK(ugvreg::manifest_command(out) == "localize");
  {
    OutputFolder folder(out, "localize", {}, false);  // the same command: replaced
    write(folder.path("online.txt"), "second");
    CHECK(read(out / "online.txt") == "first");
    folder.commit();
  }
  CHECK(read(out / "online.txt") == "second");
  CHECK_FALSE(fs::exists(out / "half.txt"));
  // Another command's output is refused.
  CHECK_THROWS_AS(OutputFolder(out, "simulate", {}, false), OutputError);
  // A failure before commit leaves the earlier output as it was and no staging folder.
  try {
    OutputFolder folder(out, "localize", {}, false);
    write(folder.path("online.txt"), "third");
    throw std::runtime_error("the command failed");
  } catch (const std::runtime_error&) {
  }
  CHECK(read(out / "online.txt") == "second");
  for (const auto& e : fs::directory_iterator(root)) CHECK(e.path().filename() == "estimates");
}

TEST_CASE("what a killed command left is cleaned up by the next one, earlier outputs intact",
          "[output]") {
  const fs::path root = fresh("killed");
  const fs::path out = root / "estimates";
  {
    OutputFolder folder(out, "localize", {}, false);
    write(folder.path("online.txt"), "kept");
    folder.commit();
  }
  const auto before = tree(out);
  const pid_t dead = killed_while_staging(out, "localize");
  const fs::path partial = root / (".estimates.partial-" + std::to_string(dead));
  REQUIRE(fs::exists(partial / "half.txt"));
  CHECK(tree(out) == before);
  // A process that died between moving the old output aside and putting the new one in place.
  const fs::path moved = root / (".estimates.old-" + std::to_string(dead));
  fs::rename(out, moved);
  CHECK(ugvreg::recover_stale(out) == 2);
  CHECK_FALSE(fs::exists(partial));
  CHECK_FALSE(fs::exists(moved));
  CHECK(tree(out) == before);
  // A live process's staging folder is left alone.
  const fs::path live = root / (".estimates.partial-" + std::to_string(::getppid()));
  fs::create_directories(live);
  CHECK(ugvreg::recover_stale(out) == 0);
  CHECK(fs::exists(live));
  // Unrelated hidden folders with a similar name are not touched.
  fs::create_directories(root / ".estimates2.partial-1");
  fs::create_directories(root / ".estimates.partial-notapid");
  ugvreg::recover_stale(out);
  CHECK(fs::exists(root / ".estimates2.partial-1"));
  CHECK(fs::exists(root / ".estimates.partial-notapid"));
}

TEST_CASE("a file written atomically is its old self or complete", "[output]") {
  const fs::path root = fresh("atomic");
  const fs::path file = root / "evaluation.json";
  ugvreg::write_file_atomically(file, "one");
  ugvreg::write_file_atomically(file, "two");
  CHECK(read(file) == "two");
  for (const auto& e : fs::directory_iterator(root))
    CHECK(e.path().filename() == "evaluation.json");
  CHECK_THROWS_WITH(ugvreg::write_file_atomically(root / "missing" / "x.json", "x"),
                    Catch::Contains("missing"));
}
