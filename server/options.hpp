// Command-line options of softbreak-server, parsed in one place for every mode.
#pragma once
#include <string>

namespace sbs {

struct Options {
  std::string scene_path;
  bool offline = false;  // run as fast as possible, deterministically, then print a summary
  // Real-time mode (the LCM loop).
  std::string lcm_url;         // empty: LCM_DEFAULT_URL or the library default
  double rate_hz = 1000;       // loop rate
  bool deterministic = false;  // one step per received pose instead of a fixed rate (replay)
  bool device_clock = false;   // --clock device: a pose's arrival starts the step
  bool multirate = false;      // --clock multirate: the body steps on its own thread every
                               // body_divisor ticks; the tick renders from its contact model
  int body_divisor = 0;        // --body-divisor N (0: the scene's, else 4)
  bool body_catch_up = false;  // --body-catch-up: a late body step covers the ticks it missed
  // Render dumps (both modes).
  std::string dump_dir;         // empty: no dumps
  int dump_every = 10;          // steps (offline) or ticks between frames
  bool dump_every_set = false;  // given on the command line: wins over the scene's render.every
  // ParaView output (offline): VTU frames and a .pvd series.
  std::string vtk_dir;  // empty: none
  int vtk_every = 10;   // steps between frames
};

// Parses argv. Returns 0 to go on, or an exit status (0 after --help, 2 on bad arguments, with
// the message printed to stderr).
int parse_options(int argc, char** argv, Options& out, bool* exit_now);

}  // namespace sbs
