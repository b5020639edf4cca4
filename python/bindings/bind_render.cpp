#include "bindings.hpp"
#include "convert.hpp"

namespace closerange::python {

// The render stage binds its types here.
void bind_render(nb::module_& m) { (void)m; }

}  // namespace closerange::python
