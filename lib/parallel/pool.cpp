#include "parallel/pool.hpp"

#include <system_error>
#if defined(__linux__)
#include <linux/futex.h>
#include <sched.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace sb {

namespace {

// Pauses a spinning core (lets the sibling hyper-thread run, saves power).
inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#else
  std::this_thread::yield();
#endif
}

// How long a worker spins for the next job before it sleeps: the jobs of one step follow each
// other within microseconds; a worker still spinning when the step ends costs a core for this
// long (about 50 µs here: a pause takes 11 to 12 ns on these machines), then sleeps until the
// next step.
constexpr int kSpinBeforeSleep = 4000;
// How long the caller spins for a chunk a worker holds before it also yields the core (a worker
// descheduled mid-chunk can only finish when it runs again).
constexpr int kSpinBeforeYield = 20000;

#if defined(__linux__)
void futex_wait(std::atomic<uint32_t>* word, uint32_t expected) {
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(word), FUTEX_WAIT_PRIVATE, expected, nullptr,
          nullptr, 0);
}
void futex_wake_all(std::atomic<uint32_t>* word) {
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(word), FUTEX_WAKE_PRIVATE, INT32_MAX, nullptr,
          nullptr, 0);
}
#else
void futex_wait(std::atomic<uint32_t>*, uint32_t) {
  std::this_thread::yield();
}
void futex_wake_all(std::atomic<uint32_t>*) {}
#endif

}  // namespace

int32_t WorkerPool::hardware_threads() {
#if defined(__linux__)
  // The cores this process may run on (a container or taskset can give fewer than the machine).
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) {
    const int n = CPU_COUNT(&set);
    if (n > 0) return n;
  }
#endif
  const unsigned n = std::thread::hardware_concurrency();
  return n > 0 ? int32_t(n) : 1;
}

WorkerPool::~WorkerPool() {
  stop_all();
}

void WorkerPool::stop_all() {
  if (workers_.empty()) return;
  stop_.store(true, std::memory_order_seq_cst);
  wake_.fetch_add(1, std::memory_order_seq_cst);
  futex_wake_all(&wake_);
  for (std::thread& t : workers_) t.join();
  workers_.clear();
  threads_.store(1, std::memory_order_relaxed);
  stop_.store(false, std::memory_order_seq_cst);
}

bool WorkerPool::set_threads(int32_t threads) {
  if (threads <= 0) threads = hardware_threads();
  if (threads > kMaxThreads) threads = kMaxThreads;
  const size_t want = size_t(threads - 1);
  if (want == workers_.size()) return true;
  if (want < workers_.size()) stop_all();
  try {
    // A worker starts from the wake count of now: one that starts late still sees every later
    // job and the stop (reading the count itself, it could miss a stop made before it ran).
    const uint32_t seen = wake_.load(std::memory_order_seq_cst);
    while (workers_.size() < want) {
      const int32_t self = int32_t(workers_.size()) + 1;
      workers_.emplace_back([this, seen, self] { worker_main(seen, self); });
    }
  } catch (...) {  // std::system_error, or std::bad_alloc from the vector or the thread's state
    threads_.store(int32_t(workers_.size()) + 1, std::memory_order_relaxed);
    return false;
  }
  // (read by workers still finishing a claim of the last job: they then find no chunk of it)
  threads_.store(int32_t(workers_.size()) + 1, std::memory_order_relaxed);
  return true;
}

namespace {
// A range's word: the job's number (32 bits), the next chunk to hand out and one past the last
// (16 bits each), so that a claim sees all three at once. (A claim confused by the job number
// wrapping would need one thread stalled for 2^32 jobs, weeks at 1 kHz.)
constexpr uint64_t kChunkMask = (uint64_t(1) << 16) - 1;
uint64_t range_word(uint32_t job, uint32_t next, uint32_t end) {
  return (uint64_t(job) << 32) | (uint64_t(next) << 16) | uint64_t(end);
}
}  // namespace

