// softbreak-server --offline end to end: the paper's sphere and cylinder scenes break the block
// and keep its mass; bad scene files are refused with the field named and exit status 2; the
// "world" section takes every field of sb_world_def by name.
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <nlohmann/json.hpp>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

#include "run_support.hpp"
#include "scene.hpp"
#include "support.hpp"

namespace {

using sbt::Run;

Run run_server(const std::string& args) {
  return sbt::run_program(SB_SERVER_BIN, args);
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

nlohmann::json last_json_line(const std::string& out) {
  size_t end = out.find_last_not_of('\n');
  size_t start = out.rfind('\n', end);
  start = start == std::string::npos ? 0 : start + 1;
  return nlohmann::json::parse(out.substr(start, end - start + 1));
}

void check_paper_scene(const char* file) {
  const Run r =
      run_server(std::string("--offline --scene ") + SB_SOURCE_DIR "/server/scenes/" + file);
  if (r.status != 0) fail_msg("%s: exit %d: %s", file, r.status, r.err.c_str());
  const nlohmann::json j = last_json_line(r.out);
  std::printf("%s\n", j.dump().c_str());
  assert_int_equal(j["nodes_initial"].get<int>(), 726);
  assert_int_equal(j["springs_initial"].get<int>(), 3625);
  assert_int_equal(j["tets_initial"].get<int>(), 2500);
  assert_int_equal(j["tets"].get<int>(), 2500);
  assert_true(j["splits"].get<int>() > 0);
  assert_int_equal(j["nodes"].get<int>(), 726 + j["splits"].get<int>());  // one node per split
  assert_true(j["mass_final"].get<double>() == j["mass_initial"].get<double>());
  assert_true(std::fabs(j["mass_initial"].get<double>() - 7.26) < 1e-12);
  assert_true(j["max_tool_force"].get<double>() > 0.1);
  assert_true(j["us_per_step_median"].get<double>() > 0);
  assert_int_equal(j["steps"].get<int>(), 350);
  assert_string_equal(j["status"].get<std::string>().c_str(), "ok");
  for (const char* key : {"momentum_initial", "momentum_final"}) assert_int_equal(j[key].size(), 3);
  // The state hash as 16 hex digits (the Python package's test compares it with a scripted run).
  const std::string hash = j["state_hash"].get<std::string>();
  assert_int_equal(hash.size(), 16);
  assert_true(hash.find_first_not_of("0123456789abcdef") == std::string::npos);
}

std::string write_scene(const std::string& text) {
  char path[] = "/tmp/sb_sceneXXXXXX";
  const int fd = mkstemp(path);
  FILE* f = fdopen(fd, "w");
  fputs(text.c_str(), f);
  fclose(f);
  return path;
}

void expect_refused(const std::string& scene, const char* field) {
  const std::string path = write_scene(scene);
  const Run r = run_server("--offline --scene " + path);
  unlink(path.c_str());
  if (r.status != 2) fail_msg("scene %s: exit %d, expected 2", scene.c_str(), r.status);
  if (r.err.find(field) == std::string::npos)
    fail_msg("message '%s' does not name '%s'", r.err.c_str(), field);
}

// Runs a scene that must succeed and returns its summary, which must be valid JSON.
nlohmann::json expect_runs(const std::string& scene) {
  const std::string path = write_scene(scene);
  const Run r = run_server("--offline --scene " + path);
  unlink(path.c_str());
  if (r.status != 0) fail_msg("scene %s: exit %d: %s", scene.c_str(), r.status, r.err.c_str());
  try {
    return last_json_line(r.out);
  } catch (const nlohmann::json::exception& e) {
    fail_msg("scene %s: last line is not JSON (%s): %s", scene.c_str(), e.what(), r.out.c_str());
  }
  return {};
}

const std::string kBody = "\"body\": {\"type\": \"box\", \"cells\": [2, 2, 2]}";

// A scene with one tool whose second waypoint has this orientation (and tools[1] the same when
// two is set, so that the message must name the right tool).
std::string with_orientation(const std::string& q, bool two = false) {
  const std::string ok = R"({"path": [{"t": 0, "position": [0, 0, 1]}]})";
  const std::string bad = R"({"path": [{"t": 0, "position": [0, 0, 1]}, {"t": 0.5, )"
                          R"("position": [0, 0, 1], "orientation": )" +
                          q + "}]}";
  return "{" + kBody + ", \"tools\": [" + (two ? ok + ", " : "") + bad + "]}";
}

// One world field set by a scene: its JSON value and what sb_world_def must then hold.
struct FieldCase {
  const char* name;
  const char* value;
  size_t offset, size;
  bool (*holds)(const sb_world_def&);
};
// clang-format off
#define FIELD_CASE(field, value, expr) \
  { #field, value, offsetof(sb_world_def, field), sizeof(sb_world_def::field), \
    [](const sb_world_def& d) { return expr; } }
// clang-format on
// Every field of sb_world_def but internal_cookie, from the header, with a value that is not
// its default.
const FieldCase kFieldCases[] = {
    FIELD_CASE(node_mass, "0.02", d.node_mass == 0.02),
    FIELD_CASE(density, "1000", d.density == 1000),
    FIELD_CASE(damping_alpha, "2.5", d.damping_alpha == 2.5),
    FIELD_CASE(spring_k, "40", d.spring_k == 40),
    FIELD_CASE(youngs_modulus, "5000", d.youngs_modulus == 5000),
    FIELD_CASE(poisson_ratio, "0.3", d.poisson_ratio == 0.3),
    FIELD_CASE(stretch_limit, "1.5", d.stretch_limit == 1.5),
    FIELD_CASE(yield_strain, "0.05", d.yield_strain == 0.05),
    FIELD_CASE(plastic_creep_rate, "4", d.plastic_creep_rate == 4),
    FIELD_CASE(plastic_max_strain, "0.2", d.plastic_max_strain == 0.2),
    FIELD_CASE(dt, "0.005", d.dt == 0.005),
    FIELD_CASE(substeps, "3", d.substeps == 3),
    FIELD_CASE(integrator, "\"implicit_euler\"", d.integrator == SB_INTEGRATOR_IMPLICIT_EULER),
    FIELD_CASE(gravity, "[0.5, 0, -9.81]",
               d.gravity[0] == 0.5 && d.gravity[1] == 0 && d.gravity[2] == -9.81),
    FIELD_CASE(cg_max_iterations, "50", d.cg_max_iterations == 50),
    FIELD_CASE(cg_tolerance, "1e-6", d.cg_tolerance == 1e-6),
    FIELD_CASE(inversion_guard, "false", d.inversion_guard == 0),
    FIELD_CASE(guard_distance, "0.001", d.guard_distance == 0.001),
    FIELD_CASE(guard_force, "0.5", d.guard_force == 0.5),
    FIELD_CASE(fracture, "false", d.fracture == 0),
    FIELD_CASE(max_splits_per_step, "4", d.max_splits_per_step == 4),
    FIELD_CASE(mass_split, "\"duplicate\"", d.mass_split == SB_MASS_SPLIT_DUPLICATE),
    FIELD_CASE(fragment_contact, "true", d.fragment_contact == 1),
    FIELD_CASE(fracture_cuts, "true", d.fracture_cuts == 1),
    FIELD_CASE(max_nodes, "1000", d.max_nodes == 1000),
    FIELD_CASE(max_tets, "6000", d.max_tets == 6000),
    FIELD_CASE(max_kinetic_energy, "2", d.max_kinetic_energy == 2),
    FIELD_CASE(sleep_speed, "0.01", d.sleep_speed == 0.01),
    FIELD_CASE(sleep_time, "0.2", d.sleep_time == 0.2),
    FIELD_CASE(sleep_margin, "0.003", d.sleep_margin == 0.003),
    FIELD_CASE(threads, "2", d.threads == 2),
    FIELD_CASE(guard_ramp, "0.5", d.guard_ramp == 0.5),
    FIELD_CASE(contact_skin, "0.2", d.contact_skin == 0.2),
};
#undef FIELD_CASE

// Loads a scene in process; returns the message ("" when it loaded).
std::string load(const std::string& text, sbs::Scene& scene) {
  const std::string path = write_scene(text);
  std::string error;
  const bool ok = sbs::load_scene(path, scene, error);
  unlink(path.c_str());
  return ok ? "" : error;
}

}  // namespace

// Each field by its name sets that member and no other; the unknown name is refused with its
// name and the list of known ones, which is exactly the header's fields.
static void test_world_fields(void**) {
  const sb_world_def def = sb_default_world_def();
  std::string names;
  for (const FieldCase& f : kFieldCases) {
    sbs::Scene scene;
    const std::string error =
        load("{" + kBody + ", \"world\": {\"" + f.name + "\": " + f.value + "}}", scene);
    if (!error.empty()) fail_msg("world.%s: %s", f.name, error.c_str());
    if (!f.holds(scene.world)) fail_msg("world.%s = %s did not reach the def", f.name, f.value);
    for (const FieldCase& g : kFieldCases) {
      if (&g == &f) continue;
      const unsigned char* a = reinterpret_cast<const unsigned char*>(&scene.world) + g.offset;
      const unsigned char* b = reinterpret_cast<const unsigned char*>(&def) + g.offset;
      if (std::memcmp(a, b, g.size) != 0) fail_msg("world.%s changed %s too", f.name, g.name);
    }
    assert_int_equal(scene.world.internal_cookie, def.internal_cookie);
    names += std::string(names.empty() ? "" : ", ") + f.name;
  }
  // All at once, and the library takes the result.
  std::string all;
  for (const FieldCase& f : kFieldCases)
    all += std::string(all.empty() ? "" : ", ") + "\"" + f.name + "\": " + f.value;
  sbs::Scene scene;
  assert_string_equal(load("{" + kBody + ", \"world\": {" + all + "}}", scene).c_str(), "");
  for (const FieldCase& f : kFieldCases) assert_true(f.holds(scene.world));
  sb_world* w = nullptr;
  SB_CHECK(sb_world_create(&scene.world, &w));
  sb_world_destroy(w);
  const std::string error = load("{" + kBody + ", \"world\": {\"spring_kk\": 1}}", scene);
  if (error.find("world.spring_kk is not a known field (known: " + names + ")") ==
      std::string::npos)
    fail_msg("unexpected message: %s", error.c_str());
  expect_refused("{" + kBody + ", \"world\": {\"spring_kk\": 1}}", "world.spring_kk");
  // Each kind refuses the wrong type with the field named.
  expect_refused("{" + kBody + ", \"world\": {\"spring_k\": true}}",
                 "world.spring_k must be a number");
  expect_refused("{" + kBody + ", \"world\": {\"substeps\": 1.5}}",
                 "world.substeps must be an integer");
  expect_refused("{" + kBody + ", \"world\": {\"fracture\": 1}}",
                 "world.fracture must be true or false");
  expect_refused("{" + kBody + ", \"world\": {\"gravity\": [0, 0]}}",
                 "world.gravity must be an array of 3 numbers");
  expect_refused("{" + kBody + ", \"world\": {\"mass_split\": \"halve\"}}",
                 "world.mass_split = \"halve\" must be one of conserve, duplicate");
}

// Integrator names are the library's: scene files take exactly sb_integrator_name's spellings.
static void test_integrator_names(void**) {
  assert_string_equal(sb_integrator_name(SB_INTEGRATOR_EXPONENTIAL), "exponential");
  assert_string_equal(sb_integrator_name(SB_INTEGRATOR_SYMPLECTIC_EULER), "symplectic_euler");
  assert_string_equal(sb_integrator_name(SB_INTEGRATOR_IMPLICIT_EULER), "implicit_euler");
  assert_string_equal(sb_integrator_name(SB_INTEGRATOR_COUNT), "unknown");
  assert_string_equal(sb_integrator_name(sb_integrator(-1)), "unknown");
  for (int i = 0; i < SB_INTEGRATOR_COUNT; ++i) {
    sbs::Scene scene;
    const std::string name = sb_integrator_name(sb_integrator(i));
    assert_string_equal(
        load("{" + kBody + ", \"world\": {\"integrator\": \"" + name + "\"}}", scene).c_str(), "");
    assert_int_equal(scene.world.integrator, i);
  }
  expect_refused("{" + kBody + ", \"world\": {\"integrator\": \"symplectic Euler\"}}",
                 "world.integrator = \"symplectic Euler\" must be one of exponential, "
                 "symplectic_euler, implicit_euler");
}

static void test_paper_sphere(void**) {
  check_paper_scene("paper-sphere.json");
}
static void test_paper_cylinder(void**) {
  check_paper_scene("paper-cylinder.json");
}

// The shipped blade scene: a blade lowered through the anchored paper block cuts it in two
// inside its tets (250 of them, into copies with 132 virtual nodes), no split needed, mass kept.
static void test_paper_blade(void**) {
  const Run r = run_server("--offline --scene " SB_SOURCE_DIR "/server/scenes/paper-blade.json");
  if (r.status != 0) fail_msg("paper-blade.json: exit %d: %s", r.status, r.err.c_str());
  const nlohmann::json j = last_json_line(r.out);
  std::printf("%s\n", j.dump().c_str());
  assert_int_equal(j["fragments"].get<int>(), 2);
  assert_int_equal(j["tets"].get<int>(), 2750);
  assert_int_equal(j["nodes"].get<int>(), 858);
  assert_int_equal(j["splits"].get<int>(), 0);
  assert_true(std::fabs(j["mass_final"].get<double>() - j["mass_initial"].get<double>()) <=
              4e-16 * j["mass_initial"].get<double>());
  assert_string_equal(j["status"].get<std::string>().c_str(), "ok");
}

// The scene's "threads" splits the step among the world's pool: the paper sphere scene run by
// the server with 1 and 3 threads ends in one state hash (and split count).
static void test_threads_same_hash(void**) {
  std::ifstream in(SB_SOURCE_DIR "/server/scenes/paper-sphere.json");
  nlohmann::json scene = nlohmann::json::parse(in);
  std::string hash[2];
  int splits[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    scene["world"]["threads"] = k == 0 ? 1 : 3;
    const std::string path = write_scene(scene.dump());
    const Run r = run_server("--offline --scene " + path);
    unlink(path.c_str());
    if (r.status != 0) fail_msg("threads %d: exit %d: %s", k == 0 ? 1 : 3, r.status, r.err.c_str());
    const nlohmann::json j = last_json_line(r.out);
    hash[k] = j["state_hash"].get<std::string>();
    splits[k] = j["splits"].get<int>();
  }
  assert_true(splits[0] > 0);
  assert_int_equal(splits[0], splits[1]);
  assert_string_equal(hash[0].c_str(), hash[1].c_str());
}

// The sphere press in material mode on the uniform block and on the graded Gmsh blocks
// (tests/data/graded): each loads its mesh, breaks under the sphere and keeps its mass exactly
// (the paper block's 7.26 kg, from the density over its 5e-4 m^3).
static void test_material_scenes(void**) {
  struct {
    const char* file;
    int nodes, tets;
  } scenes[] = {{"material-sphere.json", 726, 2500},
                {"graded-sphere.json", 1404, 6295},
                {"graded-fine-sphere.json", 3920, 20562}};
  for (const auto& sc : scenes) {
    const Run r =
        run_server(std::string("--offline --scene ") + SB_SOURCE_DIR "/server/scenes/" + sc.file);
    if (r.status != 0) fail_msg("%s: exit %d: %s", sc.file, r.status, r.err.c_str());
    const nlohmann::json j = last_json_line(r.out);
    std::printf("%s: %d splits, %d fragments\n", sc.file, j["splits"].get<int>(),
                j["fragments"].get<int>());
    assert_int_equal(j["nodes_initial"].get<int>(), sc.nodes);
    assert_int_equal(j["tets_initial"].get<int>(), sc.tets);
    assert_int_equal(j["steps"].get<int>(), 3500);
    assert_true(j["splits"].get<int>() > 100);
    assert_true(j["fragments"].get<int>() > 1);
    assert_true(j["mass_final"].get<double>() == j["mass_initial"].get<double>());
    assert_true(std::fabs(j["mass_initial"].get<double>() - 7.26) < 1e-9);
    assert_string_equal(j["status"].get<std::string>().c_str(), "ok");
  }
}

// The 40x40x20 block (1 cm cells) with sleeping, asleep from the start where it rests
// (sleep_at_start): the sphere's press breaks it and the mass is kept.
static void test_big_scene(void**) {
  const Run r = run_server("--offline --scene " SB_SOURCE_DIR "/server/scenes/big-sphere.json");
  if (r.status != 0) fail_msg("big-sphere.json: exit %d: %s", r.status, r.err.c_str());
  const nlohmann::json j = last_json_line(r.out);
  std::printf("big-sphere.json: %d splits, %d fragments, %.1f us a step (median)\n",
              j["splits"].get<int>(), j["fragments"].get<int>(),
              j["us_per_step_median"].get<double>());
  assert_int_equal(j["nodes_initial"].get<int>(), 41 * 41 * 21);
  assert_int_equal(j["tets_initial"].get<int>(), 160000);
  assert_true(j["splits"].get<int>() > 100);
  assert_true(j["fragments"].get<int>() > 1);
  assert_true(j["mass_final"].get<double>() == j["mass_initial"].get<double>());
  assert_string_equal(j["status"].get<std::string>().c_str(), "ok");
}

static void test_bad_scenes(void**) {
  const std::string body = "\"body\": {\"type\": \"box\", \"cells\": [2, 2, 2]}";
  expect_refused("{" + body + ", \"sleep_at_start\": true}", "scene.sleep_at_start");
  expect_refused("{" + body + ", \"sleep_at_start\": 1, \"world\": {\"sleep_speed\": 0.001}}",
                 "scene.sleep_at_start");
  expect_refused("{" + body + ", \"world\": {\"dt\": -1}}", "dt");
  expect_refused("{" + body + ", \"world\": {\"dt\": \"fast\"}}", "world.dt");
  expect_refused("{" + body + ", \"world\": {\"integrator\": \"rk4\"}}", "world.integrator");
  expect_refused("{" + body + ", \"world\": {\"speed\": 1}}", "world.speed");
  expect_refused("{\"body\": {\"type\": \"box\", \"cells\": [2, 0, 2]}}", "body.cells[1]");
  expect_refused("{\"body\": {\"type\": \"sphere\"}}", "body.type");
  expect_refused("{\"world\": {}}", "body");
  expect_refused("{" + body + ", \"tools\": [{\"shape\": \"sphere\"}]}", "tools[0].path");
  expect_refused("{" + body +
                     ", \"tools\": [{\"shape\": \"sphere\", \"radius\": -1, \"path\": [{\"t\": 0, "
                     "\"position\": [0,0,0]}]}]}",
                 "radius");
  expect_refused("{" + body +
                     ", \"tools\": [{\"path\": [{\"t\": 1, \"position\": [0,0,0]}, {\"t\": 0.5, "
                     "\"position\": [0,0,0]}]}]}",
                 "tools[0].path[1].t");
  expect_refused("{" + body + ", \"anchors\": [{\"nodes\": [999]}]}", "node 999");
  expect_refused("{" + body + ", \"duration\": 0}", "duration");
  expect_refused("{" + body + ", ", "not valid JSON");
  expect_refused("{\"body\": {\"type\": \"gmsh\", \"file\": \"/nonexistent.msh\"}}",
                 "/nonexistent.msh");
  const Run r = run_server("--offline --scene /nonexistent/scene.json");
  assert_int_equal(r.status, 2);
  assert_true(r.err.find("/nonexistent/scene.json") != std::string::npos);
  const Run u = run_server("--frobnicate");
  assert_int_equal(u.status, 2);
}

// duration / dt is bounded (it was llround'ed unchecked, and a timing vector of that size
// reserved: bad_alloc, length_error); a run longer than the timings kept still has a median.
static void test_step_count(void**) {
  const std::string long_run = "{" + kBody + ", \"duration\": 1e9, \"world\": {\"dt\": 1e-3}}";
  expect_refused(long_run, "scene.duration");
  expect_refused(long_run, "world.dt");
  expect_refused("{" + kBody + ", \"world\": {\"dt\": 1e-300}}", "scene.duration");
  expect_refused("{" + kBody + ", \"duration\": 1e308, \"world\": {\"dt\": 1e-308}}",
                 "scene.duration");
  const nlohmann::json j =
      expect_runs("{" + kBody + ", \"duration\": 1100, \"world\": {\"dt\": 1e-3}}");
  assert_int_equal(j["steps"].get<int64_t>(), 1100000);
  assert_true(j["us_per_step_median"].get<double>() > 0);
}

// Integers are range-checked before they become int32_t (4294967301 anchored node 5, and
// 2^64 - 1 wrapped to -1).
static void test_integer_fields(void**) {
  const std::string anchors =
      "{" + kBody + ", \"anchors\": [{\"lo\": [0, 0, 0], \"hi\": [0, 0, 0]}, ";
  expect_refused(anchors + "{\"nodes\": [0, 4294967301]}]}", "anchors[1].nodes[1]");
  expect_refused(anchors + "{\"nodes\": [-1]}]}", "anchors[1].nodes[0]");
  expect_refused(anchors + "{\"nodes\": [1.5]}]}", "anchors[1].nodes[0] must be an integer");
  expect_refused(anchors + "{\"nodes\": [18446744073709551615]}]}", "anchors[1].nodes[0]");
  expect_refused("{" + kBody + ", \"world\": {\"substeps\": 18446744073709551615}}",
                 "world.substeps");
  expect_refused("{" + kBody + ", \"world\": {\"max_nodes\": 4294967297}}", "world.max_nodes");
  expect_refused("{" + kBody + ", \"render\": {\"every\": 18446744073709551615}}", "render.every");
  expect_refused(R"({"body": {"type": "box", "cells": [2, 18446744073709551615, 2]}})",
                 "body.cells[1]");
  expect_runs(anchors + "{\"nodes\": [0, 26]}]}");
}

// Waypoint orientations that sb_tool_set_pose would refuse are refused at load (the tool used to
// stop following its path mid-run, exit 0); non-unit ones are normalised.
static void test_waypoint_orientation(void**) {
  expect_refused(with_orientation("[0, 0, 0, 0]"), "tools[0].path[1].orientation");
  expect_refused(with_orientation("[0, 0, 0, 0]", true), "tools[1].path[1].orientation");
  expect_refused(with_orientation("[1e-13, 0, 0, 0]"), "tools[0].path[1].orientation");
  expect_refused(with_orientation("[1e200, 1e200, 0, 0]"), "tools[0].path[1].orientation");
  expect_refused(with_orientation("[1, 0, 0]"), "tools[0].path[1].orientation");
  expect_refused(with_orientation("[1e999, 0, 0, 0]"), "number overflow");  // no abort
  expect_refused("{" + kBody +
                     R"(, "tools": [{"path": [{"t": 0, "position": [-1e308, 0, 1]}, )"
                     R"({"t": 0.5, "position": [1e308, 0, 1]}]}]})",
                 "tools[0].path[1].position");
  expect_refused("{" + kBody +
                     R"(, "tools": [{"path": [{"t": -1e308, "position": [0, 0, 1]}, )"
                     R"({"t": 1e308, "position": [0, 0, 1]}]}]})",
                 "tools[0].path[1].t");
  assert_string_equal(
      expect_runs(with_orientation("[2, 0, 0, 0]", true))["status"].get<std::string>().c_str(),
      "ok");
}

// --offline checks the "server" section as real-time mode does.
static void test_server_section(void**) {
  expect_refused("{" + kBody + ", \"server\": {\"max_forcee\": 3}}", "server.max_forcee");
  expect_refused("{" + kBody + ", \"server\": {\"max_force\": -1}}", "server.max_force");
  expect_refused("{" + kBody + ", \"server\": {\"lock_memory\": 1}}", "server.lock_memory");
  expect_refused("{" + kBody + ", \"server\": {\"priority\": 1}}", "server.priority");
  expect_refused("{" + kBody + ", \"server\": [1]}", "server must be an object");
  expect_runs("{" + kBody + ", \"server\": {\"max_force\": 5, \"phase_lock\": false}}");
}

// The scene name is escaped in the summary, which stays valid JSON.
static void test_name_escaped(void**) {
  const nlohmann::json j = expect_runs("{" + kBody + R"(, "name": "a\"b\\c\nd\t\u00e9\u0001"})");
  assert_string_equal(j["scene"].get<std::string>().c_str(), "a\"b\\c\nd\t\u00e9\x01");
}

