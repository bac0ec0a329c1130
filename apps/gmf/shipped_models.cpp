// SPDX-License-Identifier: MIT
#include "shipped_models.hpp"

#include <cstdlib>
#include <system_error>

#include "gmf/core/error.hpp"

namespace gmf::app {

namespace fs = std::filesystem;

fs::path shipped_models_dir() {
    if (const char* env = std::getenv("GMF_MODELS_DIR"); env && *env) {
        if (!fs::is_directory(env)) {
            throw IoError(std::string("GMF_MODELS_DIR=") + env + ": not a folder");
        }
        return env;
    }
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        const fs::path installed = exe.parent_path().parent_path() / "share" / "gmf" / "models";
        if (fs::is_directory(installed, ec)) return installed;
    }
#ifdef GMF_SOURCE_MODELS_DIR
    if (fs::is_directory(GMF_SOURCE_MODELS_DIR, ec)) return GMF_SOURCE_MODELS_DIR;
#endif
    return {};
}

fs::path shipped_model(const std::string& model, bool gmf) {
    const fs::path dir = shipped_models_dir();
    if (dir.empty()) return {};
    const fs::path p = dir / (model + (gmf ? "+gmf" : "") + ".pt");
    return fs::exists(p) ? p : fs::path();
}

}  // namespace gmf::app
