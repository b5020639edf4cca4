#include "bindings.hpp"
#include "convert.hpp"

namespace closerange::python {

// The robot stage binds its types here.
void bind_robot(nb::module_& m) { (void)m; }

}  // namespace closerange::python
