// SPDX-License-Identifier: MIT
// parse_pcd on arbitrary bytes, with and without PcdOptions::drop_nan: FormatError or a cloud that
// keeps the header's promises and survives gmf's writer (float32) unchanged up to float rounding.
#include <cstdint>

#include "fuzz_check.hpp"
#include "gmf/core/error.hpp"
#include "gmf/io/pcd.hpp"

namespace {

bool fits_float(const std::vector<Eigen::Vector3d>& v) {
    for (const auto& p : v) {
        if (p.cwiseAbs().maxCoeff() > 3.4028234e38) return false;
    }
    return true;
}

void round_trip(const gmf::PointCloud& cloud, bool binary) {
    if (!fits_float(cloud.points) || !fits_float(cloud.normals)) return;  // refused by design
    const gmf::PointCloud back =
        gmf::io::parse_pcd(gmf::io::format_pcd(cloud, binary, "fuzz.pcd"), "again.pcd");
    GMF_FUZZ_CHECK(back.size() == cloud.size());
    GMF_FUZZ_CHECK(back.has_colors() == cloud.has_colors());
    GMF_FUZZ_CHECK(back.has_normals() == cloud.has_normals());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        GMF_FUZZ_CHECK(back.points[i] == gmf::rounded_to_float(cloud.points[i]));
        if (cloud.has_normals()) {
            GMF_FUZZ_CHECK(back.normals[i] == gmf::rounded_to_float(cloud.normals[i]));
        }
        // Packed 8-bit colours are exact multiples of 1/255: they survive exactly.
        if (cloud.has_colors()) GMF_FUZZ_CHECK(back.colors[i] == cloud.colors[i]);
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view bytes = gmf::fuzz::as_bytes(data, size);
    for (const bool drop_nan : {false, true}) {
        gmf::io::PcdOptions options;
        options.drop_nan = drop_nan;
        gmf::PointCloud cloud;
        try {
            cloud = gmf::io::parse_pcd(bytes, "fuzz.pcd", options);
        } catch (const gmf::FormatError&) {
            continue;
        }
        gmf::fuzz::check_cloud(cloud);
        round_trip(cloud, /*binary=*/size % 2 == 0);
    }
    return 0;
}
