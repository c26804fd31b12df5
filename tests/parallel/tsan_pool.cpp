// The worker pool under ThreadSanitizer (built alone with -fsanitize=thread, tests/CMakeLists.txt):
// jobs of every size back to back, pauses long enough for the workers to sleep on the futex,
// thread counts changed between jobs; each chunk must run once and its plain writes be seen by
// the caller. A race ends the run with TSan's report (halt_on_error); exit 0 means none.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <vector>

#include "parallel/pool.hpp"

namespace {
struct Job {
  std::atomic<int32_t>* runs;
  int32_t* value;
  int32_t job;
};
void run_chunk(void* ctx, int32_t c) {
  Job& j = *static_cast<Job*>(ctx);
  j.runs[c].fetch_add(1, std::memory_order_relaxed);
  j.value[c] = j.job * 1000 + c;
}
}  // namespace

int main() {
  sb::WorkerPool pool;
  std::vector<std::atomic<int32_t>> runs(64);
  std::vector<int32_t> value(64);
  int32_t job = 0;
  for (int32_t threads : {2, 3, 4, 1, 2}) {
    if (!pool.set_threads(threads)) {
      std::printf("tsan_pool: could not start %d threads\n", threads);
      return 1;
    }
    for (int32_t k = 0; k < 1500; ++k, ++job) {
      const int32_t chunks = 1 + job % 61;
      for (auto& r : runs) r.store(0, std::memory_order_relaxed);
      Job j{runs.data(), value.data(), job};
      if (k % 250 == 249) {  // past the workers' spin: they sleep, the next job wakes them
        const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(3);
        while (std::chrono::steady_clock::now() < until) {
        }
      }
      pool.run(chunks, run_chunk, &j);
      for (int32_t c = 0; c < chunks; ++c)
        if (runs[size_t(c)].load() != 1 || value[size_t(c)] != job * 1000 + c) {
          std::printf("tsan_pool: threads %d, job %d, chunk %d ran %d times\n", threads, job, c,
                      runs[size_t(c)].load());
          return 1;
        }
    }
  }
  std::printf("tsan_pool: %d jobs, every chunk once, no race reported\n", job);
  return 0;
}
