#include "scene.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace sbs {

using nlohmann::json;

namespace {

struct Bad {
  std::string what;
};

[[noreturn]] void bad(const std::string& field, const std::string& why) {
  throw Bad{field + " " + why};
}

double number(const json& j, const std::string& field) {
  if (!j.is_number()) bad(field, "must be a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) bad(field, "must be finite");
  return v;
}
double number_in(const json& obj, const char* key, const std::string& at, double fallback) {
  if (!obj.contains(key)) return fallback;
  return number(obj[key], at + "." + key);
}
// An integer in lo..hi. Unsigned JSON values above INT64_MAX would wrap in get<int64_t>(), so
// they are compared as unsigned first.
int32_t integer(const json& j, const std::string& field, int32_t lo = INT32_MIN,
                int32_t hi = INT32_MAX) {
  if (!j.is_number_integer()) bad(field, "must be an integer");
  const std::string range = "must be in " + std::to_string(lo) + ".." + std::to_string(hi);
  if (j.is_number_unsigned() && j.get<uint64_t>() > uint64_t(hi))
    bad(field, "= " + std::to_string(j.get<uint64_t>()) + " " + range);
  const int64_t v = j.get<int64_t>();
  if (v < lo || v > hi) bad(field, "= " + std::to_string(v) + " " + range);
  return int32_t(v);
}
int32_t integer_in(const json& obj, const char* key, const std::string& at, int32_t fallback) {
  if (!obj.contains(key)) return fallback;
  return integer(obj[key], at + "." + key);
}
bool bool_in(const json& obj, const char* key, const std::string& at, bool fallback) {
  if (!obj.contains(key)) return fallback;
  if (!obj[key].is_boolean()) bad(at + "." + key, "must be true or false");
  return obj[key].get<bool>();
}
void vec_in(const json& obj, const char* key, const std::string& at, double* out, int n) {
  if (!obj.contains(key)) return;
  const json& j = obj[key];
  const std::string field = at + "." + key;
  if (!j.is_array() || int(j.size()) != n)
    bad(field, "must be an array of " + std::to_string(n) + " numbers");
  for (int i = 0; i < n; ++i) out[i] = number(j[size_t(i)], field + "[" + std::to_string(i) + "]");
}
std::string string_in(const json& obj, const char* key, const std::string& at,
                      const std::string& fallback) {
  if (!obj.contains(key)) return fallback;
  if (!obj[key].is_string()) bad(at + "." + key, "must be a string");
  return obj[key].get<std::string>();
}
void only_keys(const json& obj, const std::string& at, std::initializer_list<const char*> keys) {
  if (!obj.is_object()) bad(at, "must be an object");
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool known = false;
    for (const char* k : keys) known = known || it.key() == k;
    if (!known) bad(at + "." + it.key(), "is not a known field");
  }
}
template <class E>
E choice(const json& obj, const char* key, const std::string& at, E fallback,
         std::initializer_list<std::pair<const char*, E>> names) {
  if (!obj.contains(key)) return fallback;
  const std::string v = string_in(obj, key, at, "");
  std::string all;
  for (const auto& n : names) {
    if (v == n.first) return n.second;
    all += std::string(all.empty() ? "" : ", ") + n.first;
  }
  bad(at + "." + key, "= \"" + v + "\" must be one of " + all);
}

// The fields of sb_world_def a scene's "world" section takes (all but internal_cookie), in the
// header's order: the one list its parser, its accepted names and its messages come from. The
// library checks the values (its messages name the field too); the scene checks their types.
enum class Kind { Number, Integer, Flag, Vec3, Integrator, MassSplit };
struct WorldField {
  const char* name;
  Kind kind;
  size_t offset, size;
};
// clang-format off
#define SB_WORLD_FIELD(field, kind) \
  { #field, Kind::kind, offsetof(sb_world_def, field), sizeof(sb_world_def::field) }
// clang-format on
constexpr WorldField kWorldFields[] = {
    SB_WORLD_FIELD(node_mass, Number),
    SB_WORLD_FIELD(density, Number),
    SB_WORLD_FIELD(damping_alpha, Number),
    SB_WORLD_FIELD(spring_k, Number),
    SB_WORLD_FIELD(youngs_modulus, Number),
    SB_WORLD_FIELD(poisson_ratio, Number),
    SB_WORLD_FIELD(stretch_limit, Number),
    SB_WORLD_FIELD(yield_strain, Number),
    SB_WORLD_FIELD(plastic_creep_rate, Number),
    SB_WORLD_FIELD(plastic_max_strain, Number),
    SB_WORLD_FIELD(dt, Number),
    SB_WORLD_FIELD(substeps, Integer),
    SB_WORLD_FIELD(integrator, Integrator),
    SB_WORLD_FIELD(gravity, Vec3),
    SB_WORLD_FIELD(cg_max_iterations, Integer),
    SB_WORLD_FIELD(cg_tolerance, Number),
    SB_WORLD_FIELD(inversion_guard, Flag),
    SB_WORLD_FIELD(guard_distance, Number),
    SB_WORLD_FIELD(guard_force, Number),
    SB_WORLD_FIELD(fracture, Flag),
    SB_WORLD_FIELD(max_splits_per_step, Integer),
    SB_WORLD_FIELD(mass_split, MassSplit),
    SB_WORLD_FIELD(fragment_contact, Flag),
    SB_WORLD_FIELD(fracture_cuts, Flag),
    SB_WORLD_FIELD(max_nodes, Integer),
    SB_WORLD_FIELD(max_tets, Integer),
    SB_WORLD_FIELD(max_kinetic_energy, Number),
    SB_WORLD_FIELD(sleep_speed, Number),
    SB_WORLD_FIELD(sleep_time, Number),
    SB_WORLD_FIELD(sleep_margin, Number),
    SB_WORLD_FIELD(threads, Integer),
    SB_WORLD_FIELD(guard_ramp, Number),
    SB_WORLD_FIELD(contact_skin, Number),
};
#undef SB_WORLD_FIELD

constexpr size_t kind_size(Kind k) {
  switch (k) {
    case Kind::Number:
      return sizeof(double);
    case Kind::Integer:
    case Kind::Flag:
      return sizeof(int32_t);
    case Kind::Vec3:
      return 3 * sizeof(double);
    case Kind::Integrator:
      return sizeof(sb_integrator);
    case Kind::MassSplit:
      return sizeof(sb_mass_split);
  }
  return 0;
}
// Each entry's kind fits its member's size, the entries keep the header's order and the last
// ends just before internal_cookie. That none is missing is tested (tests/server/test_scenes).
constexpr bool table_fits_header() {
  size_t end = 0;
  for (const WorldField& f : kWorldFields) {
    if (f.size != kind_size(f.kind) || f.offset < end) return false;
    end = f.offset + f.size;
  }
  return end <= offsetof(sb_world_def, internal_cookie) &&
         offsetof(sb_world_def, internal_cookie) - end < sizeof(double);
}
static_assert(table_fits_header(), "kWorldFields does not match sb_world_def");

const WorldField* world_field(const std::string& name) {
  for (const WorldField& f : kWorldFields)
    if (name == f.name) return &f;
  return nullptr;
}

std::string world_field_list() {
  std::string all;
  for (const WorldField& f : kWorldFields) all += std::string(all.empty() ? "" : ", ") + f.name;
  return all;
}

// The section "world" over the defaults in d: unknown names are refused with the list of the
// known ones; each value is read as its kind.
void parse_world(const json& w, sb_world_def& d) {
  const std::string at = "world";
  if (!w.is_object()) bad(at, "must be an object");
  for (auto it = w.begin(); it != w.end(); ++it)
    if (!world_field(it.key()))
      bad(at + "." + it.key(), "is not a known field (known: " + world_field_list() + ")");
  for (const WorldField& f : kWorldFields) {
    if (!w.contains(f.name)) continue;
    unsigned char* member = reinterpret_cast<unsigned char*>(&d) + f.offset;
    auto store = [&](auto value) { std::memcpy(member, &value, sizeof value); };
    switch (f.kind) {
      case Kind::Number:
        store(number_in(w, f.name, at, 0));
        break;
      case Kind::Integer:
        store(integer_in(w, f.name, at, 0));
        break;
      case Kind::Flag:
        store(int32_t(bool_in(w, f.name, at, false) ? 1 : 0));
        break;
      case Kind::Vec3: {
        double v[3];
        std::memcpy(v, member, sizeof v);
        vec_in(w, f.name, at, v, 3);
        std::memcpy(member, v, sizeof v);
        break;
      }
      case Kind::Integrator: {
        // The library's names, so that scene files and messages spell them one way.
        const std::string v = string_in(w, f.name, at, "");
        std::string all;
        int found = -1;
        for (int i = 0; i < SB_INTEGRATOR_COUNT; ++i) {
          const char* name = sb_integrator_name(sb_integrator(i));
          if (v == name) found = i;
          all += std::string(all.empty() ? "" : ", ") + name;
        }
        if (found < 0) bad(at + "." + f.name, "= \"" + v + "\" must be one of " + all);
        store(sb_integrator(found));
        break;
      }
      case Kind::MassSplit:
        store(choice<sb_mass_split>(
            w, f.name, at, SB_MASS_SPLIT_CONSERVE,
            {{"conserve", SB_MASS_SPLIT_CONSERVE}, {"duplicate", SB_MASS_SPLIT_DUPLICATE}}));
        break;
    }
  }
}

// Normalises a waypoint's quaternion as sb_tool_set_pose would, refusing what it would refuse
// mid-run (zero, or a norm that under- or overflows). Interpolating unit quaternions along the
// shorter arc cannot pass near zero, so every pose between waypoints is accepted too.
void unit_quaternion(double q[4], const std::string& field) {
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::isfinite(n) && n > 1e-12)) {
    std::ostringstream msg;
    msg << "= [" << q[0] << ", " << q[1] << ", " << q[2] << ", " << q[3]
        << "] is not a quaternion w x y z that can be normalised (norm " << n << ")";
    bad(field, msg.str());
  }
  for (int i = 0; i < 4; ++i) q[i] /= n;
}

