// Every field of every softbreak LCM type, encoded by the C bindings, decodes to the same values
// in C and in Python (the generated classes, run by python3): each type is filled with distinct
// values (exact in float where the field is a float), encoded, decoded in C and compared field
// by field; the bytes and the values go to a folder that tests/server/decode_types.py reads,
// which also checks that the values name every field of the Python class (its __slots__), so a
// field added to a .lcm file without a value here fails the test.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "lcmtypes/softbreak_command_t.h"
#include "lcmtypes/softbreak_fracture_event_t.h"
#include "lcmtypes/softbreak_mesh_topology_t.h"
#include "lcmtypes/softbreak_node_positions_t.h"
#include "lcmtypes/softbreak_server_status_t.h"
#include "lcmtypes/softbreak_tool_force_t.h"
#include "lcmtypes/softbreak_tool_pose_t.h"
#include "support.hpp"

using nlohmann::json;

namespace {

template <class T>
json arr(const T* v, int n) {
  json j = json::array();
  for (int i = 0; i < n; ++i) j.push_back(v[i]);
  return j;
}
template <class T>
json rows(T* const* v, int n, int w) {
  json j = json::array();
  for (int i = 0; i < n; ++i) j.push_back(arr(v[i], w));
  return j;
}
json boolean(int8_t b) {
  return bool(b);
}

json to_json(const softbreak_tool_pose_t& m) {
  return {{"utime", m.utime},
          {"seq", m.seq},
          {"source", m.source},
          {"tool", m.tool},
          {"position", arr(m.position, 3)},
          {"orientation", arr(m.orientation, 4)}};
}
json to_json(const softbreak_tool_force_t& m) {
  return {{"utime", m.utime},
          {"tick", m.tick},
          {"tool", m.tool},
          {"pose_source", m.pose_source},
          {"pose_seq", m.pose_seq},
          {"pose_utime", m.pose_utime},
          {"refusal", m.refusal},
          {"refused_source", m.refused_source},
          {"refused_seq", m.refused_seq},
          {"force", arr(m.force, 3)},
          {"torque", arr(m.torque, 3)},
          {"contacts", m.contacts},
          {"clamped", boolean(m.clamped)},
          {"limited", boolean(m.limited)},
          {"state", m.state}};
}
json to_json(const softbreak_command_t& m) {
  return {{"utime", m.utime}, {"command", m.command}};
}
json to_json(const softbreak_fracture_event_t& m) {
  return {{"utime", m.utime},
          {"tick_first", m.tick_first},
          {"tick_last", m.tick_last},
          {"splits", m.splits},
          {"splits_total", m.splits_total},
          {"first_new_node", m.first_new_node},
          {"num_nodes", m.num_nodes},
          {"fragments", m.fragments},
          {"topology_version", m.topology_version},
          {"position", arr(m.position, 3)}};
}
json to_json(const softbreak_mesh_topology_t& m) {
  return {{"utime", m.utime},
          {"tick", m.tick},
          {"version", m.version},
          {"num_nodes", m.num_nodes},
          {"positions", rows(m.positions, m.num_nodes, 3)},
          {"num_tets", m.num_tets},
          {"tets", rows(m.tets, m.num_tets, 4)},
          {"num_triangles", m.num_triangles},
          {"triangles", rows(m.triangles, m.num_triangles, 3)},
          {"crack", arr(m.crack, m.num_triangles)},
          {"num_fragments", m.num_fragments},
          {"num_tools", m.num_tools},
          {"tool_shape", arr(m.tool_shape, m.num_tools)},
          {"tool_size", rows(m.tool_size, m.num_tools, 3)}};
}
json to_json(const softbreak_node_positions_t& m) {
  return {{"utime", m.utime},
          {"tick", m.tick},
          {"topology_version", m.topology_version},
          {"num_nodes", m.num_nodes},
          {"positions", rows(m.positions, m.num_nodes, 3)},
          {"num_tools", m.num_tools},
          {"tool_position", rows(m.tool_position, m.num_tools, 3)},
          {"tool_orientation", rows(m.tool_orientation, m.num_tools, 4)}};
}
json to_json(const softbreak_server_status_t& m) {
  json reasons = json::array();
  for (int i = 0; i < m.num_refusals; ++i) reasons.push_back(m.refusal_reason[i]);
  return {{"utime", m.utime},
          {"tick", m.tick},
          {"rate_hz", m.rate_hz},
          {"measured_rate_hz", m.measured_rate_hz},
          {"mode", m.mode},
          {"state", m.state},
          {"jitter_us_p50", m.jitter_us_p50},
          {"jitter_us_p99", m.jitter_us_p99},
          {"jitter_us_max", m.jitter_us_max},
          {"tick_us_p50", m.tick_us_p50},
          {"tick_us_p99", m.tick_us_p99},
          {"tick_us_max", m.tick_us_max},
          {"missed_deadlines", m.missed_deadlines},
          {"poses_received", m.poses_received},
          {"poses_applied", m.poses_applied},
          {"poses_superseded", m.poses_superseded},
          {"commands_received", m.commands_received},
          {"num_refusals", m.num_refusals},
          {"refusal_reason", reasons},
          {"refusals", arr(m.refusals, m.num_refusals)},
          {"splits_total", m.splits_total},
          {"fragments", m.fragments},
          {"num_nodes", m.num_nodes},
          {"unstable_steps", m.unstable_steps},
          {"num_tools", m.num_tools},
          {"watchdog", arr(m.watchdog, m.num_tools)},
          {"passivity_energy", arr(m.passivity_energy, m.num_tools)},
          {"passivity_corrections", m.passivity_corrections},
          {"watchdog_trips", m.watchdog_trips},
          {"reconnects", m.reconnects},
          {"connected", boolean(m.connected)},
          {"realtime_priority", boolean(m.realtime_priority)},
          {"memory_locked", boolean(m.memory_locked)}};
}

std::string g_dir;
json g_index = json::object();

// Encodes m, decodes it in C, compares every field, and writes NAME.bin for Python.
template <class M>
void check(const char* name, const M& m, int (*size)(const M*),
           int (*enc)(void*, int, int, const M*), int (*dec)(const void*, int, int, M*),
           int (*cleanup)(M*)) {
  std::vector<uint8_t> buf(size_t(size(&m)));
  assert_int_equal(enc(buf.data(), 0, int(buf.size()), &m), int(buf.size()));
  M back;
  assert_int_equal(dec(buf.data(), 0, int(buf.size()), &back), int(buf.size()));
  const json want = to_json(m), got = to_json(back);
  if (want != got)
    fail_msg("%s decodes in C to\n%s\nnot\n%s", name, got.dump().c_str(), want.dump().c_str());
  cleanup(&back);
  FILE* f = std::fopen((g_dir + "/" + name + ".bin").c_str(), "wb");
  assert_non_null(f);
  assert_int_equal(std::fwrite(buf.data(), 1, buf.size(), f), buf.size());
  std::fclose(f);
  g_index[name] = want;
}

}  // namespace

