// SPDX-License-Identifier: MIT
#include "gmf/pipeline/shipped_models.hpp"

#include <cstdlib>
#include <system_error>

#include "gmf/core/error.hpp"

namespace gmf::pipeline {

namespace fs = std::filesystem;

fs::path shipped_models_dir(const std::vector<fs::path>& installed) {
    if (const char* env = std::getenv("GMF_MODELS_DIR"); env && *env) {
        if (!fs::is_directory(env)) {
            throw IoError(std::string("GMF_MODELS_DIR=") + env + ": not a folder");
        }
        return env;
    }
    std::error_code ec;
    for (const fs::path& dir : installed) {
        if (fs::is_directory(dir, ec)) return dir;
    }
#ifdef GMF_SOURCE_MODELS_DIR
    if (fs::is_directory(GMF_SOURCE_MODELS_DIR, ec)) return GMF_SOURCE_MODELS_DIR;
#endif
    return {};
}

fs::path shipped_model(const fs::path& dir, const std::string& model, bool gmf) {
    if (dir.empty()) return {};
    const fs::path p = dir / (model + (gmf ? "+gmf" : "") + ".pt");
    return fs::exists(p) ? p : fs::path();
}

}  // namespace gmf::pipeline