std::string resolve(const std::string& dir, const std::string& p) {
  if (p.empty() || p[0] == '/') return p;
  return dir + p;
}

void parse_render(const json& r, RenderSettings& out) {
  const std::string at = "render";
  only_keys(r, at, {"width", "height", "camera", "every", "colour", "tools", "legend"});
  out.width = integer_in(r, "width", at, 0);
  out.height = integer_in(r, "height", at, 0);
  if (r.contains("width") && (out.width < 1 || out.width > 8192))
    bad("render.width", "must be in 1..8192");
  if (r.contains("height") && (out.height < 1 || out.height > 8192))
    bad("render.height", "must be in 1..8192");
  out.every = integer_in(r, "every", at, 0);
  if (r.contains("every") && out.every < 1) bad("render.every", "must be >= 1");
  out.colour = choice<std::string>(
      r, "colour", at, "", {{"plain", "plain"}, {"fragment", "fragment"}, {"strain", "strain"}});
  out.tools = choice<std::string>(
      r, "tools", at, "",
      {{"translucent", "translucent"}, {"wireframe", "wireframe"}, {"hidden", "hidden"}});
  if (r.contains("legend")) out.legend = bool_in(r, "legend", at, false) ? 1 : 0;
  if (r.contains("camera")) {
    const json& c = r["camera"];
    const std::string cat = "render.camera";
    only_keys(c, cat, {"position", "target", "up", "fov", "direction"});
    if (c.contains("position") != c.contains("target"))
      bad(cat, "needs both \"position\" and \"target\" (or \"direction\" to frame the body)");
    if (c.contains("position") && c.contains("direction"))
      bad(cat, "takes \"position\" and \"target\", or \"direction\", not both");
    out.has_camera = c.contains("position");
    vec_in(c, "position", cat, out.position, 3);
    vec_in(c, "target", cat, out.target, 3);
    out.has_direction = c.contains("direction");
    vec_in(c, "direction", cat, out.direction, 3);
    vec_in(c, "up", cat, out.up, 3);
    out.fov = number_in(c, "fov", cat, 0);
    if (c.contains("fov") && !(out.fov > 0 && out.fov <= 170))
      bad(cat + ".fov", "must be in (0, 170]");
  }
}

