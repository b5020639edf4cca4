#include "bindings.hpp"
#include "convert.hpp"

namespace closerange::python {

// The fuse stage binds its types here.
void bind_fuse(nb::module_& m) { (void)m; }

}  // namespace closerange::python
