// Fuzzes the Gmsh .msh loader (2.2, 4.0, 4.1 ASCII) through sb_world_load_gmsh: any bytes must
// load or be refused with a status and a message, never crash; a loaded body must step, and be
// cut by a plane and step again.
#include <cstdint>
#include <cstring>

#include "fuzz_support.hpp"
#include "softbreak/softbreak.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = sbf::write_file("input.msh", data, size);
  const sb_world_def def = sb_default_world_def();
  sb_world* world = nullptr;
  if (sb_world_create(&def, &world) != SB_OK) std::abort();
  if (sb_world_load_gmsh(world, path.c_str()) == SB_OK) {
    sb_counts c;
    if (sb_world_get_counts(world, &c) != SB_OK || c.nodes <= 0 || c.tets <= 0) std::abort();
    if (c.nodes <= 20000) sb_world_step(world, 1);  // may be refused as unstable, never crash
    sbf::cut_and_step(world);
  } else if (std::strlen(sb_last_error()) == 0) {
    std::abort();  // a refusal names its reason
  }
  sb_world_destroy(world);
  return 0;
}