void parse(const json& root, const std::string& dir, Scene& s) {
  only_keys(root, "scene",
            {"name", "world", "body", "anchors", "tools", "duration", "render", "server",
             "sleep_at_start"});
  s.name = string_in(root, "name", "scene", "scene");
  s.world = sb_default_world_def();
  if (root.contains("world")) parse_world(root["world"], s.world);
  if (!root.contains("body")) bad("body", "is missing");
  const json& b = root["body"];
  if (!b.is_object()) bad("body", "must be an object");
  s.body_type = string_in(b, "type", "body", "");
  s.box = sb_default_box_def();
  if (s.body_type == "box") {
    only_keys(b, "body", {"type", "cells", "cell_size", "origin"});
    if (b.contains("cells")) {
      const json& c = b["cells"];
      if (!c.is_array() || c.size() != 3) bad("body.cells", "must be an array of 3 integers");
      for (int i = 0; i < 3; ++i)
        s.box.cells[i] = integer(c[size_t(i)], "body.cells[" + std::to_string(i) + "]", 1, 1000);
    }
    s.box.cell_size = number_in(b, "cell_size", "body", s.box.cell_size);
    vec_in(b, "origin", "body", s.box.origin, 3);
  } else if (s.body_type == "tetgen") {
    only_keys(b, "body", {"type", "node", "ele"});
    s.node_path = resolve(dir, string_in(b, "node", "body", ""));
    s.ele_path = resolve(dir, string_in(b, "ele", "body", ""));
    if (s.node_path.empty() || s.ele_path.empty())
      bad("body", "of type tetgen needs \"node\" and \"ele\" paths");
  } else if (s.body_type == "gmsh") {
    only_keys(b, "body", {"type", "file"});
    s.msh_path = resolve(dir, string_in(b, "file", "body", ""));
    if (s.msh_path.empty()) bad("body.file", "is missing");
  } else {
    bad("body.type", "= \"" + s.body_type + "\" must be one of box, tetgen, gmsh");
  }
  if (root.contains("anchors")) {
    const json& a = root["anchors"];
    if (!a.is_array()) bad("anchors", "must be an array");
    for (size_t i = 0; i < a.size(); ++i) {
      const std::string at = "anchors[" + std::to_string(i) + "]";
      only_keys(a[i], at, {"lo", "hi", "nodes"});
      if (a[i].contains("nodes")) {
        const json& n = a[i]["nodes"];
        if (!n.is_array()) bad(at + ".nodes", "must be an array of node indices");
        for (size_t k = 0; k < n.size(); ++k)
          s.anchor_nodes.push_back(integer(n[k], at + ".nodes[" + std::to_string(k) + "]", 0));
      } else {
        if (!a[i].contains("lo") || !a[i].contains("hi"))
          bad(at, "needs \"lo\" and \"hi\" (a region) or \"nodes\"");
        Scene::Region r;
        vec_in(a[i], "lo", at, r.lo, 3);
        vec_in(a[i], "hi", at, r.hi, 3);
        s.anchor_regions.push_back(r);
      }
    }
  }
  if (root.contains("tools")) {
    const json& ts = root["tools"];
    if (!ts.is_array()) bad("tools", "must be an array");
    for (size_t i = 0; i < ts.size(); ++i) {
      const std::string at = "tools[" + std::to_string(i) + "]";
      const json& t = ts[i];
      only_keys(t, at, {"shape", "radius", "half_length", "half_extents", "contact", "path"});
      ToolScript tool;
      tool.def = sb_default_tool_def();
      tool.def.shape = choice<sb_tool_shape>(t, "shape", at, SB_TOOL_SPHERE,
                                             {{"sphere", SB_TOOL_SPHERE},
                                              {"cylinder", SB_TOOL_CYLINDER},
                                              {"capsule", SB_TOOL_CAPSULE},
                                              {"blade", SB_TOOL_BLADE},
                                              {"box", SB_TOOL_BOX}});
      tool.def.radius = number_in(t, "radius", at, tool.def.radius);
      tool.def.half_length = number_in(t, "half_length", at, tool.def.half_length);
      vec_in(t, "half_extents", at, tool.def.half_extents, 3);
      tool.def.contact = choice<sb_contact_mode>(
          t, "contact", at, SB_CONTACT_AUTO,
          {{"auto", SB_CONTACT_AUTO}, {"nodes", SB_CONTACT_NODES}, {"tets", SB_CONTACT_TETS}});
      if (!t.contains("path") || !t["path"].is_array() || t["path"].empty())
        bad(at + ".path", "must be a non-empty array of waypoints {t, position, orientation}");
      const json& path = t["path"];
      for (size_t k = 0; k < path.size(); ++k) {
        const std::string pat = at + ".path[" + std::to_string(k) + "]";
        only_keys(path[k], pat, {"t", "position", "orientation"});
        Waypoint wp;
        wp.pose = sb_default_tool_def().pose;
        if (!path[k].contains("t") || !path[k].contains("position"))
          bad(pat, "needs \"t\" and \"position\"");
        wp.t = number(path[k]["t"], pat + ".t");
        vec_in(path[k], "position", pat, wp.pose.position, 3);
        vec_in(path[k], "orientation", pat, wp.pose.orientation, 4);
        unit_quaternion(wp.pose.orientation, pat + ".orientation");
        if (!tool.path.empty() && !(wp.t > tool.path.back().t))
          bad(pat + ".t", "must be greater than the previous waypoint's t");
        // pose_at interpolates with these differences: an infinite one would give the tool a
        // non-finite pose mid-run.
        if (!tool.path.empty()) {
          const Waypoint& prev = tool.path.back();
          if (!std::isfinite(wp.t - prev.t)) bad(pat + ".t", "is too far from the previous t");
          for (int d = 0; d < 3; ++d)
            if (!std::isfinite(wp.pose.position[d] - prev.pose.position[d]))
              bad(pat + ".position", "is too far from the previous waypoint's position");
        }
        tool.path.push_back(wp);
      }
      tool.def.pose = tool.path.front().pose;
      s.tools.push_back(tool);
    }
  }
  if (root.contains("render")) parse_render(root["render"], s.render);
  s.duration = number_in(root, "duration", "scene", s.duration);
  if (!(s.duration > 0)) bad("scene.duration", "must be > 0");
  s.sleep_at_start = bool_in(root, "sleep_at_start", "scene", false);
  if (s.sleep_at_start && !(s.world.sleep_speed > 0))
    bad("scene.sleep_at_start", "needs world.sleep_speed > 0 (sleeping is off)");
}

}  // namespace

