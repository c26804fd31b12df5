/* softbreak_render: off-screen pictures of a softbreak world (OSMesa, no display needed).
 *
 * A plain C99 header beside softbreak.h, with the same conventions:
 *  - Every fallible call returns an sb_status; on failure sb_last_error() gives a message naming
 *    what was wrong; a renderer is left as it was, a snapshot whose capture failed is empty.
 *  - Definition structs come from sb_default_render_def() with every field filled in; change
 *    fields, then pass a pointer to sb_render_create (MuJoCo / Box2D style).
 *  - Caller buffers are owned by the caller; the renderer never keeps a pointer it was given.
 *  - Images are RGBA, 8 bits a channel, top row first, alpha 255 everywhere.
 *  - A renderer owns one OSMesa context and makes it current on the calling thread for each
 *    render call. It is not thread-safe; distinct renderers may be used from distinct threads.
 *  - Coordinates are the world's; the defaults frame the paper's 10 x 10 x 5 cm block at the
 *    origin with z up.
 *
 * Real-time use: sb_render_snapshot_capture() only copies from the world (it re-reads the
 * surface only after the topology changed), so a simulation thread can capture between steps
 * and hand the snapshot to a render thread that calls sb_render_draw_snapshot().
 */
#ifndef SOFTBREAK_SOFTBREAK_RENDER_H
#define SOFTBREAK_SOFTBREAK_RENDER_H

#include "softbreak/softbreak.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ============================================================================================
 * Definitions
 * ========================================================================================== */

typedef struct sb_renderer sb_renderer;               /* opaque: an OSMesa context + buffers */
typedef struct sb_render_snapshot sb_render_snapshot; /* opaque: a copy of what is drawn */

#define SB_RENDER_MAX_SIZE 8192 /* largest width or height in pixels */

typedef enum sb_render_colour {
  SB_RENDER_COLOUR_PLAIN = 0,    /* one material colour for the body (default) */
  SB_RENDER_COLOUR_FRAGMENT = 1, /* one colour per fragment (connected piece) */
  SB_RENDER_COLOUR_STRAIN = 2,   /* per node mean |l / l0 - 1| of its springs, viridis map */
  SB_RENDER_COLOUR_COUNT = 3
} sb_render_colour;

typedef enum sb_render_tools {
  SB_RENDER_TOOLS_TRANSLUCENT = 0, /* shaded, see-through (default) */
  SB_RENDER_TOOLS_WIREFRAME = 1,   /* the tessellation's edges */
  SB_RENDER_TOOLS_HIDDEN = 2,      /* not drawn */
  SB_RENDER_TOOLS_COUNT = 3
} sb_render_tools;

typedef struct sb_render_camera {
  double position[3]; /* eye (0.19 -0.13 0.15) */
  double target[3];   /* point at the image centre (0.05 0.05 0.02) */
  double up[3];       /* world direction shown upwards; not parallel to the view (0 0 1) */
  double fov_degrees; /* vertical field of view, in (0, 170] (30) */
} sb_render_camera;

typedef struct sb_render_style {
  sb_render_colour colour;     /* (SB_RENDER_COLOUR_PLAIN) */
  int32_t show_cracks;         /* 1 = crack faces (made by fracture) in crack_colour (1) */
  sb_render_tools tools;       /* (SB_RENDER_TOOLS_TRANSLUCENT) */
  double tool_opacity;         /* translucent tools: alpha in [0, 1] (0.35) */
  int32_t show_floor;          /* 1 = the body's faint shadow on a floor perpendicular to
                                  camera.up through the lowest anchored node (the lowest node
                                  if none are anchored) (1) */
  int32_t show_anchors;        /* 1 = anchored nodes as small dark points (1) */
  int32_t show_edges;          /* 1 = the surface triangles' edges as faint lines (1) */
  int32_t show_legend;         /* 1 = a text-free colour bar at the right in strain mode (0) */
  int32_t smooth_shading;      /* 1 = normals averaged across edges flatter than 40 degrees;
                                  0 = one normal a triangle (1) */
  int32_t lights;              /* 1 = key light only, 2 = key and fill light (2) */
  double strain_max;           /* strain shown at the top of the colour map, > 0 (0.3: l_p - 1) */
  double body_colour[3];       /* 0..1 RGB of outside faces (0.58 0.71 0.85) */
  double crack_colour[3];      /* crack faces (0.90 0.35 0.20) */
  double tool_colour[3];       /* (0.62 0.64 0.68) */
  double background_top[3];    /* vertical gradient; equal colours give a plain background */
  double background_bottom[3]; /* (0.98 0.98 0.99) to (0.86 0.87 0.89) */
} sb_render_style;

typedef struct sb_render_def {
  int32_t width;       /* image width in pixels, 1..SB_RENDER_MAX_SIZE (640) */
  int32_t height;      /* image height in pixels, 1..SB_RENDER_MAX_SIZE (480) */
  int32_t supersample; /* antialiasing: draw at this many times the size, then average, 1..4;
                          lowered if the larger image would exceed SB_RENDER_MAX_SIZE (2) */
  sb_render_camera camera;
  sb_render_style style;
  int32_t internal_cookie; /* set by sb_default_render_def(); do not touch */
} sb_render_def;

