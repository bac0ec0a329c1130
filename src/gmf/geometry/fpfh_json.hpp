// SPDX-License-Identifier: MIT
// FPFHOptions as JSON, the form run logs, correspondence caches and prepared.json record them in,
// so a cache prepared with one voxel is read back with that voxel.
#pragma once

#include <nlohmann/json.hpp>

#include "gmf/geometry/fpfh.hpp"

namespace gmf::geometry {

// {voxel_size, normal_radius, normal_max_nn, feature_radius, feature_max_nn, l2_normalize}.
nlohmann::json fpfh_options_json(const FPFHOptions& o);

// The inverse; keys that are absent keep FPFHOptions' defaults. InvalidArgument naming `what`
// and the key when a value has the wrong type, or when the result does not validate.
FPFHOptions fpfh_options_from_json(const nlohmann::json& j, const std::string& what);

}  // namespace gmf::geometry
