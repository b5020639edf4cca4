#include "bindings.hpp"
#include "convert.hpp"

namespace closerange::python {

// The dist stage binds its types here.
void bind_dist(nb::module_& m) { (void)m; }

}  // namespace closerange::python
