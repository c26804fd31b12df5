// C entry points for haptic rendering between steps (the contact's local linear model).
#include "base/boundary.hpp"
#include "query/query.hpp"

using namespace sb;

sb_status sb_tool_get_contact_stiffness(const sb_world* world, int32_t tool,
                                        double out_stiffness[9]) {
  SB_REQUIRE(world);
  SB_REQUIRE(out_stiffness);
  if (tool < 0 || tool >= int32_t(world->tools.size()))
    return fail(SB_ERR_RANGE, "%s: tool %d does not exist (%d created)", __func__, tool,
                int32_t(world->tools.size()));
  if (!world->tools[size_t(tool)].alive)
    return fail(SB_ERR_RANGE, "%s: tool %d was destroyed", __func__, tool);
  return guarded(__func__, [&] {
    tool_contact_stiffness(world, world->tools[size_t(tool)], out_stiffness);
    return SB_OK;
  });
}
