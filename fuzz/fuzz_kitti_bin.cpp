// SPDX-License-Identifier: MIT
// parse_kitti_bin on arbitrary bytes: FormatError, or one finite point per 16 bytes holding
// exactly the file's float32 values.
#include <cmath>
#include <cstdint>
#include <cstring>

#include "fuzz_check.hpp"
#include "gmf/core/error.hpp"
#include "gmf/io/kitti.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    gmf::io::KittiScan scan;
    try {
        scan = gmf::io::parse_kitti_bin(gmf::fuzz::as_bytes(data, size), "fuzz.bin");
    } catch (const gmf::FormatError&) {
        // Refused only for a ragged size or a non-finite value.
        bool non_finite = false;
        for (std::size_t k = 0; size % 16 == 0 && k < size / 4; ++k) {
            float f;
            std::memcpy(&f, data + 4 * k, 4);
            non_finite |= !std::isfinite(f);
        }
        GMF_FUZZ_CHECK(size % 16 != 0 || non_finite);
        return 0;
    }
    GMF_FUZZ_CHECK(size % 16 == 0);
    GMF_FUZZ_CHECK(scan.cloud.size() == size / 16);
    GMF_FUZZ_CHECK(scan.reflectance.size() == size / 16);
    GMF_FUZZ_CHECK(!scan.cloud.has_colors() && !scan.cloud.has_normals());
    for (std::size_t i = 0; i < scan.cloud.size(); ++i) {
        float v[4];
        std::memcpy(v, data + 16 * i, 16);  // little-endian host (x86, the only one we build on)
        GMF_FUZZ_CHECK(scan.cloud.points[i] == Eigen::Vector3d(v[0], v[1], v[2]));
        GMF_FUZZ_CHECK(scan.reflectance[i] == v[3]);
    }
    return 0;
}