static void test_every_field_c_and_python(void**) {
  char dir[] = "/tmp/sb_lcm_typesXXXXXX";
  assert_non_null(mkdtemp(dir));
  g_dir = dir;

  softbreak_tool_pose_t pose = {1700000000000001, 42, 7, 1, {0.5, -1.25, 3e-3}, {1, 0, 0, 0}};
  check("tool_pose_t", pose, softbreak_tool_pose_t_encoded_size, softbreak_tool_pose_t_encode,
        softbreak_tool_pose_t_decode, softbreak_tool_pose_t_decode_cleanup);

  softbreak_tool_force_t force;
  force.utime = 1700000000000002;
  force.tick = 123456;
  force.tool = 2;
  force.pose_source = 7;
  force.pose_seq = 41;
  force.pose_utime = 1700000000000001;
  force.refusal = SOFTBREAK_TOOL_FORCE_T_REFUSAL_TOO_FAST;
  force.refused_source = 9;
  force.refused_seq = 100041;
  const double f3[3] = {0.25, -2.5, 7.75}, t3[3] = {-0.125, 0.0625, 1e-9};
  std::copy(f3, f3 + 3, force.force);
  std::copy(t3, t3 + 3, force.torque);
  force.contacts = 23;
  force.clamped = 1;
  force.limited = 0;
  force.state = SOFTBREAK_TOOL_FORCE_T_STATE_STOPPING;
  check("tool_force_t", force, softbreak_tool_force_t_encoded_size, softbreak_tool_force_t_encode,
        softbreak_tool_force_t_decode, softbreak_tool_force_t_decode_cleanup);

  softbreak_command_t cmd = {1700000000000003, SOFTBREAK_COMMAND_T_RESUME};
  check("command_t", cmd, softbreak_command_t_encoded_size, softbreak_command_t_encode,
        softbreak_command_t_decode, softbreak_command_t_decode_cleanup);

  softbreak_fracture_event_t fe = {1700000000000004,     10, 12, 3, 345, 726, 729, 2, 5,
                                   {0.5f, 0.25f, -0.75f}};
  check("fracture_event_t", fe, softbreak_fracture_event_t_encoded_size,
        softbreak_fracture_event_t_encode, softbreak_fracture_event_t_decode,
        softbreak_fracture_event_t_decode_cleanup);

  float p0[3] = {0.5f, 1.5f, -2.5f}, p1[3] = {0.125f, 0, 4}, p2[3] = {-1, -2, -3};
  float* prow[3] = {p0, p1, p2};
  int32_t t0[4] = {0, 1, 2, 3}, t1[4] = {2, 1, 0, 3};
  int32_t* trow[2] = {t0, t1};
  int32_t tr0[3] = {0, 2, 1}, tr1[3] = {1, 2, 3}, tr2[3] = {3, 2, 0};
  int32_t* trirow[3] = {tr0, tr1, tr2};
  int8_t crack[3] = {0, 1, 1};
  int8_t shapes[2] = {0, 3};
  double s0[3] = {0.009, 0, 0}, s1[3] = {0.01, 0.02, 0.03};
  double* srow[2] = {s0, s1};
  softbreak_mesh_topology_t topo;
  topo.utime = 1700000000000005;
  topo.tick = 99;
  topo.version = 4;
  topo.num_nodes = 3;
  topo.positions = prow;
  topo.num_tets = 2;
  topo.tets = trow;
  topo.num_triangles = 3;
  topo.triangles = trirow;
  topo.crack = crack;
  topo.num_fragments = 2;
  topo.num_tools = 2;
  topo.tool_shape = shapes;
  topo.tool_size = srow;
  check("mesh_topology_t", topo, softbreak_mesh_topology_t_encoded_size,
        softbreak_mesh_topology_t_encode, softbreak_mesh_topology_t_decode,
        softbreak_mesh_topology_t_decode_cleanup);

  float q0[4] = {1, 0, 0, 0}, q1[4] = {0.5f, 0.5f, 0.5f, 0.5f};
  float* qrow[2] = {q0, q1};
  softbreak_node_positions_t np;
  np.utime = 1700000000000006;
  np.tick = 100;
  np.topology_version = 4;
  np.num_nodes = 3;
  np.positions = prow;
  np.num_tools = 2;
  np.tool_position = prow;  // the first two rows
  np.tool_orientation = qrow;
  check("node_positions_t", np, softbreak_node_positions_t_encoded_size,
        softbreak_node_positions_t_encode, softbreak_node_positions_t_decode,
        softbreak_node_positions_t_decode_cleanup);

  const char* reasons[2] = {"not_finite", "too_fast"};
  int64_t counts[2] = {3, 200};
  int8_t wd[2] = {1, 0};
  double energy[2] = {0.0849, -1.5e-6};
  softbreak_server_status_t st;
  st.utime = 1700000000000007;
  st.tick = 5000;
  st.rate_hz = 1000;
  st.measured_rate_hz = 999.5;
  st.mode = SOFTBREAK_SERVER_STATUS_T_MODE_DEVICE_CLOCK;
  st.state = SOFTBREAK_TOOL_FORCE_T_STATE_PAUSED;
  st.jitter_us_p50 = 12.5f;
  st.jitter_us_p99 = 57;
  st.jitter_us_max = 1418.25f;
  st.tick_us_p50 = 131;
  st.tick_us_p99 = 203.5f;
  st.tick_us_max = 818.125f;
  st.missed_deadlines = 4;
  st.poses_received = 60000;
  st.poses_applied = 59000;
  st.poses_superseded = 800;
  st.commands_received = 3;
  st.num_refusals = 2;
  st.refusal_reason = const_cast<char**>(reasons);
  st.refusals = counts;
  st.splits_total = 525;
  st.fragments = 8;
  st.num_nodes = 912;
  st.unstable_steps = 1;
  st.num_tools = 2;
  st.watchdog = wd;
  st.passivity_energy = energy;
  st.passivity_corrections = 17;
  st.watchdog_trips = 2;
  st.reconnects = 1;
  st.connected = 1;
  st.realtime_priority = 0;
  st.memory_locked = 1;
  check("server_status_t", st, softbreak_server_status_t_encoded_size,
        softbreak_server_status_t_encode, softbreak_server_status_t_decode,
        softbreak_server_status_t_decode_cleanup);

  assert_int_equal(g_index.size(), 7);  // every type of lcmtypes/CMakeLists.txt
  FILE* f = std::fopen((g_dir + "/values.json").c_str(), "wb");
  assert_non_null(f);
  const std::string text = g_index.dump(1);
  std::fwrite(text.data(), 1, text.size(), f);
  std::fclose(f);

  const pid_t pid = fork();
  if (pid == 0) {
    execl(SB_PYTHON3, SB_PYTHON3, SB_SOURCE_DIR "/tests/server/decode_types.py", SB_LCM_PYTHON,
          g_dir.c_str(), (char*)nullptr);
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  assert_true(WIFEXITED(status));
  assert_int_equal(WEXITSTATUS(status), 0);
  for (const auto& it : g_index.items()) unlink((g_dir + "/" + it.key() + ".bin").c_str());
  unlink((g_dir + "/values.json").c_str());
  rmdir(dir);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_every_field_c_and_python),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
