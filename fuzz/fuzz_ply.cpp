// SPDX-License-Identifier: MIT
// parse_ply on arbitrary bytes: it either throws FormatError or returns a cloud that keeps the
// header's promises (finite points and normals, colours in [0, 1], matching lengths) and that
// gmf's writer turns into a file which reads back to the same cloud.
#include <cmath>
#include <cstdint>

#include "fuzz_check.hpp"
#include "gmf/core/error.hpp"
#include "gmf/io/ply.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace gmf::io;
    gmf::PointCloud cloud;
    try {
        cloud = parse_ply(gmf::fuzz::as_bytes(data, size), "fuzz.ply");
    } catch (const gmf::FormatError&) {
        return 0;
    }
    gmf::fuzz::check_cloud(cloud);

    // Round trip through the writer, in a format picked by the input. Points are written as double,
    // so they come back exactly; colours go through uchar, normals through float.
    const PlyFormat format = static_cast<PlyFormat>(size % 3);
    std::string again;
    try {
        again = format_ply(cloud, format, /*as_double=*/true, "fuzz.ply");
    } catch (const gmf::InvalidArgument&) {
        // Only a normal beyond float range (read from a double property) is refused.
        bool big_normal = false;
        for (const auto& n : cloud.normals) big_normal |= n.cwiseAbs().maxCoeff() > 3.4028234e38;
        GMF_FUZZ_CHECK(big_normal);
        return 0;
    }
    const gmf::PointCloud back = parse_ply(again, "again.ply");
    GMF_FUZZ_CHECK(back.size() == cloud.size());
    GMF_FUZZ_CHECK(back.has_colors() == cloud.has_colors());
    GMF_FUZZ_CHECK(back.has_normals() == cloud.has_normals());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        GMF_FUZZ_CHECK(back.points[i] == cloud.points[i]);
        if (cloud.has_normals()) {
            GMF_FUZZ_CHECK(back.normals[i] == gmf::rounded_to_float(cloud.normals[i]));
        }
        if (cloud.has_colors()) {
            GMF_FUZZ_CHECK((back.colors[i] - cloud.colors[i]).cwiseAbs().maxCoeff() <=
                           0.5 / 255 + 1e-12);
        }
    }
    return 0;
}
