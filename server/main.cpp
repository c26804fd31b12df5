// softbreak-server: runs a scene. With --offline, as fast as possible and deterministically,
// ending with a one-line JSON summary; with --lcm-url, in real time against LCM clients.
#include <signal.h>

#include <cstdio>
#include <exception>
#include <string>

#include "offline.hpp"
#include "options.hpp"
#include "realtime/realtime.hpp"
#include "scene.hpp"

namespace {

int run(int argc, char** argv) {
  sbs::Options opt;
  bool exit_now = false;
  const int status = sbs::parse_options(argc, argv, opt, &exit_now);
  if (exit_now) return status;
  if (!opt.offline) {
    // Real time ends on SIGINT/SIGTERM with a zero force and a summary (run_realtime takes them
    // by sigtimedwait): blocked from here, before the scene loads, so that one arriving while
    // the server is still starting waits for it instead of killing it.
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
  }
  sbs::Scene scene;
  std::string error;
  if (!sbs::load_scene(opt.scene_path, scene, error)) {
    std::fprintf(stderr, "softbreak-server: %s\n", error.c_str());
    return 2;
  }
  if (!opt.offline) return sbs::rt::run_realtime(scene, opt);
  return sbs::run_offline(scene, opt);
}

}  // namespace

int main(int argc, char** argv) {
  // Whatever escapes (an allocation that failed while setting up, say) ends with a message and
  // exit status 1, not with std::terminate's abort.
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "softbreak-server: internal error: %s\n", e.what());
    return 1;
  }
}
