#include "bindings.hpp"

NB_MODULE(_core, m) {
  m.doc() = "closerange C++ core (private: use the `closerange` package)";
  using namespace closerange::python;
  bind_core(m);
  bind_robot(m);
  bind_sensor(m);
  bind_render(m);
  bind_reach(m);
  bind_filter(m);
  bind_classify(m);
  bind_fuse(m);
  bind_map(m);
  bind_dist(m);
  bind_pipeline(m);
  bind_coverage(m);
}
