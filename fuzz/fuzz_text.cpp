// SPDX-License-Identifier: MIT
// The small text formats on the same arbitrary text: camera intrinsics, RGB-D pose, KITTI
// calib.txt and KITTI poses. Each throws FormatError or returns what its header promises.
#include <cmath>
#include <cstdint>

#include "fuzz_check.hpp"
#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/io/kitti.hpp"
#include "gmf/io/rgbd.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace gmf::io;
    const std::string_view text = gmf::fuzz::as_bytes(data, size);
    try {
        const gmf::PinholeIntrinsics K = parse_intrinsics(text, "camera-intrinsics.txt", 640, 480);
        GMF_FUZZ_CHECK(K.width == 640 && K.height == 480);
        GMF_FUZZ_CHECK(K.fx > 0 && K.fy > 0 && std::isfinite(K.fx) && std::isfinite(K.fy));
        GMF_FUZZ_CHECK(std::isfinite(K.cx) && std::isfinite(K.cy));
    } catch (const gmf::FormatError&) {
    }
    try {
        const Eigen::Matrix4d T = parse_pose(text, "frame.pose.txt");  // also the --gt reader
        GMF_FUZZ_CHECK(gmf::is_rigid(T, 1e-2));
        GMF_FUZZ_CHECK((T.topRightCorner<3, 1>().cwiseAbs().maxCoeff() <= 1e7));
    } catch (const gmf::FormatError&) {
    }
    try {
        const KittiCalib c = parse_kitti_calib(text, "calib.txt");
        GMF_FUZZ_CHECK(c.has_Tr || c.has_P[0] || c.has_P[1] || c.has_P[2] || c.has_P[3]);
        for (const auto& P : c.P) GMF_FUZZ_CHECK(P.allFinite());
        GMF_FUZZ_CHECK(c.Tr_velo_to_cam.allFinite());
        GMF_FUZZ_CHECK(c.Tr_velo_to_cam.row(3) == Eigen::RowVector4d(0, 0, 0, 1));
    } catch (const gmf::FormatError&) {
    }
    try {
        for (const Eigen::Matrix4d& T : parse_kitti_poses(text, "00.txt")) {
            GMF_FUZZ_CHECK(T.allFinite());
            GMF_FUZZ_CHECK(T.row(3) == Eigen::RowVector4d(0, 0, 0, 1));
        }
    } catch (const gmf::FormatError&) {
    }
    return 0;
}
