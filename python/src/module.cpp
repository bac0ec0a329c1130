// SPDX-License-Identifier: MIT
// `import gmf`: the C++ library's registration pipeline on numpy arrays (python/gmf/__init__.py
// re-exports this module, _gmf). One file per area: io.cpp, features.cpp, registration.cpp,
// metrics.cpp. The library's errors become Python exceptions with its message:
// gmf.InvalidArgument and gmf.FormatError are ValueErrors, gmf.IoError an OSError, all gmf.Error.
#include <pybind11/pybind11.h>

#include "gmf/core/error.hpp"
#include "gmf/version.hpp"

namespace gmf::python {
namespace py = pybind11;
void bind_io(py::module_& m);
void bind_features(py::module_& m);
void bind_registration(py::module_& m);
void bind_metrics(py::module_& m);
void bind_models(py::module_& m);
}  // namespace gmf::python

namespace {

// A new exception class of module m with several bases (pybind11's register_exception takes one).
PyObject* new_exception(pybind11::module_& m, const char* name, pybind11::tuple bases,
                        const char* doc) {
    const std::string qualified = std::string("gmf.") + name;
    PyObject* type = PyErr_NewExceptionWithDoc(qualified.c_str(), doc, bases.ptr(), nullptr);
    if (!type) throw pybind11::error_already_set();
    m.attr(name) = pybind11::handle(type);
    return type;
}

}  // namespace

PYBIND11_MODULE(_gmf, m) {
    namespace py = pybind11;
    m.doc() = "gmf: 3-D scan registration with learned, image-aware correspondence rejection";
    m.attr("__version__") = GMF_VERSION_STRING;
    m.attr("with_torch") = bool(GMF_WITH_TORCH);

    // Leaked on purpose: exception types live as long as the interpreter.
    static PyObject* error = new_exception(m, "Error", py::make_tuple(py::handle(PyExc_RuntimeError)),
                                           "Any error gmf reports.");
    static PyObject* invalid = new_exception(
        m, "InvalidArgument", py::make_tuple(py::handle(error), py::handle(PyExc_ValueError)),
        "A bad argument: wrong shape, dtype, range or option.");
    static PyObject* format = new_exception(
        m, "FormatError", py::make_tuple(py::handle(error), py::handle(PyExc_ValueError)),
        "A file that is not what it claims to be (names the file and the problem).");
    static PyObject* io = new_exception(
        m, "IoError", py::make_tuple(py::handle(error), py::handle(PyExc_OSError)),
        "A file that cannot be opened, read or written.");
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const gmf::InvalidArgument& e) {
            PyErr_SetString(invalid, e.what());
        } catch (const gmf::FormatError& e) {
            PyErr_SetString(format, e.what());
        } catch (const gmf::IoError& e) {
            PyErr_SetString(io, e.what());
        } catch (const gmf::Error& e) {
            PyErr_SetString(error, e.what());
        }
    });

    gmf::python::bind_io(m);
    gmf::python::bind_features(m);
    gmf::python::bind_registration(m);
    gmf::python::bind_metrics(m);
    gmf::python::bind_models(m);
}