/* 640 x 480, 2x supersampling, the paper block seen obliquely from above, plain colours.
 * (never allocates) */
SB_API sb_render_def sb_default_render_def(void);

/* ============================================================================================
 * Renderer
 * ========================================================================================== */

/* Creates a renderer from def (which must come from sb_default_render_def()): an OSMesa context
 * (RGBA, 24-bit depth) and its buffers. SB_ERR_RANGE for a bad size, SB_ERR_INVALID for a bad
 * camera or style, SB_ERR_STATE if no off-screen GL context could be made.
 * (may allocate: the context and its buffers) */
SB_API sb_status sb_render_create(const sb_render_def* def, sb_renderer** out_renderer);

/* Destroys a renderer and its context; NULL is allowed and does nothing.
 * (frees; never allocates) */
SB_API void sb_render_destroy(sb_renderer* renderer);

/* Copies the renderer's current definition (size, camera, style) into *out_def.
 * (never allocates) */
SB_API sb_status sb_render_get_def(const sb_renderer* renderer, sb_render_def* out_def);

/* Replaces the camera used by later renders (checked as in sb_render_create). (never allocates) */
SB_API sb_status sb_render_set_camera(sb_renderer* renderer, const sb_render_camera* camera);

/* Replaces the style used by later renders (checked as in sb_render_create). (never allocates) */
SB_API sb_status sb_render_set_style(sb_renderer* renderer, const sb_render_style* style);

/* A camera looking along view_direction (world; need not be unit) at the centre of the world's
 * nodes' bounding box, far enough that their bounding sphere fits the image; up and fov_degrees
 * are kept from *in_out_camera, and the position and target replaced.
 * (may allocate: a copy of the positions) */
SB_API sb_status sb_render_fit_camera(const sb_renderer* renderer, const sb_world* world,
                                      const double view_direction[3],
                                      sb_render_camera* in_out_camera);

/* Draws the world's current state into rgba_out (width x height x 4 bytes, top row first).
 * SB_ERR_CAPACITY if capacity_bytes is smaller than that.
 * (may allocate: its copy of the world, and OSMesa's own) */
SB_API sb_status sb_render_world(sb_renderer* renderer, const sb_world* world, uint8_t* rgba_out,
                                 int32_t capacity_bytes);

/* Draws the world's current state and writes it as a PNG file (SB_ERR_IO names the path).
 * (may allocate) */
SB_API sb_status sb_render_world_png(sb_renderer* renderer, const sb_world* world,
                                     const char* path);

/* ============================================================================================
 * Snapshots: what a frame needs, copied out of a world, to be drawn later or elsewhere
 * ========================================================================================== */

/* Creates an empty snapshot (draws as background only). (may allocate: the snapshot) */
SB_API sb_status sb_render_snapshot_create(sb_render_snapshot** out_snapshot);

/* Destroys a snapshot; NULL is allowed and does nothing. (frees; never allocates) */
SB_API void sb_render_snapshot_destroy(sb_render_snapshot* snapshot);

/* Copies the world's node positions, anchors and tools into the snapshot, and the surface of cut
 * copies' material (sb_world_get_cut_surface, drawn instead of their faces), which moves with the
 * nodes; the surface, crack flags, fragments and springs are re-read only when the world or its
 * node, tet or spring count changed since the last capture into this snapshot (fracture always
 * adds a node). The world is
 * only read. On failure the snapshot is left empty. Never allocates while the topology and the
 * number of tools stay as they were at the last capture; a capture that re-reads the surface
 * may allocate (the buffers grow to the world's size). */
SB_API sb_status sb_render_snapshot_capture(sb_render_snapshot* snapshot, const sb_world* world);

/* As sb_render_snapshot_capture, but keeps the surface the snapshot already holds for this
 * world even if a split changed the topology: a bounded cost (a copy of the nodes) for a tick
 * that must not stall; nodes and crack faces made since then show at the next full capture.
 * The first capture of a world into the snapshot reads the surface anyway.
 * (never allocates while the node count stays within what an earlier capture held) */
SB_API sb_status sb_render_snapshot_capture_motion(sb_render_snapshot* snapshot,
                                                   const sb_world* world);

/* Draws a snapshot into rgba_out as sb_render_world does. (may allocate: OSMesa's own) */
SB_API sb_status sb_render_draw_snapshot(sb_renderer* renderer, const sb_render_snapshot* snapshot,
                                         uint8_t* rgba_out, int32_t capacity_bytes);

/* Draws a snapshot and writes it as a PNG file (SB_ERR_IO names the path). (may allocate) */
SB_API sb_status sb_render_draw_snapshot_png(sb_renderer* renderer,
                                             const sb_render_snapshot* snapshot, const char* path);

/* ============================================================================================
 * Images
 * ========================================================================================== */

/* Writes an RGBA image (width x height x 4 bytes, top row first) as an 8-bit RGB PNG file: to
 * path.tmp first, then renamed, so a reader never sees half a file. SB_ERR_IO names the path.
 * (may allocate) */
SB_API sb_status sb_render_write_png(const char* path, const uint8_t* rgba, int32_t width,
                                     int32_t height);

#ifdef __cplusplus
}
#endif

#endif /* SOFTBREAK_SOFTBREAK_RENDER_H */