int32_t WorkerPool::claim(uint32_t job, int32_t self, ChunkFn* fn, void** ctx) {
  const int32_t threads = threads_.load(std::memory_order_relaxed);
  // Its own range first (the same share of every job: the nodes it integrated are the nodes
  // whose springs it computes next, still in its cache), then what the others have not begun.
  for (int32_t k = 0; k < threads; ++k) {
    std::atomic<uint64_t>& r = ranges_[(self + k) % threads].word;
    uint64_t word = r.load(std::memory_order_acquire);
    for (;;) {
      const uint32_t of = uint32_t(word >> 32);
      if (of != job) {
        // a later job (serial numbers): this one is over; an earlier: not handed out yet
        if (int32_t(of - job) > 0) return -1;
        break;
      }
      const uint32_t next = uint32_t((word >> 16) & kChunkMask), end = uint32_t(word & kChunkMask);
      if (next >= end) break;
      // Read after the range's word (acquire: at least this job's values) and before the claim
      // (acq_rel: a later job's values are written only after every chunk of this one is
      // claimed and done, so a successful claim proves these are this job's).
      *fn = fn_.load(std::memory_order_relaxed);
      *ctx = ctx_.load(std::memory_order_relaxed);
      if (r.compare_exchange_weak(word, range_word(job, next + 1, end), std::memory_order_acq_rel,
                                  std::memory_order_acquire))
        return int32_t(next);
    }
  }
  return -1;
}

void WorkerPool::work_on(uint32_t job, int32_t self) {
  for (;;) {
    ChunkFn fn = nullptr;
    void* ctx = nullptr;
    const int32_t chunk = claim(job, self, &fn, &ctx);
    if (chunk < 0) return;
    fn(ctx, chunk);
    done_.fetch_add(1, std::memory_order_release);
  }
}

void WorkerPool::worker_main(uint32_t seen, int32_t self) {
  for (;;) {
    int spins = 0;
    uint32_t now;
    while ((now = wake_.load(std::memory_order_acquire)) == seen) {
      if (++spins < kSpinBeforeSleep) {
        cpu_relax();
        continue;
      }
      // Sleep until a job starts. The caller bumps wake_ before reading sleepers_, this
      // worker counts itself before reading wake_ again (both sequentially consistent), so
      // either the caller sees a sleeper and wakes it or the worker sees the new job.
      sleepers_.fetch_add(1, std::memory_order_seq_cst);
      if (wake_.load(std::memory_order_seq_cst) == seen) futex_wait(&wake_, seen);
      sleepers_.fetch_sub(1, std::memory_order_seq_cst);
      spins = 0;
    }
    seen = now;
    if (stop_.load(std::memory_order_acquire)) return;
    work_on(job_word_.load(std::memory_order_acquire), self);
  }
}

void WorkerPool::run(int32_t chunks, ChunkFn fn, void* ctx) {
  if (chunks <= 0) return;
  if (workers_.empty() || chunks == 1 || uint64_t(chunks) > kChunkMask) {
    for (int32_t c = 0; c < chunks; ++c) fn(ctx, c);
    return;
  }
  ++job_;
  fn_.store(fn, std::memory_order_relaxed);
  ctx_.store(ctx, std::memory_order_relaxed);
  done_.store(0, std::memory_order_relaxed);
  // Thread t's share: the t-th of T contiguous pieces of the chunks (callers order chunks so
  // that a piece holds the same part of the body in every job).
  const int32_t threads = threads_.load(std::memory_order_relaxed);  // the claims' count
  for (int32_t t = 0; t < threads; ++t)
    ranges_[t].word.store(range_word(job_, uint32_t(int64_t(chunks) * t / threads),
                                     uint32_t(int64_t(chunks) * (t + 1) / threads)),
                          std::memory_order_release);
  job_word_.store(job_, std::memory_order_release);  // publishes the job
  wake_.fetch_add(1, std::memory_order_seq_cst);
  if (sleepers_.load(std::memory_order_seq_cst) > 0) futex_wake_all(&wake_);
  work_on(job_, 0);
  int spins = 0;
  while (done_.load(std::memory_order_acquire) < chunks) {
    if (++spins < kSpinBeforeYield)
      cpu_relax();
    else
      std::this_thread::yield();
  }
}

}  // namespace sb
