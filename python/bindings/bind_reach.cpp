#include "bindings.hpp"
#include "convert.hpp"

namespace closerange::python {

// The reach stage binds its types here.
void bind_reach(nb::module_& m) { (void)m; }

}  // namespace closerange::python
