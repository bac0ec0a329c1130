// SPDX-License-Identifier: MIT
// The models that ship with gmf (the repository's models/ folder: trained by us on the built-in
// synthetic data, float16; models/README.md says how). They are the defaults of a learned method
// given without weights, for the gmf command and the Python package alike.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace gmf::pipeline {

// Where the shipped models are: $GMF_MODELS_DIR when set (it must exist: IoError otherwise), else
// the first of `installed` that exists (the gmf command passes <executable>/../share/gmf/models,
// the Python module the share/gmf/models of its own prefix), else the source tree's models/ this
// gmf was built from. Empty when none exists.
std::filesystem::path shipped_models_dir(const std::vector<std::filesystem::path>& installed = {});

// <dir>/<model>.pt, or <dir>/<model>+gmf.pt with gmf; empty when dir is empty or the file is not
// there.
std::filesystem::path shipped_model(const std::filesystem::path& dir, const std::string& model,
                                    bool gmf);

}  // namespace gmf::pipeline
