#include "bindings.hpp"
#include "convert.hpp"

namespace closerange::python {

// The classify stage binds its types here.
void bind_classify(nb::module_& m) { (void)m; }

}  // namespace closerange::python