bool load_scene(const std::string& path, Scene& out, std::string& error) {
  std::ifstream in(path);
  if (!in) {
    error = "cannot open scene file " + path;
    return false;
  }
  std::stringstream text;
  text << in.rdbuf();
  json root;
  try {
    root = json::parse(text.str());
  } catch (const json::exception& e) {  // parse_error, or out_of_range for a number like 1e999
    error = path + ": not valid JSON: " + e.what();
    return false;
  }
  const size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "" : path.substr(0, slash + 1);
  try {
    parse(root, dir, out);
  } catch (const Bad& b) {
    error = path + ": " + b.what;
    return false;
  } catch (const json::exception& e) {
    error = path + ": " + e.what();
    return false;
  } catch (const std::exception& e) {  // e.g. bad_alloc: still a message and exit 2, no abort
    error = path + ": " + e.what();
    return false;
  }
  return true;
}

sb_pose pose_at(const ToolScript& tool, double t) {
  const auto& p = tool.path;
  if (t <= p.front().t) return p.front().pose;
  if (t >= p.back().t) return p.back().pose;
  size_t k = 1;
  while (p[k].t < t) ++k;
  const double s = (t - p[k - 1].t) / (p[k].t - p[k - 1].t);
  sb_pose out;
  for (int i = 0; i < 3; ++i)
    out.position[i] =
        p[k - 1].pose.position[i] + s * (p[k].pose.position[i] - p[k - 1].pose.position[i]);
  double dot = 0;
  for (int i = 0; i < 4; ++i) dot += p[k - 1].pose.orientation[i] * p[k].pose.orientation[i];
  const double sign = dot < 0 ? -1 : 1;
  for (int i = 0; i < 4; ++i)
    out.orientation[i] = p[k - 1].pose.orientation[i] +
                         s * (sign * p[k].pose.orientation[i] - p[k - 1].pose.orientation[i]);
  return out;  // the library normalises the quaternion
}

