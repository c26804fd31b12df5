// Scene files (JSON): body, material, integrator, anchors, tools with scripted paths, duration.
#pragma once
#include <string>
#include <vector>

#include "softbreak/softbreak.h"

namespace sbs {

struct Waypoint {
  double t = 0;
  sb_pose pose;
};

struct ToolScript {
  sb_tool_def def;
  std::vector<Waypoint> path;  // sorted by t; poses between are interpolated, held after the end
};

// The optional "render" section: how --dump frames look. Unset fields keep the defaults.
struct RenderSettings {
  int32_t width = 0, height = 0;  // pixels; 0 = the renderer's default (640 x 480)
  bool has_camera = false;        // position and target given
  double position[3] = {0, 0, 0}, target[3] = {0, 0, 0};
  double up[3] = {0, 0, 1};
  bool has_direction = false;  // no position: frame the body seen along direction
  double direction[3] = {0, 0, 0};
  double fov = 0;      // vertical degrees; 0 = the renderer's default
  int32_t every = 0;   // steps between frames; 0 = --dump-every
  std::string colour;  // "" (plain), "plain", "fragment", "strain"
  std::string tools;   // "" (translucent), "translucent", "wireframe", "hidden"
  int legend = -1;     // -1 = default (off), 0, 1
};

struct Scene {
  std::string name;
  sb_world_def world;
  std::string body_type;  // "box", "tetgen", "gmsh"
  sb_box_def box;
  std::string node_path, ele_path, msh_path;  // resolved against the scene's folder
  struct Region {
    double lo[3], hi[3];
  };
  std::vector<Region> anchor_regions;
  std::vector<int32_t> anchor_nodes;
  std::vector<ToolScript> tools;
  double duration = 1.0;
  RenderSettings render;
  // The body starts asleep where it is at rest (sb_world_sleep_resting, after the tools are
  // placed): a large body costs nothing until touched, from the first step on.
  bool sleep_at_start = false;
};

// Parses a scene file. On failure returns false with a message naming the file and the field.
bool load_scene(const std::string& path, Scene& out, std::string& error);

// Builds the world the scene describes (body, anchors, tools at their first waypoints).
// On failure returns false with the library's message; *out is NULL then.
bool build_world(const Scene& scene, sb_world** out, std::vector<int32_t>& tool_ids,
                 std::string& error);

// Pose of a scripted tool at time t (linear in position, normalised lerp in orientation).
sb_pose pose_at(const ToolScript& tool, double t);

}  // namespace sbs
