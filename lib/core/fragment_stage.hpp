// The glue that runs fragment contact (contact/fragment_contact.hpp) over the world: labels the
// fragments again when the topology changed, then resolves the nodes of one fragment out of the
// tets of the others in the substep's new state.
#pragma once
#include "state/world.hpp"

namespace sb {

// After the tools' contact of a substep, on (x1, v1). Returns the projections made.
int32_t fragment_contact_stage(sb_world* w, double* x1, double* v1);

}  // namespace sb
