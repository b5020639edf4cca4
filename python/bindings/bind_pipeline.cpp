#include "bindings.hpp"
#include "convert.hpp"

namespace closerange::python {

// The pipeline stage binds its types here.
void bind_pipeline(nb::module_& m) { (void)m; }

}  // namespace closerange::python
