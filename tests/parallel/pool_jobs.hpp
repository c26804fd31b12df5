// Jobs that count how often each chunk runs and write a value per chunk, for the pool's tests
// (test_parallel, and tsan_pool, which is built alone with ThreadSanitizer and no CMocka).
#pragma once
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "parallel/pool.hpp"

namespace sbt {

struct CountJob {
  std::atomic<int32_t>* runs;  // per chunk: how many times it ran
  int32_t* value;              // per chunk: written by whoever ran it (plain memory)
  int32_t job;
};

inline void count_chunk(void* ctx, int32_t c) {
  CountJob& j = *static_cast<CountJob*>(ctx);
  j.runs[c].fetch_add(1, std::memory_order_relaxed);
  j.value[c] = j.job * 1000 + c;
}

// Runs jobs first_job .. first_job + jobs - 1 of 1 + job % 61 chunks back to back and, every
// `pause_every` jobs, after `pause_ms` of busy waiting (long enough for the workers to sleep on
// their futex). After each, every chunk must have run once, no other slot at all, and each
// chunk's plain write must be visible to the caller. Returns "" or what went wrong.
inline std::string run_count_jobs(sb::WorkerPool& pool, int32_t first_job, int32_t jobs,
                                  int32_t pause_every, int32_t pause_ms) {
  constexpr int32_t kSlots = 64;
  std::vector<std::atomic<int32_t>> runs(kSlots);
  std::vector<int32_t> value(kSlots);
  char what[160];
  for (int32_t job = first_job; job < first_job + jobs; ++job) {
    const int32_t chunks = 1 + job % 61;
    for (auto& r : runs) r.store(0, std::memory_order_relaxed);
    CountJob j{runs.data(), value.data(), job};
    if ((job - first_job) % pause_every == pause_every - 1) {
      const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(pause_ms);
      while (std::chrono::steady_clock::now() < until) {
      }
    }
    pool.run(chunks, count_chunk, &j);
    for (int32_t c = 0; c < kSlots; ++c) {
      const int32_t ran = runs[size_t(c)].load();
      if (ran != (c < chunks ? 1 : 0)) {
        std::snprintf(what, sizeof what, "threads %d, job %d: chunk %d ran %d times",
                      pool.threads(), job, c, ran);
        return what;
      }
      if (c < chunks && value[size_t(c)] != job * 1000 + c) {
        std::snprintf(what, sizeof what, "threads %d, job %d: chunk %d's write is not visible",
                      pool.threads(), job, c);
        return what;
      }
    }
  }
  return "";
}

}  // namespace sbt
