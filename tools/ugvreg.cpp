// ugvreg <command>: the one command-line program. Each command (cmd_*.cpp, sweep_command.cpp)
// parses its options, builds a library config, calls the library, and turns results and errors
// into files and messages; its CLI11 callback ends the parse with the exit code (command.hpp).

#include <malloc.h>

#include <CLI/CLI.hpp>
#include <cstdio>

#include "cmd_evaluate.hpp"
#include "cmd_localize.hpp"
#include "cmd_mcap.hpp"
#include "cmd_pcap.hpp"
#include "cmd_replay.hpp"
#include "cmd_run.hpp"
#include "cmd_segment.hpp"
#include "cmd_simulate.hpp"
#include "provenance.hpp"
#include "sweep_command.hpp"

int main(int argc, char** argv) {
  // The per-frame path allocates and frees ~20 MB of image temporaries (segmentation features):
  // with glibc's defaults each is a fresh mmap whose pages fault in again, which cost more than
  // the arithmetic (docs/BENCHMARKS.md). Keep such blocks on the heap and the heap untrimmed.
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  CLI::App app{"ugvreg: UGV registration in UAV maps without GPS, and its simulation testbed"};
  app.require_subcommand(1);
  app.set_version_flag("--version", ugvreg::version_line());
  // --threads N anywhere on the line (fallthrough), applied as soon as it is parsed: before any
  // command runs, including those run by their CLI11 callback.
  app.fallthrough();
  app.add_option_function<int>(
         "--threads", [](const int& n) { ugvreg::set_threads(n); },
         "Worker threads of every command (TBB, OpenCV, Mesa llvmpipe); 0: every core")
      ->check(CLI::Range(0, 4096))
      ->trigger_on_parse();

  ugvreg::add_simulate_commands(app);
  ugvreg::add_localize_command(app);
  ugvreg::add_replay_command(app);
  ugvreg::add_evaluate_command(app);
  ugvreg::add_pcap_command(app);
  ugvreg::add_segment_commands(app);
  ugvreg::add_mcap_commands(app);
  ugvreg::add_run_command(app);
  ugvreg::add_sweep_commands(app);

  // Exit codes: 0 done, 1 bad input or a failure (the message names the file and the problem),
  // 2 a bad command line, 3 a regression check or gate that does not hold (run --check/--baseline,
  // sweep aggregate --baselines).
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --version, or a command that succeeded
    return app.exit(e);
  } catch (const CLI::RuntimeError& e) {  // a command that failed has said why (run_command)
    return e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "ugvreg: error: %s (see ugvreg %s--help)\n", e.what(),
                 app.get_subcommands().empty()
                     ? ""
                     : (app.get_subcommands().front()->get_name() + " ").c_str());
    return 2;
  }
  return 1;  // unreachable: require_subcommand(1), and every command ends the parse
}
