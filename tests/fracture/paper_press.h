/* The tool of the paper's scripted presses as server/scenes/paper-*.json define them: the
 * default sphere (Fig. 5) or a cylinder of radius 1 cm and half length 8 cm lying along y
 * (Fig. 6), over the middle of the default block, going linearly from *z0 to *z1 over 3 s.
 * Shared by test_force_continuity.c and bench_continuity.cpp (C and C++). */
#ifndef SOFTBREAK_TESTS_PAPER_PRESS_H
#define SOFTBREAK_TESTS_PAPER_PRESS_H

#include "softbreak/softbreak.h"

static inline sb_tool_def paper_press_tool(int cylinder, double* z0, double* z1) {
  sb_tool_def tool = sb_default_tool_def();
  *z0 = 0.08, *z1 = 0.02;
  if (cylinder) {
    tool.shape = SB_TOOL_CYLINDER;
    tool.radius = 0.01, tool.half_length = 0.08;
    tool.pose.orientation[0] = tool.pose.orientation[1] = 0.7071067811865476;
    tool.pose.orientation[2] = tool.pose.orientation[3] = 0;
    *z0 = 0.07, *z1 = 0.015;
  }
  tool.pose.position[0] = tool.pose.position[1] = 0.05, tool.pose.position[2] = *z0;
  return tool;
}

#endif
