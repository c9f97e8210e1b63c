// The Python bindings (pybind11) of the compiled kernel, the module stability._kernel (built by
// setup.py): the search of kernel/kernel.hpp, whose LPs are kernel/simplex.hpp, and the pieces'
// independent bases of kernel/bases.hpp. pybind11 (and so Python.h) comes before the standard
// headers those include.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "kernel/kernel.hpp"
#include "kernel/bases.hpp"

PYBIND11_MODULE(_kernel, mod) {
  mod.doc() = "The compiled kernel of stability's fast path (see stability/backends/fast.py)";
  py::class_<Kernel>(mod, "Kernel")
      .def(py::init<int, py::array_t<int, py::array::c_style | py::array::forcecast>,
                    py::array_t<int, py::array::c_style | py::array::forcecast>, int>(),
           py::arg("m"), py::arg("members"), py::arg("point_starts"), py::arg("n_dir"))
      .def("piece_columns", [](const Kernel& k, int j) { return k.piece_columns(j); }, py::arg("piece"))
      .def_readwrite("max_iterations", &Kernel::max_iterations)
      .def("evaluate", &Kernel::evaluate, py::arg("at"), py::arg("rhs"), py::arg("rays"), py::arg("factors"),
           py::arg("threshold"), py::arg("per_direction"), py::arg("chain"), py::arg("fallback"), py::arg("progress"))
      .def("equilibrium", &Kernel::equilibrium, py::arg("at"), py::arg("rhs"), py::arg("rays"), py::arg("factors"),
           py::arg("fallback"))
      .def("batch", &Kernel::batch, py::arg("at"), py::arg("rhs"), py::arg("rays"), py::arg("factors"),
           py::arg("thresholds"), py::arg("chain"), py::arg("equilibrium_only"), py::arg("fallback"))
      .def("current_rhs", &Kernel::current_rhs)
      .def("held_points", &Kernel::held_points)
      .def("intervals", &Kernel::intervals, py::arg("at"), py::arg("rhs"), py::arg("rays"), py::arg("factors"),
           py::arg("pieces"), py::arg("held"), py::arg("fallback"));
  mod.def("independent_bases", &independent_bases, py::arg("vectors"), py::arg("rank"), py::arg("tol"),
          py::arg("strict"), py::arg("budget"));
}
