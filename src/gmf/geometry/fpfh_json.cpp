// SPDX-License-Identifier: MIT
#include "gmf/geometry/fpfh_json.hpp"

#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>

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
    // Strict types: nlohmann's get<int>() of 1e300 is a float-to-int cast out of range
    // (undefined behaviour), and of 2.5 a silent truncation.
    const auto read = [&](const char* key, auto* value) {
        using T = std::remove_pointer_t<decltype(value)>;
        const auto it = j.find(key);
        if (it == j.end()) return;
        bool ok = false;
        if constexpr (std::is_same_v<T, bool>) {
            ok = it->is_boolean();
            if (ok) *value = it->template get<bool>();
        } else if constexpr (std::is_integral_v<T>) {
            if (it->is_number_integer()) {
                const auto v = it->template get<std::int64_t>();
                ok = it->is_number_unsigned() ? it->template get<std::uint64_t>() <=
                                                    std::uint64_t(std::numeric_limits<T>::max())
                                              : v >= std::numeric_limits<T>::min() &&
                                                    v <= std::numeric_limits<T>::max();
                if (ok) *value = static_cast<T>(v);
            }
        } else {
            ok = it->is_number();
            if (ok) *value = it->template get<T>();
        }
        if (!ok) {
            throw InvalidArgument(what + ": FPFH option '" + key + "' = " + it->dump() +
                                  " has the wrong type or is out of range");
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
