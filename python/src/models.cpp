// SPDX-License-Identifier: MIT
// The models that ship with gmf, as the Python module finds them: $GMF_MODELS_DIR, else the
// share/gmf/models of the prefix the module was installed into, else the source tree's models/.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>

#include "arrays.hpp"
#include "gmf/pipeline/shipped_models.hpp"

namespace gmf::python {

// GMF_PYTHON_MODELS_RELATIVE: from the installed package folder (.../site-packages/gmf) to
// PREFIX/share/gmf/models, set by python/CMakeLists.txt.
std::vector<std::filesystem::path> installed_models_dirs() {
    const std::string file = py::str(py::module_::import("gmf._gmf").attr("__file__"));
    return {(std::filesystem::path(file).parent_path() / GMF_PYTHON_MODELS_RELATIVE).lexically_normal()};
}

void bind_models(py::module_& m) {
    m.def(
        "models_dir", [] { return pipeline::shipped_models_dir(installed_models_dirs()); },
        "The folder of the shipped models (empty when none is found).");
    m.def(
        "models",
        [] {
            py::list out;
            const auto dir = pipeline::shipped_models_dir(installed_models_dirs());
            if (dir.empty()) return out;
            std::vector<std::filesystem::path> files;
            for (const auto& e : std::filesystem::directory_iterator(dir))
                if (e.path().extension() == ".pt") files.push_back(e.path());
            std::sort(files.begin(), files.end());
            for (const auto& f : files) {
                const std::string name = f.stem().string();
                const auto plus = name.find("+gmf");
                py::dict d;
                d["name"] = name;
                d["model"] = name.substr(0, plus);
                d["gmf"] = plus != std::string::npos;
                d["path"] = f;
                out.append(d);
            }
            return out;
        },
        "The shipped models: a list of dicts (name, model, gmf, path); pass a path as "
        "gmf.register(..., weights=PATH), or just method=model to use it.");
}

}  // namespace gmf::python
