#include "bindings.hpp"
#include "convert.hpp"

namespace closerange::python {

// The map stage binds its types here.
void bind_map(nb::module_& m) { (void)m; }

}  // namespace closerange::python
