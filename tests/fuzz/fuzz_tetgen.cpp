// Fuzzes the TetGen .node/.ele loader through sb_world_load_tetgen. An input is the .node text,
// a NUL byte, then the .ele text (no NUL: both files get the whole input).
#include <cstdint>
#include <cstring>

#include "fuzz_support.hpp"
#include "softbreak/softbreak.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const uint8_t* nul = static_cast<const uint8_t*>(std::memchr(data, 0, size));
  const size_t node_size = nul ? size_t(nul - data) : size;
  const uint8_t* ele = nul ? nul + 1 : data;
  const size_t ele_size = nul ? size - node_size - 1 : size;
  const std::string node_path = sbf::write_file("input.node", data, node_size);
  const std::string ele_path = sbf::write_file("input.ele", ele, ele_size);
  const sb_world_def def = sb_default_world_def();
  sb_world* world = nullptr;
  if (sb_world_create(&def, &world) != SB_OK) std::abort();
  if (sb_world_load_tetgen(world, node_path.c_str(), ele_path.c_str()) == SB_OK) {
    sb_counts c;
    if (sb_world_get_counts(world, &c) != SB_OK || c.nodes <= 0 || c.tets <= 0) std::abort();
    if (c.nodes <= 20000) sb_world_step(world, 1);
    sbf::cut_and_step(world);
  } else if (std::strlen(sb_last_error()) == 0) {
    std::abort();
  }
  sb_world_destroy(world);
  return 0;
}
