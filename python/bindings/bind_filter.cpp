#include "bindings.hpp"
#include "convert.hpp"

namespace closerange::python {

// The filter stage binds its types here.
void bind_filter(nb::module_& m) { (void)m; }

}  // namespace closerange::python
