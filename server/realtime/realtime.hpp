// The real-time server: a loop thread that steps the world at a fixed rate on absolute
// CLOCK_MONOTONIC deadlines, and an I/O thread that owns the LCM connection. They meet only in
// lock-free mailboxes (mailbox.hpp), so a tick never allocates, locks or waits on I/O. With
// Config::device_clock the stepping thread owns the LCM link instead: a pose's arrival starts its
// step there and the force is sent from there (the clock steps only when poses stop). With
// Config::deterministic there is one thread, and each received pose advances exactly one step
// (replaying a log gives bit-identical forces).
//
// Runs in a process (run_realtime, from main) or inside a test: init(), start(), then
// request_stop() and join(); with memq:// pass the test's lcm_t as `shared`, since memq only
// delivers within one lcm_t.
#pragma once
#include <lcm/lcm.h>

#include <atomic>
#include <memory>
#include <string>

#include "options.hpp"
#include "realtime/config.hpp"
#include "scene.hpp"

namespace sbs::rt {

class Server {
 public:
  Server();
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Builds the world and every buffer. url: the LCM URL; shared: an lcm_t the caller owns and
  // keeps handling nothing on (its handlers then run on the server's I/O thread), or NULL.
  bool init(const Scene& scene, const Config& cfg, const std::string& url, lcm_t* shared,
            std::string& error);
  // Writes PNG frames of the body every options.dump_every ticks (or the scene's render.every):
  // the loop only copies the state, another thread draws. Call after init, before start.
  bool enable_dumps(const Options& options, std::string& error);
  // Starts the threads (and tries SCHED_FIFO / mlockall as configured).
  bool start(std::string& error);
  // Asks both threads to stop: they publish a zero force per tool and end. Async-signal-safe.
  void request_stop();
  // True once the threads have ended (after request_stop, or a fatal LCM error).
  bool finished() const;
  void join();
  // One-line JSON summary of the run (after join): rates, jitter, latencies, counts.
  std::string summary_json() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// softbreak-server's real-time mode: runs until SIGINT or SIGTERM, then prints the summary as
// the last line of stdout. Returns the exit status (0, or 2 on bad settings).
int run_realtime(const Scene& scene, const Options& options);

}  // namespace sbs::rt
