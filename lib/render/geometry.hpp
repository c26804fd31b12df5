// What a frame draws, as flat float arrays for GL client arrays: the body's surface with normals
// and colours per triangle corner, its edges, and the tools tessellated in world coordinates.
// No GL here, so it can be tested and timed alone.
#pragma once
#include <cstdint>
#include <vector>

#include "snapshot.hpp"
#include "softbreak/softbreak_render.h"

namespace sbr {

// Unindexed triangles (normals and colours per corner, so flat and creased shading need no
// vertex splitting) and line segments.
struct Mesh {
  std::vector<float> pos, nrm, col;  // 3, 3 and 4 floats per corner
  std::vector<float> lines;          // 3 floats per line end
  void clear() { pos.clear(), nrm.clear(), col.clear(), lines.clear(); }
  int32_t corners() const { return int32_t(pos.size() / 3); }
  void add(const double p[3], const double n[3], const float c[4]);
};

// Viridis (van der Walt and Smith's perceptual map) at t in [0, 1], clamped.
void viridis(double t, float out[3]);

// Mean |l / l0 - 1| of each node's springs (0 for a node without springs).
void node_strain(const Snapshot& s, std::vector<float>& out);

struct BodyScratch {
  std::vector<double> face_normal;   // 3 per triangle, area-weighted
  std::vector<int32_t> first, next;  // node -> incident triangle corners
  std::vector<float> strain;         // per node
};

// The body's surface as coloured triangles (the faces of cut copies replaced by their material's
// cut surface), and (when style.show_edges) each surface edge once.
void build_body(const Snapshot& s, const sb_render_style& style, BodyScratch& scratch, Mesh& out);

// A tool's closed surface (outward normals) and, for wireframes, its edges, in world coordinates.
void build_tool(const ToolShape& t, const float rgba[4], Mesh& out);

// Bounding sphere radius of a tool about its centre.
double tool_bounding_radius(const ToolShape& t);

// Fragment colours: index 0 is the plain body colour, the rest a muted palette without reds.
void fragment_colour(int32_t fragment, const double body[3], float out[3]);

}  // namespace sbr