// world takes the sleeping fields of sb_world_def too.
static void test_sleep_fields(void**) {
  const nlohmann::json j = expect_runs(
      "{" + kBody +
      ", \"world\": {\"sleep_speed\": 0.01, \"sleep_time\": 0.05, \"sleep_margin\": 0.001}}");
  assert_string_equal(j["status"].get<std::string>().c_str(), "ok");
  expect_refused("{" + kBody + ", \"world\": {\"sleep_speed\": -1}}", "sleep_speed");
  expect_refused("{" + kBody + ", \"world\": {\"sleep_time\": 0}}", "sleep_time");
  expect_refused("{" + kBody + ", \"world\": {\"sleep_margin\": \"far\"}}", "world.sleep_margin");
}

// --vtk: frames every N steps plus the first and last state, indexed by body.pvd; each frame's
// piece has the world's node count and its tets (the Python tests read the arrays back with
// meshio and compare them with the API's values).
static void test_vtk_frames(void**) {
  char dir[] = "/tmp/sb_vtkXXXXXX";
  assert_non_null(mkdtemp(dir));
  const std::string out = std::string(dir) + "/frames";
  const Run r =
      run_server("--offline --scene " SB_SOURCE_DIR "/server/scenes/paper-sphere.json --vtk " +
                 out + " --vtk-every 100");
  if (r.status != 0) fail_msg("exit %d: %s", r.status, r.err.c_str());
  const nlohmann::json j = last_json_line(r.out);
  assert_int_equal(j["vtk_frames"].get<int>(), 5);  // steps 0, 100, 200, 300, 350
  const std::string pvd = read_file(out + "/body.pvd");
  size_t sets = 0;
  for (size_t at = pvd.find("<DataSet"); at != std::string::npos; at = pvd.find("<DataSet", at + 1))
    ++sets;
  assert_int_equal(sets, 5);
  assert_non_null(std::strstr(pvd.c_str(), "file=\"body_000004.vtu\""));
  const std::string vtu = read_file(out + "/body_000004.vtu");
  const std::string points = "NumberOfPoints=\"" + std::to_string(j["nodes"].get<int>()) + "\"";
  assert_true(vtu.find(points) != std::string::npos);
  assert_true(vtu.find("<AppendedData encoding=\"raw\">") != std::string::npos);
  assert_true(vtu.find("Name=\"fragment\"") != std::string::npos);
  std::filesystem::remove_all(dir);
  // Refused: a bad stride, and --vtk outside an offline run.
  const std::string scene = " --scene " SB_SOURCE_DIR "/server/scenes/paper-sphere.json";
  assert_int_equal(run_server("--offline --vtk " + out + " --vtk-every 0" + scene).status, 2);
  assert_int_equal(run_server("--vtk " + out + scene).status, 2);
  assert_false(std::filesystem::exists(out));
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_paper_sphere),
      cmocka_unit_test(test_paper_cylinder),
      cmocka_unit_test(test_paper_blade),
      cmocka_unit_test(test_bad_scenes),
      cmocka_unit_test(test_step_count),
      cmocka_unit_test(test_integer_fields),
      cmocka_unit_test(test_waypoint_orientation),
      cmocka_unit_test(test_server_section),
      cmocka_unit_test(test_name_escaped),
      cmocka_unit_test(test_sleep_fields),
      cmocka_unit_test(test_world_fields),
      cmocka_unit_test(test_integrator_names),
      cmocka_unit_test(test_vtk_frames),
      cmocka_unit_test(test_material_scenes),
      cmocka_unit_test(test_big_scene),
      cmocka_unit_test(test_threads_same_hash),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
