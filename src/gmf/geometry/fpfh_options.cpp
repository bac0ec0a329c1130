// SPDX-License-Identifier: MIT
// FPFHOptions' own methods, apart from the descriptor code so that readers of recorded options
// (geometry/fpfh_json.hpp, the prepared.json fuzzer) need no Open3D.
#include <cmath>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/geometry/fpfh.hpp"  // FPFHOptions

namespace gmf::geometry {

namespace {

void check_radius(double r, const char* field) {
    if (!(r > 0.0) || !std::isfinite(r)) {
        throw InvalidArgument(std::string("FPFHOptions.") + field + " = " + std::to_string(r) +
                              ": must be finite and > 0");
    }
}

void check_max_nn(int nn, const char* field) {
    if (nn < 3) {
        throw InvalidArgument(std::string("FPFHOptions.") + field + " = " + std::to_string(nn) +
                              ": must be >= 3");
    }
}

}  // namespace

FPFHOptions FPFHOptions::for_voxel(double voxel_size) {
    FPFHOptions o;
    o.voxel_size = voxel_size;
    o.normal_radius = 2 * voxel_size;
    o.feature_radius = 5 * voxel_size;
    return o;
}

void FPFHOptions::validate() const {
    if (!(voxel_size >= 0.0) || !std::isfinite(voxel_size)) {
        throw InvalidArgument("FPFHOptions.voxel_size = " + std::to_string(voxel_size) +
                              ": must be finite and >= 0");
    }
    check_radius(normal_radius, "normal_radius");
    check_max_nn(normal_max_nn, "normal_max_nn");
    check_radius(feature_radius, "feature_radius");
    check_max_nn(feature_max_nn, "feature_max_nn");
}

}  // namespace gmf::geometry
