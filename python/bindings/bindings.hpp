#pragma once
//! One bind function per stage folder; module.cpp calls them in pipeline order.
#include <nanobind/nanobind.h>

namespace closerange::python {
namespace nb = nanobind;
void bind_core(nb::module_& m);
void bind_robot(nb::module_& m);
void bind_sensor(nb::module_& m);
void bind_render(nb::module_& m);
void bind_reach(nb::module_& m);
void bind_filter(nb::module_& m);
void bind_classify(nb::module_& m);
void bind_fuse(nb::module_& m);
void bind_map(nb::module_& m);
void bind_dist(nb::module_& m);
void bind_pipeline(nb::module_& m);
void bind_coverage(nb::module_& m);
}  // namespace closerange::python
