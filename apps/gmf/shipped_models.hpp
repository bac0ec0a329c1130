// SPDX-License-Identifier: MIT
// The shipped models (gmf/pipeline/shipped_models.hpp) as the gmf command finds them: the defaults
// of a learned --method given without --weights, and what `gmf experiment` uses without --models.
#pragma once

#include <filesystem>
#include <string>

namespace gmf::app {

// Where the shipped models are: $GMF_MODELS_DIR when set (it must exist), else
// <executable>/../share/gmf/models when that exists (an installed gmf), else the source tree's
// models/ this gmf was built from. Empty when none exists.
std::filesystem::path shipped_models_dir();

// <dir>/<model>.pt, or <dir>/<model>+gmf.pt with gmf; empty when that file is not there.
std::filesystem::path shipped_model(const std::string& model, bool gmf);

}  // namespace gmf::app
