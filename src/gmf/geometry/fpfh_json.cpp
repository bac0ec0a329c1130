// SPDX-License-Identifier: MIT
#include "gmf/geometry/fpfh_json.hpp"

#include <string>

#include "gmf/core/error.hpp"

namespace gmf::geometry {

nlohmann::json fpfh_options_json(const FPFHOptions& o) {
    return {{"voxel_size", o.voxel_size},         {"normal_radius", o.normal_radius},
            {"normal_max_nn", o.normal_max_nn},   {"feature_radius", o.feature_radius},
            {"feature_max_nn", o.feature_max_nn}, {"l2_normalize", o.l2_normalize}};
}

FPFHOptions fpfh_options_from_json(const nlohmann::json& j, const std::string& what) {
    if (!j.is_object()) throw InvalidArgument(what + ": the FPFH options are not a JSON object");
    FPFHOptions o;
    const auto read = [&](const char* key, auto* value) {
        if (!j.contains(key)) return;
        try {
            *value = j.at(key).get<std::remove_pointer_t<decltype(value)>>();
        } catch (const nlohmann::json::exception&) {
            throw InvalidArgument(what + ": FPFH option '" + key + "' = " + j.at(key).dump() +
                                  " has the wrong type");
        }
    };
    read("voxel_size", &o.voxel_size);
    read("normal_radius", &o.normal_radius);
    read("normal_max_nn", &o.normal_max_nn);
    read("feature_radius", &o.feature_radius);
    read("feature_max_nn", &o.feature_max_nn);
    read("l2_normalize", &o.l2_normalize);
    try {
        o.validate();
    } catch (const InvalidArgument& e) {
        throw InvalidArgument(what + ": " + e.what());
    }
    return o;
}

}  // namespace gmf::geometry
