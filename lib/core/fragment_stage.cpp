#include "core/fragment_stage.hpp"

namespace sb {

int32_t fragment_contact_stage(sb_world* w, double* x1, double* v1) {
  FragmentContact& fc = w->fragments;
  // Labels follow the topology: a split or a new body bumps its version (O(tets) then).
  if (!fc.labelled || fc.version != w->topology_version) {
    fc.count = tet_fragments(w->topo, fc.tet_fragment.data());
    fragment_contact_label(fc, w->topo, w->def.fracture != 0, w->def.stretch_limit);
    fc.version = w->topology_version;
    fc.labelled = true;
  }
  // A node is put a thousandth of a cell outside the face it left through; the kept broad
  // phase is made again once a node moved 0.15 of a cell (half its margin: in the paper press a
  // tenth of a cell made it again every other step, half a cell made its lists long).
  const double skin = 1e-3 * w->median_edge, margin = 0.3 * w->median_edge;
  return fragment_contact_resolve(fc, w->topo, w->mass.data(), w->fixed.data(), skin, margin, x1,
                                  v1);
}

}  // namespace sb
