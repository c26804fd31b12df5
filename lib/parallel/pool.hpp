// A persistent pool of worker threads owned by a world, for the stages of a step that split into
// independent chunks (springs, tets or nodes by index range). The caller thread takes part; work
// is handed out chunk by chunk from one atomic counter, so a worker the system has descheduled
// simply takes fewer chunks and the caller does the rest. Results never depend on who ran a
// chunk: each chunk writes its own index range, and a chunk's size is fixed by the stage, not by
// the thread count, so the step is bit-identical for 1, 2 or N threads.
//
// In a step nothing allocates, locks or makes a system call but the wake of sleeping workers:
// workers spin (with pause) for a short while after each job, so the jobs of one step (µs apart)
// find them awake; between steps they sleep on a futex and the next job wakes them.
#pragma once
#include <atomic>
#include <cstdint>
#include <cstring>
#include <thread>
#include <vector>

namespace sb {

class WorkerPool {
 public:
  using ChunkFn = void (*)(void* ctx, int32_t chunk);
  static constexpr int32_t kMaxThreads = 256;

  WorkerPool() = default;
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Threads a step uses, the caller's included: 1 = no worker. `threads` 0 means one per core.
  // Starts or stops workers to match (may allocate and create threads: never call in a step).
  // Returns false when a thread cannot be created; the pool then has the workers it could start
  // (results never depend on how many).
  bool set_threads(int32_t threads);
  int32_t threads() const { return int32_t(workers_.size()) + 1; }

  // Runs fn(ctx, c) for every c in [0, chunks), on the caller and the workers; returns when all
  // have finished (their writes are then visible to the caller). Thread t of T starts on the
  // t-th of T contiguous pieces of [0, chunks) and then helps with what the others have not
  // begun. Not reentrant.
  void run(int32_t chunks, ChunkFn fn, void* ctx);

  // Threads of this machine (at least 1).
  static int32_t hardware_threads();

 private:
  void worker_main(uint32_t seen, int32_t self);
  void stop_all();
  // Claims the next chunk of job `job` for thread `self` (0: the caller) from its own range,
  // else from another's, with the job's function and context; -1 when none is left or the job
  // is no longer current.
  int32_t claim(uint32_t job, int32_t self, ChunkFn* fn, void** ctx);
  void work_on(uint32_t job, int32_t self);

  std::vector<std::thread> workers_;  // touched by the caller alone
  std::atomic<int32_t> threads_{1};   // workers_ and the caller, for the workers' claims
  // Each thread's range of the current job's chunks, in one word (pool.cpp: the job's number,
  // the next chunk, the end), so that a thread late for one job can never take a chunk of the
  // next. (A job of more than 65535 chunks runs on the caller alone.)
  struct alignas(64) Range {
    std::atomic<uint64_t> word{0};
  };
  Range ranges_[kMaxThreads];
  std::atomic<uint32_t> job_word_{0};  // the current job's number
  std::atomic<ChunkFn> fn_{nullptr};
  std::atomic<void*> ctx_{nullptr};
  std::atomic<int32_t> done_{0};  // chunks of the current job finished
  // Bumped when a job starts (and at shutdown): what sleeping workers wait on.
  std::atomic<uint32_t> wake_{0};
  std::atomic<int32_t> sleepers_{0};
  std::atomic<bool> stop_{false};
  uint32_t job_ = 0;
};

// A job's chunks that each wrote a list from their own slot (chunk c from out + c x chunk_size,
// counts[c] entries): the lists moved together in chunk order, as one pass would have written
// them; returns how many entries.
template <class T>
int32_t join_chunk_lists(T* out, int32_t chunks, int32_t chunk_size, const int32_t* counts) {
  int32_t count = 0;
  for (int32_t c = 0; c < chunks; ++c) {
    if (counts[c] > 0 && count != c * chunk_size)
      std::memmove(out + count, out + size_t(c) * size_t(chunk_size),
                   sizeof(T) * size_t(counts[c]));
    count += counts[c];
  }
  return count;
}

}  // namespace sb