bool build_world(const Scene& s, sb_world** out, std::vector<int32_t>& tool_ids,
                 std::string& error) {
  *out = nullptr;
  sb_world* w = nullptr;
  auto check = [&](sb_status st) {
    if (st == SB_OK) return true;
    error = sb_last_error();
    sb_world_destroy(w);
    w = nullptr;
    return false;
  };
  if (!check(sb_world_create(&s.world, &w))) return false;
  sb_status st = SB_OK;
  if (s.body_type == "box") st = sb_world_add_box(w, &s.box);
  if (s.body_type == "tetgen")
    st = sb_world_load_tetgen(w, s.node_path.c_str(), s.ele_path.c_str());
  if (s.body_type == "gmsh") st = sb_world_load_gmsh(w, s.msh_path.c_str());
  if (!check(st)) return false;
  for (const auto& r : s.anchor_regions)
    if (!check(sb_world_anchor_region(w, r.lo, r.hi, nullptr))) return false;
  for (int32_t n : s.anchor_nodes)
    if (!check(sb_world_anchor_node(w, n, 1))) return false;
  tool_ids.clear();
  for (const auto& t : s.tools) {
    int32_t id;
    if (!check(sb_tool_create(w, &t.def, &id))) return false;
    tool_ids.push_back(id);
  }
  if (s.sleep_at_start && !check(sb_world_sleep_resting(w, nullptr))) return false;
  *out = w;
  return true;
}

}  // namespace sbs
