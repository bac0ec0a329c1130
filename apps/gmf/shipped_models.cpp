// SPDX-License-Identifier: MIT
#include "shipped_models.hpp"

#include <system_error>

#include "gmf/pipeline/shipped_models.hpp"

namespace gmf::app {

namespace fs = std::filesystem;

fs::path shipped_models_dir() {
    std::vector<fs::path> installed;
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) installed.push_back(exe.parent_path().parent_path() / "share" / "gmf" / "models");
    return pipeline::shipped_models_dir(installed);
}

fs::path shipped_model(const std::string& model, bool gmf) {
    return pipeline::shipped_model(shipped_models_dir(), model, gmf);
}

}  // namespace gmf::app
