// The worker pool (every chunk of every job run exactly once, its writes visible to the caller,
// any thread count, resized between jobs) and the chunked force pass it runs: per-spring forces
// in chunks and the per-node gather from the rows give the bits of the serial scatter, before
// and after the topology changes under it, with and without AVX2.
#include <atomic>
#include <cstring>
#include <random>
#include <vector>

#include "mesh/box.hpp"
#include "mesh/mesh_data.hpp"
#include "mesh/topology.hpp"
#include "parallel/pool.hpp"
#include "physics/springs.hpp"
#include "pool_jobs.hpp"
#include "support.hpp"

static void test_pool_runs_every_chunk_once(void**) {
  for (int32_t threads : {1, 2, 3, 4, 0}) {
    sb::WorkerPool pool;
    assert_true(pool.set_threads(threads));
    assert_int_equal(pool.threads(), threads == 0 ? sb::WorkerPool::hardware_threads() : threads);
    // Jobs back to back and, every 100, after a pause long enough for the workers to sleep.
    const std::string bad = sbt::run_count_jobs(pool, 0, 3000, 100, 2);
    if (!bad.empty()) fail_msg("%s", bad.c_str());
  }
}

static void test_pool_resizes_between_jobs(void**) {
  sb::WorkerPool pool;
  assert_int_equal(pool.threads(), 1);
  std::vector<std::atomic<int32_t>> runs(40);
  std::vector<int32_t> value(40);
  for (int32_t threads : {4, 1, 3, 2, 2, 1}) {
    assert_true(pool.set_threads(threads));
    assert_int_equal(pool.threads(), threads);
    for (auto& r : runs) r.store(0);
    sbt::CountJob j{runs.data(), value.data(), threads};
    pool.run(40, sbt::count_chunk, &j);
    for (auto& r : runs) assert_int_equal(r.load(), 1);
  }
  assert_true(sb::WorkerPool::hardware_threads() >= 1);
}

namespace {

// A 6 x 5 x 4 box's topology with its nodes moved off their rest positions.
struct Body {
  sb::Topology topo;
  std::vector<double> x;
  explicit Body(uint32_t seed) {
    sb_box_def def = sb_default_box_def();
    def.cells[0] = 6, def.cells[1] = 5, def.cells[2] = 4;
    sb::MeshData mesh;
    assert_true(sb::make_box(def, mesh).ok());
    assert_true(sb::validate_and_orient(mesh, "box").ok());
    const int32_t nodes = mesh.node_count(), tets = mesh.tet_count();
    topo.reserve(4 * nodes, tets, 6 * tets);
    append_mesh(topo, mesh, mesh.positions, sb::SpringMaterial{30, 0, 0});
    x = mesh.positions;
    x.resize(size_t(3 * topo.node_capacity), 0.0);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> jitter(-3e-3, 3e-3);
    for (int32_t i = 0; i < 3 * nodes; ++i) x[size_t(i)] += jitter(rng);
  }
};

// f by the serial scatter and by chunks of `chunk` springs then the gather: equal bits, and
// the same over-stretched springs in the same order.
void compare_passes(sb::Topology& topo, const std::vector<double>& x, int32_t chunk) {
  const sb::SpringView springs = sb::all_springs(topo);
  const size_t n3 = 3 * size_t(topo.node_count);
  std::vector<double> scratch(4 * size_t(topo.spring_capacity) + 8);
  double* F = scratch.data();
  while (reinterpret_cast<uintptr_t>(F) % 32) ++F;  // the pass's blocks are 32-byte aligned
  std::vector<double> f_scatter(n3, 0.0), f_gather(n3, -1.0);
  std::vector<sb::SplitCandidate> c_scatter(size_t(topo.spring_capacity)),
      c_chunks(size_t(topo.spring_capacity));
  int32_t found_scatter = 0, found = 0;
  const double limit = 1.2;  // some of the jittered springs are past it
  const double m1 = sb::spring_forces(springs, x.data(), f_scatter.data(), limit, c_scatter.data(),
                                      &found_scatter, F, topo.spring_capacity);
  double m2 = 0;
  for (int32_t s0 = 0; s0 < springs.count; s0 += chunk) {
    int32_t count = 0;
    const int32_t s1 = std::min(springs.count, s0 + chunk);
    m2 = std::max(m2, sb::spring_pass_range(springs, s0, s1, x.data(), limit, F,
                                            c_chunks.data() + found, &count));
    found += count;
  }
  topo.refresh_rows();
  sb::gather_spring_forces(topo, 0, topo.node_count, F, f_gather.data());
  assert_true(m1 == m2);
  assert_int_equal(found, found_scatter);
  assert_true(found > 0);
  for (int32_t i = 0; i < found; ++i) {
    assert_int_equal(c_chunks[size_t(i)].a, c_scatter[size_t(i)].a);
    assert_int_equal(c_chunks[size_t(i)].b, c_scatter[size_t(i)].b);
    assert_true(c_chunks[size_t(i)].stretch == c_scatter[size_t(i)].stretch);
  }
  assert_memory_equal(f_gather.data(), f_scatter.data(), sizeof(double) * n3);
  // Each chunk's row_chunk_max bounds the spring indices its rows name (the one-thread pass
  // gathers a chunk once the springs up to it are computed).
  for (int32_t n = 0; n < topo.node_count; ++n)
    for (int32_t j = 0; j < topo.row_len[size_t(n)]; ++j) {
      const int32_t v = topo.row_entries[size_t(topo.row_start[size_t(n)] + j)];
      assert_true((v < 0 ? ~v : v) <= topo.row_chunk_max[size_t(n / sb::Topology::kRowChunk)]);
    }
}

}  // namespace

