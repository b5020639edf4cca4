#include "bindings.hpp"
#include "convert.hpp"

namespace closerange::python {

// The sensor stage binds its types here.
void bind_sensor(nb::module_& m) { (void)m; }

}  // namespace closerange::python
