// The worker pool under ThreadSanitizer (built alone with -fsanitize=thread, tests/CMakeLists.txt):
// jobs of every size back to back, pauses long enough for the workers to sleep on the futex,
// thread counts changed between jobs; each chunk must run once and its plain writes be seen by
// the caller. A race ends the run with TSan's report (halt_on_error); exit 0 means none.
#include <cstdio>
#include <string>

#include "parallel/pool.hpp"
#include "pool_jobs.hpp"

int main() {
  sb::WorkerPool pool;
  int32_t job = 0;
  for (int32_t threads : {2, 3, 4, 1, 2}) {
    if (!pool.set_threads(threads)) {
      std::printf("tsan_pool: could not start %d threads\n", threads);
      return 1;
    }
    // every 250 jobs past the workers' spin: they sleep, the next job wakes them
    const std::string bad = sbt::run_count_jobs(pool, job, 1500, 250, 3);
    if (!bad.empty()) {
      std::printf("tsan_pool: %s\n", bad.c_str());
      return 1;
    }
    job += 1500;
  }
  std::printf("tsan_pool: %d jobs, every chunk once, no race reported\n", job);
  return 0;
}