static void test_gather_matches_scatter(void**) {
  const bool before = sb::spring_simd_enabled();
  for (int simd = 0; simd < 2; ++simd) {
    sb::spring_simd(simd == 1);
    Body body(7);
    sb::Topology& topo = body.topo;
    compare_passes(topo, body.x, 97);
    compare_passes(topo, body.x, 4096);
    // Topology edits as splits make them: springs removed (the last moves into the hole),
    // springs added to new nodes and between old ones; the rows follow by their marks alone.
    std::mt19937 rng(11);
    for (int round = 0; round < 20; ++round) {
      for (int k = 0; k < 5; ++k) topo.remove_spring(int32_t(rng() % uint32_t(topo.spring_count)));
      const int32_t q = topo.node_count++;
      for (int d = 0; d < 3; ++d) body.x[size_t(3 * q + d)] = body.x[size_t(3 * (q % 50) + d)];
      for (int k = 0; k < 4; ++k) {
        const int32_t a = int32_t(rng() % uint32_t(q)),
                      b = k == 0 ? q : int32_t(rng() % uint32_t(q));
        if (a != b && topo.find_spring(a, b) < 0)
          topo.add_spring(std::min(a, b), std::max(a, b), 0.01, 1, 30);
      }
      compare_passes(topo, body.x, 97);
    }
    // Rows kept by marks equal rows built afresh.
    const std::vector<int32_t> len = topo.row_len;
    std::vector<int32_t> kept;
    for (int32_t n = 0; n < topo.node_count; ++n)
      for (int32_t j = 0; j < topo.row_len[size_t(n)]; ++j)
        kept.push_back(topo.row_entries[size_t(topo.row_start[size_t(n)] + j)]);
    topo.rows_valid = false;
    topo.refresh_rows();
    std::vector<int32_t> fresh;
    for (int32_t n = 0; n < topo.node_count; ++n)
      for (int32_t j = 0; j < topo.row_len[size_t(n)]; ++j)
        fresh.push_back(topo.row_entries[size_t(topo.row_start[size_t(n)] + j)]);
    assert_true(kept == fresh);
    assert_true(std::equal(len.begin(), len.begin() + topo.node_count, topo.row_len.begin()));
  }
  sb::spring_simd(before);
}

int main() {
  const CMUnitTest tests[] = {cmocka_unit_test(test_pool_runs_every_chunk_once),
                              cmocka_unit_test(test_pool_resizes_between_jobs),
                              cmocka_unit_test(test_gather_matches_scatter)};
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
